#!/usr/bin/env bash
# CPU reference and lavapipe, two binaries interleaved on this machine (A/B in one run):
#   bash bench/local_ab.sh OLD_BINARY NEW_BINARY > results.jsonl
# Each line: {"bin": "old"|"new", "rep": k, ...one `bench --json` result}.
set -euo pipefail
old=$1 new=$2
for rep in 1 2; do
  for bin in old new; do
    b=$old; [ $bin = new ] && b=$new
    for n in 16384 65536; do
      for backend in cpu gpu; do
        if [ $backend = cpu ]; then steps=1000 warm=300; else steps=200 warm=50; fi
        "$b" bench --backend $backend --particles $n --steps $steps --warmup $warm --json 2>/dev/null \
          | python3 -c "import json,sys; r=json.loads(sys.stdin.readline()); r.update(bin='$bin', rep=$rep); print(json.dumps(r))"
      done
    done
  done
done
