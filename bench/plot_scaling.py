#!/usr/bin/env python3
"""Scaling plot for BENCHMARKS.md: particle-steps/s against particle count for every grid strategy
and cell order, optimized and naive, from the sweep JSON files. Needs matplotlib.

    .venv/bin/pip install matplotlib
    .venv/bin/python bench/plot_scaling.py bench/results/h100_opt_sweep.json bench/results/h100_opt_call_baseline_sweep.json docs/scaling_h100.png
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

opt, base, out = sys.argv[1:4]
fig, ax = plt.subplots(figsize=(8, 5), dpi=110)
for path, style, tag in [(opt, "-o", "optimized"), (base, ":x", "naive")]:
    runs = {}
    for r in json.load(open(path))["results"]:
        runs.setdefault((r["strategy"], r["order"]), []).append((r["particles"], r["particle_steps_per_second"]))
    for (strategy, order), pts in sorted(runs.items()):
        pts.sort()
        ax.plot([p for p, _ in pts], [v / 1e9 for _, v in pts], style, label=f"{strategy}/{order} ({tag})")
ax.axhline(3.0e12 / 170 / 1e9, color="gray", lw=0.8)
ax.text(2e4, 3.0e12 / 170 / 1e9 * 1.05, "memory floor, 170 B/particle-step at 3.0 TB/s", fontsize=8, color="gray")
ax.set_xscale("log", base=2)
ax.set_yscale("log")
ax.set_xlabel("particles (cuda-sample density)")
ax.set_ylabel("G particle-steps / s")
ax.set_title("particle_sim on NVIDIA H100 (Vulkan, wgpu 30)")
ax.grid(True, which="both", alpha=0.3)
ax.legend(fontsize=7, ncol=2)
fig.tight_layout()
fig.savefig(out)
print("wrote", out)
