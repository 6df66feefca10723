"""A robot from its URDF, as robot_state_publisher hands it to every ROS tool: the description on
/robot_description (reliable, transient local), a mesh behind package:// under an ament prefix,
the links on TF; the node fits spheres to each link's collision geometry and they push the pile."""

import struct
import time

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import Log
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from conftest import rss_mb
from test_files import clouds_in, wait_log
from test_node import CPU, get_param, set_param
from test_robotics import latched, transform

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
TOL = 0.005
TOOL_HALF = np.array([0.04, 0.03, 0.02])  # the STL box's half extents, m

# Where TF puts each link (no rotation): far apart above the pile, the ball in it.
AT = {"base": [-0.5, -0.5, 1.2], "arm": [0.0, -0.5, 1.2], "tool": [0.5, -0.5, 1.2], "ball": [0.3, 0.2, 0.06]}

URDF = """<?xml version="1.0"?>
<robot name="probe">
  <link name="base"><collision><geometry><box size="0.2 0.1 0.05"/></geometry></collision></link>
  <link name="arm"><collision><origin xyz="0 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.03" length="0.2"/></geometry></collision></link>
  <link name="tool"><collision><geometry><mesh filename="package://probe_description/meshes/tool.stl"/></geometry></collision></link>
  <link name="ball"><collision><geometry><sphere radius="0.08"/></geometry></collision></link>
  <link name="visual_only"/>
  <joint name="j1" type="fixed"><parent link="base"/><child link="arm"/></joint>
</robot>"""


def box_stl(half):
    """A box centred on the origin as a binary STL (12 triangles)."""
    corners = [np.array([sx, sy, sz]) * half for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    faces = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    tris = [t for a, b, c, d in faces for t in ((a, b, c), (a, c, d))]
    out = b"\0" * 80 + struct.pack("<I", len(tris))
    for t in tris:
        out += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *corners[i]) for i in t) + b"\0\0"
    return out


def prefix(tmp_path):
    """An ament prefix holding probe_description/meshes/tool.stl."""
    meshes = tmp_path / "prefix" / "share" / "probe_description" / "meshes"
    meshes.mkdir(parents=True)
    (meshes / "tool.stl").write_bytes(box_stl(TOOL_HALF))
    return tmp_path / "prefix"


def spheres_near(markers, centre, reach=0.3):
    """The sphere markers (centre, radius) within `reach` of `centre`."""
    out = []
    for m in markers.markers:
        if m.ns == "colliders" and m.id > 0 and m.action == 0:
            c = np.array([m.pose.position.x, m.pose.position.y, m.pose.position.z])
            if np.linalg.norm(c - centre) < reach:
                out.append((c - centre, m.scale.x / 2))
    return out


def box_bounds(spheres, half, tol):
    """The worst coverage gap of the box's surface and the worst protrusion beyond it."""
    rng = np.random.default_rng(1)
    p = rng.uniform(-1, 1, (4000, 3)) * half
    axis = rng.integers(0, 3, 4000)
    p[np.arange(4000), axis] = np.sign(rng.uniform(-1, 1, 4000)) * half[axis]
    c = np.array([s[0] for s in spheres])
    r = np.array([s[1] for s in spheres])
    gap = (np.linalg.norm(p[:, None, :] - c[None], axis=2) - r[None]).min(axis=1).max()
    d = rng.normal(size=(64, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    q = (c[:, None, :] + d[None] * r[:, None, None]).reshape(-1, 3)
    e = np.abs(q) - half
    sd = np.linalg.norm(np.maximum(e, 0), axis=1) + np.minimum(e.max(axis=1), 0)
    return gap, sd.max()


def test_a_urdf_on_robot_description_puts_every_link_in_the_pile(ros, start_node, tmp_path):
    logs = []
    ros.node.create_subscription(Log, "/rosout", logs.append, 100)
    node = start_node(*CPU, "--publish-rate", "5", "--set", "collider_radius=0", env={"AMENT_PREFIX_PATH": str(prefix(tmp_path))})
    ros.listen()
    description = ros.node.create_publisher(String, "/robot_description", latched())
    description.publish(String(data=URDF))
    keep = ros.node.create_publisher(TFMessage, "/tf_static", latched())
    now = ros.node.get_clock().now().to_msg()
    keep.publish(TFMessage(transforms=[transform("world", link, now, xyz) for link, xyz in AT.items()]))
    wait_log(ros, node, r"robot_description: 4 links, \d+ spheres; robot 'probe', 1 mesh files, fitted within 0.005 m")
    markers = []
    ros.node.create_subscription(MarkerArray, "/markers", markers.append, latched())
    ros.spin_until(lambda: markers and all(spheres_near(markers[-1], np.array(AT[k])) for k in AT), 20, "every link's spheres on markers")
    last = markers[-1]
    # The ball is itself; the box and the cylinder and the mesh each several spheres.
    ball = spheres_near(last, np.array(AT["ball"]), 0.05)
    assert len(ball) == 1 and abs(ball[0][1] - 0.08) < 1e-6 and np.linalg.norm(ball[0][0]) < 1e-6, ball
    assert len(spheres_near(last, np.array(AT["base"]))) > 4 and len(spheres_near(last, np.array(AT["arm"]))) > 4
    gap, out = box_bounds(spheres_near(last, np.array(AT["tool"])), TOOL_HALF, TOL)
    assert gap <= TOL * 1.01 and out <= TOL * 1.01, f"the mesh's spheres: gap {gap * 1e3:.2f} mm, protrusion {out * 1e3:.2f} mm"
    # The ball in the pile feels it.
    got = []
    ros.node.create_subscription(WrenchStamped, "/wrench/ball", got.append, RELIABLE)
    force = lambda m: np.linalg.norm([m.wrench.force.x, m.wrench.force.y, m.wrench.force.z])  # noqa: E731
    ros.spin_until(lambda: any(force(m) > 0.01 for m in got), 30, "a force on the ball in the pile")
    assert " ERROR " not in node.output()
    assert not any("visual_only" in m.msg for m in logs), "a link with no collision geometry is not a body"
    del keep


def test_a_new_description_replaces_the_robot_and_a_bad_one_changes_nothing(ros, start_node, tmp_path):
    pre = prefix(tmp_path)
    huge = pre / "share" / "probe_description" / "meshes" / "huge.stl"
    with open(huge, "wb") as f:
        f.truncate(2 << 30)
    node = start_node(*CPU, "--publish-rate", "5", env={"AMENT_PREFIX_PATH": str(pre)})
    ros.listen()
    assert set_param(ros, "robot_description", URDF).successful
    wait_log(ros, node, r"robot_description: 4 links")
    bad = {
        "<robot name='x'><link": "not URDF",
        URDF.replace("<robot ", '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" ').replace("</robot>", '<xacro:include filename="x"/></robot>'): "xacro",
        URDF.replace("probe_description/meshes/tool.stl", "nowhere/tool.stl"): "link tool, mesh package://nowhere/tool.stl: package 'nowhere'",
        URDF.replace("tool.stl", "huge.stl"): "larger than",
        URDF.replace('<sphere radius="0.08"/>', '<sphere radius="-1"/>'): "link ball",
        '<robot name="many">' + '<link name="l"/>' * 1_000_000 + "</robot>": "at most",
    }
    for text, said in bad.items():
        t0 = time.monotonic()
        r = set_param(ros, "robot_description", text)
        assert not r.successful and said in r.reason and len(r.reason) < 600, (said, r.reason[:300])
        assert time.monotonic() - t0 < 10
        assert get_param(ros, "robot_description") == URDF
    # On the topic too: refused in the log, the robot unchanged.
    description = ros.node.create_publisher(String, "/robot_description", latched())
    description.publish(String(data="<robot name='x'><link"))
    wait_log(ros, node, r"robot_description from /robot_description refused: robot_description: not URDF")
    # A new robot, whole: one link only.
    one = '<robot name="one"><link name="paddle"><collision><geometry><sphere radius="0.1"/></geometry></collision></link></robot>'
    description.publish(String(data=one))
    wait_log(ros, node, r"robot_description: 1 links, 1 spheres; robot 'one'")
    assert get_param(ros, "robot_description") == one
    # A coarser tolerance re-fits the robot in force.
    assert set_param(ros, "robot_description", URDF).successful
    assert set_param(ros, "sphere_fit_tolerance", 0.02).successful
    wait_log(ros, node, r"robot_description: 4 links, \d+ spheres; robot 'probe', 1 mesh files, fitted within 0.02 m")


def test_the_examples_robot_state_publisher_puts_the_panda_where_franka_says():
    # examples/urdf_tf.py (the demo's robot_state_publisher) on the demo's URDF: in Franka's
    # "ready" pose the hand's TCP is at (0.3069, 0, 0.4869) m in the base frame, pointing down
    # (libfranka's O_T_EE for q = [0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4]).
    import math
    import sys
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    sys.path.insert(0, str(root / "examples"))
    from urdf_tf import Robot
    panda = Robot((root / "examples" / "franka" / "panda.urdf").read_text())
    q = dict(zip([f"panda_joint{i}" for i in range(1, 8)], [0, -math.pi / 4, 0, -3 * math.pi / 4, 0, math.pi / 2, math.pi / 4]))
    poses = panda.poses({**q, "panda_finger_joint1": 0.03})
    o0, r0 = poses["panda_link0"]
    o, r = poses["panda_hand_tcp"]
    assert np.allclose(r0.T @ (o - o0), [0.3069, 0.0, 0.4869], atol=1e-4)
    assert np.allclose(r0.T @ r, np.diag([1.0, -1.0, -1.0]), atol=1e-6)
    # The mimic joint follows, and the base sits where the URDF's world joint puts it.
    assert panda.positions({"panda_finger_joint1": 0.03})["panda_finger_joint2"] == 0.03
    assert np.allclose(o0, [0.0, -0.95, 0.0])
    # robot_state_publisher's split: fixed joints on /tf_static, the nine that move on /tf.
    from builtin_interfaces.msg import Time
    static, moving = panda.tf_messages(q, Time())
    assert len(moving) == 9 and {t.child_frame_id for t in static} >= {"panda_link0", "panda_hand", "panda_hand_tcp"}


def test_a_flood_of_descriptions_keeps_the_clouds_the_latest_wins_and_memory_stays_flat(ros, start_node, tmp_path):
    # A robot_state_publisher restarted in a loop (or a script gone wrong): two robots in turn on
    # /robot_description, 20 a second for 3 s. Fits run off the loop, the latest wins.
    node = start_node(*CPU, "--publish-rate", "30", env={"AMENT_PREFIX_PATH": str(prefix(tmp_path))})
    ros.listen()
    description = ros.node.create_publisher(String, "/robot_description", latched())
    description.publish(String(data=URDF))
    wait_log(ros, node, r"robot_description: 4 links")
    calm, before = clouds_in(ros, 3.0), rss_mb(node.proc.pid)
    one = '<robot name="one"><link name="paddle"><collision><geometry><sphere radius="0.1"/></geometry></collision></link></robot>'
    n0, t0, sent = len(ros.clouds), time.monotonic(), 0
    while time.monotonic() - t0 < 3.0:
        description.publish(String(data=URDF if sent % 2 else one))
        sent += 1
        ros.spin_for(0.05)
    flooded = (len(ros.clouds) - n0) / (time.monotonic() - t0) * 3.0
    assert sent > 40 and flooded > 0.7 * calm, f"{sent} descriptions: {flooded:.0f} clouds in 3 s, {calm} before"
    last = URDF if sent % 2 else one
    description.publish(String(data=last))
    ros.spin_until(lambda: get_param(ros, "robot_description") == last, 20, "the last description in force")
    ros.spin_for(1.0)
    grew = rss_mb(node.proc.pid) - before
    assert grew < 100, f"RSS grew {grew:.0f} MB over the flood"
    assert " ERROR " not in node.output()
