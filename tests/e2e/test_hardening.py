"""Hostile and careless input on the node's newer surfaces (TF, collider lists, rates, churn), and
the first run as a new user sees it, through rclpy and the command line."""

import math
import os
import re
import subprocess
import time

import numpy as np
import pytest
from geometry_msgs.msg import Pose, PoseStamped
from rcl_interfaces.msg import Log, Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from conftest import BIN, points, rss_mb
from test_node import CPU, call, get_param, set_param
from test_robotics import latched, transform

TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)


def refused_at_start(*args, env=None, timeout=30):
    """Runs the node with `args`; asserts it exits non-zero; returns (its output, seconds taken)."""
    t0 = time.monotonic()
    out = subprocess.run([str(BIN), "run", *args], capture_output=True, text=True, timeout=timeout,
                         env=dict(os.environ, **(env or {})))
    assert out.returncode != 0, out.stderr[-2000:]
    return out.stderr + out.stdout, time.monotonic() - t0


class TfWatch:
    """The node's collider spheres as `collider_tf` puts them on /tf: name -> newest (x, y, z)."""

    def __init__(self, ros):
        from tf2_msgs.msg import TFMessage
        self.ros, self.at = ros, {}
        ros.node.create_subscription(TFMessage, "/tf", self.on_tf, TF_QOS)
        self.pub = ros.node.create_publisher(TFMessage, "/tf", TF_QOS)
        self.static = ros.node.create_publisher(TFMessage, "/tf_static", latched())
        self.TFMessage = TFMessage

    def on_tf(self, m):
        for t in m.transforms:
            if t.child_frame_id.startswith("particle_sim_collider"):
                v = t.transform.translation
                self.at[t.child_frame_id] = np.array([v.x, v.y, v.z])

    def send(self, transforms, static=False):
        (self.static if static else self.pub).publish(self.TFMessage(transforms=transforms))

    def now(self):
        return self.ros.node.get_clock().now().to_msg()

    def wait_at(self, sphere, xyz, feed, timeout=15):
        """Calls `feed()` (a TF stream) until sphere `sphere` is at `xyz` within 1 mm."""
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            feed()
            self.ros.spin_for(0.1)
            if sphere in self.at and np.linalg.norm(self.at[sphere] - np.array(xyz)) < 1e-3:
                return
        raise AssertionError(f"{sphere} at {self.at.get(sphere)}, not {xyz}")


def test_far_future_flooded_and_huge_quaternion_transforms_leave_the_spheres_placeable(ros, start_node):
    # Sphere 1 on `c`, 2 on `d`, 3 on `e` (a child of `q`, whose rotation is (0, 0, 3e19, 3e19)).
    logs = []
    ros.node.create_subscription(Log, "/rosout", logs.append, 100)
    tf = TfWatch(ros)
    start_node(*CPU, "--publish-rate", "10", "--collider-frames", "c,d,e", "--collider-tf", "true")
    ros.listen()
    # One far-future sample (sec 2^31-1, x = 3e38) first, then the normal stream.
    wild = transform("world", "c", tf.now(), [3e38, 0.0, 0.0])
    wild.header.stamp.sec = 2**31 - 1
    tf.send([wild])
    tf.wait_at("particle_sim_collider_1", [0.2, 0.0, 0.4], lambda: tf.send([transform("world", "c", tf.now(), [0.2, 0.0, 0.4])]))
    # 10,000 frames nobody uses, then a new collider frame still gets in.
    for k in range(0, 10_000, 500):
        tf.send([transform("world", f"junk{j}", tf.now(), [0.0, 0.0, 0.0]) for j in range(k, k + 500)])
    tf.wait_at("particle_sim_collider_2", [0.0, 0.3, 0.5], lambda: tf.send([transform("world", "d", tf.now(), [0.0, 0.3, 0.5])]))
    # A quarter turn about z in huge but finite components: e's origin at (0.1, 0.2, 0.3).
    q = transform("world", "q", tf.now(), [0.1, 0.0, 0.3])
    q.transform.rotation.z, q.transform.rotation.w = 3e19, 3e19
    tf.send([q], static=True)
    tf.wait_at("particle_sim_collider_3", [0.1, 0.2, 0.3], lambda: tf.send([transform("q", "e", tf.now(), [0.2, 0.0, 0.0])]))
    # Each kind of trouble said once.
    said = [m.msg for m in logs]
    assert sum("TF: a transform of 'c' skipped" in m for m in said) == 1, said
    assert sum("more than 1024 frames" in m for m in said) == 1, said


def test_more_spheres_than_slots_and_radii_that_fit_no_rule_are_refused(ros, start_node):
    frames = ",".join(f"f{k}" for k in range(16))
    err, _ = refused_at_start(*CPU, "--collider-frames", frames, "--collider-pose-topics", "/p")
    assert "17 spheres" in err and "at most 16" in err, err
    err, _ = refused_at_start(*CPU, "--collider-frames", "a,b,c", "--collider-radii", "0.1,0.2")
    assert "2 radii for 3 spheres" in err, err
    # The same rules at a set, and a refused set changes nothing.
    start_node(*CPU, "--collider-frames", "a,b,c", "--collider-pose-topics", "/p")
    ros.listen()
    r = set_param(ros, "collider_frames", frames)
    assert not r.successful and "17 spheres" in r.reason, r.reason
    r = set_param(ros, "collider_radii", "0.1,0.2")
    assert not r.successful and "2 radii for 4 spheres" in r.reason, r.reason
    assert set_param(ros, "collider_radii", "0.1,0.2,0.3,0.4").successful


def test_a_frame_whose_stream_is_a_little_slow_does_not_flap_in_the_log(ros, start_node):
    # TF at 1.8 Hz: 0.56 s between samples, a little over the 0.5 s a sample stays fresh. Each gap
    # used to log "stale" and then "found again" (21 times in 20 s in the robot demo).
    tf = TfWatch(ros)
    node = start_node(*CPU, "--collider-frames", "slow")
    ros.listen()
    t0 = time.monotonic()
    while time.monotonic() - t0 < 8:
        tf.send([transform("world", "slow", tf.now(), [0.0, 0.0, 0.3])])
        ros.spin_for(0.56)
    out = node.output()
    assert out.count("stale") == 0 and out.count("found again") == 0, out[-3000:]


def wait_clouds(ros, n, timeout):
    after = time.monotonic()
    ros.spin_until(lambda: sum(1 for t, _ in ros.clouds if t > after) >= n, timeout, f"{n} clouds")


def test_a_raised_rate_takes_effect_at_once_and_denormal_rates_are_refused(ros, start_node):
    clocks = []
    ros.node.create_subscription(Clock, "/clock", clocks.append, 10)
    start_node(*CPU, "--publish-rate", "10")
    ros.listen(qos="reliable")
    for name in ("publish_rate", "clock_rate", "image_rate"):
        r = set_param(ros, name, 5e-324)
        assert not r.successful and "[0.001, 1000]" in r.reason, (name, r.reason)
    assert set_param(ros, "publish_rate", 1e-3).successful
    assert set_param(ros, "clock_rate", 1e-3).successful
    ros.spin_for(1.5)
    # Back to 30 Hz: clouds within 2 s, not after the 1,000 s period; /clock the same.
    assert set_param(ros, "publish_rate", 30.0).successful
    wait_clouds(ros, 5, 2.0)
    n = len(clocks)
    assert set_param(ros, "clock_rate", 100.0).successful
    ros.spin_until(lambda: len(clocks) >= n + 10, 2.0, "/clock at 100 Hz again")


def test_memory_stays_flat_under_input_churn(ros, start_node):
    # 1,000 moving collider/pose messages a second, the same of a kinematic entity's
    # cmd_pose/<entity>, then frame_id and
    # collider_frames churn at the rate a client can set them. Memory after warm-up stays within
    # a few MB (it grew by 77 MB and 112 MB: latched writers with no reader held 6 s of markers and
    # /tf_static samples), and the warnings of ever-new frame names are rate-limited (16 per set
    # before: 178 MB of log in 30 s).
    from rclpy.qos import qos_profile_sensor_data
    from test_entities import Result, ball_urdf, spawn
    node = start_node(*CPU, "--publish-rate", "10")
    ros.listen()
    pub = ros.node.create_publisher(Pose, "/collider/pose", 10)
    ros.spin_until(lambda: pub.get_subscription_count() > 0, 15, "the node on /collider/pose")
    joint = '<joint name="j" type="floating"><parent link="world"/><child link="body"/></joint>'
    assert spawn(ros, "pusher", ball_urdf(0.05, 1.0, joint), at=(0.0, 0.0, 0.5)).result.result == Result.OK
    cmd = ros.node.create_publisher(PoseStamped, "/cmd_pose/pusher", qos_profile_sensor_data)
    ros.spin_until(lambda: cmd.get_subscription_count() > 0, 15, "the node on /cmd_pose/pusher")
    cli = ros.client(SetParameters, "/particle_sim/set_parameters")

    def set_text(name, value):
        p = Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value))
        fut = cli.call_async(SetParameters.Request(parameters=[p]))
        ros.spin_until(fut.done, 10, f"set {name}")

    def churn(seconds, step):
        t0, k = time.monotonic(), 0
        while time.monotonic() - t0 < seconds:
            step(k)
            k += 1
        return k

    def pose(k):
        m = Pose()
        m.position.x, m.position.z, m.orientation.w = 0.3 * (k % 100) / 100.0, 0.2, 1.0
        pub.publish(m)
        if k % 20 == 0:
            ros.exec.spin_once(timeout_sec=0.0)
        time.sleep(0.001)

    def entity_pose(k):
        m = PoseStamped()
        m.pose.position.x, m.pose.position.z = 0.3 * (k % 100) / 100.0, 0.5
        m.pose.orientation.z, m.pose.orientation.w = math.sin(0.005 * k), math.cos(0.005 * k)
        cmd.publish(m)
        if k % 20 == 0:
            ros.exec.spin_once(timeout_sec=0.0)
        time.sleep(0.001)

    steps = {
        "pose": pose,
        "cmd_pose": entity_pose,
        "frame_id": lambda k: set_text("frame_id", f"f{k % 2}"),
        "collider_frames": lambda k: set_text("collider_frames", ",".join(f"n{k}_{i}" for i in range(16))),
    }
    for name, step in steps.items():
        churn(3, step)  # warm-up
        before = rss_mb(node.proc.pid)
        n = churn(12, step)
        grew = rss_mb(node.proc.pid) - before
        assert n > 1000 and grew < 8, f"{name}: {n} inputs grew the node by {grew:.1f} MB"
    warnings = node.output().count(" WARN ")
    assert warnings < 60, f"{warnings} warnings logged"


def test_huge_values_are_never_echoed(ros, start_node):
    node = start_node(*CPU)
    ros.listen()
    huge = "x" * (1 << 20)
    for name in ("qos", "fields", "frame_id", "collider_frames"):
        r = set_param(ros, name, huge)
        assert not r.successful and len(r.reason) < 300, (name, len(r.reason))
    ros.spin_for(0.5)
    assert len(node.output()) < 100_000 and "x" * 1000 not in node.output()


def test_bad_command_lines_are_refused_early_with_the_reason(tmp_path):
    err, _ = refused_at_start(*CPU, "--ros-args", "--log-level", "bogus")
    assert "--log-level 'bogus'" in err and "expected debug, info" in err, err
    err, _ = refused_at_start(*CPU, "--collider-pose-topics", "//x,~/y,/z/")
    assert "'//x' is not a topic name" in err, err
    # ROS_DOMAIN_ID is checked before the simulation is allocated (30 M particles would take GBs).
    err, _ = refused_at_start("--backend", "cpu", "--particles", "30000000", env={"ROS_DOMAIN_ID": "999", "RUST_LOG": "info"})
    assert "ROS_DOMAIN_ID '999'" in err and "simulation:" not in err, err
    # A params file nested 100,000 levels deep is refused at once (a YAML parser took 24 s).
    deep = tmp_path / "deep.yaml"
    deep.write_text("/**:\n  ros__parameters:\n    x: " + "[" * 100_000 + "1" + "]" * 100_000 + "\n")
    err, secs = refused_at_start(*CPU, "--ros-args", "--params-file", str(deep))
    assert "nested deeper than 32 levels" in err and secs < 5, (secs, err[-500:])


def test_undefined_reset_scopes_are_unsupported_and_reset_nothing(ros, start_node):
    from simulation_interfaces.msg import Result
    from simulation_interfaces.srv import ResetSimulation
    start_node(*CPU)
    ros.listen()
    ros.wait_sim_time(0.2)
    for scope in (8, 16, 128):
        t0 = ros.stats[-1].sim_time
        r = call(ros, ResetSimulation, "/reset_simulation", ResetSimulation.Request(scope=scope)).result
        assert r.result == Result.FEATURE_UNSUPPORTED and f"scope {scope}" in r.error_message, (scope, r)
        ros.wait_sim_time(0.05)
        assert ros.stats[-1].sim_time > t0, "the time was reset"
    assert call(ros, ResetSimulation, "/reset_simulation", ResetSimulation.Request(scope=ResetSimulation.Request.SCOPE_SPAWNED)).result.result == Result.OK


def test_the_startup_line_names_the_topics_as_remapped(ros, start_node):
    node = start_node(*CPU, "--ros-args", "-r", "__ns:=/demo", "-r", "particles:=cloud")
    ros.spin_until(lambda: "publishing" in node.output(), 30, "the startup line")
    line = next(x for x in node.output().splitlines() if "publishing" in x)
    assert "publishing /demo/cloud (PointCloud2" in line and "/demo/particles" not in line, line


def test_a_default_node_logs_no_error_or_warning_in_its_first_minute(ros, domain):
    # As a new user starts it: no arguments, no RUST_LOG. Its CPU count is measured at start and
    # said with the figures; nothing is an ERROR or a warning (an unmatched publisher's count
    # logged an ERROR every 5 s; a software-only adapter was a warning). Its scene is the
    # glass-bead pile: the block it starts as has fallen into a heap by the end of the minute.
    env = {k: v for k, v in os.environ.items() if k != "RUST_LOG"}
    env["ROS_DOMAIN_ID"] = str(domain)
    log = open(BIN.parent.parent / "e2e-logs" / "first_minute.log", "w+")
    proc = subprocess.Popen([str(BIN)], stdout=log, stderr=subprocess.STDOUT, env=env)
    try:
        ros.listen()
        assert (get_param(ros, "material"), get_param(ros, "contact_model")) == ("glass_beads", "hertz_mindlin")
        radius = get_param(ros, "particle_radius")
        ros.spin_for(55)
        last = points(ros.clouds[-1][1])
    finally:
        proc.send_signal(2)
        proc.wait(timeout=10)
    log.seek(0)
    text = log.read()
    bad = [x for x in text.splitlines() if re.search(r"\b(ERROR|WARN)\b", x)]
    assert not bad, "\n".join(bad[:20])
    m = re.search(r"CPU backend: (\d+) particles .*steps/s by count: ([^;]+);", text) or re.search(r"particles on (?!cpu)", text)
    assert m, text[:3000]
    assert len(re.findall(r"realtime factor [0-9.]+ \(asked 1\)", text)) >= 10, text[-2000:]
    # The grid reset stacks the beads 2r apart in a cube from the floor; a heap is lower.
    block_top = 2 * radius * math.ceil(len(last) ** (1 / 3))
    assert np.isfinite(last[:, :3]).all() and last[:, 2].min() >= 0
    assert last[:, 2].max() < 0.75 * block_top, (last[:, 2].max(), block_top)
    # ... of beads side by side, none inside another (a reset once left them all in one corner).
    xyz = last[:, :3]
    some = xyz[:128]
    d = np.linalg.norm(some[:, None, :] - xyz[None, :, :], axis=2)
    d[np.arange(len(some)), np.arange(len(some))] = np.inf
    assert d.min() > radius, d.min()