#!/usr/bin/env python3
"""The node at its default with free bodies: the CPU node (its own particle count), its stats'
realtime factor over WINDOW s of a settled pile, then again with 16 balls spawned on it through
simulation_interfaces/SpawnEntity (8 cm radius, the particles' density). Run inside a
loopback-only network namespace, from the repository root:

    bash tests/e2e/netns.sh .venv/bin/python bench/entity_node.py [--window 20] [--backend cpu] [--particles N]
"""
import argparse
import math
import os
import signal
import subprocess
import time
from pathlib import Path

import rclpy
from geometry_msgs.msg import PoseStamped
from particle_sim_msgs.msg import SimStats
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from simulation_interfaces.msg import Resource
from simulation_interfaces.srv import SpawnEntity

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(os.environ.get("CARGO_TARGET_DIR") or ROOT / "target") / "release" / "particle_sim"
RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--window", type=float, default=20.0)
    ap.add_argument("--backend", default="cpu")
    ap.add_argument("--particles", help="a count instead of the node's own choice")
    a = ap.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", "77")
    extra = ["--particles", a.particles] if a.particles else []
    proc = subprocess.Popen([str(BIN), "--backend", a.backend, *extra], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    rclpy.init()
    node = rclpy.create_node("entity_node_bench")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    stats = []
    node.create_subscription(SimStats, "/stats", stats.append, RELIABLE)

    def spin_until(pred, timeout):
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout and not pred():
            ex.spin_once(timeout_sec=0.05)
        assert pred(), "timed out"

    def factor(seconds):
        """Simulated over wall seconds across the stats of the next `seconds` s."""
        spin_until(lambda: stats, 60)
        first = stats[-1]
        t0 = time.monotonic()
        spin_until(lambda: time.monotonic() - t0 >= seconds, seconds + 5)
        last = stats[-1]
        wall = (last.stamp.sec + 1e-9 * last.stamp.nanosec) - (first.stamp.sec + 1e-9 * first.stamp.nanosec)
        return (last.sim_time - first.sim_time) / wall, last

    try:
        factor(10.0)  # the pile settles
        alone, s = factor(a.window)
        print(f"{s.particle_count} particles on {s.backend}: realtime factor {alone:.3f} alone")
        cli = node.create_client(SpawnEntity, "/spawn_entity")
        spin_until(cli.service_is_ready, 20)
        r = 0.08
        for k in range(16):
            pose = PoseStamped()
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = -0.6 + 0.4 * (k % 4), -0.6 + 0.4 * (k // 4), 0.5
            m = 2500.0 * 4 / 3 * math.pi * r ** 3
            i = 0.4 * m * r * r
            urdf = (f'<robot name="b"><link name="l"><inertial><mass value="{m}"/><inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/>'
                    f'</inertial><collision><geometry><sphere radius="{r}"/></geometry></collision></link></robot>')
            fut = cli.call_async(SpawnEntity.Request(name=f"ball_{k}", entity_resource=Resource(resource_string=urdf), initial_pose=pose))
            spin_until(fut.done, 10)
            assert fut.result().result.result == 1, fut.result().result
        factor(5.0)  # the balls fall in
        some, s = factor(a.window)
        print(f"{s.particle_count} particles and 16 balls: realtime factor {some:.3f} ({alone / some:.3f}x the step time alone)")
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(10)
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    main()
