#!/usr/bin/python3
"""Plot of `rigcal crossval` output: DIR/crossval.png.

usage: crossval_plot.py DIR
Reads DIR/crossval.csv. halves (columns diff_over_sigma): the difference of the two halves' estimates in
combined sigmas per estimate, with the +-3 sigma band; bars red outside it. jackknife (column ratio): the
jackknife sigma over the reported sigma per estimate (log scale), with the factor-2 band; red outside it.
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    folder = sys.argv[1]
    with open(os.path.join(folder, "crossval.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        print("crossval_plot.py: crossval.csv has no rows", file=sys.stderr)
        return 1
    halves = "diff_over_sigma" in rows[0]
    names = [r["name"] for r in rows]
    fig, ax = plt.subplots(figsize=(max(8.0, 0.28 * len(rows)), 5.5))
    x = range(len(rows))
    if halves:
        y = [float(r["diff_over_sigma"]) for r in rows]
        bad = [abs(v) > 3.0 for v in y]
        ax.axhspan(-3.0, 3.0, color="tab:green", alpha=0.15, label="within 3 combined sigma")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_ylabel("(second half - first half) / sqrt(s1^2 + s2^2)")
        inside = sum(1 for b in bad if not b)
        ax.set_title("halves in time: %d of %d estimates within 3 combined sigma" % (inside, len(rows)))
    else:
        y = [float(r["ratio"]) for r in rows]
        bad = [not (0.5 <= v <= 2.0) for v in y]
        ax.axhspan(0.5, 2.0, color="tab:green", alpha=0.15, label="within a factor 2")
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_yscale("log")
        ax.set_ylabel("jackknife sigma / reported sigma")
        inside = sum(1 for b in bad if not b)
        ax.set_title("leave one station out: %d of %d ratios within a factor 2" % (inside, len(rows)))
    ax.bar(x, y, color=["tab:red" if b else "tab:blue" for b in bad])
    ax.set_xticks(list(x))
    ax.set_xticklabels(names, rotation=90, fontsize=7)
    ax.set_xlim(-0.6, len(rows) - 0.4)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    png = os.path.join(folder, "crossval.png")
    fig.savefig(png, dpi=110)
    print("crossval_plot.py: wrote %s" % png, file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
