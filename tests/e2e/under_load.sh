#!/usr/bin/env bash
# The rclpy end-to-end suite N times in a row (default 5) with a CPU-bound process beside it on
# the same cores, in the loopback-only namespace: the flakiness check. Prints each run's result and
# the pass count. Needs what tests/run_all.sh sets up (the release binary, .venv).
#   bash tests/e2e/under_load.sh [N]
set -uo pipefail
cd "$(dirname "$0")/../.."
runs=${1:-5}
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp/particle_sim-xdg-$(id -u)}
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp ROS_DISTRO=kilted ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST PYTHONUNBUFFERED=1
export ROS_LOG_DIR=$PWD/target/ros-logs
mkdir -p "$ROS_LOG_DIR" target/under-load
source tests/e2e/socket_buffers.sh
# The load: one busy process, stopped when this script ends.
python3 -c 'while True: pass' &
hog=$!
trap 'kill $hog 2>/dev/null; restore_rmem' EXIT
passed=0
for k in $(seq 1 "$runs"); do
  log=target/under-load/run$k.log
  if timeout -k 10 1200 bash tests/e2e/netns.sh .venv/bin/python -m pytest -q -p no:cacheprovider -o faulthandler_timeout=200 tests/e2e > "$log" 2>&1; then
    passed=$((passed + 1)); echo "run $k: passed ($(tail -1 "$log"))"
  else
    echo "run $k: FAILED ($(grep -E '^FAILED|passed|failed' "$log" | tail -3 | tr '\n' ' '))"
  fi
done
echo "under load: $passed of $runs runs passed"
[ "$passed" = "$runs" ]
