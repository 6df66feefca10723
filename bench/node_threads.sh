#!/usr/bin/env bash
# CPU of each thread of the node over 5 s, and of the whole process (BENCHMARKS.md, "Large clouds"), on the CPU backend with
# the simulation nearly still, publishing POINTS-point clouds at RATE Hz to an rclpy subscriber in
# its own process, inside the loopback-only namespace:
#   [BIN=other/particle_sim] bash bench/node_threads.sh POINTS RATE
set -euo pipefail
cd "$(dirname "$0")/.."
bash tests/setup_env.sh >/dev/null
cargo build --release --quiet
source bench/ros_env.sh
export ROS_DOMAIN_ID=50 BIN=${BIN:-target/release/particle_sim}
bash tests/e2e/netns.sh bash -c '
  "$BIN" run --backend cpu --preset cuda-sample --particles "$1" --realtime-factor 0.001 --publish-rate "$2" >/dev/null 2>&1 &
  node=$!
  .venv/bin/python tests/e2e/cloud_listener.py /particles reliable 10 >/dev/null &
  sub=$!
  sleep 4  # start-up and discovery, before the measured window
  ticks() { for t in /proc/$node/task/*; do echo "$(tr " " _ < "$t/comm") $(cut -d")" -f2 "$t/stat" | awk "{print \$12 + \$13}")"; done; }
  total() { cut -d")" -f2 /proc/$node/stat | awk "{print \$12 + \$13}"; }
  t0=$(total); ticks > /tmp/node_threads.a; sleep 5; ticks > /tmp/node_threads.b; t1=$(total)
  paste /tmp/node_threads.a /tmp/node_threads.b | awk -v hz="$(getconf CLK_TCK)" "{d = (\$4 - \$2) * 100 / hz / 5; if (d > 0) printf \"%-20s %5.1f%%\n\", \$1, d}"
  echo "$t0 $t1" | awk -v hz="$(getconf CLK_TCK)" "{printf \"%-20s %5.1f%% (every thread, short-lived ones too)\n\", \"process\", (\$2 - \$1) * 100 / hz / 5}"
  kill -INT $node; kill $sub; wait' _ "$1" "$2"
