"""The node on the ROS graph: its names, remappings and domain, /rosout, descriptions, the params
message, and how it exits on a signal, through rclpy."""

import signal
import time

import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters
from rclpy.qos import qos_profile_sensor_data
from std_msgs.msg import Float32

from conftest import points
from test_node import CPU, R, call, get_param


def test_graph_rosout_describe_and_clean_exit(ros, start_node):
    from rcl_interfaces.msg import Log
    logs = []
    ros.node.create_subscription(Log, "/rosout", lambda m: logs.append(m), 100)
    node = start_node(*CPU)
    ros.listen()
    ros.spin_until(lambda: ("particle_sim", "/") in ros.node.get_node_names_and_namespaces(), 10, "node in the graph")
    want = [("/particles", "sensor_msgs/msg/PointCloud2"), ("/stats", "particle_sim_msgs/msg/SimStats"),
            ("/collider/pose", "geometry_msgs/msg/Pose"), ("/params", "particle_sim_msgs/msg/SimParams"),
            ("/params/dt", "std_msgs/msg/Float32"), ("/params/gravity", "geometry_msgs/msg/Vector3"),
            ("/reset", "std_msgs/msg/String"), ("/drop_ball", "geometry_msgs/msg/Point"), ("/particle_count", "std_msgs/msg/UInt32")]
    # Each endpoint is discovered on its own: wait until the graph lists them all.
    listed = lambda: all(ty in dict(ros.node.get_topic_names_and_types()).get(name, []) for name, ty in want)
    ros.spin_until(listed, 15, f"every topic of the node in the graph ({dict(ros.node.get_topic_names_and_types())})")
    ros.spin_until(lambda: any("particles" in l.msg and l.name.endswith("particle_sim") for l in logs), 10, "the status line on /rosout")
    d = call(ros, DescribeParameters, "/particle_sim/describe_parameters", DescribeParameters.Request(names=["dt", "gravity"]))
    assert [x.type for x in d.descriptors] == [ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_DOUBLE_ARRAY]
    dt, grav = d.descriptors
    assert "time step" in dt.description and "[s]" in dt.description
    assert [(r.from_value, r.to_value) for r in dt.floating_point_range] == [(1e-06, 1.0)]
    assert "x, y, z" in grav.additional_constraints and "m/s^2" in grav.description
    q = call(ros, DescribeParameters, "/particle_sim/describe_parameters", DescribeParameters.Request(names=["qos", "publish_rate"])).descriptors
    assert q[0].read_only and not q[1].read_only and q[1].floating_point_range[0].to_value == 1000.0
    from rcl_interfaces.srv import ListParameters, SetParametersAtomically
    names = call(ros, ListParameters, "/particle_sim/list_parameters", ListParameters.Request()).result.names
    assert {"dt", "gravity", "publish_rate", "qos", "image_rate"} <= set(names)
    # Atomic: one bad value, nothing set.
    bad = [Parameter(name="drag", value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=3.0)),
           Parameter(name="dt", value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=-1.0))]
    r = call(ros, SetParametersAtomically, "/particle_sim/set_parameters_atomically", SetParametersAtomically.Request(parameters=bad)).result
    assert not r.successful and "dt" in r.reason
    assert get_param(ros, "drag") != 3.0
    code, secs = node.stop(signal.SIGINT)
    assert code == 0 and secs < 2.0, (code, secs)


def test_sigterm_exits_cleanly(ros, start_node):
    node = start_node(*CPU)
    ros.listen()
    code, secs = node.stop(signal.SIGTERM)
    assert code == 0 and secs < 2.0, (code, secs)


def test_a_count_too_slow_to_step_is_refused_before_anything_is_allocated(ros, start_node):
    # 50,000,000 particles fit this machine's memory, but one CPU step of them takes seconds, and
    # the node answers only between steps: refused with the estimate, the state unchanged.
    from particle_sim_msgs.srv import SetParticleCount
    node = start_node(*CPU)
    ros.listen()
    ros.spin_until(lambda: ros.stats[-1].steps_per_second > 0, 20, "stepping")
    r = call(ros, SetParticleCount, "/set_particle_count", SetParticleCount.Request(count=50_000_000))
    assert not r.success and "one step would take" in r.message, r.message
    c = ros.next_cloud(after=time.monotonic())
    assert c.width == 4096 and ros.stats[-1].particle_count == 4096
    assert node.proc.poll() is None


def test_a_second_signal_ends_a_long_step_at_once(ros, start_node):
    # 300,000 particles asked for on the command line (overlapping in the default box): each CPU
    # step takes about a second. The first SIGINT waits for the step to end; a second one ends
    # the process then and there.
    node = start_node("--backend", "cpu", "--particles", "300000")
    t0 = time.monotonic()
    while "publishing /particles" not in node.output() and time.monotonic() - t0 < 60:
        time.sleep(0.1)
    assert "publishing /particles" in node.output()
    node.proc.send_signal(signal.SIGINT)
    t1 = time.monotonic()
    time.sleep(0.2)
    if node.proc.poll() is None:
        node.proc.send_signal(signal.SIGINT)
    code = node.proc.wait(timeout=10)
    assert time.monotonic() - t1 < 1.0 and code in (0, 130), (code, time.monotonic() - t1)


def test_namespace_name_and_reliable_qos(ros, start_node):
    start_node(*CPU, "--namespace", "/demo", "--node-name", "sim1", "--qos", "reliable", "--publish-rate", "10")
    ros.listen(ns="/demo", qos="reliable")
    # Discovery lists the node some time after its first cloud: wait for it, never read once.
    ros.spin_until(lambda: ("sim1", "/demo") in ros.node.get_node_names_and_namespaces(), 15, "node /demo/sim1 in the graph")
    assert get_param(ros, "qos", node="/demo/sim1") == "reliable"
    pub = ros.publisher(Float32, "/demo/params/drag")
    ros.publish_until(pub, Float32(data=2.5), lambda: get_param(ros, "drag", node="/demo/sim1") == 2.5, 10, "drag via the namespaced topic")


def test_ros_args_remap_name_namespace_and_parameters(ros, start_node):
    # What `ros2 run` / launch_ros pass: node name, namespace, a topic remap, parameters.
    start_node(*CPU, "--ros-args", "-r", "__node:=sim2", "-r", "__ns:=/lab", "-r", "particles:=cloud",
               "-p", "publish_rate:=8.0", "-p", "gravity:=[0.0, 0.0, 0.0]", "-p", "frame_id:=lab_world")
    from sensor_msgs.msg import PointCloud2
    clouds = []
    ros.node.create_subscription(PointCloud2, "/lab/cloud", lambda m: clouds.append(m), qos_profile_sensor_data)
    ros.spin_until(lambda: clouds, 30, "a cloud on the remapped /lab/cloud")
    assert clouds[-1].header.frame_id == "lab_world"
    ros.spin_until(lambda: ("sim2", "/lab") in ros.node.get_node_names_and_namespaces(), 15, "node /lab/sim2 in the graph")
    assert get_param(ros, "publish_rate", node="/lab/sim2") == 8.0
    assert get_param(ros, "gravity", node="/lab/sim2") == [0.0, 0.0, 0.0]
    ros.spin_until(lambda: "/lab/stats" in dict(ros.node.get_topic_names_and_types()), 15, "/lab/stats in the graph")
    topics = dict(ros.node.get_topic_names_and_types())
    assert "/lab/cloud" in topics and "/lab/particles" not in topics


def test_params_message_is_applied_atomically(ros, start_node):
    from particle_sim_msgs.msg import SimParams
    from rcl_interfaces.msg import Log
    logs = []
    ros.node.create_subscription(Log, "/rosout", lambda m: logs.append(m), 100)
    start_node(*CPU)
    ros.listen()
    pub = ros.publisher(SimParams, "/params")
    m = SimParams()
    # Every field from the node's parameter of its name: a number, a vector, a name.
    for n, ty in m.get_fields_and_field_types().items():
        v = get_param(ros, n)
        if ty == "double":
            setattr(m, n, float(v))
        elif ty == "string":
            setattr(m, n, v)
        else:
            getattr(m, n).x, getattr(m, n).y, getattr(m, n).z = v
    # Move the whole box up by 1 m: each corner alone would be invalid, both together are fine.
    m.world_min.z, m.world_max.z = 1.0, 2.6
    m.drag = 1.5
    ros.publish_until(pub, m, lambda: get_param(ros, "world_min")[2] == 1.0 and get_param(ros, "drag") == 1.5, 10, "the params message")
    ros.spin_until(lambda: points(ros.clouds[-1][1])[:, 2].min() >= 1.0 + R - 1e-4, 10, "a cloud in the moved box")
    # A message with one bad value changes nothing (its refusal is on /rosout).
    m.dt = float("nan")
    m.drag = 3.0
    n_logs = len(logs)
    ros.publish_until(pub, m, lambda: any("params rejected" in l.msg for l in logs[n_logs:]), 10, "the refusal on /rosout")
    assert get_param(ros, "drag") == 1.5


def test_ros_domain_id_is_honoured(domain, start_node):
    from conftest import Ros
    start_node(*CPU)
    same = Ros(domain)
    t0 = time.monotonic()
    same.listen()
    found = time.monotonic() - t0
    same.close()
    # Nothing on another domain in five times what the node's own domain took (10 s at least).
    other = Ros(domain + 100)
    try:
        with pytest.raises(AssertionError):
            other.listen(timeout=max(10.0, 5 * found))
    finally:
        other.close()
