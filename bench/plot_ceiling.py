#!/usr/bin/env python3
"""Plot of bench/cloud_ceiling.py's results for BENCHMARKS.md: for each binary and QoS, the highest
asked rate the subscriber received at >= 99%, against cloud size, beside the loopback's UDP
ceiling and the rclpy subscriber's decode ceiling measured in the same run (as clouds/s of that
size). Needs matplotlib (`.venv/bin/pip install matplotlib`).

    .venv/bin/python bench/plot_ceiling.py bench/results/ros/ceiling_written_once_2.jsonl docs/cloud_ceiling.png
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

rows = [json.loads(line) for line in open(sys.argv[1])]
udp = next(r["MB_per_s"] for r in rows if r.get("ceiling") == "loopback_udp")
decode = {r["points"]: r["hz"] for r in rows if r.get("ceiling") == "rclpy_decode"}
sizes = sorted(decode)
best = {}
for r in rows:
    if "bin" in r:
        key = (r["bin"], r["qos"])
        ok = r["received_hz"] >= 0.99 * r["asked_hz"]
        best.setdefault(key, {})
        best[key][r["points"]] = max(best[key].get(r["points"], 0.0), r["asked_hz"] if ok else 0.0)
fig, ax = plt.subplots(figsize=(7, 4.5))
ax.plot(sizes, [udp * 1e6 / (12 * n) for n in sizes], "k--", label=f"loopback UDP ceiling ({udp / 1000:.1f} GB/s)")
ax.plot(sizes, [decode[n] for n in sizes], "k:", label="rclpy decode ceiling")
for (name, qos), by in sorted(best.items()):
    # No point where even the first rate fell short (0 on a log axis).
    ax.plot(sizes, [by.get(n) or float("nan") for n in sizes], "o-", label=f"{name}, {qos}")
ax.set_xscale("log", base=2)
ax.set_yscale("log")
ax.set_xlabel("points per cloud (12 bytes each)")
ax.set_ylabel("clouds/s received at >= 99% of asked")
ax.grid(True, which="both", alpha=0.3)
ax.legend(fontsize=8)
ax.set_title("node -> rclpy subscriber (own process), loopback, 2 cores")
fig.tight_layout()
fig.savefig(sys.argv[2], dpi=110)
print("wrote", sys.argv[2])
