"""Robots that feel the pile, through rclpy: a sphere-set arm from a cuRobo collision_spheres file
on a TF chain, the WrenchStamped on every link, and the wrench proved by momentum balance on the
messages a subscriber receives (its force integrated over the stamps against the cloud's
velocity field)."""

import time
from pathlib import Path

import numpy as np
from geometry_msgs.msg import Point, Pose, WrenchStamped
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from tf2_msgs.msg import TFMessage

from conftest import points
from test_node import CPU, R, call, get_param, set_param
from test_robotics import latched

ROOT = Path(__file__).resolve().parents[2]
ARM = ROOT / "examples" / "arm7_spheres.yml"
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)


def stamp_s(m):
    return m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec


def test_the_impulse_the_messages_carry_is_the_momentum_the_particles_gain(ros, start_node):
    # Gravity and drag off, walls 40 m away (the fastest particles must not reach them), a ball of particles at rest at the origin; a sphere
    # on a TF frame is driven through it at 1 m/s of simulated time (the frame stamped on the
    # node's clock, so the node's lookups at the state's time move it smoothly). Integrated over
    # the stamps, wrench/probe gives the sphere's impulse; the particles' momentum from the
    # cloud's velocity field must be minus that.
    from geometry_msgs.msg import TransformStamped
    from particle_sim_msgs.srv import DropBall
    start_node(*CPU, "--publish-rate", "5", "--fields", "velocity", "--cloud-max-points", "0", "--use-sim-time", "true",
               "--wrench-rate", "20", "--ball-radius", "10", "--collider-frames", "probe", "--collider-radii", "0.1",
               "--set", "gravity=0,0,0", "--set", "drag=0", "--set", "world_min=-40,-40,-40", "--set", "world_max=40,40,40",
               "--set", "collider_radius=0")
    ros.listen(qos="reliable")
    clock = SimClock(ros)
    wrenches = []
    ros.node.create_subscription(WrenchStamped, "/wrench/probe", wrenches.append, RELIABLE)
    moving = ros.node.create_publisher(TFMessage, "/tf", RELIABLE)

    def probe_at(x):
        t = TransformStamped()
        t.header.frame_id, t.header.stamp, t.child_frame_id = "world", clock.now, "probe"
        t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = float(x), 0.05, -0.03
        t.transform.rotation.w = 1.0
        moving.publish(TFMessage(transforms=[t]))

    # (Its wrench topic comes once TF has placed the probe.)
    t0 = time.monotonic()
    while not wrenches and time.monotonic() - t0 < 20:
        probe_at(-1.0)
        ros.spin_for(0.05)
    assert wrenches, "no wrench/probe"
    m = get_param(ros, "particle_density") * 4 / 3 * np.pi * get_param(ros, "particle_radius") ** 3
    assert call(ros, DropBall, "/drop_ball", DropBall.Request(center=Point(x=0.0, y=0.0, z=0.0))).success

    def momentum(msg):
        p = points(msg)
        return m * p[:, 3:6].astype(np.float64).sum(axis=0)

    # A cloud of the ball (its jittered lattice overlaps a little: it swells at a few cm/s, with
    # no momentum), the probe waiting at x = -1, and a wrench message stamped after the cloud.
    dropped = time.monotonic()
    ball = lambda: [m for t, m in ros.clouds if t > dropped and np.linalg.norm(points(m)[:, :3], axis=1).max() < 0.6]
    ros.spin_until(ball, 20, "the ball")
    start = ball()[0]
    assert np.abs(momentum(start)).max() < 1e-4
    t0 = time.monotonic()
    while stamp_s(wrenches[-1]) <= stamp_s(start) and time.monotonic() - t0 < 10:
        probe_at(-1.0)
        ros.spin_for(0.02)
    sim0 = stamp_s(wrenches[-1])
    x = -1.0
    while x < 1.5 and time.monotonic() - t0 < 60:
        x = -1.0 + (clock.now.sec + 1e-9 * clock.now.nanosec - sim0)
        probe_at(x)
        ros.spin_for(0.02)
    # The probe at x = 1.5 goes (radius 0: particles trailing it would catch up with it), then a
    # cloud, then a wrench message after that cloud.
    assert set_param(ros, "collider_radii", "0").successful
    t1 = time.monotonic()
    gone = clock.now.sec + 1e-9 * clock.now.nanosec
    while not (ros.clouds and stamp_s(ros.clouds[-1][1]) > gone + 0.3) and time.monotonic() - t1 < 10:
        probe_at(1.5)
        ros.spin_for(0.02)
    end = ros.clouds[-1][1]
    while stamp_s(wrenches[-1]) <= stamp_s(end) + 0.1 and time.monotonic() - t1 < 20:
        probe_at(1.5)
        ros.spin_for(0.02)
    # Each message is the mean over the simulated time since the one before (no contact before
    # the ball's cloud nor after the last one).
    impulse = np.zeros(3)
    for prev, w in zip(wrenches, wrenches[1:]):
        if stamp_s(w) > stamp_s(start):
            f = w.wrench.force
            impulse += np.array([f.x, f.y, f.z]) * (stamp_s(w) - stamp_s(prev))
    gained = momentum(end) - momentum(start)
    assert gained[0] > 1.0, f"the probe hardly pushed: {gained}"
    assert np.linalg.norm(gained + impulse) < 0.01 * np.linalg.norm(gained), f"momentum {gained}, impulse {impulse}"
    assert {w.header.frame_id for w in wrenches} == {"probe"}


class SimClock:
    """The node's /clock, to stamp a robot's TF in simulated time as a sim-time robot does."""

    def __init__(self, ros):
        self.now = None
        ros.node.create_subscription(Clock, "/clock", lambda m: setattr(self, "now", m.clock), 10)
        ros.spin_until(lambda: self.now is not None, 15, "/clock")


def arm_tf(ros, q, base=(0.0, -0.7, 0.1)):
    """Publishes the arm's TF at joint angles q: its base on /tf_static, its joints on /tf
    stamped with the node's clock (keep calling `move`)."""
    import sys
    sys.path.insert(0, str(ROOT / "examples"))
    import arm7
    clock = SimClock(ros)
    static = ros.node.create_publisher(TFMessage, "/tf_static", latched())
    moving = ros.node.create_publisher(TFMessage, "/tf", RELIABLE)
    s, _ = arm7.tf_messages(q, clock.now, base)
    static.publish(TFMessage(transforms=s))

    def move():
        _, m = arm7.tf_messages(q, clock.now, base)
        moving.publish(TFMessage(transforms=m))
    return arm7, move


def test_an_arm_from_a_sphere_file_reports_the_wrench_on_every_link(ros, start_node):
    start_node(*CPU, "--publish-rate", "5", "--collider-spheres", str(ARM), "--use-sim-time", "true", "--wrench-rate", "10",
               "--set", "collider_radius=0")
    ros.listen()
    import math
    arm7, move = arm_tf(ros, [math.pi / 2, 1.4, 0.0, 0.8, 0.0, 0.9, 0.0])
    got = {link: [] for link in arm7.LINKS}
    for link in arm7.LINKS:
        ros.node.create_subscription(WrenchStamped, f"/wrench/{link}", got[link].append, RELIABLE)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 40 and not (all(len(v) >= 5 for v in got.values()) and any(
            np.linalg.norm([m.wrench.force.x, m.wrench.force.y, m.wrench.force.z]) > 1.0 for m in got["arm_scoop"][-5:])):
        move()
        ros.spin_for(0.05)
    assert all(len(v) >= 5 for v in got.values()), {k: len(v) for k, v in got.items()}
    for link, msgs in got.items():
        assert {m.header.frame_id for m in msgs} == {link}
        s = [stamp_s(m) for m in msgs]
        assert all(b > a for a, b in zip(s, s[1:])), f"{link}: stamps {s}"
        assert all(np.isfinite([m.wrench.force.x, m.wrench.force.y, m.wrench.force.z, m.wrench.torque.x, m.wrench.torque.y,
                                m.wrench.torque.z]).all() for m in msgs)
    # Stamped in simulated time (use_sim_time): close to the stats' time, not the wall clock's.
    assert abs(stamp_s(got["arm_scoop"][-1]) - ros.stats[-1].sim_time) < 2.0
    scoop = got["arm_scoop"][-1].wrench.force
    assert np.linalg.norm([scoop.x, scoop.y, scoop.z]) > 1.0, "the scoop in the pile feels nothing"
    # Every sphere is a marker.
    from visualization_msgs.msg import MarkerArray
    markers = []
    ros.node.create_subscription(MarkerArray, "/markers", markers.append, latched())
    ros.spin_until(lambda: markers and sum(1 for k in markers[-1].markers if k.ns == "colliders" and k.id > 0 and k.action == 0) == 56,
                   10, "56 sphere markers")


def test_a_rotated_link_clears_the_pile_where_the_rotation_puts_its_sphere(ros, start_node, tmp_path):
    # A paddle link with one sphere 0.3 m along its x axis, the link turned 90 degrees about z:
    # the sphere is at world (0, 0.3), and that is where the pile is cleared, not at (0.3, 0).
    from geometry_msgs.msg import TransformStamped
    from std_srvs.srv import Trigger
    f = tmp_path / "paddle.yml"
    f.write_text("collision_spheres:\n  paddle:\n    - {center: [0.3, 0.0, 0.0], radius: 0.15}\n")
    start_node(*CPU, "--publish-rate", "5", "--collider-spheres", str(f), "--set", "collider_radius=0")
    ros.listen()
    assert call(ros, Trigger, "/reset_random", Trigger.Request()).success
    ros.wait_sim_time(1.5)
    moving = ros.node.create_publisher(TFMessage, "/tf", RELIABLE)
    t = TransformStamped()
    t.header.frame_id, t.child_frame_id = "world", "paddle"
    t.transform.translation.z = 0.06
    t.transform.rotation.z, t.transform.rotation.w = np.sin(np.pi / 4), np.cos(np.pi / 4)
    at, away = np.array([0.0, 0.3, 0.06]), np.array([0.3, 0.0, 0.06])
    inside = lambda c, p: int((np.linalg.norm(p[:, :3] - c, axis=1) < 0.15).sum())
    before = points(ros.next_cloud())
    assert inside(at, before) > 40 and inside(away, before) > 40
    t0, sim0 = time.monotonic(), ros.stats[-1].sim_time
    while ros.stats[-1].sim_time < sim0 + 1.0 and time.monotonic() - t0 < 30:
        t.header.stamp = ros.node.get_clock().now().to_msg()
        moving.publish(TFMessage(transforms=[t]))
        ros.spin_for(0.05)
    after = points(ros.next_cloud())
    assert inside(at, after) <= 2, f"{inside(at, after)} particles left where the sphere is"
    assert inside(away, after) > 20, f"the pile at (0.3, 0) was cleared: {inside(away, after)} left"


def test_a_bad_sphere_file_is_refused_and_changes_nothing_a_good_one_is_taken_live(ros, start_node, tmp_path):
    # A set over the network reads files only where the operator allowed at start.
    start_node(*CPU, "--publish-rate", "5", "--ros-args", "-p", f"sphere_file_dirs:=[{tmp_path}]")
    ros.listen()
    many = "collision_spheres:\n  a:\n" + "    - {center: [0, 0, 0], radius: 0.01}\n" * 4096
    cases = {
        "missing.yml": None,
        "nan.yml": "collision_spheres: {a: [{center: [0, 0, 0], radius: .nan}]}\n",
        "negative.yml": "collision_spheres: {a: [{center: [0, 0, 0], radius: -0.1}]}\n",
        "unknown.yml": "collision_spheres: {a: [{center: [0, 0, 0], radius: 0.1, mass: 2}]}\n",
        "broken.yml": "collision_spheres: {a: [{center: [0, 0\n",
        "many.yml": many,
    }
    for name, text in cases.items():
        if text is not None:
            (tmp_path / name).write_text(text)
        r = set_param(ros, "collider_spheres", str(tmp_path / name))
        assert not r.successful and "collider_spheres" in r.reason and len(r.reason) < 1000, (name, r.reason)
        assert get_param(ros, "collider_spheres") == ""
    r = set_param(ros, "collider_spheres", "x" * 5000)
    assert not r.successful and len(r.reason) < 1000
    good = tmp_path / "good.yml"
    good.write_text("collision_spheres:\n  tool0:\n    - {center: [0, 0, 0], radius: 0.05}\n")
    assert set_param(ros, "collider_spheres", str(good)).successful
    # Its link's wrench topic comes once TF places the link.
    from test_robotics import transform
    static = ros.node.create_publisher(TFMessage, "/tf_static", latched())
    static.publish(TFMessage(transforms=[transform("world", "tool0", ros.node.get_clock().now().to_msg(), [0.0, 0.0, 0.5])]))
    ros.spin_until(lambda: any(n == "/wrench/tool0" for n, _ in ros.node.get_topic_names_and_types()), 15, "/wrench/tool0")


def test_wrench_rate_zero_publishes_none_and_a_rate_starts_them(ros, start_node):
    start_node(*CPU, "--publish-rate", "5", "--wrench-rate", "0")
    ros.listen()
    got = []
    ros.node.create_subscription(WrenchStamped, "/collider/wrench", got.append, RELIABLE)
    ros.spin_for(2.0)
    assert not got
    assert set_param(ros, "wrench_rate", 20.0).successful
    ros.spin_until(lambda: len(got) >= 10, 10, "ten wrench messages")
    s = [stamp_s(m) for m in got]
    assert all(b > a for a, b in zip(s, s[1:]))
    # The parameter's sphere: about its centre, in the cloud's frame.
    assert got[-1].header.frame_id == "world"
    assert R > 0


def test_a_turning_link_drags_the_pile_with_its_surface(ros, start_node):
    # A sphere on a TF frame that turns in place about y, half buried in the pile on the floor.
    # Its centre never moves: only its surface does, so only the link's turn between its TF poses
    # can make the particles feel it. Their friction brakes it: the torque about y on the link
    # opposes the turn, and changes sign when the turn does.
    import math
    from geometry_msgs.msg import TransformStamped
    start_node(*CPU, "--publish-rate", "5", "--use-sim-time", "true", "--wrench-rate", "20", "--collider-frames", "wheel",
               "--collider-radii", "0.1", "--set", "collider_radius=0")
    ros.listen()
    clock = SimClock(ros)
    torques = []
    ros.node.create_subscription(WrenchStamped, "/wrench/wheel", lambda m: torques.append((stamp_s(m), m.wrench.torque.y)), RELIABLE)
    moving = ros.node.create_publisher(TFMessage, "/tf", RELIABLE)
    sim_now = lambda: clock.now.sec + 1e-9 * clock.now.nanosec
    ros.wait_sim_time(1.5)

    def turn_for(omega, seconds):
        """Turns the wheel at omega rad/s of simulated time for `seconds`; its mean torque about y
        over the last 0.7 s of them."""
        start = sim_now()
        t0 = time.monotonic()
        while sim_now() < start + seconds and time.monotonic() - t0 < 60:
            a = 0.5 * omega * (sim_now() - start)
            t = TransformStamped()
            t.header.frame_id, t.header.stamp, t.child_frame_id = "world", clock.now, "wheel"
            t.transform.translation.z = 0.1
            t.transform.rotation.y, t.transform.rotation.w = math.sin(a), math.cos(a)
            moving.publish(TFMessage(transforms=[t]))
            ros.spin_for(0.02)
        late = [ty for s, ty in torques if start + seconds - 0.7 < s <= start + seconds]
        assert len(late) >= 5, f"{len(late)} wrench messages in 0.7 s"
        return float(np.mean(late))

    turn_for(0.0, 0.8)
    still = turn_for(0.0, 1.0)
    forward = turn_for(8.0, 1.2)
    backward = turn_for(-8.0, 1.2)
    # Resting, the pile's pushes on the wheel pass close to its centre.
    assert forward < -0.02 and backward > 0.02, f"torque about y at rest {still}, turning +8 rad/s {forward}, -8 rad/s {backward}"
    assert abs(still) < 0.25 * min(-forward, backward), f"at rest {still}, turning {forward} / {backward}"
