"""README.md's topic table against a running node: every topic the node advertises is in the
table with its type, and every row of the table is a topic a node with those outputs on
advertises (the table cannot drift from the node)."""

import re
from pathlib import Path

from geometry_msgs.msg import TransformStamped
from tf2_msgs.msg import TFMessage

from conftest import ROOT
from test_node import CPU
from test_robotics import latched

ROW = re.compile(r"^\| (.+?) \| (\S+/msg/\S+)(?: \(scalars\), (\S+/msg/\S+) \(vectors\))? \| (read|published)")


def readme_topics():
    """(name or pattern, [types], read/published) of each row; `<x>` is any name."""
    rows = []
    for line in (ROOT / "README.md").read_text().splitlines():
        m = ROW.match(line)
        if not m:
            continue
        names = [n.strip().strip("`") for n in m.group(1).split(",")]
        types = [t for t in (m.group(2), m.group(3)) if t]
        rows += [(n, types, m.group(4)) for n in names]
    return rows


def matches(pattern, topic):
    regex = "^" + re.escape("/" + pattern.lstrip("/")).replace(re.escape("<link>"), "[^/]+(/[^/]+)*").replace(re.escape("<name>"), "[^/]+") + "$"
    return re.match(regex, topic) is not None


def test_the_readme_topic_table_is_what_the_node_advertises(ros, start_node, tmp_path):
    spheres = tmp_path / "tool.yml"
    spheres.write_text("collision_spheres:\n  tool0:\n    - {center: [0, 0, 0], radius: 0.05}\n")
    start_node(*CPU, "--publish-rate", "5", "--image-rate", "1", "--image-width", "32", "--image-height", "24",
               "--depth-points-rate", "1", "--collider-tf", "true", "--collider-spheres", str(spheres),
               "--collider-pose-topics", "/gripper_pose")
    static = ros.node.create_publisher(TFMessage, "/tf_static", latched())
    t = TransformStamped()
    t.header.frame_id, t.child_frame_id, t.transform.rotation.w = "world", "tool0", 1.0
    static.publish(TFMessage(transforms=[t]))
    # A kinematic entity: its cmd_pose/<entity> and wrench/<entity>.
    from test_entities import ball_urdf, spawn
    from simulation_interfaces.msg import Result
    joint = '<joint name="j" type="floating"><parent link="world"/><child link="body"/></joint>'
    assert spawn(ros, "pusher", ball_urdf(0.05, 1.0, joint)).result.result == Result.OK
    rows = readme_topics()
    assert len(rows) >= 20, rows
    ours = lambda: {n: ty for n, ty in ros.node.get_topic_names_and_types()
                    if ros.node.get_publishers_info_by_topic(n) and any(i.node_name == "particle_sim" for i in ros.node.get_publishers_info_by_topic(n))
                    or any(i.node_name == "particle_sim" for i in ros.node.get_subscriptions_info_by_topic(n))}
    ros.spin_until(lambda: {"/wrench/tool0", "/depth/points", "/cmd_pose/pusher"} <= set(ours()), 30,
                   "the node's topics, /wrench/tool0 and /cmd_pose/pusher among them")
    advertised = ours()
    standard = {"/rosout", "/parameter_events"}
    for topic, types in advertised.items():
        if topic in standard:
            continue
        row = [r for r in rows if matches(r[0], topic) or (r[0].startswith("each of") and topic == "/gripper_pose")]
        assert row, f"{topic} ({types}) is advertised but not in README.md's table"
        assert set(types) <= set(row[0][1]), f"{topic}: advertised {types}, README says {row[0][1]}"
    for name, types, _ in rows:
        if name.startswith("each of"):
            continue
        assert any(matches(name, t) for t in advertised), f"README.md's {name} is not a topic of the node"
