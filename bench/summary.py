#!/usr/bin/env python3
"""Prints a table of `particle_sim bench --json` files (the sweep's results)."""
import json
import sys


def table(name, d):
    print(f"== {name}")
    for r in d["results"]:
        st = " ".join(f"{n}={t * 1000:.1f}us" for n, t in (r["stage_ms"] or []) if t > 0)
        split = r.get("collide_threads") or "-"
        print(f'{r["particles"]:>9} {r["strategy"]:>6} {r["order"]:>6} {split:>5} {r["steps_per_second"]:>9.0f} steps/s '
              f'{r["particle_steps_per_second"] / 1e9:6.2f} Gp-steps/s {r["bytes_per_particle"]:5.0f} B/p '
              f'{"x".join(map(str, r["grid"])):>13} | {st}')
    for e in d["errors"]:
        print("error:", e)


for path in sys.argv[1:]:
    d = json.load(open(path))
    # One sweep, or {label: sweep} (bench/device.sh's sweeps.json).
    for name, sweep in ([(path, d)] if "results" in d else d.items()):
        table(name, sweep)
