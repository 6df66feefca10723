#!/usr/bin/env python3
"""A Franka Emika Panda digging in the pile, as a ROS user would set it up: this script is
robot_state_publisher and the robot (an rclpy node that publishes the arm's URDF on
/robot_description, transient local, and its TF from joint positions: examples/urdf_tf.py),
and it starts particle_sim with nothing written by hand: the node fits spheres to each link's
collision meshes (package://franka_description under examples/franka, an ament prefix) and
they follow the links on TF. The camera is a TF frame looking at the arm. It saves the node's
colour and depth images as PNG frames (a Vulkan driver renders them; Mesa lavapipe does on a
machine without a GPU) and the hand's wrench (wrench/panda_hand) as CSV, for
examples/plot_wrench.py. At the end it prints one JSON line: frames written, the spheres the
node fitted and those it shows (markers), wrench messages, the largest force on the hand, how
deep the pile is where it digs, and the realtime factor.

    .venv/bin/python examples/robot_demo.py --seconds 14 --out target/robot_demo    (simulated s)
    (inside tests/e2e/netns.sh to keep DDS on loopback)
"""
import argparse
import json
import math
import os
import re
import signal
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import rclpy
import rclpy.parameter
from geometry_msgs.msg import TransformStamped, WrenchStamped
from rcl_interfaces.msg import Log
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Image, PointCloud2
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
from urdf_tf import Robot  # noqa: E402

# franka_ros's Panda as Gazebo takes it (examples/franka/SOURCE.md): its base joint puts
# panda_link0 at (0, -0.95, 0) facing +y, just outside the pile's box.
PREFIX = ROOT / "examples" / "franka"
URDF = PREFIX / "panda.urdf"
# Half a particle radius: finer detail than that the particles cannot feel (and 5 mm, the
# default, takes 1,945 spheres where this takes 587: BENCHMARKS.md).
TOLERANCE = 0.01
SPHERES_SAID = re.compile(r"robot_description: (\d+) links, (\d+) spheres")
# The pile the arm digs: 4,096 particles of 2 cm radius in a 0.8 m x 1.0 m box, about seven
# diameters deep where the scoop passes (the default 1.6 m box spreads them four deep), and few
# enough to simulate in real time on a two-core CPU beside the robot and the camera: the seed's
# law (`--preset default`; the node's glass beads step 2.0e-4 s and cost 3-4x a step, which a GPU
# affords). A 1 ms step (twice the preset's) still resolves a contact's spring in 20 steps
# (dt*sqrt(stiffness) = 0.32).
SCENE = ["--preset", "default", "--particles", "4096", "--set", "world_min=-0.4,-0.8,0", "--set", "world_max=0.4,0.2,1.6", "--set", "dt=0.001"]
RADIUS = 0.02
DIG_STARTS = 2.0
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


def stamp_s(m):
    return m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec


def joints(t):
    """The dig at simulated time t (s): raised while the pile settles (2 s), then the shoulder
    and elbow lower the hand into the pile (pointing down, the wrist keeping it so) and raise it
    again every 6 s, while the base joint turns it from side to side."""
    dig = 0.5 - 0.5 * math.cos(2 * math.pi * max(t - DIG_STARTS, 0.0) / 6.0)
    up, down = (-0.3, -2.2, 2.0), (0.6, -2.0, 2.6)
    j2, j4, j6 = (u + (d - u) * dig for u, d in zip(up, down))
    return {"panda_joint1": 0.4 * math.sin(2 * math.pi * t / 12.0), "panda_joint2": j2, "panda_joint4": j4,
            "panda_joint6": j6, "panda_joint7": math.pi / 4, "panda_finger_joint1": 0.02}


def look_at(parent, child, stamp, eye, target):
    """An optical frame (z forward, x right, y down: REP 103) at `eye` looking at `target`, z up."""
    z = np.array(target, float) - np.array(eye, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.column_stack([x, y, z])
    w = math.sqrt(max(1.0 + m[0, 0] + m[1, 1] + m[2, 2], 1e-12)) / 2
    q = ((m[2, 1] - m[1, 2]) / (4 * w), (m[0, 2] - m[2, 0]) / (4 * w), (m[1, 0] - m[0, 1]) / (4 * w), w)
    t = TransformStamped()
    t.header.frame_id, t.header.stamp, t.child_frame_id = parent, stamp, child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = map(float, eye)
    t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w = map(float, q)
    return t


def pile_depth(cloud):
    """How deep the pile is where the scoop digs (|x| < 0.25 m, 0.1 m either side of y = -0.05):
    twice the median height of the particles there (a filled column's surface), in particle
    diameters."""
    p = np.frombuffer(bytes(cloud.data), dtype="<f4").reshape(-1, cloud.point_step // 4)
    under = p[(np.abs(p[:, 0]) < 0.25) & (np.abs(p[:, 1] + 0.05) < 0.1)]
    return 2.0 * float(np.median(under[:, 2])) / (2 * RADIUS) if len(under) else 0.0


def depth_png(m):
    """A 32FC1 depth image (m) as colours: near yellow to far purple, no depth black."""
    d = np.frombuffer(bytes(m.data), dtype="<f4").reshape(m.height, m.width)
    ok = np.isfinite(d)
    lo, hi = (np.percentile(d[ok], 1), np.percentile(d[ok], 99)) if ok.any() else (0.0, 1.0)
    t = np.nan_to_num(np.clip((d - lo) / max(hi - lo, 1e-6), 0, 1))
    near, far = np.array([250, 230, 60.0]), np.array([60, 20, 110.0])
    rgb = (near * (1 - t[..., None]) + far * t[..., None]).astype(np.uint8)
    rgb[~ok] = 0
    return rgb


def start_node(binary):
    """particle_sim on the CPU with the pile, the camera, the hand's wrench, and its meshes'
    package on the ament prefixes (as a workspace's install/ would put it)."""
    env = dict(os.environ, AMENT_PREFIX_PATH=os.pathsep.join(filter(None, [str(PREFIX), os.environ.get("AMENT_PREFIX_PATH")])))
    return subprocess.Popen(
        [binary, "run", "--backend", "cpu", *SCENE, "--publish-rate", "10", "--wrench-rate", "30",
         "--set", "collider_radius=0", "--sphere-fit-tolerance", str(TOLERANCE),
         "--image-rate", "2", "--image-width", "480", "--image-height", "320", "--camera-frame", "demo_camera",
         "--use-sim-time", "true"],
        env=env)


def write_wrench_csv(path, wrenches):
    with open(path, "w") as f:
        f.write("t,fx,fy,fz,tx,ty,tz\n")
        t_first = None
        for m in wrenches:
            t = stamp_s(m)
            t_first = t if t_first is None else t_first
            w = m.wrench
            f.write(f"{t - t_first:.4f},{w.force.x:.5g},{w.force.y:.5g},{w.force.z:.5g},{w.torque.x:.5g},{w.torque.y:.5g},{w.torque.z:.5g}\n")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=12.0)
    ap.add_argument("--out", default=str(ROOT / "target" / "robot_demo"))
    ap.add_argument("--bin", default=str(Path(os.environ.get("CARGO_TARGET_DIR") or ROOT / "target") / "release" / "particle_sim"))
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    node_proc = start_node(a.bin)
    urdf = URDF.read_text()
    panda = Robot(urdf)
    rclpy.init()
    # The robot runs on the simulation's clock (/clock), as a robot in Gazebo does: its joints
    # move in simulated time however fast the simulation runs, and its TF is stamped in it.
    robot = rclpy.create_node("robot_demo", parameter_overrides=[rclpy.parameter.Parameter("use_sim_time", value=True)])
    description = robot.create_publisher(String, "/robot_description", LATCHED)
    static = robot.create_publisher(TFMessage, "/tf_static", LATCHED)
    moving = robot.create_publisher(TFMessage, "/tf", QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST))
    frames, depths, markers, wrenches, before_dig, fitted = [], {}, [], [], [], []
    robot.create_subscription(PointCloud2, "/particles", lambda m: before_dig.append(m) if stamp_s(m) < DIG_STARTS else None,
                              qos_profile_sensor_data)
    robot.create_subscription(Image, "/color/image", frames.append, RELIABLE)
    robot.create_subscription(Image, "/depth/image", lambda m: depths.__setitem__((m.header.stamp.sec, m.header.stamp.nanosec), m), RELIABLE)
    robot.create_subscription(MarkerArray, "/markers", markers.append, LATCHED)
    robot.create_subscription(WrenchStamped, "/wrench/panda_hand", wrenches.append, RELIABLE)
    # /rosout as rcl publishes it (transient local, the last 10 s): the fit's line is there
    # however late discovery makes this reader.
    rosout = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                        history=HistoryPolicy.KEEP_LAST)
    robot.create_subscription(Log, "/rosout", lambda m: fitted.extend(int(x.group(2)) for x in [SPHERES_SAID.search(m.msg)] if x), rosout)
    description.publish(String(data=urdf))
    written = 0
    try:
        wall0 = time.monotonic()
        static_tf, _ = panda.tf_messages(joints(0.0), robot.get_clock().now().to_msg())
        # The camera: an optical frame on /tf_static looking at the arm (a wrist camera would be
        # a frame on the arm instead: launch_notes.md).
        camera = look_at("world", "demo_camera", robot.get_clock().now().to_msg(), (1.1, -1.5, 0.9), (0.0, -0.4, 0.2))
        static.publish(TFMessage(transforms=static_tf + [camera]))
        sim_t = 0.0
        while sim_t < a.seconds and time.monotonic() - wall0 < 10 * a.seconds + 30:
            now = robot.get_clock().now()
            sim_t = now.nanoseconds * 1e-9
            _, moving_tf = panda.tf_messages(joints(sim_t), now.to_msg())
            moving.publish(TFMessage(transforms=moving_tf))
            rclpy.spin_once(robot, timeout_sec=0.02)
            while frames and (frames[0].header.stamp.sec, frames[0].header.stamp.nanosec) in depths:
                m = frames.pop(0)
                img = np.frombuffer(bytes(m.data), dtype=np.uint8).reshape(m.height, m.width, 3)
                write_png(out / f"frame_{written:04d}.png", img)
                write_png(out / f"depth_{written:04d}.png", depth_png(depths.pop((m.header.stamp.sec, m.header.stamp.nanosec))))
                written += 1
        shown = sum(1 for m in (markers[-1].markers if markers else []) if m.ns == "colliders" and m.id > 0 and m.action == 0)
        write_wrench_csv(out / "wrench_panda_hand.csv", wrenches)
        peak = max((math.sqrt(m.wrench.force.x ** 2 + m.wrench.force.y ** 2 + m.wrench.force.z ** 2) for m in wrenches), default=0.0)
        frame_ids = sorted({m.header.frame_id for m in wrenches})
        print(json.dumps({"sim_seconds": sim_t, "frames": written, "spheres_fitted": fitted[-1] if fitted else 0, "spheres_shown": shown,
                          "wrench_messages": len(wrenches), "wrench_frames": frame_ids, "peak_force": peak,
                          "pile_diameters": pile_depth(before_dig[-1]) if before_dig else 0.0,
                          "realtime_factor": sim_t / (time.monotonic() - wall0), "out": str(out)}), flush=True)
    finally:
        node_proc.send_signal(signal.SIGINT)
        node_proc.wait(timeout=20)
        robot.destroy_node()
        rclpy.shutdown()
    return 0 if written > 0 and fitted and shown == fitted[-1] else 1


if __name__ == "__main__":
    sys.exit(main())
