"""The frozen-reader scenario of tests/e2e/test_node.py, in a loop, with what a stall needs to be
understood: a node of 1,048,576 points at 5 Hz (reliable), two reliable cloud_listener.py
readers, one SIGSTOPped for 12 s; after SIGCONT it must get 3 clouds within 60 s. On a stall the
resumed reader's threads (`gdb -batch`) and /proc status are saved. `--buffers MIB` gives the
readers a Fast DDS profile with that UDP receive buffer (0: the OS default); `--sniff` records
every RTPS datagram (bench/rtps_sniff.py). Run it beside a CPU hog, in the namespace:

    python3 -c 'while True: pass' &
    RMW_IMPLEMENTATION=rmw_fastrtps_cpp ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
      bash tests/e2e/netns.sh .venv/bin/python bench/frozen_reader.py 14 --buffers 4 --out target/frozen
"""
import argparse
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(os.environ.get("CARGO_TARGET_DIR") or ROOT / "target") / "release" / "particle_sim"
LISTENER = ROOT / "tests" / "e2e" / "cloud_listener.py"
sys.path.insert(0, str(ROOT / "tests" / "e2e"))
from fastdds_profile import write_profile  # noqa: E402


def listener(env):
    p = subprocess.Popen([sys.executable, str(LISTENER), "/particles", "reliable", "10"], stdout=subprocess.PIPE, text=True, env=env)
    got = []
    threading.Thread(target=lambda: [got.append(time.monotonic()) for line in p.stdout if len(line.split()) == 2], daemon=True).start()
    return p, got


def wait(pred, timeout):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            return True
        time.sleep(0.1)
    return False


def one(k, args, out):
    env = dict(os.environ, ROS_DOMAIN_ID=str(20 + k % 50), RUST_LOG="info,rustdds=warn,rustdds::network::udp_sender=error")
    node = subprocess.Popen([str(BIN), "run", "--backend", "cpu", "--preset", "cuda-sample", "--particles", "1048576", "--qos", "reliable",
                             "--publish-rate", "5", "--realtime-factor", "0.001"], stdout=open(out / f"node{k}.log", "w"), stderr=subprocess.STDOUT, env=env)
    procs = [node]
    if args.sniff:
        procs.append(subprocess.Popen([sys.executable, str(ROOT / "bench" / "rtps_sniff.py"), str(out / f"packets{k}.txt")]))
    if args.buffers:
        env = dict(env, **write_profile(out / "profile.xml", args.buffers << 20))
    (frozen, got), (live, other) = listener(env), listener(env)
    procs += [frozen, live]
    try:
        if not wait(lambda: len(got) >= 3 and len(other) >= 3, 60):
            return "no start"
        time.sleep(8)
        frozen.send_signal(signal.SIGSTOP)
        print(f"run {k}: reader {frozen.pid} stopped at {time.monotonic():.3f}", flush=True)
        time.sleep(12)
        n, live_n = len(got), len(other)
        frozen.send_signal(signal.SIGCONT)
        ok = wait(lambda: len(got) > n + 2, 60)
        print(f"run {k}: {'ok' if ok else 'STALL'}; before the freeze {n} clouds, after {len(got) - n}; live reader {live_n} then {len(other)}", flush=True)
        if not ok:
            subprocess.run(["gdb", "-p", str(frozen.pid), "-batch", "-ex", "thread apply all bt 8"], stdout=open(out / f"gdb{k}.txt", "w"), stderr=subprocess.STDOUT)
            (out / f"status{k}.txt").write_text(Path(f"/proc/{frozen.pid}/status").read_text())
        return "ok" if ok else "stall"
    finally:
        for p in procs[1:]:
            p.kill()
        node.send_signal(signal.SIGINT)
        node.wait(10)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", type=int)
    ap.add_argument("--buffers", type=int, default=0, help="readers' UDP receive buffer, MiB (0: the OS default)")
    ap.add_argument("--sniff", action="store_true")
    ap.add_argument("--out", default="target/frozen")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = [one(k, args, out) for k in range(args.runs)]
    print(f"{results.count('stall')} of {len(results)} runs stalled: {results}")


if __name__ == "__main__":
    main()
