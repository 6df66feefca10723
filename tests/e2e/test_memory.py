"""The node's memory under slow, frozen and departed readers, through rclpy."""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path


from conftest import big_buffers_env, rss_mb


def main_thread_cpu(pid):
    """User + system CPU seconds of process `pid`'s main thread (where rclpy takes messages)."""
    fields = open(f"/proc/{pid}/task/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_reliable_qos_memory_stays_flat(ros, start_node, domain):
    # 65,536 points (786 KB a cloud) at 15 Hz to a reliable subscriber in its own process: the
    # node holds at most its KeepLast depth of clouds (the unpatched RustDDS held 6 s of them,
    # ~70 MB at this rate). (The subscriber is a process of its own: an rclpy subscriber in this
    # one stalled inside Fast DDS's take at 30-60 Hz in a few of many runs on 2 cores, which held
    # the whole suite; now such a stall is this test's failure, not a hang.)
    node = start_node("--backend", "cpu", "--preset", "cuda-sample", "--particles", "65536", "--qos", "reliable",
                      "--publish-rate", "15", "--realtime-factor", "1")
    reader, got = listener(domain, "reliable")
    try:
        ros.spin_until(lambda: len(got) >= 1, 30, "a reliable cloud")
        first, peak, n0 = rss_mb(node.proc.pid), 0.0, len(got)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 14.0:
            ros.spin_for(0.5)
            peak = max(peak, rss_mb(node.proc.pid))
        rate = (len(got) - n0) / (time.monotonic() - t0)
        assert peak - first < 40, f"node RSS grew from {first:.0f} to {peak:.0f} MB in 14 s"
        # The status line (every 5 s) counts the subscriber.
        assert "clouds/s to 1 subscriber" in node.output(), node.output()[-500:]
        # And the reliable stream kept flowing.
        assert rate > 5, f"reliable clouds arrive at {rate:.1f} Hz"
    finally:
        reader.kill()


def listener(domain, reliability):
    """A cloud_listener.py process (with the large-cloud buffers users are told to give it) and the
    list its received clouds' sizes go into."""
    env = big_buffers_env(dict(os.environ, ROS_DOMAIN_ID=str(domain)))
    proc = subprocess.Popen([sys.executable, str(Path(__file__).parent / "cloud_listener.py"), "/particles", reliability, "10"],
                            stdout=subprocess.PIPE, text=True, env=env)
    got = []
    threading.Thread(target=lambda: [got.append(int(line.split()[1])) for line in proc.stdout], daemon=True).start()
    return proc, got


def test_a_frozen_reliable_reader_costs_at_most_its_history(ros, start_node, domain):
    # 1,048,576 points (12 MB a cloud), reliable KeepLast 10, one reader SIGSTOPped: the node holds
    # at most its depth of clouds for it (vendor/rustdds/PATCHED.md, KeepLast; before, the frozen
    # reader's clouds piled up until its lease ran out, ~60 MB/s here), keeps publishing to the
    # other reader, and the frozen one gets new clouds once resumed.
    node = start_node("--backend", "cpu", "--preset", "cuda-sample", "--particles", "1048576", "--qos", "reliable",
                      "--publish-rate", "5", "--realtime-factor", "0.001")
    frozen, got = listener(domain, "reliable")
    live, other = listener(domain, "reliable")
    try:
        ros.spin_until(lambda: len(got) >= 3 and len(other) >= 3, 60, "clouds at both readers")
        cloud_mb = got[-1] / 2**20
        # The live reader's delivery with both readers live first, then while the other is frozen
        # (both printed). With the OS's default 212 KB receive buffers delivery swung from 6 to 37
        # clouds in 8 s and a resumed reader could fall behind for good; with the buffers users are
        # told to give large-cloud readers it is the publish rate (docs/journal/resumed-reader.md).
        n_other = len(other)
        ros.spin_for(8.0)
        baseline = len(other) - n_other
        frozen.send_signal(signal.SIGSTOP)
        base, peak, n_other = rss_mb(node.proc.pid), 0.0, len(other)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 12.0:
            ros.spin_for(0.5)
            peak = max(peak, rss_mb(node.proc.pid))
        during = len(other) - n_other
        print(f"live reader: {baseline} clouds in 8 s before the freeze, {during} in 12 s during it")
        assert peak - base < 10 * cloud_mb + 40, f"RSS {base:.0f} -> {peak:.0f} MB with a frozen reader ({cloud_mb:.1f} MB clouds)"
        assert during >= 5, f"the other reader got {during} clouds while one was frozen ({baseline} in 8 s before)"
        n = len(got)
        frozen.send_signal(signal.SIGCONT)
        t0, cpu0 = time.monotonic(), main_thread_cpu(frozen.pid)
        try:
            ros.spin_until(lambda: len(got) > n + 2, 60, "clouds at the resumed reader")
        except AssertionError:
            # Fast DDS 3.2 (the rclpy wheels') can hand a resumed reader a sample whose payload it
            # has already released, when a HEARTBEAT's first sequence number passes a sample it
            # had only in part (as KeepLast makes it do): its take then fails to deserialize and
            # retries forever, its main thread busy and silent (eProsima/Fast-DDS#6500, the gap
            # #2239 describes; backtrace in docs/journal/resumed-reader.md). That reader is lost whatever the
            # writer does. Anything else, a reader idle in its wait set, is this node's fault.
            busy = (main_thread_cpu(frozen.pid) - cpu0) / (time.monotonic() - t0)
            assert busy > 0.2, f"the resumed reader got {len(got) - n} clouds in 60 s, its main thread idle ({busy:.2f} CPU s/s)"
            print(f"the resumed reader is stuck in Fast DDS's take loop ({busy:.2f} CPU s/s); a new reader must be served")
            late, fresh = listener(domain, "reliable")
            try:
                ros.spin_until(lambda: len(fresh) >= 3, 60, "clouds at a reader started after the freeze")
            finally:
                late.kill()
        assert node.proc.poll() is None
    finally:
        frozen.kill()
        live.kill()
