#!/usr/bin/env bash
# Cloud transport ceiling (BENCHMARKS.md, "Large clouds"): bench/cloud_ceiling.py in the
# loopback-only namespace with large socket buffers. Arguments go to the script, e.g.
#   bash bench/cloud_ceiling.sh --bin old=/tmp/old/particle_sim --bin new=target/release/particle_sim
set -euo pipefail
cd "$(dirname "$0")/.."
bash tests/setup_env.sh >/dev/null
cargo build --release --quiet
source bench/ros_env.sh
bash tests/e2e/netns.sh .venv/bin/python bench/cloud_ceiling.py "$@"
