#!/usr/bin/env python3
"""Scaling plot for BENCHMARKS.md: particle-steps/s against particle count for every grid strategy
and cell order, for two sweeps (this version and an earlier one), from the sweep JSON files. A
file of bench/device.sh's sweeps.json takes the sweep's label after a colon. Needs matplotlib.

    .venv/bin/pip install matplotlib
    .venv/bin/python bench/plot_scaling.py bench/results/h100_opt_sweep.json bench/results/h100_opt_call_baseline_sweep.json docs/scaling_h100.png
    .venv/bin/python bench/plot_scaling.py --card H200 --tbps 4.3 --names "session 2" \\
        bench/results/h200_session2/sweeps.json:full - docs/scaling_h200.png
"""
import argparse
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("new")
ap.add_argument("old", help="an earlier sweep, or - for none")
ap.add_argument("out")
ap.add_argument("--card", default="H100")
ap.add_argument("--tbps", type=float, default=3.0, help="the card's copy rate, TB/s (the floor line)")
ap.add_argument("--names", default="optimized,naive")
a = ap.parse_args()


def results(spec):
    path, _, label = spec.partition(":")
    d = json.load(open(path))
    return (d[label] if label else d)["results"]


fig, ax = plt.subplots(figsize=(8, 5), dpi=110)
for spec, style, tag in zip([a.new, a.old], ["-o", ":x"], a.names.split(",")):
    if spec == "-":
        continue
    runs = {}
    for r in results(spec):
        runs.setdefault((r["strategy"], r["order"]), []).append((r["particles"], r["particle_steps_per_second"]))
    for (strategy, order), pts in sorted(runs.items()):
        pts.sort()
        ax.plot([p for p, _ in pts], [v / 1e9 for _, v in pts], style, label=f"{strategy}/{order} ({tag})")
floor = a.tbps * 1e12 / 170 / 1e9
ax.axhline(floor, color="gray", lw=0.8)
ax.text(2e4, floor * 1.05, f"memory floor, 170 B/particle-step at {a.tbps} TB/s", fontsize=8, color="gray")
ax.set_xscale("log", base=2)
ax.set_yscale("log")
ax.set_xlabel("particles (cuda-sample density)")
ax.set_ylabel("G particle-steps / s")
ax.set_title(f"particle_sim on NVIDIA {a.card} (Vulkan, wgpu 30)")
ax.grid(True, which="both", alpha=0.3)
ax.legend(fontsize=7, ncol=2)
fig.tight_layout()
fig.savefig(a.out)
print("wrote", a.out)
