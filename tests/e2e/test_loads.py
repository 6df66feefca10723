"""A robot's links as a user names them, the camera's outputs under readers and rate changes, and a
node past the grid's capacity, through rclpy."""

import re
import time

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import PointCloud2
from tf2_msgs.msg import TFMessage

from conftest import points
from test_files import clouds_in, wait_log
from test_hardening import refused_at_start
from test_node import CPU, get_param, set_param
from test_robotics import latched, transform

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)


def sphere_file(path, links):
    path.write_text("collision_spheres:\n" + "".join(f"  '{l}':\n    - {{center: [0, 0, 0], radius: 0.05}}\n" for l in links))
    return path


def place(ros, links, z=1.2):
    """The links on /tf_static, high above the pile; returns the publisher (keep it alive)."""
    static = ros.node.create_publisher(TFMessage, "/tf_static", latched())
    now = ros.node.get_clock().now().to_msg()
    static.publish(TFMessage(transforms=[transform("world", l, now, [0.0, 0.0, z]) for l in links]))
    return static


def test_every_link_gets_a_wrench_topic_whatever_its_name(ros, start_node, tmp_path):
    links = ["..", "gripper__finger", "l" * 256, "good"]
    f = sphere_file(tmp_path / "odd.yml", links)
    node = start_node(*CPU, "--publish-rate", "5", "--collider-spheres", str(f), "--set", "collider_radius=0")
    ros.listen()
    keep = place(ros, links)
    mapped = {}
    ros.spin_until(lambda: mapped.update(re.findall(r"the wrench of (.+?) is on (\S+) \(its name", node.output())) or len(mapped) == 3,
                   15, "three links' topics said")
    topics = sorted(mapped.values()) + ["wrench/good"]
    got = {t: [] for t in topics}
    for t in topics:
        ros.node.create_subscription(WrenchStamped, "/" + t, got[t].append, RELIABLE)
    ros.spin_until(lambda: all(got.values()), 20, f"a wrench on each of {topics}")
    assert {m[-1].header.frame_id for m in got.values()} == set(links)
    assert " ERROR " not in node.output() and "no wrench topic" not in node.output()
    del keep


def test_links_not_on_tf_are_named_every_few_seconds_until_they_come(ros, start_node, tmp_path):
    f = sphere_file(tmp_path / "abc.yml", ["link_a", "link_b", "link_c"])
    node = start_node(*CPU, "--publish-rate", "5", "--collider-spheres", str(f))
    ros.listen()
    keep = place(ros, ["link_a"])
    wait_log(ros, node, r"collider_spheres \S+abc\.yml: 3 links, 3 spheres")
    said = "2 of 3 links not on TF yet: link_b, link_c"
    ros.spin_until(lambda: node.output().count(said) >= 2, 20, "the summary twice")
    assert "suppressed" not in node.output()
    keep = place(ros, ["link_a", "link_b", "link_c"])
    ros.spin_until(lambda: any(n == "/wrench/link_c" for n, _ in ros.node.get_topic_names_and_types()), 15, "/wrench/link_c")
    n = node.output().count("links not on TF yet")
    ros.spin_for(6.0)
    assert node.output().count("links not on TF yet") == n, "still listed after every link came"
    del keep


def test_an_image_too_large_to_deliver_is_refused(ros, start_node):
    out, _ = refused_at_start(*CPU, "--image-width", "8192", "--image-height", "8192")
    assert "8192 x 8192" in out and "at most" in out, out[-800:]
    start_node(*CPU, "--publish-rate", "5")
    ros.listen()
    assert set_param(ros, "image_width", 8192).successful
    r = set_param(ros, "image_height", 8192)
    assert not r.successful and "8192 x 8192" in r.reason and "at most" in r.reason, r.reason
    assert get_param(ros, "image_height") == 540


def test_many_depth_points_readers_leave_the_clouds_flowing(ros, start_node):
    start_node(*CPU, "--publish-rate", "20", "--image-width", "160", "--image-height", "120", "--depth-points-rate", "5")
    ros.listen()
    calm = clouds_in(ros, 3.0)
    got = []
    for _ in range(20):
        ros.node.create_subscription(PointCloud2, "/depth/points", lambda m: got.append(m.header.stamp), qos_profile_sensor_data)
    ros.spin_until(lambda: len(got) >= 40, 20, "depth/points to the 20 readers")
    busy = clouds_in(ros, 3.0)
    assert busy >= 0.8 * calm, f"{busy} clouds in 3 s with 20 depth/points readers, {calm} without"


def test_a_raised_depth_points_rate_takes_effect_at_once(ros, start_node):
    start_node(*CPU, "--publish-rate", "5", "--image-width", "80", "--image-height", "60", "--depth-points-rate", "0.05")
    ros.listen()
    got = []
    ros.node.create_subscription(PointCloud2, "/depth/points", got.append, qos_profile_sensor_data)
    ros.spin_until(lambda: ros.node.count_publishers("/depth/points") == 1, 15, "the depth/points writer")
    ros.spin_for(1.0)
    n = len(got)
    assert set_param(ros, "depth_points_rate", 5.0).successful
    # At 5 Hz from now, not after the old 20 s period.
    ros.spin_until(lambda: len(got) >= n + 3, 3.0, "depth/points at the new rate")


def test_a_million_particles_past_the_presets_grid_stay_in_a_box_that_holds_them(ros, start_node):
    n = 1_000_000
    node = start_node("--backend", "cpu", "--preset", "cuda-sample", "--particles", str(n), "--publish-rate", "1",
                      "--cloud-max-points", "20000")
    ros.listen()
    lo, hi = np.array(get_param(ros, "world_min")), np.array(get_param(ros, "world_max"))
    r = get_param(ros, "particle_radius")
    # The preset's box (2 m) holds 262,144; this one is grown to hold a million at its density.
    assert np.all(hi - lo > 2.0) and np.prod((hi - lo) / (2 * r)) >= n, (lo, hi, r)
    assert re.search(rf"{n} particles", node.output())
    for _ in range(2):
        p = points(ros.next_cloud(timeout=60))[:, :3]
        assert len(p) == 20000 and np.isfinite(p).all()
        assert np.all(p >= lo + r - 1e-4) and np.all(p <= hi - r + 1e-4), (p.min(0), p.max(0), lo, hi)
