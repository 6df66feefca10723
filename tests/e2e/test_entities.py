"""Free bodies through the standard simulation_interfaces entity services, as a ROS user scripts
them with rclpy: spawn a URDF ball, list it, read its state against its TF, teleport it into the
pile, delete it; every refusal's code; a heavy ball carried by the pile at its weight (its
wrench topic) and a light one floating above a heavy one; momentum and angular momentum through
a block of particles (the cloud's velocities and spins, the ball's state); the README's snippet."""

import math
import time

import numpy as np
from geometry_msgs.msg import PoseStamped, Vector3, WrenchStamped
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from simulation_interfaces.msg import Bounds, EntityCategory, EntityFilters, Resource, Result, SimulationState, SimulatorFeatures
from simulation_interfaces.srv import (DeleteEntity, GetEntities, GetEntityBounds, GetEntityInfo, GetEntityState, GetSimulatorFeatures,
                                       ResetSimulation, SetEntityState, SetSimulationState, SpawnEntity, StepSimulation)
from tf2_msgs.msg import TFMessage

from conftest import points
from test_node import CPU, call, get_param
from test_robotics import latched

RELIABLE = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)


def ball_urdf(radius, mass=None, joint=""):
    inertial = ""
    if mass is not None:
        i = 0.4 * mass * radius ** 2
        inertial = f'<inertial><mass value="{mass}"/><inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>'
    return (f'<robot name="ball"><link name="world"/><link name="body">{inertial}'
            f'<collision><geometry><sphere radius="{radius}"/></geometry></collision></link>{joint}</robot>')


def spawn(ros, name, urdf="", at=(0.0, 0.0, 0.8), q=(0.0, 0.0, 0.0, 1.0), renaming=False, uri="", ns="", frame=""):
    pose = PoseStamped()
    pose.header.frame_id = frame
    pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = map(float, at)
    o = pose.pose.orientation
    o.x, o.y, o.z, o.w = map(float, q)
    req = SpawnEntity.Request(name=name, allow_renaming=renaming, entity_resource=Resource(uri=uri, resource_string=urdf),
                              entity_namespace=ns, initial_pose=pose)
    return call(ros, SpawnEntity, "/spawn_entity", req)


def entities(ros, **filters):
    r = call(ros, GetEntities, "/get_entities", GetEntities.Request(filters=EntityFilters(**filters)))
    assert r.result.result == Result.OK, r.result
    return list(r.entities)


def state(ros, name):
    return call(ros, GetEntityState, "/get_entity_state", GetEntityState.Request(entity=name))


def set_state(ros, name, at=None, q=(0.0, 0.0, 0.0, 1.0), v=None):
    req = SetEntityState.Request(entity=name, set_pose=at is not None, set_twist=v is not None)
    if at is not None:
        p = req.state.pose
        p.position.x, p.position.y, p.position.z = map(float, at)
        p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = map(float, q)
    if v is not None:
        req.state.twist.linear = Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))
    return call(ros, SetEntityState, "/set_entity_state", req).result


def xyz(p):
    return np.array([p.x, p.y, p.z])


def stamp_s(h):
    return h.stamp.sec + 1e-9 * h.stamp.nanosec


def pause(ros):
    req = SetSimulationState.Request(state=SimulationState(state=SimulationState.STATE_PAUSED))
    assert call(ros, SetSimulationState, "/set_simulation_state", req).result.result == Result.OK


def step(ros, n):
    r = call(ros, StepSimulation, "/step_simulation", StepSimulation.Request(steps=n), timeout=60)
    assert r.result.result == Result.OK, r.result


SERVED = {SimulatorFeatures.SPAWNING, SimulatorFeatures.DELETING, SimulatorFeatures.ENTITY_TAGS, SimulatorFeatures.ENTITY_BOUNDS,
          SimulatorFeatures.ENTITY_BOUNDS_BOX, SimulatorFeatures.ENTITY_CATEGORIES, SimulatorFeatures.SPAWNING_RESOURCE_STRING,
          SimulatorFeatures.ENTITY_STATE_GETTING, SimulatorFeatures.ENTITY_STATE_SETTING, SimulatorFeatures.ENTITY_INFO_GETTING,
          SimulatorFeatures.SIMULATION_RESET, SimulatorFeatures.SIMULATION_RESET_TIME, SimulatorFeatures.SIMULATION_RESET_STATE,
          SimulatorFeatures.SIMULATION_RESET_SPAWNED, SimulatorFeatures.SIMULATION_STATE_GETTING, SimulatorFeatures.SIMULATION_STATE_SETTING,
          SimulatorFeatures.SIMULATION_STATE_PAUSE, SimulatorFeatures.STEP_SIMULATION_SINGLE, SimulatorFeatures.STEP_SIMULATION_MULTIPLE}


def test_spawn_list_state_on_tf_teleport_into_the_pile_and_delete(ros, start_node):
    from visualization_msgs.msg import Marker, MarkerArray
    start_node(*CPU, "--use-sim-time", "true", "--cloud-max-points", "0")
    ros.listen(qos="reliable")
    features = call(ros, GetSimulatorFeatures, "/get_simulator_features", GetSimulatorFeatures.Request()).features
    assert set(features.features) == SERVED and list(features.spawn_formats) == ["urdf"]
    tf, markers = [], []
    ros.node.create_subscription(TFMessage, "/tf", lambda m: tf.extend(t for t in m.transforms if t.child_frame_id == "ball"), RELIABLE)
    ros.node.create_subscription(MarkerArray, "/markers", markers.append, latched())
    density = get_param(ros, "particle_density")
    # The block falls and spreads into a pile first (the teleport below lands in it).
    ros.wait_sim_time(2.0)
    # Paused: the queries see it where it was spawned, and the state's pose is on TF at its stamp.
    pause(ros)
    r = spawn(ros, "ball", ball_urdf(0.1, 2 * density * 4 / 3 * math.pi * 0.1 ** 3))
    assert r.result.result == Result.OK and r.entity_name == "ball", r.result
    assert entities(ros) == ["ball"] and entities(ros, filter="^b.l+$") == ["ball"] and entities(ros, filter="^x") == []
    assert entities(ros, categories=[EntityCategory(category=EntityCategory.CATEGORY_DYNAMIC_OBJECT)]) == ["ball"]
    assert entities(ros, categories=[EntityCategory(category=EntityCategory.CATEGORY_STATIC_OBJECT)]) == []
    near = Bounds(type=Bounds.TYPE_SPHERE, points=[Vector3(x=0.0, y=0.0, z=0.8), Vector3(x=0.2)])
    far = Bounds(type=Bounds.TYPE_BOX, points=[Vector3(x=0.5, y=0.5, z=0.0), Vector3(x=0.7, y=0.7, z=0.1)])
    assert entities(ros, bounds=near) == ["ball"] and entities(ros, bounds=far) == []
    info = call(ros, GetEntityInfo, "/get_entity_info", GetEntityInfo.Request(entity="ball"))
    assert info.info.category.category == EntityCategory.CATEGORY_DYNAMIC_OBJECT and list(info.info.tags) == ["dynamic"]
    s = state(ros, "ball")
    assert s.result.result == Result.OK and s.state.header.frame_id == "world"
    ros.spin_until(lambda: any(stamp_s(t.header) == stamp_s(s.state.header) for t in tf), 10, "the ball's TF at the state's stamp")
    t = next(t for t in tf if stamp_s(t.header) == stamp_s(s.state.header))
    assert t.header.frame_id == "world"
    assert np.abs(xyz(t.transform.translation) - xyz(s.state.pose.position)).max() < 1e-6
    b = call(ros, GetEntityBounds, "/get_entity_bounds", GetEntityBounds.Request(entity="ball")).bounds
    assert b.type == Bounds.TYPE_BOX and np.allclose(xyz(b.points[1]) - xyz(b.points[0]), 0.2, atol=1e-5)
    # Teleported into the pile, it pushes the particles out of where it is.
    inside = (0.3, 0.2, 0.08)
    def in_ball(cloud):
        return int((np.linalg.norm(points(cloud)[:, :3] - inside, axis=1) < 0.1).sum())
    before = in_ball(ros.clouds[-1][1])
    assert before > 20, before
    assert set_state(ros, "ball", at=inside).result == Result.OK
    assert np.abs(xyz(state(ros, "ball").state.pose.position) - inside).max() < 1e-6
    step(ros, 100)
    stepped = stamp_s(state(ros, "ball").state.header)
    ros.spin_until(lambda: stamp_s(ros.clouds[-1][1].header) >= stepped, 10, "a cloud of the stepped state")
    assert in_ball(ros.clouds[-1][1]) < before / 4, (before, in_ball(ros.clouds[-1][1]))
    # Its sphere is a marker; deleted, the marker goes, and its TF stops.
    ros.spin_until(lambda: markers and any(m.ns == "colliders" and m.id > 0 and m.action == Marker.ADD and abs(m.scale.x - 0.2) < 1e-6
                                           for m in markers[-1].markers), 10, "the ball's marker")
    assert call(ros, DeleteEntity, "/delete_entity", DeleteEntity.Request(entity="ball")).result.result == Result.OK
    assert entities(ros) == []
    ros.spin_until(lambda: all(m.action == Marker.DELETE for m in markers[-1].markers if m.ns == "colliders" and m.id > 0), 10,
                   "the ball's marker deleted")
    req = SetSimulationState.Request(state=SimulationState(state=SimulationState.STATE_PLAYING))
    assert call(ros, SetSimulationState, "/set_simulation_state", req).result.result == Result.OK
    seen = len(tf)
    ros.wait_sim_time(0.5)
    assert len(tf) == seen, "no TF of a deleted entity"


def test_every_refusal_answers_its_code_and_changes_nothing(ros, start_node):
    start_node(*CPU)
    ros.listen()
    ok = ball_urdf(0.05)
    assert spawn(ros, "ball", ok).result.result == Result.OK
    R = SpawnEntity.Response
    cases = [
        ("ball", dict(urdf=ok), R.NAME_NOT_UNIQUE),
        ("", dict(urdf=ok.replace('name="ball"', 'name=""')), R.NAME_INVALID),
        ("bad name!", dict(urdf=ok), R.NAME_INVALID),
        ("x" * 1_000_000, dict(urdf=ok), R.NAME_INVALID),
        ("b2", dict(urdf=ok, ns="bad ns!"), R.NAMESPACE_INVALID),
        ("b2", dict(), R.NO_RESOURCE),
        ("b2", dict(urdf='<sdf version="1.9"><model name="m"/></sdf>'), R.UNSUPPORTED_FORMAT),
        ("b2", dict(urdf="<robot name='x'><link"), R.RESOURCE_PARSE_ERROR),
        ("b2", dict(urdf=ok.replace("</robot>", '<link name="two"><collision><geometry><sphere radius="0.1"/></geometry></collision></link></robot>')),
         R.RESOURCE_PARSE_ERROR),
        ("b2", dict(urdf=ok.replace('<sphere radius="0.05"/>', '<mesh filename="package://nowhere/ball.stl"/>')), R.MISSING_ASSETS),
        ("b2", dict(uri="/etc/passwd"), R.MISSING_ASSETS),
        ("b2", dict(urdf=ok.replace('<sphere radius="0.05"/>', '<box size="60 60 60"/>')), R.UNSUPPORTED_ASSETS),
        ("b2", dict(urdf=ok, at=(math.nan, 0.0, 0.5)), R.INVALID_POSE),
        ("b2", dict(urdf=ok, q=(0.0, 0.0, 0.0, 2.0)), R.INVALID_POSE),
        ("b2", dict(urdf=ok, at=(1e9, 0.0, 0.0)), R.INVALID_POSE),
        ("b2", dict(urdf=ok, frame="map"), R.INVALID_POSE),
    ]
    for name, kw, code in cases:
        r = spawn(ros, name, **kw)
        assert r.result.result == code, (name[:20], kw, r.result)
        assert r.result.error_message and len(r.result.error_message) < 400 and "root:" not in r.result.error_message
        assert entities(ros) == ["ball"], (name[:20], kw)
    renamed = spawn(ros, "ball", ok, renaming=True)
    assert renamed.result.result == Result.OK and renamed.entity_name == "ball_1"
    assert spawn(ros, "", ok, renaming=True, ns="/shelf").entity_name == "shelf/ball"
    assert entities(ros) == ["ball", "ball_1", "shelf/ball"]
    for srv, ty in [("/delete_entity", DeleteEntity), ("/get_entity_state", GetEntityState), ("/get_entity_info", GetEntityInfo),
                    ("/get_entity_bounds", GetEntityBounds)]:
        assert call(ros, ty, srv, ty.Request(entity="nobody")).result.result == Result.NOT_FOUND, srv
    assert set_state(ros, "nobody", at=(0, 0, 0.5)).result == Result.NOT_FOUND
    before = xyz(state(ros, "ball").state.pose.position)
    assert set_state(ros, "ball", at=(math.inf, 0, 0.5)).result == SetEntityState.Response.INVALID_POSE
    assert set_state(ros, "ball", at=(0, 0, 0.5), q=(0.5, 0.0, 0.0, 0.5)).result == SetEntityState.Response.INVALID_POSE
    assert set_state(ros, "ball", v=(math.nan, 0, 0)).result == Result.OPERATION_FAILED
    r = call(ros, GetEntities, "/get_entities", GetEntities.Request(filters=EntityFilters(filter="(unclosed")))
    assert r.result.result == Result.OPERATION_FAILED and "regular expression" in r.result.error_message
    hull = Bounds(type=Bounds.TYPE_CONVEX_HULL, points=[Vector3(), Vector3(x=1.0), Vector3(y=1.0)])
    r = call(ros, GetEntities, "/get_entities", GetEntities.Request(filters=EntityFilters(bounds=hull)))
    assert r.result.result == Result.FEATURE_UNSUPPORTED
    assert np.linalg.norm(xyz(state(ros, "ball").state.pose.position) - before) < 0.5
    # A static body takes a pose, not a twist.
    fixed = '<joint name="j" type="fixed"><parent link="world"/><child link="body"/></joint>'
    assert spawn(ros, "rock", ball_urdf(0.05, joint=fixed), at=(0.5, 0.5, 0.3)).result.result == Result.OK
    assert set_state(ros, "rock", v=(1, 0, 0)).result == Result.OPERATION_FAILED
    assert set_state(ros, "rock", at=(0.4, 0.4, 0.3)).result == Result.OK
    ros.wait_sim_time(0.2)
    assert np.abs(xyz(state(ros, "rock").state.pose.position) - (0.4, 0.4, 0.3)).max() < 1e-6
    # Reset: the state scope puts every entity back where it was spawned; the spawned scope deletes them.
    assert call(ros, ResetSimulation, "/reset_simulation", ResetSimulation.Request(scope=ResetSimulation.Request.SCOPE_STATE)).result.result == Result.OK
    assert np.abs(xyz(state(ros, "rock").state.pose.position) - (0.5, 0.5, 0.3)).max() < 1e-6
    assert call(ros, ResetSimulation, "/reset_simulation", ResetSimulation.Request(scope=ResetSimulation.Request.SCOPE_SPAWNED)).result.result == Result.OK
    assert entities(ros) == []


def test_a_heavy_ball_is_carried_at_its_weight_and_a_light_one_floats_above_it(ros, start_node):
    # Both dropped from one height onto 8,192 particles (the seed's law): the heavy one, 0.1 m
    # and twice the particles' density, sinks in and is carried; the light one (a tenth) floats.
    start_node("--backend", "cpu", "--particles", "8192", "--use-sim-time", "true", "--wrench-rate", "20")
    ros.listen(qos="reliable")
    rho = get_param(ros, "particle_density")
    mass = lambda k: k * rho * 4 / 3 * math.pi * 0.1 ** 3
    wrenches = []
    ros.node.create_subscription(WrenchStamped, "/wrench/heavy", wrenches.append, RELIABLE)
    assert spawn(ros, "heavy", ball_urdf(0.1, mass(2.0)), at=(0.4, 0.0, 0.7)).result.result == Result.OK
    assert spawn(ros, "light", ball_urdf(0.1, mass(0.1)), at=(-0.4, 0.0, 0.7)).result.result == Result.OK
    ros.wait_sim_time(2.5, timeout=120)
    t0 = max(stamp_s(w.header) for w in wrenches)
    ros.spin_until(lambda: stamp_s(wrenches[-1].header) >= t0 + 1.0, 60, "1 s of wrenches")
    # Each message is the mean since the one before: weighted by the stamps, over 1 s.
    late = [(a, b) for a, b in zip(wrenches, wrenches[1:]) if stamp_s(a.header) >= t0]
    span = sum(stamp_s(b.header) - stamp_s(a.header) for a, b in late)
    fz = sum(b.wrench.force.z * (stamp_s(b.header) - stamp_s(a.header)) for a, b in late) / span
    weight = mass(2.0) * 9.81
    assert abs(fz / weight - 1) < 0.05, f"mean contact force {fz:.2f} N over {span:.2f} s vs weight {weight:.2f} N"
    assert {w.header.frame_id for w in wrenches} == {"world"}
    zh, zl = state(ros, "heavy").state.pose.position.z, state(ros, "light").state.pose.position.z
    assert zl > zh + 0.05, f"light at {zl:.3f} m, heavy at {zh:.3f} m"


def test_the_readme_snippet_spawns_and_drops_a_ball(ros, start_node, domain, tmp_path):
    import os
    import re
    import subprocess
    import sys
    from conftest import ROOT
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    snippet = next(b for b in blocks if "SpawnEntity" in b)
    script = tmp_path / "drop.py"
    script.write_text(snippet)
    start_node(*CPU)
    ros.listen()
    out = subprocess.run([sys.executable, str(script)], env=dict(os.environ, ROS_DOMAIN_ID=str(domain)), capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.splitlines()[0] == "1 ball", out.stdout
    assert entities(ros) == ["ball"]
    # Spawned at 1 m, it falls (the snippet printed its position while it did).
    ros.spin_until(lambda: state(ros, "ball").state.pose.position.z < 0.5, 10, "the ball below 0.5 m")


def test_momentum_passes_between_a_thrown_ball_and_a_block_of_particles(ros, start_node):
    # Gravity and drag off, walls 3 m away (no particle reaches them in the 0.6 s), the linear law
    # (its particles spin, so angular momentum is the particles' orbits, their spins and the
    # ball's): a ball of particles at rest at the origin, a 0.1 m ball thrown past its centre.
    from geometry_msgs.msg import Point
    from particle_sim_msgs.srv import DropBall
    start_node("--backend", "cpu", "--particles", "2048", "--use-sim-time", "true", "--cloud-max-points", "0", "--publish-rate", "5",
               "--fields", "velocity,spin,radius", "--ball-radius", "6", "--set", "gravity=0,0,0", "--set", "drag=0",
               "--set", "world_min=-3,-3,-3", "--set", "world_max=3,3,3", "--set", "collider_radius=0", "--set", "dt=0.00025",
               "--set", "contact_model=linear")
    ros.listen(qos="reliable")
    pause(ros)
    assert call(ros, DropBall, "/drop_ball", DropBall.Request(center=Point(x=0.0, y=0.0, z=0.0))).success
    rho, r = get_param(ros, "particle_density"), get_param(ros, "particle_radius")
    big = 4 * rho * 4 / 3 * math.pi * 0.1 ** 3
    assert spawn(ros, "ball", ball_urdf(0.1, big), at=(-0.45, 0.12, 0.0)).result.result == Result.OK
    assert set_state(ros, "ball", v=(1.5, 0.0, 0.0)).result == Result.OK

    def momenta():
        s = state(ros, "ball").state
        at = stamp_s(s.header)
        ros.spin_until(lambda: stamp_s(ros.clouds[-1][1].header) == at, 10, "a cloud of the state")
        p = points(ros.clouds[-1][1]).astype(np.float64)
        m = rho * 4 / 3 * np.pi * p[:, 9] ** 3
        x, v, w = p[:, :3], p[:, 3:6], p[:, 6:9]
        bx, bv, bw = xyz(s.pose.position), xyz(s.twist.linear), xyz(s.twist.angular)
        total = m.sum() + big
        com = ((m[:, None] * x).sum(axis=0) + big * bx) / total
        vcm = ((m[:, None] * v).sum(axis=0) + big * bv) / total
        lin = (m[:, None] * v).sum(axis=0) + big * bv
        ang = (m[:, None] * np.cross(x - com, v - vcm)).sum(axis=0) + (0.4 * m[:, None] * p[:, 9:10] ** 2 * w).sum(axis=0)
        ang += big * np.cross(bx - com, bv - vcm) + 0.4 * big * 0.1 ** 2 * bw
        return lin, ang, bv

    p0, l0, v0 = momenta()
    step(ros, 2400)
    p1, l1, v1 = momenta()
    assert v1[0] < 0.95 * v0[0], f"the ball gave the particles momentum: {v0} -> {v1}"
    assert np.linalg.norm(p1 - p0) < 0.01 * np.linalg.norm(p0), (p0, p1)
    assert np.linalg.norm(l0) > 1.0 and np.linalg.norm(l1 - l0) < 0.02 * np.linalg.norm(l0), (l0, l1)


def test_a_kinematic_entity_follows_its_pose_topic(ros, start_node):
    # A body on a floating joint from world is kinematic: it goes where cmd_pose/<name> says (a
    # pose in a TF frame moved into the cloud's), at the twist of that motion, and rests when
    # the poses stop; a refused pose moves nothing.
    from builtin_interfaces.msg import Time
    from rclpy.qos import qos_profile_sensor_data
    from test_robotics import transform
    node = start_node(*CPU, "--use-sim-time", "true")
    ros.listen(qos="reliable")
    table = (0.2, 0.1, 0.5)
    static = ros.node.create_publisher(TFMessage, "/tf_static", latched())
    static.publish(TFMessage(transforms=[transform("world", "table", Time(), table)]))
    joint = '<joint name="j" type="floating"><parent link="world"/><child link="body"/></joint>'
    assert spawn(ros, "pusher", ball_urdf(0.08, 1.0, joint), at=table).result.result == Result.OK
    info = call(ros, GetEntityInfo, "/get_entity_info", GetEntityInfo.Request(entity="pusher")).info
    assert info.category.category == EntityCategory.CATEGORY_DYNAMIC_OBJECT and list(info.tags) == ["kinematic"]
    pub = ros.node.create_publisher(PoseStamped, "/cmd_pose/pusher", qos_profile_sensor_data)
    ros.spin_until(lambda: pub.get_subscription_count() > 0, 15, "the node to subscribe cmd_pose/pusher")

    def command(k, frame="table", w=1.0):
        m = PoseStamped()
        m.header.frame_id = frame
        m.pose.position.x = 0.002 * k  # 0.1 m/s at 50 Hz
        a = 0.01 * k  # 0.5 rad/s about z
        m.pose.orientation.z, m.pose.orientation.w = math.sin(a / 2) * w, math.cos(a / 2) * w
        pub.publish(m)
        ros.spin_for(0.02)

    # A client made once: a call takes a few turns, not the 0.25 s that stops the pusher.
    client = ros.client(GetEntityState, "/get_entity_state")

    def sample():
        fut = client.call_async(GetEntityState.Request(entity="pusher"))
        ros.spin_until(fut.done, 10, "the pusher's state")
        return fut.result().state

    # Until the node's reader has matched this publisher (best effort: poses before are lost).
    t0 = time.monotonic()
    while abs(sample().pose.position.x - (table[0] + 0.002)) > 1e-5:
        assert time.monotonic() - t0 < 15, "the first pose taken"
        command(1)
    samples = []
    for k in range(2, 150):
        command(k)
        if k in (40, 60, 80, 100, 120):
            samples.append(sample())
    a, b = samples[0], samples[-1]
    dt = stamp_s(b.header) - stamp_s(a.header)
    assert dt > 0.1, dt
    dx = b.pose.position.x - a.pose.position.x
    yaw = lambda s: 2 * math.atan2(s.pose.orientation.z, s.pose.orientation.w)
    # Where it was told (the table's offset added), at the twist of its motion in simulated time
    # (the mean of the samples': each is the motion over the last 0.1 s, which a loaded machine's
    # uneven stepping makes uneven).
    assert abs(b.pose.position.y - table[1]) < 1e-5 and abs(b.pose.position.z - table[2]) < 1e-5, b.pose.position
    vx = np.mean([s.twist.linear.x for s in samples])
    wz = np.mean([s.twist.angular.z for s in samples])
    assert dx > 0.05 and abs(vx / (dx / dt) - 1) < 0.3, ([s.twist.linear.x for s in samples], dx / dt)
    assert abs(wz / ((yaw(b) - yaw(a)) / dt) - 1) < 0.3, ([s.twist.angular.z for s in samples], (yaw(b) - yaw(a)) / dt)
    # Quiet: at rest where it was last put.
    ros.spin_until(lambda: np.abs(xyz(state(ros, "pusher").state.twist.linear)).max() == 0.0, 10, "the pusher at rest")
    rest = xyz(state(ros, "pusher").state.pose.position)
    assert abs(rest[0] - (table[0] + 0.002 * 149)) < 1e-5, rest
    # A non-unit quaternion and an unknown frame: refused, said, nothing moves.
    for _ in range(20):
        command(500, w=3.0)
        command(500, frame="nowhere")
    ros.spin_until(lambda: "cmd_pose/pusher rejected" in node.output(), 10, "the refusal in the log")
    assert np.abs(xyz(state(ros, "pusher").state.pose.position) - rest).max() < 1e-6
