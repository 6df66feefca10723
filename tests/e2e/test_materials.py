"""Granular materials through the node's parameters, as a ROS user sets them."""

import time

import numpy as np
from rcl_interfaces.msg import ParameterEvent

from conftest import points
from test_node import get_param, set_param


def test_a_material_sets_its_values_as_one_change_and_announces_each(ros, start_node):
    node = start_node("--backend", "cpu", "--particles", "2048", "--publish-rate", "10", "--fields", "spin,radius")
    events = []
    ros.node.create_subscription(ParameterEvent, "/parameter_events", lambda m: events.append(m), 100)
    ros.listen()
    ros.next_cloud(timeout=30)
    r = set_param(ros, "material", "glass_beads")
    assert r.successful, r.reason
    assert get_param(ros, "contact_model") == "hertz_mindlin"
    assert abs(get_param(ros, "friction") - 0.45) < 1e-9 and abs(get_param(ros, "rolling_friction") - 0.15) < 1e-9
    dt = get_param(ros, "dt")
    assert 1e-4 < dt < 3e-4, dt

    def announced(name):
        return any(p.name == name for e in events if e.node.endswith("particle_sim") for p in e.changed_parameters)
    names = ["material", "contact_model", "friction", "dt", "poisson_ratio"]
    ros.spin_until(lambda: all(announced(n) for n in names), 10,
                   f"/parameter_events naming each of {names}: got {[(e.node, [p.name for p in e.changed_parameters + e.new_parameters]) for e in events]}")
    # A step the contact cannot resolve, an unknown law, a radius ratio past 2: refused with
    # the reason, nothing changed.
    for name, value, says in [("dt", 0.01, "stable"), ("contact_model", "hertz", "contact_model"), ("radius_min", 0.005, "radius_min")]:
        r = set_param(ros, name, value)
        assert not r.successful and says in r.reason, (name, r.reason)
    assert get_param(ros, "dt") == dt and get_param(ros, "contact_model") == "hertz_mindlin"
    # The granular pile keeps publishing: finite, in the box, settling on the floor.
    ros.wait_sim_time(0.5, timeout=60)
    c = ros.next_cloud(after=time.monotonic())
    assert [f.name for f in c.fields] == ["x", "y", "z", "wx", "wy", "wz", "radius"]
    p = points(c)
    assert np.isfinite(p).all() and p[:, 2].min() >= 0.0, p[:, 2].min()
    # Glass beads of one radius, rolling and spinning as they settle.
    assert np.all(p[:, 6] == np.float32(0.02)) and np.abs(p[:, 3:6]).max() > 0.1
    assert ros.stats[-1].particle_count == 2048 and ros.stats[-1].contact_overflow == 0
    assert node.proc.poll() is None


def test_a_material_on_the_command_line(ros, start_node):
    start_node("--backend", "cpu", "--particles", "1024", "--set", "material=dry_sand")
    ros.listen()
    ros.next_cloud(timeout=30)
    assert get_param(ros, "material") == "dry_sand"
    assert get_param(ros, "particle_radius") == 0.01 and get_param(ros, "radius_min") == 0.0075
    assert get_param(ros, "contact_model") == "hertz_mindlin"
