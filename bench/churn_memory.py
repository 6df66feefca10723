"""Node RSS under a flood of one input, the probe behind docs/journal.md's churn figures: the
node at 1,024 CPU particles and 10 Hz clouds; MODE is pose (collider/pose as fast as rclpy
sends), frame_id or frames (two 16-name collider_frames lists alternating) or newframes (ever-new
16-name lists); prints RSS every 5 s, at the end and after 10 s idle. In the loopback namespace:
    RMW_IMPLEMENTATION=rmw_fastrtps_cpp ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
      bash tests/e2e/netns.sh .venv/bin/python bench/churn_memory.py MODE SECONDS
"""
import os, sys, time, subprocess, signal
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "e2e"))
os.environ.setdefault("PARTICLE_SIM_IN_NETNS", "1")
import rclpy
from conftest import Ros, BIN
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
p = subprocess.Popen([str(BIN), "run", "--backend", "cpu", "--particles", "1024", "--publish-rate", "10"], stdout=log, stderr=subprocess.STDOUT, env=env)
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
    if time.monotonic() - last > 5:
        print(f"{time.monotonic()-t0:.0f}s k={k} rss={rss(p.pid):.1f}", flush=True); last = time.monotonic()
print("end", k, rss(p.pid), flush=True)
ros.spin_for(10)
print("idle", rss(p.pid), flush=True)
p.send_signal(signal.SIGINT); p.wait(10)
ros.close()
print("log bytes", os.path.getsize(log_path))
