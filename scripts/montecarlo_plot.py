#!/usr/bin/python3
"""Plot of `rigcal montecarlo` output: DIR/montecarlo.png.

usage: montecarlo_plot.py DIR
Reads DIR/montecarlo.csv (ratio = rms_error / mean_sigma per scalar), DIR/nees.csv (NEES per run) and
DIR/nees_summary.csv (95 % interval of the mean NEES). Top: ratio per parameter with the acceptance band
[0.8, 1.25] (issue 5), bars red where cover3 < 0.97. Bottom: NEES per run, its dimension, the mean NEES and the
interval of the mean.
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    d = sys.argv[1]
    mc = read(os.path.join(d, "montecarlo.csv"))
    nees = read(os.path.join(d, "nees.csv"))
    summary = read(os.path.join(d, "nees_summary.csv"))[0]

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(max(10, 0.22 * len(mc)), 9))
    names = [r["name"] for r in mc]
    ratio = [float(r["ratio"]) for r in mc]
    colors = ["tab:blue" if float(r["cover3"]) >= 0.97 and 0.8 <= float(r["ratio"]) <= 1.25 else "tab:red"
              for r in mc]
    a1.bar(range(len(mc)), ratio, color=colors)
    a1.axhspan(0.8, 1.25, color="tab:green", alpha=0.15, label="accepted ratio [0.8, 1.25]")
    a1.axhline(1.0, color="k", lw=0.8)
    a1.set_xticks(range(len(mc)))
    a1.set_xticklabels(names, rotation=90, fontsize=7)
    a1.set_xlim(-0.6, len(mc) - 0.4)
    a1.set_ylabel("rms error / mean sigma")
    a1.set_title("Monte Carlo, %s runs: error vs. reported sigma (red: outside band or cover3 < 0.97)"
                 % summary["runs"])
    a1.legend(loc="upper right", fontsize=8)

    seeds = [int(r["seed"]) for r in nees]
    values = [float(r["nees"]) for r in nees]
    dims = [int(r["dim"]) for r in nees]
    a2.plot(seeds, values, "o", label="NEES per run")
    a2.plot(seeds, dims, "k--", lw=0.8, label="dimension (expected NEES)")
    mean, lo, hi = float(summary["mean_nees"]), float(summary["lower_95"]), float(summary["upper_95"])
    a2.axhline(mean, color="tab:orange", label="mean NEES %.2f" % mean)
    a2.axhspan(lo, hi, color="tab:orange", alpha=0.2, label="95 %% interval of the mean [%.2f, %.2f]" % (lo, hi))
    a2.set_xlabel("seed")
    a2.set_ylabel("NEES (1)")
    a2.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(d, "montecarlo.png"), dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main())
