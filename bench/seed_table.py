#!/usr/bin/env python3
"""The table of `bench/device.sh seed`: at each of the seed's sizes, the median steps/s of the seed's
CUDA code (cuda_anchor.jsonl), of the previous binary and of this one (bench.jsonl), and the
ratios, from the files in the folder argv[1]."""
import json
import statistics
import sys
from pathlib import Path

out = Path(sys.argv[1])


def rows(name):
    p = out / name
    return [json.loads(line) for line in p.read_text().splitlines() if line.strip().startswith("{")] if p.exists() else []


runs = {}
for r in rows("cuda_anchor.jsonl"):
    if "steps_per_second" in r:
        runs.setdefault(("cuda", r["particles"]), []).append(r["steps_per_second"])
for r in rows("bench.jsonl"):
    if "steps_per_second" in r:
        runs.setdefault((r["binary"], r["particles"]), []).append(r["steps_per_second"])
    else:
        print("error:", r)
sizes = sorted({n for _, n in runs})
med = {k: statistics.median(v) for k, v in runs.items()}
print("| particles | seed's CUDA | prev | this | this / CUDA | this / prev | runs |")
print("| --- | --- | --- | --- | --- | --- | --- |")
for n in sizes:
    c, p, t = (med.get((b, n)) for b in ("cuda", "prev", "this"))
    f = lambda x: f"{x:,.0f}" if x else "-"  # noqa: E731
    ratio = lambda a, b: f"{a / b:.2f}x" if a and b else "-"  # noqa: E731
    spread = " ".join(f"{b}: {min(runs[(b, n)]):,.0f}-{max(runs[(b, n)]):,.0f}" for b in ("cuda", "prev", "this") if (b, n) in runs)
    print(f"| {n:,} | {f(c)} | {f(p)} | {f(t)} | {ratio(t, c)} | {ratio(t, p)} | {spread} |")
