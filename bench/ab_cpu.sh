#!/usr/bin/env bash
# The step's speed against an earlier commit, on this machine's CPU backend (and lavapipe with
# BACKENDS="cpu gpu"): both binaries interleaved, REPS times each, in one run, so that a slower
# step is seen the day it lands. The earlier commit is built in a git worktree with its own
# target dir (target/revs/REV), once.
#   bash bench/ab_cpu.sh [REV] [COUNTS]      default REV d8be4af (the fastest step before the
#                                            robots' colliders), COUNTS "16384 65536"
# Prints one line per run and a summary: the median steps/s of each binary and new/old.
set -euo pipefail
cd "$(dirname "$0")/.."
rev=${1:-d8be4af} counts=${2:-16384 65536} reps=${REPS:-5} backends=${BACKENDS:-cpu}
old=target/revs/$rev/release/particle_sim
if [ ! -x "$old" ]; then
  wt=/tmp/particle_sim-$rev
  [ -d "$wt" ] || { git worktree prune; git worktree add --detach "$wt" "$rev" >/dev/null; }
  (cd "$wt" && CARGO_TARGET_DIR="$OLDPWD/target/revs/$rev" cargo build --release --bin particle_sim)
fi
cargo build --release --bin particle_sim
new=target/release/particle_sim
out=$(mktemp)
for rep in $(seq 1 "$reps"); do
  for backend in $backends; do
    for n in $counts; do
      # About two seconds a run whatever the count (the CPU does ~1e7 particle-steps/s here).
      steps=$(( 20000000 / n )); [ "$backend" = gpu ] && steps=$(( steps / 8 ))
      for bin in old new; do
        b=$old; [ $bin = new ] && b=$new
        r=$("$b" bench --backend "$backend" --particles "$n" --steps "$steps" --warmup $(( steps / 4 )) 2>/dev/null | head -1)
        echo "$rep $backend $n $bin $(echo "$r" | grep -o '[0-9.]* steps/s' | cut -d' ' -f1)" | tee -a "$out"
      done
    done
  done
done
python3 - "$out" "$rev" <<'PY'
import sys, statistics
rows = [l.split() for l in open(sys.argv[1]) if len(l.split()) == 5]
keys = sorted({(r[1], int(r[2])) for r in rows})
print(f"median steps/s of {len(rows) // max(1, 2 * len(keys))} runs each, {sys.argv[2]} (old) vs this tree (new):")
for backend, n in keys:
    m = {b: statistics.median(float(r[4]) for r in rows if (r[1], int(r[2]), r[3]) == (backend, n, b)) for b in ("old", "new")}
    print(f"  {backend} {n:>9}: old {m['old']:.0f}, new {m['new']:.0f}, new/old {m['new'] / m['old']:.3f}")
PY
