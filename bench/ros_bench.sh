#!/usr/bin/env bash
# PointCloud2 throughput benchmark (BENCHMARKS.md, "ROS"): large socket buffers, a Fast DDS profile
# with 64 MiB UDP buffers for rclpy, everything in a loopback-only network namespace.
#   bash bench/ros_bench.sh [seconds per case] [soak seconds] [only cases matching] [realtime factor at 1M]
set -euo pipefail
cd "$(dirname "$0")/.."
bash tests/setup_env.sh >/dev/null
cargo build --release --quiet
source bench/ros_env.sh
bash tests/e2e/netns.sh bash -c '
  sysctl net.core.rmem_max net.core.wmem_max
  .venv/bin/python bench/ros_bench.py --seconds '"${1:-10}"' --soak '"${2:-120}"' --only '"'${3:-}'"' --big-rtf '"${4:-2}"' --out target/ros_bench.json'
