#!/usr/bin/env python3
"""PointCloud2 at fixed rates: the particle_sim node -> an rclpy subscriber, for both QoS, and the
node's memory with a slow and then a departed subscriber (RSS every second; flat = no growth).
(The transport's ceilings, beside the loopback's and the subscriber's, are bench/cloud_ceiling.py.) Run inside a loopback-only network namespace:

    bash tests/e2e/netns.sh .venv/bin/python bench/ros_bench.py --out target/ros_bench.json

Loss: for `reliable`, messages the node wrote (its stats' publish count) that never arrived; for
`sensor` (best effort) the same count. The node's own cloud rate is in its stats.
"""
import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy, qos_profile_sensor_data
from sensor_msgs.msg import PointCloud2

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(os.environ.get("PARTICLE_SIM_BIN") or Path(os.environ.get("CARGO_TARGET_DIR") or ROOT / "target") / "release" / "particle_sim")
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)


def qos_of(name):
    return qos_profile_sensor_data if name == "sensor" else RELIABLE


def rss_mb(pid):
    try:
        for line in open(f"/proc/{pid}/status"):
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None


class Receiver:
    def __init__(self, node, topic, qos, slow=0.0):
        self.times, self.bytes, self.slow = [], 0, slow
        node.create_subscription(PointCloud2, topic, self.cb, qos_of(qos))

    def cb(self, m):
        self.times.append(time.monotonic())
        self.bytes += len(m.data)
        if self.slow:
            time.sleep(self.slow)


def spin(ex, seconds, every=None):
    t0 = time.monotonic()
    next_tick = t0
    while time.monotonic() - t0 < seconds:
        ex.spin_once(timeout_sec=0.005)
        if every and time.monotonic() >= next_tick:
            every()
            next_tick += 1.0


def node_run(points, rate, qos, seconds, domain, slow=0.0, extra=(), leave_after=None):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), RUST_LOG="warn")
    args = [str(BIN), "run", "--backend", "cpu", "--preset", "cuda-sample", "--particles", str(points),
            "--publish-rate", str(rate), "--qos", qos, *extra]
    proc = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("bench_sub", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    from particle_sim_msgs.msg import SimStats
    stats = []
    node.create_subscription(SimStats, "/stats", lambda m: stats.append(m), RELIABLE)
    rx = Receiver(node, "/particles", qos, slow)
    t0 = time.monotonic()
    while not rx.times and time.monotonic() - t0 < 60:
        ex.spin_once(timeout_sec=0.05)
    warm = time.monotonic()
    spin(ex, 2.0)
    n0, b0, s0 = len(rx.times), rx.bytes, (stats[-1] if stats else None)
    mem = []
    t_start = time.monotonic()
    spin(ex, leave_after or seconds, every=lambda: mem.append(rss_mb(proc.pid)))
    t_end = time.monotonic()
    n1, b1, s1 = len(rx.times), rx.bytes, (stats[-1] if stats else None)
    if leave_after:
        # The subscriber goes away; the node keeps publishing to nobody.
        node.destroy_node()
        t1 = time.monotonic()
        while time.monotonic() - t1 < seconds - leave_after:
            mem.append(rss_mb(proc.pid))
            time.sleep(1.0)
        node = rclpy.create_node("bench_after", context=ctx)
    proc.send_signal(signal.SIGINT)
    t_sig = time.monotonic()
    proc.wait(timeout=20)
    exit_s = time.monotonic() - t_sig
    ex.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=ctx)
    got = n1 - n0
    secs = t_end - t_start
    # The node's stats carry its measured cloud rate (clouds written per second).
    window = [s for s in stats if s0 is not None and s.step > s0.step and (s1 is None or s.step <= s1.step)]
    pub_rate = sum(s.publish_rate for s in window) / len(window) if window else 0.0
    sent = pub_rate * secs
    return {
        "source": "particle_sim", "points": points, "qos": qos, "target_hz": rate, "seconds": round(secs, 2),
        "received_hz": round(got / secs, 1), "MB_per_s": round((b1 - b0) / secs / 1e6, 1),
        "node_publish_hz": round(pub_rate, 1), "loss": round(max(0.0, 1 - got / sent), 3) if sent else None,
        "steps_per_second": round(s1.steps_per_second, 1) if s1 else None, "backend": s1.backend if s1 else None,
        "rss_mb_first_last_max": [round(m, 1) for m in (mem[1], mem[-1], max(mem))] if len(mem) > 2 else mem,
        "rss_mb_series": [round(m, 1) for m in mem if m is not None],
        "slow_subscriber_s": slow, "startup_s": round(warm - t0, 1), "exit_s": round(exit_s, 2), "exit_code": proc.returncode,
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(ROOT / "target" / "ros_bench.json"))
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--soak", type=float, default=120.0, help="seconds of the memory run (0: skip)")
    ap.add_argument("--only", default="", help="run only cases whose 'points/qos' contains this, e.g. 1048576/sensor")
    ap.add_argument("--big-rtf", type=float, default=2.0, help="realtime factor of the 1,048,576 case (2: 4 steps/s)")
    a = ap.parse_args()
    results, dom = [], 60
    # cuda-sample scene (dt 0.5): realtime factor 50 asks for 100 steps/s at 65,536 particles,
    # 2 for 4 steps/s at 1,048,576 (what this machine's CPUs sustain while publishing).
    # The 1M scene keeps the sample's density in a larger box (as `bench --sweep` does).
    big = ("--set", "world_min=-4,-4,-4", "--set", "world_max=4,4,4")
    for points, rate, rtf, box in [(65_536, 60, 50, ()), (1_048_576, 10, a.big_rtf, big)]:
        for qos in ["sensor", "reliable"]:
            if a.only and a.only not in f"{points}/{qos}" or a.only.startswith("soak"):
                continue
            dom += 1
            r = node_run(points, rate, qos, a.seconds, dom, extra=("--realtime-factor", str(rtf), *box))
            print(json.dumps(r), flush=True)
            results.append(r)
    if a.soak <= 0:
        Path(a.out).write_text(json.dumps(results, indent=1))
        return
    # Memory: 65,536 points with a slow subscriber (50 ms per message), then with the subscriber
    # gone (second half), for both QoS; RSS every second.
    for qos in ["sensor", "reliable"]:
        if a.only and a.only not in f"soak/{qos}":
            continue
        dom += 1
        r = node_run(65_536, 60, qos, a.soak, dom, slow=0.05, extra=("--realtime-factor", "50"), leave_after=a.soak / 2)
        print(json.dumps(r), flush=True)
        results.append(r)
    Path(a.out).write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    sys.exit(main())
