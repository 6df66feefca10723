"""What a robotics demo needs of the node, through rclpy: a cloud every common subscriber profile
receives, the camera frame on /tf_static, and the RViz config of the package."""

import time
from pathlib import Path

import pytest
import yaml
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy, qos_profile_sensor_data
from sensor_msgs.msg import PointCloud2

from test_node import CPU

ROOT = Path(__file__).resolve().parents[2]


def test_every_common_subscriber_profile_receives_the_default_cloud(ros, start_node):
    # The default QoS, as a new user gets it: rclpy's default profile (reliable, depth 10), the
    # sensor-data profile (best effort, depth 5) and RViz 2's PointCloud2 default (reliable, depth 5).
    start_node(*CPU, "--publish-rate", "20")
    profiles = {
        "rclpy default": 10,
        "sensor data": qos_profile_sensor_data,
        "reliable depth 5": QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST),
    }
    got = {name: [] for name in profiles}
    for name, qos in profiles.items():
        ros.node.create_subscription(PointCloud2, "/particles", lambda m, name=name: got[name].append(m.width), qos)
    ros.spin_until(lambda: all(len(v) >= 5 for v in got.values()), 30, f"clouds at every profile: { {k: len(v) for k, v in got.items()} }")
    assert all(set(v) == {4096} for v in got.values())


def test_the_rviz_config_parses_and_names_topics_the_node_publishes(ros, start_node):
    cfg = yaml.safe_load((ROOT / "ros_package" / "rviz" / "particle_sim.rviz").read_text())
    manager = cfg["Visualization Manager"]
    displays = {d["Class"]: d for d in manager["Displays"]}
    assert manager["Global Options"]["Fixed Frame"] == "world"
    topics = {d["Topic"]["Value"]: d for d in displays.values() if "Topic" in d}
    assert {"/particles", "/markers", "/image"} <= set(topics), topics
    assert displays["rviz_default_plugins/MarkerArray"]["Topic"]["Durability Policy"] == "Transient Local"
    cloud = displays["rviz_default_plugins/PointCloud2"]
    assert cloud["Topic"]["Reliability Policy"] == "Reliable" and cloud["Color Transformer"] in ("RGB8", "Intensity")
    images = {d["Topic"]["Value"] for d in manager["Displays"] if d["Class"] == "rviz_default_plugins/Image"}
    assert images == {"/image", "/depth/image"}, images
    topics.update({t: None for t in images})
    wrenches = [d for d in manager["Displays"] if d["Class"] == "rviz_default_plugins/Wrench"]
    assert {d["Topic"]["Value"] for d in wrenches} == {"/collider/wrench", "/wrench/arm_scoop"}
    assert all(d["Topic"]["Reliability Policy"] == "Reliable" for d in wrenches)
    topics.update({d["Topic"]["Value"]: d for d in wrenches})
    start_node(*CPU, "--image-rate", "2", "--fields", "rgb", "--collider-spheres", str(ROOT / "examples" / "arm7_spheres.yml"))
    # The arm's TF, so that its links are placed (and their wrench topics made).
    import math
    import sys
    from tf2_msgs.msg import TFMessage
    sys.path.insert(0, str(ROOT / "examples"))
    import arm7
    static = ros.node.create_publisher(TFMessage, "/tf_static", latched())
    moving = ros.node.create_publisher(TFMessage, "/tf", QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST))
    q = [math.pi / 2, 0.8, 0.0, 0.8, 0.0, 0.9, 0.0]
    s, _ = arm7.tf_messages(q, ros.node.get_clock().now().to_msg(), (0.0, -0.7, 0.1))
    static.publish(TFMessage(transforms=s))
    t0 = time.monotonic()
    while time.monotonic() - t0 < 20:
        _, m = arm7.tf_messages(q, ros.node.get_clock().now().to_msg(), (0.0, -0.7, 0.1))
        moving.publish(TFMessage(transforms=m))
        ros.spin_for(0.2)
        published = {name for name, _ in ros.node.get_topic_names_and_types()}
        if set(topics) <= published:
            break
    assert set(topics) <= published, f"{set(topics) - published} not published"


def test_the_camera_frame_is_on_tf_static_for_a_late_subscriber(ros, start_node):
    # Latched (transient local): a subscriber that comes after the node still gets it, and the
    # optical frame's z axis points from the camera at the scene.
    import numpy as np
    from rclpy.qos import DurabilityPolicy
    from tf2_msgs.msg import TFMessage
    start_node(*CPU, "--frame-id", "map")
    ros.listen()
    got = []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
    ros.node.create_subscription(TFMessage, "/tf_static", got.append, latched)
    ros.spin_until(lambda: got, 15, "/tf_static")
    t = got[-1].transforms[0]
    assert (t.header.frame_id, t.child_frame_id) == ("map", "particle_sim_camera")
    q = t.transform.rotation
    x, y, z, w = q.x, q.y, q.z, q.w
    forward = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
    eye = np.array([t.transform.translation.x, t.transform.translation.y, t.transform.translation.z])
    # The default camera looks at the box's centre (0, 0, 0.8 m) from outside it.
    to_scene = np.array([0.0, 0.0, 0.8]) - eye
    assert np.dot(forward, to_scene / np.linalg.norm(to_scene)) > 0.95 and abs(math_norm(q) - 1) < 1e-6


def math_norm(q):
    return (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w) ** 0.5


def test_markers_show_the_collider_and_the_box_and_follow_a_change(ros, start_node):
    from rclpy.qos import DurabilityPolicy
    from visualization_msgs.msg import Marker, MarkerArray
    from test_node import set_param
    start_node(*CPU)
    ros.listen()
    got = []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
    ros.node.create_subscription(MarkerArray, "/markers", got.append, latched)
    ros.spin_until(lambda: got, 15, "latched markers")
    by_id = {(m.ns, m.id): m for m in got[-1].markers}
    sphere, walls = by_id[("colliders", 0)], by_id[("box", 0)]
    assert sphere.type == Marker.SPHERE and sphere.action == Marker.ADD and sphere.header.frame_id == "world"
    assert walls.type == Marker.LINE_LIST and len(walls.points) == 24
    zs = sorted({round(p.z, 3) for p in walls.points})
    assert zs == [0.0, 1.6], zs
    # A new radius is shown: the sphere's diameter follows.
    assert set_param(ros, "collider_radius", 0.25).successful
    ros.spin_until(lambda: any(m.ns == "colliders" and m.id == 0 and abs(m.scale.x - 0.5) < 1e-6 for m in got[-1].markers), 10, "the new radius")


def transform(parent, child, stamp, xyz):
    from geometry_msgs.msg import TransformStamped
    t = TransformStamped()
    t.header.frame_id, t.header.stamp, t.child_frame_id = parent, stamp, child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = map(float, xyz)
    t.transform.rotation.w = 1.0
    return t


def latched():
    from rclpy.qos import DurabilityPolicy
    return QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)


def sweep_empties(ros, move_to, target, radius=0.15):
    """Randomly reset, then `move_to(x)` sweeps a sphere in from outside the box (x = -1.2) to
    `target` over 0.8 s and holds it there (as a robot keeps publishing its state) for a second of
    simulated time: the particles that were inside are pushed out."""
    import numpy as np
    from std_srvs.srv import Trigger
    from conftest import points
    from test_node import call
    assert call(ros, Trigger, "/reset_random", Trigger.Request()).success
    ros.wait_sim_time(1.5)
    before = points(ros.next_cloud())
    inside_before = int((np.linalg.norm(before[:, :3] - target, axis=1) < radius).sum())
    assert inside_before > 40, f"only {inside_before} particles where the sphere goes"
    for k in range(25):
        move_to(-1.2 + (target[0] + 1.2) * (k + 1) / 25)
        ros.spin_for(0.032)
    t0, sim0 = time.monotonic(), ros.stats[-1].sim_time
    while ros.stats[-1].sim_time < sim0 + 1.0 and time.monotonic() - t0 < 30:
        move_to(target[0])
        ros.spin_for(0.05)
    after = points(ros.next_cloud())
    inside_after = int((np.linalg.norm(after[:, :3] - target, axis=1) < radius).sum())
    assert inside_after <= 2, f"{inside_after} particles still inside the sphere (were {inside_before})"


def test_a_sphere_follows_a_moving_tf_frame_and_empties_its_volume(ros, start_node):
    # A robot as a ROS user writes one: base fixed on /tf_static, its link moving on /tf. The
    # node's sphere on `link` sweeps in and pushes the particles out; the markers show it there.
    import numpy as np
    from tf2_msgs.msg import TFMessage
    from visualization_msgs.msg import MarkerArray
    start_node(*CPU, "--publish-rate", "15", "--collider-frames", "link", "--collider-radii", "0.15")
    ros.listen()
    static = ros.node.create_publisher(TFMessage, "/tf_static", latched())
    moving = ros.node.create_publisher(TFMessage, "/tf", QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST))
    markers = []
    ros.node.create_subscription(MarkerArray, "/markers", markers.append, latched())
    static.publish(TFMessage(transforms=[transform("world", "base", ros.node.get_clock().now().to_msg(), [0.0, 0.0, 0.02])]))

    def link_at(x):
        # The link's origin in base (2 cm up): the sphere's centre at (x, 0, 0.06) in world.
        moving.publish(TFMessage(transforms=[transform("base", "link", ros.node.get_clock().now().to_msg(), [x, 0.0, 0.04])]))

    sweep_empties(ros, link_at, np.array([0.0, 0.0, 0.06]))
    link_at(0.0)
    ros.spin_until(lambda: markers and any(m.id == 1 and m.action == 0 and abs(m.pose.position.z - 0.06) < 1e-4 and abs(m.pose.position.x) < 1e-4
                                           for m in markers[-1].markers), 10, "the sphere's marker at the link")


def test_a_sphere_on_a_pose_stamped_topic_in_another_frame(ros, start_node):
    # A gripper's pose in the `tool` frame (2 cm above `world` on /tf_static), on a best-effort
    # topic: moved into the cloud's frame through TF.
    import numpy as np
    from geometry_msgs.msg import PoseStamped
    from tf2_msgs.msg import TFMessage
    start_node(*CPU, "--publish-rate", "15", "--collider-pose-topics", "/gripper_pose", "--collider-radii", "0.15")
    ros.listen()
    static = ros.node.create_publisher(TFMessage, "/tf_static", latched())
    static.publish(TFMessage(transforms=[transform("world", "tool", ros.node.get_clock().now().to_msg(), [0.0, 0.0, 0.02])]))
    pose = ros.node.create_publisher(PoseStamped, "/gripper_pose", qos_profile_sensor_data)
    ros.spin_until(lambda: pose.get_subscription_count() > 0, 15, "the node on /gripper_pose")

    def gripper_at(x):
        m = PoseStamped()
        m.header.frame_id, m.header.stamp = "tool", ros.node.get_clock().now().to_msg()
        m.pose.position.x, m.pose.position.z, m.pose.orientation.w = float(x), 0.04, 1.0
        pose.publish(m)

    sweep_empties(ros, gripper_at, np.array([0.0, 0.0, 0.06]))


def test_an_unknown_collider_frame_is_said_once(ros, start_node):
    from rcl_interfaces.msg import Log
    logs = []
    ros.node.create_subscription(Log, "/rosout", logs.append, 100)
    node = start_node(*CPU, "--collider-frames", "gripper")
    ros.listen()
    ros.spin_until(lambda: any("'gripper'" in m.msg for m in logs), 15, "the missing frame on /rosout")
    ros.wait_sim_time(0.5)
    said = [m.msg for m in logs if "'gripper'" in m.msg]
    assert len(said) == 1 and "stays where it was" in said[0], said
    assert node.output().count("'gripper'") == 1


def test_the_robot_demo_runs_here(tmp_path, domain):
    # examples/robot_demo.py as README runs it, shorter (6 simulated s: one dig, the wrench stream past its discovery): the
    # Panda's URDF fitted by the node and every one of its spheres shown, frames written, the
    # hand's wrench recorded in its frame; then
    # examples/plot_wrench.py plots the recording. (Its realtime factor is reported, not held
    # here: the suite also runs beside a CPU hog.)
    import csv
    import json
    import os
    import subprocess
    import sys
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    r = subprocess.run([sys.executable, str(ROOT / "examples" / "robot_demo.py"), "--seconds", "6", "--out", str(tmp_path)],
                       capture_output=True, text=True, env=env, timeout=240)
    line = next((x for x in r.stdout.splitlines() if x.startswith("{")), None)
    assert r.returncode == 0 and line, r.stdout[-2000:] + r.stderr[-2000:]
    summary = json.loads(line)
    assert summary["frames"] >= 1 and summary["spheres_fitted"] > 100 and summary["spheres_shown"] == summary["spheres_fitted"], summary
    assert summary["wrench_frames"] == ["panda_hand"] and summary["peak_force"] > 1.0, summary
    # A pile to dig: at least five particle diameters deep where the scoop passes.
    assert summary["pile_diameters"] >= 5.0, summary
    first = tmp_path / "frame_0000.png"
    assert first.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and first.stat().st_size > 1000
    rows = list(csv.DictReader(open(tmp_path / "wrench_panda_hand.csv")))
    assert len(rows) == summary["wrench_messages"] and float(rows[-1]["t"]) > 2.0
    plot = tmp_path / "scoop.png"
    p = subprocess.run([sys.executable, str(ROOT / "examples" / "plot_wrench.py"), str(tmp_path / "wrench_panda_hand.csv"), str(plot)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", p.stdout + p.stderr


def test_collider_tf_puts_the_spheres_on_tf_when_asked(ros, start_node):
    from tf2_msgs.msg import TFMessage
    start_node(*CPU, "--publish-rate", "10")
    ros.listen()
    got = []
    ros.node.create_subscription(TFMessage, "/tf", got.append, QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST))
    ros.spin_for(1.0)
    assert not got, "off by default"
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from test_node import call
    on = Parameter(name="collider_tf", value=ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=True))
    assert call(ros, SetParameters, "/particle_sim/set_parameters", SetParameters.Request(parameters=[on])).results[0].successful
    ros.spin_until(lambda: got, 10, "the spheres on /tf")
    t = got[-1].transforms[0]
    assert (t.header.frame_id, t.child_frame_id) == ("world", "particle_sim_collider")
    from test_node import get_param
    center = get_param(ros, "collider_center")
    assert [t.transform.translation.x, t.transform.translation.y, t.transform.translation.z] == pytest.approx(center, abs=1e-6)
