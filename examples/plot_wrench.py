#!/usr/bin/env python3
"""Plots one link's contact force over simulated time from the CSV examples/robot_demo.py
records (wrench/<link>, as rclpy received it; the link is the file's name after `wrench_`): the
force's components and its magnitude.

    .venv/bin/python examples/plot_wrench.py target/robot_demo/wrench_panda_hand.csv docs/scoop_force.png
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main(csv, png):
    d = np.genfromtxt(csv, delimiter=",", names=True)
    if d.size < 2:
        print(f"{csv}: fewer than two messages", file=sys.stderr)
        return 1
    t = d["t"]
    link = Path(csv).stem.removeprefix("wrench_")
    fig, ax = plt.subplots(figsize=(7.2, 3.2), dpi=100)
    for k, c in zip(("fx", "fy", "fz"), ("tab:red", "tab:green", "tab:blue")):
        ax.plot(t, d[k], color=c, lw=1.0, label=k.replace("f", "F") + f" ({link} frame)")
    ax.plot(t, np.sqrt(d["fx"] ** 2 + d["fy"] ** 2 + d["fz"] ** 2), color="black", lw=1.4, label="|F|")
    ax.set_xlabel("simulated time (s)")
    ax.set_ylabel(f"force on {link} (N)")
    ax.set_title(f"wrench/{link}: the pile's force on the link, mean per message")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, ncol=4)
    fig.tight_layout()
    tmp = Path(png).with_suffix(".tmp.png")
    fig.savefig(tmp)
    tmp.replace(png)
    print(f"wrote {png} ({len(t)} messages over {t[-1] - t[0]:.1f} s)")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2]))
