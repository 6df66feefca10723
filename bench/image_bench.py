#!/usr/bin/env python3
"""Cost of the node's camera (colour and depth images, their camera_info, and with --points the
registered cloud): steps/s with image_rate 0 and with image_rate R, interleaved (0, R, 0, R),
next to the frame time that `particle_sim render` measures for the same scene and size. Run in a
loopback-only namespace:
    bash tests/e2e/netns.sh .venv/bin/python bench/image_bench.py [--particles 65536] [--size 640x480] [--rate 30] [--points]"""
import argparse
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy

ROOT = Path(__file__).resolve().parents[1]
BIN = str(Path(os.environ.get("CARGO_TARGET_DIR") or ROOT / "target") / "release" / "particle_sim")


def steps_per_second(a, image_rate, domain, seconds=10.0):
    w, h = a.size.split("x")
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), RUST_LOG="warn")
    extra = ["--depth-points-rate", str(image_rate)] if a.points else []
    p = subprocess.Popen([BIN, "run", *scene(a), "--realtime-factor", "1000", "--image-width", w, "--image-height", h,
                          "--publish-rate", "5", "--image-rate", str(image_rate), *extra], env=env,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("image_bench", context=ctx)
    from particle_sim_msgs.msg import SimStats
    stats = []
    node.create_subscription(SimStats, "/stats", lambda m: stats.append(m), QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    from rclpy.executors import SingleThreadedExecutor
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        ex.spin_once(timeout_sec=0.1)
    ex.shutdown()
    p.send_signal(signal.SIGINT)
    p.wait(timeout=10)
    node.destroy_node()
    rclpy.shutdown(context=ctx)
    tail = [s.steps_per_second for s in stats[-6:]]
    return sum(tail) / len(tail)


def scene(a):
    return ["--backend", a.backend, "--preset", "cuda-sample", "--particles", str(a.particles)]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--particles", type=int, default=65536)
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--rate", type=float, default=30.0)
    ap.add_argument("--backend", default="gpu")
    ap.add_argument("--points", action="store_true", help="depth/points at the image rate too")
    a = ap.parse_args()
    w, h = a.size.split("x")
    env = dict(os.environ, RUST_LOG="info")
    out = subprocess.run([BIN, "render", *scene(a), "--width", w, "--height", h, "--steps", "0", "--out", "/tmp/image_bench.png"],
                         env=env, capture_output=True, text=True)
    frame_ms = float(re.search(r"([0-9.]+) ms per frame", out.stderr).group(1))
    runs = {0: [], a.rate: []}
    for k, rate in enumerate([0, a.rate, 0, a.rate]):
        runs[rate].append(steps_per_second(a, rate, 71 + k))
    off, on = (sum(v) / len(v) for v in (runs[0], runs[a.rate]))
    r = {"backend": a.backend, "particles": a.particles, "image": a.size, "image_rate_hz": a.rate, "points": a.points, "frame_ms": frame_ms,
         "steps_per_second_off": [round(x, 1) for x in runs[0]], "steps_per_second_on": [round(x, 1) for x in runs[a.rate]],
         "slowdown": round(1 - on / off, 3), "frame_time_share": round(a.rate * frame_ms / 1000.0, 3)}
    print(json.dumps(r))
    (ROOT / "target" / "image_bench.json").write_text(json.dumps(r, indent=1))


if __name__ == "__main__":
    sys.exit(main())
