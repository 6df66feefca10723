"""What launch_ros passes and what a use_sim_time system expects: parameter files in launch_ros's
own format, -p use_sim_time, /clock, and stamps in simulation time."""

import subprocess
from pathlib import Path

from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters
from rcl_interfaces.msg import Parameter, ParameterValue

from conftest import BIN, ROOT
from test_node import CPU, call, get_param

FIXTURE = ROOT / "tests" / "fixtures" / "launch_ros_params.yaml"
# rclcpp's ClockQoS, what a use_sim_time node subscribes to /clock with.
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)


def secs(t):
    return t.sec + t.nanosec * 1e-9


def test_params_files_in_launch_ros_format_then_p(ros, start_node, tmp_path):
    more = tmp_path / "more.yaml"
    more.write_text("/other_node:\n  ros__parameters:\n    publish_rate: 1.0\n    bogus: 3\n"
                    "/demo/sim:\n  ros__parameters:\n    fields: speed\n    ball_radius: 6\n")
    start_node(*CPU, "--ros-args", "-r", "__node:=sim", "-r", "__ns:=/demo", "--params-file", str(FIXTURE),
               "--params-file", str(more), "-p", "publish_rate:=9.0")
    ros.listen(ns="/demo")
    cloud = ros.clouds[-1][1]
    assert cloud.header.frame_id == "map"
    assert [f.name for f in cloud.fields] == ["x", "y", "z", "speed"]
    g = lambda n: get_param(ros, n, node="/demo/sim")
    assert g("publish_rate") == 9.0, "-p applies after the files"
    assert g("ball_radius") == 6, "the second file after the first"
    assert g("gravity") == [0.0, 0.0, -9.81]
    assert g("use_sim_time") is True


def test_a_bad_parameter_file_is_refused_at_start_naming_file_key_and_reason(tmp_path):
    for body, needle in [("bogus: 1", "unknown parameter 'bogus'"), ("publish_rate: -1.0", "is not in [0.001, 1000]"),
                         ("frame_id: 3", "expected a string"), ("dt: [1, x]", "one type")]:
        f = tmp_path / "bad.yaml"
        f.write_text(f"particle_sim:\n  ros__parameters:\n    {body}\n")
        out = subprocess.run([str(BIN), "run", *CPU, "--ros-args", "--params-file", str(f)], capture_output=True, text=True, timeout=30)
        err = out.stderr + out.stdout
        assert out.returncode != 0 and str(f) in err and "particle_sim" in err and needle in err, (body, err)


def test_clock_and_stamps_follow_the_simulation_time(ros, start_node):
    clocks = []
    ros.node.create_subscription(__import__("rosgraph_msgs.msg", fromlist=["Clock"]).Clock, "/clock",
                                 lambda m: clocks.append(secs(m.clock)), CLOCK_QOS)
    # As launch_ros passes a global SetParameter(name="use_sim_time", value=True).
    start_node(*CPU, "--realtime-factor", "0.5", "--ros-args", "-p", "use_sim_time:=True")
    ros.listen()
    ros.spin_until(lambda: len(clocks) >= 20, 20, "/clock messages")
    assert all(b >= a for a, b in zip(clocks, clocks[1:])) and clocks[-1] > clocks[0], clocks
    # Stamps are simulation seconds (small), not seconds since the epoch, and never ahead of it.
    stamps = [secs(m.header.stamp) for _, m in ros.clouds]
    assert all(0 <= t < 1e5 for t in stamps) and stamps == sorted(stamps), stamps
    s = ros.stats[-1]
    assert abs(secs(s.stamp) - s.sim_time) < 1e-6, (secs(s.stamp), s.sim_time)
    # One /clock topic, correctly typed (ros2-client's own /clock reader included).
    ros.spin_until(lambda: dict(ros.node.get_topic_names_and_types()).get("/clock") == ["rosgraph_msgs/msg/Clock"], 15,
                   f"/clock typed rosgraph_msgs/msg/Clock only: {dict(ros.node.get_topic_names_and_types()).get('/clock')}")
    d = call(ros, DescribeParameters, "/particle_sim/describe_parameters", DescribeParameters.Request(names=["use_sim_time", "clock_rate"]))
    assert [x.type for x in d.descriptors] == [ParameterType.PARAMETER_BOOL, ParameterType.PARAMETER_DOUBLE]
    assert "simulation time" in d.descriptors[0].description
    # Back to wall time at run time: the next clouds are stamped with the epoch's seconds.
    p = Parameter(name="use_sim_time", value=ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=False))
    assert call(ros, SetParameters, "/particle_sim/set_parameters", SetParameters.Request(parameters=[p])).results[0].successful
    ros.spin_until(lambda: secs(ros.clouds[-1][1].header.stamp) > 1.6e9, 10, "a cloud stamped with wall time")
