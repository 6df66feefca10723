#!/usr/bin/env bash
# A short device call: this version and the carried previous one (devbin/particle_sim_prev), sorted
# grid, up to 1M (this) and 262,144 (previous, every grid), same card, same call.
#   device run: bash bench/device_quick.sh
set -uo pipefail
OUT=${OUT:-out}; mkdir -p "$OUT"
for f in .gl/*.deb; do dpkg -x "$f" /; done; ldconfig
[ -f /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json ] && export VK_DRIVER_FILES=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
export WGPU_ADAPTER_NAME=nvidia XDG_RUNTIME_DIR=/tmp RUST_LOG=warn
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader > "$OUT/gpu.txt"
timeout 60 devbin/particle_sim bench --backend gpu --sweep --json --sweep-one-grid --sweep-max 1048576 > "$OUT/new.json"
timeout 60 devbin/particle_sim_prev bench --backend gpu --sweep --json --sweep-max 262144 > "$OUT/prev.json"
python3 bench/summary.py "$OUT/new.json" "$OUT/prev.json" | tee "$OUT/summary.txt"
