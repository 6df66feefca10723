#!/usr/bin/env bash
# What the granular laws cost beside the seed's: steps/s of the default scene (the bench's
# reset, a falling block of 2 cm particles) under contact_model cuda_sample (the seed's law and
# values), hertz_mindlin (material glass_beads) and linear (glass_beads with the linear law),
# interleaved, REPS (default 2) times at each count. One line per run: count, law, steps/s.
#   bash bench/granular_cost.sh [--backend cpu|gpu] [COUNTS...]    (default: cpu 16384 262144)
set -euo pipefail
B=${BIN:-target/release/particle_sim}
backend=cpu
if [ "${1:-}" = --backend ]; then backend=$2; shift 2; fi
counts=${*:-16384 262144}
steps_for() {
  local n=$1
  if [ "$backend" = gpu ]; then echo $(( n <= 262144 ? 2000 : 500 )); else echo $(( n <= 16384 ? 1000 : 100 )); fi
}
for n in $counts; do
  for rep in $(seq 1 "${REPS:-2}"); do
    for law in cuda_sample hertz_mindlin linear; do
      case $law in
        cuda_sample) extra=() ;;
        hertz_mindlin) extra=(--set material=glass_beads) ;;
        linear) extra=(--set material=glass_beads --set contact_model=linear) ;;
      esac
      rate=$("$B" bench --backend "$backend" --preset default --particles "$n" --steps "$(steps_for "$n")" --warmup 20 "${extra[@]}" 2>&1 \
        | grep -o "[0-9.]* steps/s" | tail -1)
      echo "$n $law ${rate:-failed}"
    done
  done
done
