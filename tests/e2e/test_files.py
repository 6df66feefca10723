"""The sphere-file surface as an attacker and as a careless operator meet it, through rclpy: a set
that arrives over the network reads only where the operator allowed, never quotes a file, never
blocks the loop, and a flood of them leaves the clouds flowing."""

import math
import os
import re
import time

from rcl_interfaces.msg import Log, Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters

from conftest import peak_rss_mb
from test_hardening import refused_at_start
from test_node import CPU, get_param, set_param

SECRET = "SECRET-HASH-7f3a9c"
ONE_LINK = "collision_spheres:\n  tool0:\n    - {center: [0, 0, 0], radius: 0.05}\n"


def allowed_node(start_node, allowed, rate="10"):
    return start_node(*CPU, "--publish-rate", rate, "--ros-args", "-p", f"sphere_file_dirs:=[{allowed}]")


class Setter:
    """One set_parameters client (a new client's discovery would be timed too)."""

    def __init__(self, ros):
        self.ros, self.cli = ros, ros.client(SetParameters, "/particle_sim/set_parameters")
        # One empty request first: "ready" says this client sees the server, not that the
        # server has matched this client's reply reader yet (a first reply can wait for that).
        fut = self.cli.call_async(SetParameters.Request(parameters=[]))
        ros.spin_until(fut.done, 15, "the reply to an empty set")

    def ask(self, path):
        p = Parameter(name="collider_spheres", value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=str(path)))
        return self.cli.call_async(SetParameters.Request(parameters=[p]))

    def timed(self, path):
        """(the reply, seconds it took)."""
        t0, fut = time.monotonic(), self.ask(path)
        self.ros.spin_until(fut.done, 10, f"the reply to {path}")
        return fut.result().results[0], time.monotonic() - t0


def rosout(ros):
    logs = []
    ros.node.create_subscription(Log, "/rosout", logs.append, 100)
    return logs


def clouds_in(ros, seconds):
    n = len(ros.clouds)
    ros.spin_for(seconds)
    return len(ros.clouds) - n


def wait_log(ros, node, pattern, timeout=15):
    """Spins until the node's log has a line matching `pattern`; returns the match."""
    found = []
    ros.spin_until(lambda: found.append(re.search(pattern, node.output())) or found[-1], timeout, f"log line {pattern!r}")
    return found[-1]


def test_a_network_set_reads_only_allowed_directories_and_never_quotes_a_file(ros, start_node, tmp_path):
    allowed, private = tmp_path / "allowed", tmp_path / "private"
    allowed.mkdir()
    private.mkdir()
    shadow = f"root:$6${SECRET}:19000:0:99999:7:::\n"
    (private / "shadow").write_text(shadow)
    (allowed / "shadow.yml").write_text(shadow)
    (allowed / "broken.yml").write_text(f"{SECRET}: [unclosed, {SECRET}\n")
    (allowed / "wrong.yml").write_text(f"collision_spheres:\n  a:\n    - {{center: [0, 0, 0], radius: {SECRET}}}\n")
    (allowed / "cfg.yml").write_text("robot_cfg:\n  kinematics:\n    collision_spheres: ../private/shadow\n")
    (allowed / "link.yml").symlink_to(private / "shadow")
    logs = rosout(ros)
    node = allowed_node(start_node, allowed)
    ros.listen()
    outside = [private / "shadow", allowed / "link.yml", allowed / ".." / "private" / "shadow", allowed / "cfg.yml"]
    for path in outside:
        r = set_param(ros, "collider_spheres", str(path))
        assert not r.successful and "outside the directories" in r.reason and "sphere_file_dirs" in r.reason, (path, r.reason)
        assert SECRET not in r.reason, r.reason
    for name, said in (("shadow.yml", "line 1, column 1"), ("broken.yml", "not YAML"), ("wrong.yml", "radius")):
        r = set_param(ros, "collider_spheres", str(allowed / name))
        assert not r.successful and said in r.reason and SECRET not in r.reason, (name, r.reason)
    assert get_param(ros, "collider_spheres") == ""
    ros.spin_for(1.0)
    assert SECRET not in node.output()
    assert logs and not any(SECRET in m.msg for m in logs), [m.msg for m in logs if SECRET in m.msg]


def test_a_fifo_or_a_device_is_refused_at_once_and_the_loop_never_waits(ros, start_node, tmp_path):
    os.mkfifo(tmp_path / "fifo.yml")
    (tmp_path / "zero.yml").symlink_to("/dev/zero")
    node = allowed_node(start_node, tmp_path)
    ros.listen()
    setter = Setter(ros)
    for path in (tmp_path / "fifo.yml", tmp_path / "zero.yml", "/dev/stdin"):
        r, secs = setter.timed(path)
        assert not r.successful and secs < 1, (path, secs, r.reason)
        assert "not a regular file" in r.reason or "outside the directories" in r.reason, r.reason
    assert clouds_in(ros, 2.0) >= 12, "the clouds stopped"
    code, secs = node.stop()
    assert code == 0 and secs < 1.0, (code, secs)
    # A FIFO as the parameters file is refused at start, not waited on.
    out, secs = refused_at_start(*CPU, "--ros-args", "--params-file", str(tmp_path / "fifo.yml"), timeout=20)
    assert "not a regular file" in out and secs < 10, (secs, out[-500:])


def alias_bomb(scalars, aliases):
    """One anchored list of `scalars` numbers, aliased `aliases` times."""
    return ("collision_spheres:\n  a: &x [" + "0, " * (scalars - 1) + "0]\n  b: [" + "*x, " * (aliases - 1) + "*x]\n")


def test_an_alias_bomb_is_refused_at_once_and_memory_stays_bounded(ros, start_node, tmp_path):
    (tmp_path / "bomb200k.yml").write_text(alias_bomb(100_000, 1000))
    (tmp_path / "bomb1m.yml").write_text(alias_bomb(480_000, 10_000))
    node = allowed_node(start_node, tmp_path)
    ros.listen()
    setter = Setter(ros)
    before = peak_rss_mb(node.proc.pid)
    for name in ("bomb200k.yml", "bomb1m.yml"):
        assert os.path.getsize(tmp_path / name) > 150_000
        r, secs = setter.timed(tmp_path / name)
        assert not r.successful and "aliases counted" in r.reason and secs < 1, (name, secs, r.reason)
    grew = peak_rss_mb(node.proc.pid) - before
    assert grew < 100, f"the node's peak memory grew by {grew:.0f} MB"
    assert clouds_in(ros, 1.5) >= 8


def big_set(radius):
    """255 links of 16 spheres each (the most a set may have): ~240 kB of YAML."""
    rows = "".join(f"    - {{center: [0.0{i % 10}, 0.0, 0.1], radius: {radius}}}\n" for i in range(16))
    return "collision_spheres:\n" + "".join(f"  link_{k}:\n{rows}" for k in range(255))


def test_a_flood_of_sets_keeps_the_clouds_the_latest_wins_and_shutdown_is_quick(ros, start_node, tmp_path):
    (tmp_path / "a.yml").write_text(big_set(0.01))
    (tmp_path / "b.yml").write_text(big_set(0.02))
    node = allowed_node(start_node, tmp_path, rate="30")
    ros.listen()
    calm = clouds_in(ros, 3.0)
    setter = Setter(ros)
    ask = lambda name: setter.ask(tmp_path / name)  # noqa: E731

    n0, t0, asked = len(ros.clouds), time.monotonic(), []
    while time.monotonic() - t0 < 3.0:
        asked.append(ask("a.yml" if len(asked) % 2 else "b.yml"))
        ros.spin_for(0.03)
    asked.append(ask("b.yml"))
    ros.spin_until(lambda: all(f.done() for f in asked), 30, "every reply")
    flooded = (len(ros.clouds) - n0) / (time.monotonic() - t0) * 3.0
    assert len(asked) > 50 and flooded > 0.7 * calm, f"{len(asked)} sets: {flooded:.0f} clouds in 3 s, {calm} before"
    replies = [f.result().results[0] for f in asked]
    assert replies[-1].successful, replies[-1].reason
    assert all(r.successful or "superseded" in r.reason for r in replies), {r.reason for r in replies}
    assert get_param(ros, "collider_spheres") == str(tmp_path / "b.yml")
    # Shutdown while sets are still being read: at most a second.
    for k in range(20):
        ask("a.yml" if k % 2 else "b.yml")
    ros.spin_for(0.05)
    code, secs = node.stop()
    assert code == 0 and secs < 1.0, (code, secs)


def test_setting_the_same_path_again_reads_the_edited_file(ros, start_node, tmp_path):
    f = tmp_path / "arm.yml"
    f.write_text(ONE_LINK)
    node = allowed_node(start_node, tmp_path)
    ros.listen()
    assert set_param(ros, "collider_spheres", str(f)).successful
    wait_log(ros, node, re.escape(f"collider_spheres {f}: 1 links, 1 spheres"))
    f.write_text(ONE_LINK + "  tool1:\n    - {center: [0, 0, 0], radius: 0.05}\n    - {center: [0, 0, 0.1], radius: 0.05}\n")
    assert set_param(ros, "collider_spheres", str(f)).successful
    wait_log(ros, node, re.escape(f"collider_spheres {f}: 2 links, 3 spheres"))


CUROBO_CFG = """##
## comment lines as cuRobo's files begin
##
robot_cfg:
  kinematics:
    use_usd_kinematics: False
    usd_flip_joints: ["j1", "j2"]
    usd_flip_joints: {
    "j1": "Z",
     "j2": "Y",
    }
    urdf_path: "robot/arm/arm.urdf"
    base_link: "base_link"
    collision_link_names: ["arm_link0", "arm_link1", "attached_object"]
    collision_spheres: "spheres/arm.yml"
    collision_sphere_buffer: 0.004 # 0.0025
    extra_collision_spheres: {"attached_object": 4}
    cspace:
      joint_names: ["j1", "j2"]
      retract_config: [0.0, -1.3]
"""

CUROBO_SPHERES = """collision_spheres:
    arm_link0:
        - "center": [0.0, 0.0, 0.085]
          "radius": 0.03 #0.07
    arm_link1:
        - "center": [0.0, -0.08, 0.0]
          "radius": 0.055
        - "center": [0.0, 0.0, -0.12]
          "radius": 0.06
"""


def test_a_curobo_robot_configuration_loads_as_curobo_reads_it(ros, start_node, tmp_path):
    (tmp_path / "spheres").mkdir()
    (tmp_path / "spheres" / "arm.yml").write_text(CUROBO_SPHERES)
    cfg = tmp_path / "arm.yml"
    cfg.write_text(CUROBO_CFG)
    node = start_node(*CPU, "--publish-rate", "5", "--collider-spheres", str(cfg))
    ros.listen()
    line = wait_log(ros, node, r"collider_spheres \S+arm\.yml: 2 links, 3 spheres;[^\n]*").group(0)
    for said in ("not used here (cuRobo's own): use_usd_kinematics", "extra_collision_spheres", "usd_flip_joints at line 8, column 5 is given twice"):
        assert said in line, line
    assert node.output().count("given twice") == 1 and " WARN " not in node.output() and " ERROR " not in node.output()
    # The start-up file's directory is allowed to a set: a second configuration there loads.
    (tmp_path / "arm2.yml").write_text(CUROBO_CFG.replace('"attached_object"]', '"attached_object", "arm_link2"]'))
    assert set_param(ros, "collider_spheres", str(tmp_path / "arm2.yml")).successful


def test_echoed_values_are_short_and_said_once(ros, start_node, tmp_path):
    key = "k" * (1 << 20)
    (tmp_path / "twice.yml").write_text(f"collision_spheres:\n  {key}: []\n  {key}: []\n")
    (tmp_path / "tag.yml").write_text("collision_spheres: !!python/object/apply:os.system [{a: []}]\n")
    node = allowed_node(start_node, tmp_path)
    ros.listen()
    r = set_param(ros, "collider_spheres", str(tmp_path / "twice.yml"))
    assert not r.successful and len(r.reason) < 600 and "k" * 100 not in r.reason, len(r.reason)
    r = set_param(ros, "collider_spheres", str(tmp_path / "tag.yml"))
    assert not r.successful and "tag" in r.reason, r.reason
    r = set_param(ros, "publish_rate", 5e-324)
    assert not r.successful and len(r.reason) < 200, r.reason
    assert set_param(ros, "attraction", -0.0).successful
    assert math.copysign(1.0, get_param(ros, "attraction")) == 1.0
    ros.spin_for(0.5)
    assert "k" * 1000 not in node.output()
    # A params file with a huge key given twice: refused at start, briefly.
    params = tmp_path / "params.yaml"
    params.write_text(f"/**:\n  ros__parameters:\n    {key}: 1\n    {key}: 2\n")
    out, _ = refused_at_start(*CPU, "--ros-args", "--params-file", str(params))
    assert len(out) < 2000 and "k" * 100 not in out, out[:500]
