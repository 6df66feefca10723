#!/usr/bin/env python3
"""A robot arm stirring the default pile, as a ROS user would set it up: this script is the
"robot" (an rclpy node publishing a TF chain: world -> base fixed on /tf_static, then shoulder
turning about z, elbow 0.3 m out, wrist turning back the other way, tip 0.15 m further), and it
starts particle_sim with three collider spheres on the elbow, wrist and tip frames. The node's
`image` topic (a Vulkan driver renders it; Mesa lavapipe does on a machine without a GPU) is
saved as PNG frames; the last one shows the spheres' trails in the pile. At the end it prints
one JSON line: frames written, spheres the node shows (markers), particles left inside them.

    .venv/bin/python examples/robot_demo.py --seconds 12 --out target/robot_demo
    (inside tests/e2e/netns.sh to keep DDS on loopback)
"""
import argparse
import json
import math
import os
import signal
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import rclpy
from geometry_msgs.msg import TransformStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image, PointCloud2
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

ROOT = Path(__file__).resolve().parents[1]
LINKS = ["elbow", "wrist", "tip"]
RADII = [0.1, 0.09, 0.08]
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     history=HistoryPolicy.KEEP_LAST)
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)


def write_png(path, rgb):
    """An RGB8 image (H x W x 3 uint8) as PNG, with the standard library only."""
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[y].tobytes() for y in range(h))

    def chunk(kind, data):
        c = struct.pack(">I", len(data)) + kind + data
        return c + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    Path(path).write_bytes(png + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def tf(parent, child, stamp, xyz, yaw=0.0):
    t = TransformStamped()
    t.header.frame_id, t.header.stamp, t.child_frame_id = parent, stamp, child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = map(float, xyz)
    t.transform.rotation.z, t.transform.rotation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return t


def arm(stamp, t):
    """The moving part of the chain at time t (s): the shoulder turns at 0.8 rad/s, the wrist
    back at twice that."""
    return [
        tf("base", "shoulder", stamp, [0.0, 0.0, 0.0], 0.8 * t),
        tf("shoulder", "elbow", stamp, [0.3, 0.0, 0.0]),
        tf("elbow", "wrist", stamp, [0.2, 0.0, 0.0], -1.6 * t),
        tf("wrist", "tip", stamp, [0.15, 0.0, 0.0]),
    ]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=12.0)
    ap.add_argument("--out", default=str(ROOT / "target" / "robot_demo"))
    ap.add_argument("--bin", default=str(ROOT / "target" / "release" / "particle_sim"))
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    node_proc = subprocess.Popen(
        [a.bin, "run", "--backend", "cpu", "--particles", "4096", "--publish-rate", "10",
         "--collider-frames", ",".join(LINKS), "--collider-radii", ",".join(map(str, RADII)),
         "--image-rate", "2", "--width", "480", "--height", "320", "--eye", "0,-1.25,1.1", "--target", "0,0,0"],
        env=os.environ)
    rclpy.init()
    robot = rclpy.create_node("robot_demo")
    static = robot.create_publisher(TFMessage, "/tf_static", LATCHED)
    moving = robot.create_publisher(TFMessage, "/tf", QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST))
    frames, clouds, markers = [], [], []
    robot.create_subscription(Image, "/image", frames.append, RELIABLE)
    robot.create_subscription(PointCloud2, "/particles", clouds.append, RELIABLE)
    robot.create_subscription(MarkerArray, "/markers", markers.append, LATCHED)
    written = 0
    try:
        t0 = time.monotonic()
        # The base sits 3 cm above the floor: the spheres plough through the settled layer.
        static.publish(TFMessage(transforms=[tf("world", "base", robot.get_clock().now().to_msg(), [0.0, 0.0, 0.03])]))
        while time.monotonic() - t0 < a.seconds:
            now = robot.get_clock().now().to_msg()
            moving.publish(TFMessage(transforms=arm(now, time.monotonic() - t0)))
            rclpy.spin_once(robot, timeout_sec=0.03)
            while frames:
                m = frames.pop(0)
                img = np.frombuffer(bytes(m.data), dtype=np.uint8).reshape(m.height, m.width, 3)
                write_png(out / f"frame_{written:04d}.png", img)
                written += 1
        shown = sum(1 for m in (markers[-1].markers if markers else []) if m.ns == "colliders" and m.id > 0 and m.action == 0)
        inside = None
        if clouds and markers:
            c = clouds[-1]
            p = np.frombuffer(bytes(c.data), dtype=np.float32).reshape(-1, c.point_step // 4)[:, :3]
            spheres = [(np.array([m.pose.position.x, m.pose.position.y, m.pose.position.z]), m.scale.x / 2)
                       for m in markers[-1].markers if m.ns == "colliders" and m.id > 0 and m.action == 0]
            inside = int(sum((np.linalg.norm(p - c0, axis=1) < 0.8 * r).sum() for c0, r in spheres))
        print(json.dumps({"frames": written, "spheres_shown": shown, "inside_spheres": inside, "out": str(out)}), flush=True)
    finally:
        node_proc.send_signal(signal.SIGINT)
        node_proc.wait(timeout=20)
        robot.destroy_node()
        rclpy.shutdown()
    return 0 if written > 0 and shown == len(LINKS) else 1


if __name__ == "__main__":
    sys.exit(main())
