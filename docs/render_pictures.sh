#!/usr/bin/env bash
# Regenerates the README's pictures (needs a wgpu adapter; Mesa lavapipe is enough).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
./target/release/particle_sim render --preset cuda-sample --backend gpu --steps 120 --width 640 --height 360 --out docs/cuda_sample.png
./target/release/particle_sim render --backend gpu --particles 8192 --steps 3000 --width 640 --height 360 \
  --set collider_center=0.0,0.0,0.12 --set collider_radius=0.25 --out docs/default_collider.png
