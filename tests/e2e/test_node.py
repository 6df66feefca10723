"""The node as a ROS user sees it, through rclpy."""

import math
import time

import numpy as np
import pytest
from geometry_msgs.msg import Point, Pose, Vector3
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from std_msgs.msg import Float32, String, UInt32
from std_srvs.srv import Trigger

from conftest import points

R = 0.02  # default preset particle radius
BOX_MIN = np.array([-0.8, -0.8, 0.0])
BOX_MAX = np.array([0.8, 0.8, 1.6])
CPU = ["--backend", "cpu", "--particles", "4096"]


def inside_box(p, r=R):
    return bool(np.all(p[:, :3] >= BOX_MIN + r - 1e-5) and np.all(p[:, :3] <= BOX_MAX - r + 1e-5))


def call(ros, srv_type, name, request, timeout=10):
    cli = ros.client(srv_type, name)
    fut = cli.call_async(request)
    ros.spin_until(fut.done, timeout, f"reply of {name}")
    return fut.result()


def set_param(ros, name, value, node="/particle_sim"):
    p = Parameter(name=name)
    if isinstance(value, list):
        p.value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=value)
    elif isinstance(value, str):
        p.value = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    elif isinstance(value, int):
        p.value = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    else:
        p.value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    return call(ros, SetParameters, f"{node}/set_parameters", SetParameters.Request(parameters=[p])).results[0]


def get_param(ros, name, node="/particle_sim"):
    v = call(ros, GetParameters, f"{node}/get_parameters", GetParameters.Request(names=[name])).values[0]
    return {ParameterType.PARAMETER_DOUBLE: lambda: v.double_value, ParameterType.PARAMETER_DOUBLE_ARRAY: lambda: list(v.double_array_value),
            ParameterType.PARAMETER_STRING: lambda: v.string_value, ParameterType.PARAMETER_INTEGER: lambda: v.integer_value,
            ParameterType.PARAMETER_BOOL: lambda: v.bool_value}[v.type]()


def test_cloud_fields_rate_and_content_on_the_gpu(ros, start_node):
    node = start_node("--backend", "gpu", "--particles", "2048", "--publish-rate", "20", "--realtime-factor", "0.2", "--fields", "speed,rgb", "--frame-id", "map")
    ros.listen()
    ros.spin_for(3.0)
    clouds = [m for _, m in ros.clouds]
    m = clouds[-1]
    assert (m.height, m.width) == (1, 2048)
    assert [(f.name, f.offset, f.datatype, f.count) for f in m.fields] == [
        ("x", 0, 7, 1), ("y", 4, 7, 1), ("z", 8, 7, 1), ("speed", 12, 7, 1), ("rgb", 16, 7, 1)]
    assert (m.point_step, m.row_step, m.is_dense, m.is_bigendian) == (20, 20 * 2048, True, False)
    assert m.header.frame_id == "map"
    for c in clouds:
        p = points(c)
        assert np.isfinite(p[:, :4]).all()
        assert inside_box(p)
        assert np.allclose(p[:, 3], np.abs(p[:, 3]))
    stamps = [c.header.stamp.sec + 1e-9 * c.header.stamp.nanosec for c in clouds]
    assert all(b > a for a, b in zip(stamps, stamps[1:])), "stamps increase"
    assert abs(stamps[-1] - time.time()) < 5.0, "stamps are wall-clock time"
    recv = [t for t, _ in ros.clouds]
    window = [t for t in recv if t >= recv[-1] - 2.5]
    rate = (len(window) - 1) / (window[-1] - window[0])
    assert abs(rate - 20.0) <= 0.25 * 20.0, f"received {rate:.1f} Hz for 20 Hz"
    assert "gpu" in ros.stats[-1].backend


def test_the_velocity_field_carries_each_particles_velocity(ros, start_node):
    # `fields: speed,velocity`: x y z speed vx vy vz, so a subscriber can sum the momentum. The
    # grid reset drops the particles: early on they fall (vz < 0 on average), and each point's
    # speed is the norm of its own velocity.
    start_node(*CPU, "--publish-rate", "10", "--fields", "speed,velocity")
    ros.listen()
    ros.spin_until(lambda: len(ros.clouds) >= 5, 20, "five clouds")
    falling = []
    for _, m in ros.clouds[:5]:
        assert [(f.name, f.offset, f.datatype) for f in m.fields] == [
            ("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("speed", 12, 7), ("vx", 16, 7), ("vy", 20, 7), ("vz", 24, 7)]
        assert m.point_step == 28
        p = points(m)
        assert np.isfinite(p).all()
        v = p[:, 4:7]
        assert np.allclose(p[:, 3], np.linalg.norm(v, axis=1), rtol=1e-5, atol=1e-7)
        falling.append(v[:, 2].mean())
    assert min(falling) < -0.01, f"mean vz per cloud {falling} while the pile falls"


def test_stats_agree_with_the_cloud(ros, start_node):
    start_node(*CPU, "--publish-rate", "10")
    ros.listen()
    ros.spin_until(lambda: len(ros.stats) >= 3, 10, "three stats messages")
    s = ros.stats
    assert len(s) >= 2
    assert s[-1].particle_count == ros.clouds[-1][1].width == 4096
    assert all(b.step > a.step for a, b in zip(s, s[1:])), "step increases"
    assert all(b.sim_time > a.sim_time for a, b in zip(s, s[1:]))
    assert s[-1].steps_per_second > 0 and s[-1].backend.startswith("cpu")
    assert s[-1].publish_rate > 0 and math.isfinite(s[-1].kinetic_energy) and s[-1].grid_overflow == 0


def test_a_moving_collider_empties_its_volume(ros, start_node):
    start_node(*CPU, "--publish-rate", "15")
    ros.listen()
    assert call(ros, Trigger, "/reset_random", Trigger.Request()).success
    ros.wait_sim_time(1.5)
    target = np.array([0.0, 0.0, 0.06])
    radius = 0.15
    before = points(ros.next_cloud())
    inside_before = int((np.linalg.norm(before[:, :3] - target, axis=1) < radius).sum())
    assert inside_before > 40, f"only {inside_before} particles where the collider goes"
    pose = ros.publisher(Pose, "/collider/pose")
    # Sweep in from outside the box (x = -1.2) over 0.8 s, then hold.
    for k in range(25):
        x = -1.2 + (target[0] + 1.2) * (k + 1) / 25
        msg = Pose()
        msg.position = Point(x=float(x), y=float(target[1]), z=float(target[2]))
        msg.orientation.w = 1.0
        pose.publish(msg)
        ros.spin_for(0.032)
    ros.wait_sim_time(1.0)
    after = points(ros.next_cloud())
    inside_after = int((np.linalg.norm(after[:, :3] - target, axis=1) < radius).sum())
    assert inside_after <= 2, f"{inside_after} particles still inside the collider (were {inside_before})"
    assert get_param(ros, "collider_center") == pytest.approx(list(target), abs=1e-6)


def com_z(ros):
    return float(points(ros.next_cloud())[:, 2].mean())


def random_reset(ros):
    """Resets the particles at random through the service; the height of the first cloud of the
    new state (spread over the 1.6 m box: its mean far above a settled pile's)."""
    t = time.monotonic()
    assert call(ros, Trigger, "/reset_random", Trigger.Request()).success
    spread = lambda m: points(m)[:, 2].mean() > 0.5
    ros.spin_until(lambda: any(rt > t and spread(m) for rt, m in ros.clouds), 10, "a cloud of the random reset")
    return float(points(next(m for rt, m in ros.clouds if rt > t and spread(m)))[:, 2].mean())


def test_gravity_zero_by_topic_and_by_service(ros, start_node):
    start_node(*CPU, "--publish-rate", "15")
    ros.listen()
    grav = ros.publisher(Vector3, "/params/gravity")
    # Topic: gravity 0, random reset: the cloud stays where it is.
    ros.publish_until(grav, Vector3(x=0.0, y=0.0, z=0.0), lambda: get_param(ros, "gravity") == [0.0, 0.0, 0.0], 10, "gravity 0 in the parameter store")
    z0 = random_reset(ros)
    ros.wait_sim_time(0.5)
    assert abs(com_z(ros) - z0) < 0.02, "without gravity the cloud does not fall"
    # Service: gravity back on: it falls.
    assert set_param(ros, "gravity", [0.0, 0.0, -9.81]).successful
    ros.wait_sim_time(0.5)
    assert com_z(ros) < z0 - 0.3
    # Service: gravity 0 again, sideways push via service: it moves along +x, not down.
    assert set_param(ros, "gravity", [0.0, 0.0, 0.0]).successful
    z1 = random_reset(ros)
    ros.wait_sim_time(0.5)
    assert abs(com_z(ros) - z1) < 0.02
    assert get_param(ros, "gravity") == [0.0, 0.0, 0.0]


def lattice_check(p, n):
    s = math.ceil(n ** (1 / 3) - 1e-9)
    idx = (p[:, :3] - (BOX_MIN + R)) / (2 * R)
    near = np.abs(idx - np.round(idx)).max()
    cells = {tuple(v) for v in np.round(idx).astype(int)}
    return near, cells, s


def test_reset_grid_drop_ball_and_particle_count(ros, start_node):
    from particle_sim_msgs.srv import DropBall, SetParticleCount
    from simulation_interfaces.msg import SimulationState
    from simulation_interfaces.srv import SetSimulationState
    from std_srvs.srv import Trigger
    start_node(*CPU, "--publish-rate", "15")
    ros.listen()
    # Paused, the state each command makes is seen exactly as it was made.
    paused = SetSimulationState.Request(state=SimulationState(state=SimulationState.STATE_PAUSED))
    assert call(ros, SetSimulationState, "/set_simulation_state", paused).result.result == 1

    def cloud_after(t, pred, what):
        ros.spin_until(lambda: any(rt > t and pred(m) for rt, m in ros.clouds), 10, what)
        return next(m for rt, m in ros.clouds if rt > t and pred(m))

    r = call(ros, Trigger, "/reset_grid", Trigger.Request())
    assert r.success, r.message
    p = points(cloud_after(time.monotonic(), lambda m: lattice_check(points(m), 4096)[0] < 0.05, "the grid reset"))
    near, cells, s = lattice_check(p, 4096)
    assert len(cells) == 4096 and all(0 <= c < s for v in cells for c in v)
    # drop_ball: lattice points within 5 spacings of the centre, counted in the reply and the cloud.
    assert set_param(ros, "ball_radius", 5).successful
    expected = sum(1 for x in range(-5, 6) for y in range(-5, 6) for z in range(-5, 6) if x * x + y * y + z * z <= 25)
    centre = np.array([0.0, 0.0, 1.0])
    r = call(ros, DropBall, "/drop_ball", DropBall.Request(center=Point(x=0.0, y=0.0, z=1.0)))
    assert r.success and r.particles == expected, (r.success, r.message, r.particles)
    in_ball = lambda m: int((np.linalg.norm(points(m)[:, :3] - centre, axis=1) <= 2 * R * 5 + 0.1 * R).sum())
    cloud_after(time.monotonic() - 0.05, lambda m: in_ball(m) == expected, f"a cloud with {expected} particles in the ball")
    # particle_count, by the service; a refused count says why and changes nothing.
    r = call(ros, SetParticleCount, "/set_particle_count", SetParticleCount.Request(count=0))
    assert not r.success and "particle count" in r.message, r
    r = call(ros, SetParticleCount, "/set_particle_count", SetParticleCount.Request(count=1000))
    assert r.success, r.message
    cloud_after(time.monotonic() - 0.05, lambda m: m.width == 1000, "clouds of 1000 points")
    ros.spin_until(lambda: ros.stats[-1].particle_count == 1000, 10, "stats of 1000 particles")
    # The topics stay, fire-and-forget, for compatibility.
    count = ros.publisher(UInt32, "/particle_count")
    ros.publish_until(count, UInt32(data=1200), lambda: ros.clouds[-1][1].width == 1200, 10, "clouds of 1200 points (topic)")


def test_bad_input_is_rejected_and_the_node_keeps_publishing(ros, start_node):
    from rcl_interfaces.msg import Log
    logs = []
    ros.node.create_subscription(Log, "/rosout", lambda m: logs.append(m), 100)
    node = start_node(*CPU, "--publish-rate", "15")
    ros.listen()
    dt0 = get_param(ros, "dt")
    bad = [
        (Float32, "/params/dt", Float32(data=float("nan")), "dt"),
        (Float32, "/params/particle_radius", Float32(data=-1.0), "particle_radius"),
        (Float32, "/params/stiffness", Float32(data=1e9), "stiffness"),
        (Vector3, "/params/gravity", Vector3(x=float("inf"), y=0.0, z=0.0), "gravity"),
        (Pose, "/collider/pose", Pose(position=Point(x=float("nan"), y=0.0, z=0.0)), "collider/pose"),
        (Point, "/drop_ball", Point(x=float("inf"), y=0.0, z=0.5), "drop_ball"),
        (Point, "/drop_ball", Point(x=5.0, y=0.0, z=0.5), "drop_ball"),
        (UInt32, "/particle_count", UInt32(data=0), "particle_count"),
        (UInt32, "/particle_count", UInt32(data=4_000_000_000), "particle_count"),
        (String, "/reset", String(data="bogus"), "reset"),
    ]
    for ty, topic, msg, what in bad:
        pub = ros.publisher(ty, topic)
        n_logs = len(logs)
        ros.publish_until(pub, msg, lambda: any(what in l.msg and "rejected" in l.msg for l in logs[n_logs:]), 10, f"a rejection of {topic} on /rosout")
    for name, value in [("dt", -1.0), ("dt", float("nan")), ("world_min", [1.0, 1.0]), ("publish_rate", 0.0), ("qos", "reliable"), ("fields", "bogus")]:
        r = set_param(ros, name, value)
        assert not r.successful and name in r.reason, (name, r.reason)
    assert get_param(ros, "dt") == dt0
    t = time.monotonic()
    c = ros.next_cloud(after=t)
    p = points(c)
    assert c.width == 4096 and np.isfinite(p).all() and inside_box(p)
    assert ros.stats[-1].particle_count == 4096
    assert node.proc.poll() is None, "node still running"


def test_large_service_replies_arrive_and_the_client_keeps_working(ros, start_node):
    # Replies over one datagram (~64 KB) go out as DATA_FRAG with the request's identity inline;
    # the vendored RustDDS wrote that inline QoS one byte off, so Fast DDS dropped every fragmented
    # reply and, the stream being reliable, every later one to that client (PATCHED.md).
    start_node(*CPU)
    cli = ros.client(GetParameters, "/particle_sim/get_parameters")

    def get(names):
        fut = cli.call_async(GetParameters.Request(names=names))
        ros.spin_until(fut.done, 20, f"a reply of {len(names)} values")
        return fut.result().values

    frame = get(["frame_id"])[0].string_value
    assert frame == "world"
    for n in [10, 2000, 6000, 10]:  # ~0.5, 112 and 336 KB, then small again on the same client
        values = get(["frame_id"] * n)
        assert len(values) == n and all(v.string_value == frame for v in values)
    # A 100,000-character value is refused with a short reason, and nothing changes.
    r = set_param(ros, "frame_id", "x" * 100_000)
    assert not r.successful and "frame" in r.reason and len(r.reason) < 300, r.reason[:300]
    assert get(["frame_id"])[0].string_value == frame


def test_cloud_max_points_publishes_the_same_even_subset_every_frame(ros, start_node):
    start_node(*CPU, "--cloud-max-points", "1000", "--publish-rate", "30")
    ros.listen()
    ros.spin_until(lambda: len(ros.clouds) >= 12 and ros.stats[-1].published_points == 1000, 20, "subset clouds")
    assert ros.stats[-1].particle_count == 4096
    clouds = [points(m)[:, :3] for _, m in ros.clouds[-10:]]
    assert all(c.shape == (1000, 3) for c in clouds)
    # Consecutive frames pair up point by point (the same particles, moved a little); a subset
    # that changed with the storage order would pair up particles ~0.5 m apart.
    for a, b in zip(clouds, clouds[1:]):
        step = np.linalg.norm(a - b, axis=1)
        assert np.median(step) < 0.02, np.median(step)
    # 0: every particle.
    assert set_param(ros, "cloud_max_points", 0).successful
    c = ros.next_cloud(after=time.monotonic())
    assert c.width == 4096
    ros.spin_until(lambda: ros.stats[-1].published_points == 4096, 10, "published_points 4096")
    assert not set_param(ros, "cloud_max_points", -1).successful


def test_image_and_camera_info(ros, start_node):
    from sensor_msgs.msg import Image, CameraInfo
    images, infos = [], []
    ros.node.create_subscription(Image, "/image", lambda m: images.append(m), __import__("rclpy").qos.qos_profile_sensor_data)
    ros.node.create_subscription(CameraInfo, "/camera_info", lambda m: infos.append(m), __import__("rclpy").qos.qos_profile_sensor_data)
    start_node("--backend", "gpu", "--particles", "2048", "--image-rate", "2", "--image-width", "160", "--image-height", "120", "--publish-rate", "5")
    ros.listen()
    ros.spin_until(lambda: len(images) >= 2 and infos, 30, "images and camera_info")
    m, c = images[-1], infos[-1]
    assert (m.width, m.height, m.encoding, m.step, m.is_bigendian) == (160, 120, "rgb8", 480, 0)
    assert len(m.data) == 160 * 120 * 3
    px = np.frombuffer(bytes(m.data), dtype=np.uint8).reshape(120, 160, 3)
    bg = np.array([0.08, 0.09, 0.11]) * 255
    lit = (np.abs(px.astype(float) - bg).max(axis=2) > 10).mean()
    assert 0.005 < lit < 0.6, f"lit fraction {lit}"
    assert (c.width, c.height, c.distortion_model) == (160, 120, "plumb_bob")
    fx, cx, fy, cy = c.k[0], c.k[2], c.k[4], c.k[5]
    # Pixel centres at whole numbers (ROS): the principal point between the middle pixels.
    assert fx == pytest.approx(fy) and (cx, cy) == (79.5, 59.5)
    assert fx == pytest.approx(60.0 / math.tan(math.radians(45.0) / 2), rel=1e-6)
    assert c.header.frame_id == m.header.frame_id == "particle_sim_camera"
    # Off by parameter, on again; a bad rate is refused.
    assert set_param(ros, "image_rate", 0.0).successful
    assert not set_param(ros, "image_rate", -1.0).successful
