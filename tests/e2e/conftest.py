"""Fixtures for the rclpy end-to-end tests: start the release binary as a ROS user would, talk to
it with plain rclpy, time out every wait. Run inside a loopback-only network namespace
(tests/e2e/netns.sh); tests/run_all.sh does that."""

import itertools
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy, qos_profile_sensor_data

from fastdds_profile import write_profile

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("CARGO_TARGET_DIR") or ROOT / "target") / "release" / "particle_sim"
LOGS = ROOT / "target" / "e2e-logs"
_domains = itertools.count(11)

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)


# What launch_notes.md ("Large clouds: socket buffers") tells users of large clouds: a Fast DDS
# profile with a UDP receive buffer of megabytes. The OS default (212,992 bytes) holds three of a
# 12.6 MB cloud's 197 datagrams: a reader that is not scheduled while a cloud arrives loses the
# rest, asks for them again, loses them again, and falls further behind (a packet dump showed it,
# docs/journal/resumed-reader.md). The size is what the machine allows a process (net.core.rmem_max), at most 64 MiB.
BIG_BUFFERS_MIN = 4 << 20


def big_buffers_env(env):
    """`env` with FASTDDS_DEFAULT_PROFILES_FILE naming a profile with large UDP buffers."""
    size = min(int(Path("/proc/sys/net/core/rmem_max").read_text()), 64 << 20)
    assert size >= BIG_BUFFERS_MIN, f"net.core.rmem_max is {size}: large-cloud readers need >= {BIG_BUFFERS_MIN} (launch_notes.md)"
    return dict(env, **write_profile(LOGS / f"fastdds_buffers_{size}.xml", size))


def pytest_configure(config):
    assert os.environ.get("PARTICLE_SIM_IN_NETNS") == "1", "run the e2e tests through tests/e2e/netns.sh"
    # The ROS wheels' lark imports two modules Python 3.11 deprecates: their noise, not ours.
    for module in ("sre_parse", "sre_constants"):
        config.addinivalue_line("filterwarnings", f"ignore:module '{module}' is deprecated:DeprecationWarning")
    assert BIN.exists(), f"{BIN} missing: cargo build --release first"
    LOGS.mkdir(parents=True, exist_ok=True)


def status_mb(pid, key):
    """A memory line of /proc/PID/status (`VmRSS`: now, `VmHWM`: the peak), MB."""
    for line in open(f"/proc/{pid}/status"):
        if line.startswith(key + ":"):
            return int(line.split()[1]) / 1024
    raise AssertionError(f"no {key} in /proc/{pid}/status")


def rss_mb(pid):
    return status_mb(pid, "VmRSS")


def peak_rss_mb(pid):
    return status_mb(pid, "VmHWM")


# The scene the tests start the node on unless they name one: the seed's law in SI units (the
# `default` preset: a dt 2.5x the glass beads' and a cheaper law, so the tests' thousands of
# particles keep up on 2 cores). The pile's own tests pass scene=None (the node's default).
SCENE = "default"


class SimNode:
    """The particle_sim binary as a child process, on `scene` unless `args` name a --preset."""

    def __init__(self, args, domain, name, env=None, scene=SCENE):
        if scene is not None and "--preset" not in args:
            args = ["--preset", scene, *args]
        self.log_path = LOGS / f"{name}.log"
        self.log = open(self.log_path, "w")
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), RUST_LOG=os.environ.get("RUST_LOG", "info,rustdds=warn,rustdds::network::udp_sender=error"),
                   **(env or {}))
        self.proc = subprocess.Popen([str(BIN), "run", *args], stdout=self.log, stderr=subprocess.STDOUT, env=env)

    def stop(self, sig=signal.SIGINT, timeout=5.0):
        """Sends `sig`; returns (exit code, seconds to exit)."""
        if self.proc.poll() is not None:
            return self.proc.returncode, 0.0
        t0 = time.monotonic()
        self.proc.send_signal(sig)
        try:
            code = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            code = self.proc.wait()
        return code, time.monotonic() - t0

    def output(self):
        self.log.flush()
        return self.log_path.read_text()


class Ros:
    """One rclpy context on the test's domain, with helpers that always time out."""

    def __init__(self, domain):
        self.domain = domain
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node("e2e_tester", context=self.ctx)
        self.exec = SingleThreadedExecutor(context=self.ctx)
        self.exec.add_node(self.node)
        self.clouds = []  # (receive time, msg)
        self.stats = []
        self._clients = {}

    def client(self, srv_type, name, timeout=15):
        """One client per service, as a user's node keeps it: discovery matches it once, not
        once a call. Returns it once its service is ready (within `timeout` s)."""
        key = (srv_type, name)
        if key not in self._clients:
            self._clients[key] = self.node.create_client(srv_type, name)
        cli = self._clients[key]
        self.spin_until(cli.service_is_ready, timeout, f"service {name}")
        return cli

    def spin_until(self, pred, timeout, what):
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            self.exec.spin_once(timeout_sec=0.05)
            if pred():
                return
        raise AssertionError(f"timed out after {timeout} s waiting for {what}")

    def spin_for(self, seconds):
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds:
            self.exec.spin_once(timeout_sec=0.02)

    def listen(self, ns="", qos="sensor", timeout=30):
        from sensor_msgs.msg import PointCloud2
        from particle_sim_msgs.msg import SimStats
        q = qos_profile_sensor_data if qos == "sensor" else RELIABLE
        self.node.create_subscription(PointCloud2, f"{ns}/particles", lambda m: self.clouds.append((time.monotonic(), m)), q)
        self.node.create_subscription(SimStats, f"{ns}/stats", lambda m: self.stats.append(m), RELIABLE)
        self.spin_until(lambda: len(self.clouds) >= 2 and self.stats, timeout, f"first clouds and stats on {ns}/particles")

    def publisher(self, ty, topic):
        pub = self.node.create_publisher(ty, topic, RELIABLE)
        self.spin_until(lambda: pub.get_subscription_count() > 0, 15, f"node to subscribe {topic}")
        # (The node's side may match this writer later: a volatile message sent before is lost,
        # so every test republishes until it sees the effect: `publish_until`.)
        return pub

    def publish_until(self, pub, msg, pred, timeout, what):
        """Publishes `msg` every 0.5 s until `pred()` (for idempotent commands)."""
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            pub.publish(msg)
            t1 = time.monotonic()
            while time.monotonic() - t1 < 0.5:
                self.exec.spin_once(timeout_sec=0.02)
                if pred():
                    return
        raise AssertionError(f"timed out after {timeout} s waiting for {what}")

    def next_cloud(self, after=None, timeout=10):
        """The first cloud received after monotonic time `after` (default now)."""
        after = time.monotonic() if after is None else after
        self.spin_until(lambda: any(t > after for t, _ in self.clouds), timeout, "a new cloud")
        return next(m for t, m in self.clouds if t > after)

    def wait_sim_time(self, seconds, timeout=60):
        """Waits until the node's sim_time has advanced by `seconds` from now."""
        self.spin_until(lambda: self.stats, timeout, "stats")
        t0 = self.stats[-1].sim_time
        self.spin_until(lambda: self.stats[-1].sim_time >= t0 + seconds, timeout, f"{seconds} s of simulated time")

    def close(self):
        self.exec.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


def points(msg):
    """(N, floats per point) array of a PointCloud2."""
    a = np.frombuffer(bytes(msg.data), dtype="<f4")
    return a.reshape(msg.width * msg.height, msg.point_step // 4)


@pytest.fixture
def domain():
    return next(_domains)


@pytest.fixture
def ros(domain):
    r = Ros(domain)
    yield r
    r.close()


@pytest.fixture
def start_node(domain, request):
    started = []

    def start(*args, env=None, scene=SCENE):
        n = SimNode(list(args), domain, request.node.name, env, scene)
        started.append(n)
        return n

    yield start
    for n in started:
        n.stop(signal.SIGKILL if n.proc.poll() is None and False else signal.SIGINT)
