#!/usr/bin/env bash
# Regenerates the README's pictures (needs a wgpu adapter for the drawing; Mesa lavapipe is
# enough). The simulation runs on the CPU reference, which repeats bit for bit, so the same commit
# writes the same bytes (the GPU engine's atomics order its sums differently from run to run).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
./target/release/particle_sim render --preset cuda-sample --backend cpu --steps 120 --width 640 --height 360 --out docs/cuda_sample.png
./target/release/particle_sim render --backend cpu --particles 8192 --steps 15000 --width 640 --height 360 \
  --set collider_center=0.0,0.0,0.12 --set collider_radius=0.25 --out docs/default_collider.png
