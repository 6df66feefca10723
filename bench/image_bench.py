#!/usr/bin/env python3
"""Cost of the node's `image` topic: steps/s with image_rate 0 and with image_rate R, next to the
frame time that `particle_sim render` measures for the same scene and size. Run in a loopback-only
namespace: bash tests/e2e/netns.sh .venv/bin/python bench/image_bench.py"""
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
BIN = str(ROOT / "target" / "release" / "particle_sim")
SCENE = ["--backend", "gpu", "--preset", "cuda-sample", "--particles", "4096", "--realtime-factor", "1000"]
SIZE = ["--width", "320", "--height", "240"]


def steps_per_second(image_rate, domain, seconds=8.0):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), RUST_LOG="warn")
    p = subprocess.Popen([BIN, "run", *SCENE, *SIZE, "--publish-rate", "5", "--image-rate", str(image_rate)], env=env,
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


def main():
    env = dict(os.environ, RUST_LOG="info")
    out = subprocess.run([BIN, "render", *SCENE[:6], *SIZE, "--steps", "0", "--out", "/tmp/image_bench.png"], env=env,
                         capture_output=True, text=True)
    frame_ms = float(re.search(r"([0-9.]+) ms per frame", out.stderr).group(1))
    rate = 5.0
    off = steps_per_second(0, 71)
    on = steps_per_second(rate, 72)
    share = rate * frame_ms / 1000.0
    r = {"particles": 4096, "image": "320x240", "image_rate_hz": rate, "frame_ms": frame_ms, "steps_per_second_off": round(off, 1),
         "steps_per_second_on": round(on, 1), "slowdown": round(1 - on / off, 3), "frame_time_share": round(share, 3)}
    print(json.dumps(r))
    (ROOT / "target" / "image_bench.json").write_text(json.dumps(r, indent=1))


if __name__ == "__main__":
    sys.exit(main())
