"""Node RSS under a flood of one input, the probe behind docs/journal/'s churn figures: the
node at 1,024 CPU particles and 10 Hz clouds; MODE is pose (collider/pose as fast as rclpy
sends), frame_id or frames (two 16-name collider_frames lists alternating), newframes (ever-new
16-name lists), spawn (a kinematic and a dynamic ball spawned and deleted, ever-new names; each
gets a wrench writer, the kinematic one a pose reader) or respawn (the same, eight names
reused); prints RSS every 5 s, at the end and after 10 s idle. BIN=path runs another binary (a
heaptrack wrapper, say); STOP=kill ends the node with SIGKILL, so that heaptrack reports what it
held as leaked. In the loopback namespace:
    RMW_IMPLEMENTATION=rmw_fastrtps_cpp ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
      bash tests/e2e/netns.sh .venv/bin/python bench/churn_memory.py MODE SECONDS
"""
import os, sys, time, subprocess, signal
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "e2e"))
os.environ.setdefault("PARTICLE_SIM_IN_NETNS", "1")
import rclpy
from conftest import Ros, BIN
BIN = os.environ.get("BIN", BIN)
from geometry_msgs.msg import Pose
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters

def rss(pid):
    for l in open(f"/proc/{pid}/status"):
        if l.startswith("VmRSS"): return int(l.split()[1]) / 1024
mode = sys.argv[1]; secs = float(sys.argv[2])
env = dict(os.environ, ROS_DOMAIN_ID="40", RUST_LOG="info,rustdds=warn")
log_path = f"/tmp/churn_{mode}.log"
log = open(log_path, "w")
p = subprocess.Popen([str(BIN), "run", "--backend", "cpu", "--particles", "1024", "--publish-rate", "10", "--wrench-rate", "200"],
                     stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True)
ros = Ros(40)
ros.listen()
print("start", rss(p.pid), flush=True)
pub = ros.node.create_publisher(Pose, "/collider/pose", 10)
cli = ros.node.create_client(SetParameters, "/particle_sim/set_parameters")
ros.spin_until(lambda: cli.service_is_ready(), 15, "svc")
def set_param(ros, name, value):
    pm = Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value))
    fut = cli.call_async(SetParameters.Request(parameters=[pm]))
    ros.spin_until(fut.done, 10, "reply")
if mode in ("spawn", "respawn"):
    from geometry_msgs.msg import PoseStamped
    from simulation_interfaces.msg import Resource, Result
    from simulation_interfaces.srv import DeleteEntity, SpawnEntity
    spawn_cli = ros.node.create_client(SpawnEntity, "/spawn_entity")
    delete_cli = ros.node.create_client(DeleteEntity, "/delete_entity")
    ros.spin_until(lambda: spawn_cli.service_is_ready() and delete_cli.service_is_ready(), 15, "entity services")
    from test_entities import ball_urdf
    floating = '<joint name="j" type="floating"><parent link="world"/><child link="body"/></joint>'
    def call(cli, req):
        fut = cli.call_async(req)
        ros.spin_until(fut.done, 10, "reply")
        r = fut.result().result
        assert r.result == Result.OK, f"{type(req).__name__}: {r.error_message}"
    def churn_entities(k):
        names = [f"e{k}_{j}" if mode == "spawn" else f"e{k % 4}_{j}" for j in range(2)]
        for j, name in enumerate(names):
            pose = PoseStamped(); pose.pose.position.z = 1.0; pose.pose.position.x = 0.3 * j; pose.pose.orientation.w = 1.0
            call(spawn_cli, SpawnEntity.Request(name=name, entity_resource=Resource(resource_string=ball_urdf(0.05, 0.5, floating if j == 0 else "")), initial_pose=pose))
        ros.spin_for(0.05)  # a wrench turn at 200 Hz: each entity gets its writer
        for name in names:
            call(delete_cli, DeleteEntity.Request(entity=name))
t0 = time.monotonic(); k = 0; last = t0
a = ",".join(f"a{i}" for i in range(16)); b = ",".join(f"b{i}" for i in range(16))
while time.monotonic() - t0 < secs:
    k += 1
    if mode == "pose":
        m = Pose(); m.position.x = 0.3 * ((k % 100) / 100.0); m.position.z = 0.2; pub.publish(m)
        if k % 10 == 0: ros.exec.spin_once(timeout_sec=0.0)
        time.sleep(0.001)
    elif mode == "frames":
        set_param(ros, "collider_frames", a if k % 2 else b)
    elif mode == "frame_id":
        set_param(ros, "frame_id", f"f{k % 2}")
    elif mode == "newframes":
        set_param(ros, "collider_frames", ",".join(f"n{k}_{i}" for i in range(16)))
    elif mode in ("spawn", "respawn"):
        churn_entities(k)
    if time.monotonic() - last > 5:
        print(f"{time.monotonic()-t0:.0f}s k={k} rss={rss(p.pid):.1f}", flush=True); last = time.monotonic()
print("end", k, rss(p.pid), flush=True)
ros.spin_for(10)
print("idle", rss(p.pid), flush=True)
if os.environ.get("STOP") == "kill":
    # The node killed where it stands, its wrapper left to finish: under heaptrack what the node
    # holds then is reported as leaked (a clean exit frees it all).
    pids = subprocess.run(["pgrep", "-g", str(p.pid), "-x", "particle_sim"], capture_output=True, text=True).stdout.split()
    for pid in pids:
        os.kill(int(pid), signal.SIGKILL)
    p.wait(300)
else:
    p.send_signal(signal.SIGINT)
    try:
        p.wait(10)
    except subprocess.TimeoutExpired:
        # A wrapper (BIN=a heaptrack script) may not pass the signal on: stop its whole group, the
        # node with it (one left behind stepped on for minutes).
        os.killpg(p.pid, signal.SIGKILL)
        p.wait()
ros.close()
print("log bytes", os.path.getsize(log_path))
