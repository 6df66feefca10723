#!/usr/bin/env python3
"""Cloud transport ceiling (BENCHMARKS.md, "Large clouds"): for each cloud size and QoS, the asked
publish rate steps up until the rclpy subscriber, in its own process, receives less than 99% of
it. Beside it, in the same run: the loopback's raw UDP ceiling (60 KB datagrams between two
processes) and the subscriber's own decode ceiling (rclpy deserializing a PointCloud2 of that
size), so each limit can be attributed. The simulation is nearly still (realtime factor 0.001)
so that the node's CPU goes to the cloud. Several node binaries (`--bin NAME=PATH`) run side by
side for an A/B. Run inside the loopback-only namespace (bench/cloud_ceiling.sh does).

Each result is one JSON line: bin, points, qos, asked_hz, received_hz, MB_per_s, loss (of the
clouds the node wrote), node_cpu_pct, node_rss_mb, subscriber_cpu_pct (the rclpy process).
"""
import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy

ROOT = Path(__file__).resolve().parents[1]
LISTENER = ROOT / "tests" / "e2e" / "cloud_listener.py"
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
# Up to the node's largest publish_rate (1,000 Hz).
LADDER = {65536: [300, 500, 700, 1000], 1048576: [30, 45, 60, 80, 100, 130, 160, 200],
          4194304: [2, 4, 6, 10, 15, 25, 35, 50]}
TICK = os.sysconf("SC_CLK_TCK")


def proc_stat(pid):
    """(cpu seconds, RSS MB) of a process."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    cpu = (int(fields[11]) + int(fields[12])) / TICK
    rss = int(fields[21]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    return cpu, rss


def udp_ceiling(seconds=3.0, size=60_000):
    """Bytes/s of `size`-byte datagrams from one process to another on loopback."""
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 64 << 20)
    rx.bind(("127.0.0.1", 0))
    port = rx.getsockname()[1]
    code = (f"import socket,time\ns=socket.socket(socket.AF_INET,socket.SOCK_DGRAM)\nb=bytes({size})\n"
            f"end=time.monotonic()+{seconds + 1.0}\nwhile time.monotonic()<end:\n"
            f"  try: s.sendto(b,('127.0.0.1',{port}))\n  except OSError: pass\n")
    sender = subprocess.Popen([sys.executable, "-c", code])
    rx.settimeout(2.0)
    buf = bytearray(size + 100)
    rx.recv_into(buf)
    got, t0 = 0, time.monotonic()
    while time.monotonic() - t0 < seconds:
        try:
            got += rx.recv_into(buf)
        except socket.timeout:
            break
    secs = time.monotonic() - t0
    sender.wait()
    return got / secs


def decode_ceiling(points, point_step):
    """Clouds/s an rclpy subscriber can deserialize at this size (a subprocess: its own core)."""
    code = f"""
import time
from rclpy.serialization import serialize_message, deserialize_message
from sensor_msgs.msg import PointCloud2, PointField
m = PointCloud2(height=1, width={points}, point_step={point_step}, row_step={point_step * points}, is_dense=True)
m.fields = [PointField(name=n, offset=4 * i, datatype=7, count=1) for i, n in enumerate('xyz')]
m.data = bytes({point_step * points})
raw = serialize_message(m)
n, t0 = 0, time.monotonic()
while time.monotonic() - t0 < 2.0:
    deserialize_message(raw, PointCloud2)
    n += 1
print(n / (time.monotonic() - t0))
"""
    return float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)


class Listener:
    """tests/e2e/cloud_listener.py in its own process; counts clouds and bytes."""

    def __init__(self, domain, qos):
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
        self.proc = subprocess.Popen([sys.executable, str(LISTENER), "/particles", qos, "10"], stdout=subprocess.PIPE, text=True, env=env)
        self.count, self.bytes = 0, 0
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stdout:
            self.count, b = int(line.split()[0]), int(line.split()[1])
            self.bytes += b

    def stop(self):
        self.proc.kill()
        self.proc.wait()


def set_param(ex, cli, p):
    fut = cli.call_async(SetParameters.Request(parameters=[p]))
    ex.spin_until_future_complete(fut, timeout_sec=10)
    return fut.done() and fut.result().results[0].successful


def set_rate(ex, cli, rate):
    p = Parameter(name="publish_rate", value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(rate)))
    assert set_param(ex, cli, p), f"publish_rate {rate} not set"


def ceiling(name, binary, points, qos, domain, window, out):
    from particle_sim_msgs.msg import SimStats
    ladder = LADDER[points]
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), RUST_LOG="warn")
    node_proc = subprocess.Popen([binary, "run", "--backend", "cpu", "--preset", "cuda-sample", "--particles", str(points),
                                  "--realtime-factor", "0.001", "--qos", qos, "--publish-rate", str(ladder[0])],
                                 env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("ceiling_bench", context=ctx)
    stats = []
    node.create_subscription(SimStats, "/stats", stats.append, RELIABLE)
    cli = node.create_client(SetParameters, "/particle_sim/set_parameters")
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    listener = Listener(domain, qos)
    rows = []
    try:
        t0 = time.monotonic()
        while (listener.count < 2 or not cli.service_is_ready()) and time.monotonic() - t0 < 90:
            ex.spin_once(timeout_sec=0.1)
        if listener.count < 2:
            raise RuntimeError(f"{name} {points} {qos}: no clouds in 90 s")
        # Every particle in the cloud (a binary without cloud_max_points refuses: it has no cap).
        every = Parameter(name="cloud_max_points", value=ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=0))
        set_param(ex, cli, every)
        for rate in ladder:
            set_rate(ex, cli, rate)
            t1 = time.monotonic()
            while time.monotonic() - t1 < 1.0:
                ex.spin_once(timeout_sec=0.05)
            n0, b0, c0, s0 = listener.count, listener.bytes, proc_stat(node_proc.pid)[0], len(stats)
            l0 = proc_stat(listener.proc.pid)[0]
            # At least 30 clouds a step: at 2 Hz, 3 s would count 6, each one 17% of the rate.
            ts, span = time.monotonic(), max(window, 30.0 / rate)
            while time.monotonic() - ts < span:
                ex.spin_once(timeout_sec=0.05)
            secs = time.monotonic() - ts
            n1, b1, (c1, rss) = listener.count, listener.bytes, proc_stat(node_proc.pid)
            l1 = proc_stat(listener.proc.pid)[0]
            published = [s.publish_rate for s in stats[s0:]]
            pub_hz = sum(published) / len(published) if published else 0.0
            got_hz = (n1 - n0) / secs
            row = {"bin": name, "points": points, "qos": qos, "asked_hz": rate, "received_hz": round(got_hz, 1),
                   "node_publish_hz": round(pub_hz, 1), "MB_per_s": round((b1 - b0) / secs / 1e6, 1),
                   "loss": round(max(0.0, 1 - got_hz / pub_hz), 3) if pub_hz else None,
                   "node_cpu_pct": round(100 * (c1 - c0) / secs), "node_rss_mb": round(rss),
                   "subscriber_cpu_pct": round(100 * (l1 - l0) / secs)}
            print(json.dumps(row), flush=True)
            out.write(json.dumps(row) + "\n")
            out.flush()
            rows.append(row)
            if got_hz < 0.99 * rate:
                break
    finally:
        listener.stop()
        node_proc.send_signal(signal.SIGINT)
        try:
            node_proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            node_proc.kill()
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", action="append", default=[], help="NAME=PATH of a node binary (repeatable)")
    ap.add_argument("--sizes", default="65536,1048576,4194304")
    ap.add_argument("--qos", default="sensor,reliable")
    ap.add_argument("--window", type=float, default=3.0, help="seconds measured at each rate (at least 30 clouds' worth)")
    ap.add_argument("--out", default=str(ROOT / "target" / "cloud_ceiling.jsonl"))
    a = ap.parse_args()
    bins = [b.split("=", 1) for b in a.bin] or [["current", str(Path(os.environ.get("CARGO_TARGET_DIR") or ROOT / "target") / "release" / "particle_sim")]]
    domain = 40
    with open(a.out, "w") as out:
        udp = udp_ceiling()
        row = {"ceiling": "loopback_udp", "MB_per_s": round(udp / 1e6, 1)}
        print(json.dumps(row), flush=True)
        out.write(json.dumps(row) + "\n")
        for points in [int(s) for s in a.sizes.split(",")]:
            hz = decode_ceiling(points, 12)
            row = {"ceiling": "rclpy_decode", "points": points, "hz": round(hz, 1), "MB_per_s": round(hz * points * 12 / 1e6, 1)}
            print(json.dumps(row), flush=True)
            out.write(json.dumps(row) + "\n")
            for qos in a.qos.split(","):
                for name, binary in bins:
                    domain += 1
                    ceiling(name, binary, points, qos, domain, a.window, out)


if __name__ == "__main__":
    main()
