#!/usr/bin/python3
"""Line plots for pmcsim results, drawn with matplotlib from the CSVs the C++ code writes.

usage:
  plots.py scanlog LOG.csv OUT.png [--title T]      per-TR applied vs ideal orientation, error, age
  plots.py motion  LOG.csv OUT.png [--title T]      orientation (rotation vector, deg) and angular rate
  plots.py ablation ABLATION.csv OUT.png            sensor-vs-truth deviations per imperfection
Run with Debian's /usr/bin/python3 (numpy, matplotlib).
"""
import argparse
import csv
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_csv(path):
    rows = []
    with open(path, newline="") as f:
        lines = [ln for ln in f if not ln.startswith("#")]
    for r in csv.DictReader(lines):
        rows.append(r)
    if not rows:
        sys.exit(f"plots.py: {path}: no data rows")
    return rows


def rotvec_deg(q):
    """Rotation vector (deg) of unit quaternions q[:, (w,x,y,z)], sign chosen with w >= 0."""
    q = np.array(q, dtype=float)
    q[q[:, 0] < 0] *= -1
    w = np.clip(q[:, 0], -1, 1)
    ang = 2 * np.arccos(w)
    s = np.sqrt(np.maximum(1 - w * w, 1e-30))
    axis = q[:, 1:] / s[:, None]
    axis[ang < 1e-9] = 0
    return np.degrees(ang)[:, None] * axis


def col(rows, names):
    return np.array([[float(r[n]) for n in names] for r in rows])


def plot_scanlog(args):
    rows = read_csv(args.input)
    t = col(rows, ["t_echo_s"])[:, 0]
    ideal = rotvec_deg(col(rows, ["ideal_qw", "ideal_qx", "ideal_qy", "ideal_qz"]))
    applied = rotvec_deg(col(rows, ["applied_qw", "applied_qx", "applied_qy", "applied_qz"]))
    err = col(rows, ["err_deg"])[:, 0]
    age = col(rows, ["age_ms"])[:, 0]
    miss = np.array([int(r["miss"]) for r in rows])
    fig, ax = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True)
    for i, (lbl, c) in enumerate(zip("xyz", ["tab:red", "tab:green", "tab:blue"])):
        ax[0].plot(t, ideal[:, i], color=c, lw=2.2, alpha=0.35, label=f"true θ{lbl}")
        ax[0].plot(t, applied[:, i], color=c, lw=0.9, label=f"applied θ{lbl}")
    ax[0].set_ylabel("rotation vector (deg)")
    ax[0].legend(ncol=3, fontsize=8)
    ax[0].set_title(args.title or "Per-TR gradient-frame rotation")
    ax[1].plot(t, err, color="k", lw=0.8)
    if miss.any():
        ax[1].plot(t[miss > 0], err[miss > 0], "rx", ms=5, label=f"misses ({miss.sum()})")
        ax[1].legend(fontsize=8)
    ax[1].set_ylabel("orientation error (deg)")
    ax[2].plot(t, age, color="tab:purple", lw=0.6)
    ax[2].set_ylabel("estimate age (ms)")
    ax[2].set_xlabel("scan time (s)")
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.output, dpi=110)


def plot_motion(args):
    rows = read_csv(args.input)
    if "t_echo_s" in rows[0]:
        t = col(rows, ["t_echo_s"])[:, 0]
        q = col(rows, ["ideal_qw", "ideal_qx", "ideal_qy", "ideal_qz"])
    else:
        t = col(rows, ["t_s"])[:, 0]
        q = col(rows, ["qw", "qx", "qy", "qz"])
    rv = rotvec_deg(q)
    qn = q / np.linalg.norm(q, axis=1)[:, None]
    dots = np.abs(np.sum(qn[1:] * qn[:-1], axis=1)).clip(0, 1)
    dang = np.degrees(2 * np.arccos(dots))
    dt = np.diff(t)
    rate = np.where(dt > 0, dang / np.where(dt > 0, dt, 1), 0)
    fig, ax = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    for i, (lbl, c) in enumerate(zip("xyz", ["tab:red", "tab:green", "tab:blue"])):
        ax[0].plot(t, rv[:, i], color=c, lw=1, label=f"θ{lbl}")
    ax[0].set_ylabel("orientation (deg)")
    ax[0].legend(ncol=3, fontsize=8)
    ax[0].set_title(args.title or "Orientation and angular rate")
    ax[1].plot(t[1:], rate, color="k", lw=0.7)
    ax[1].set_ylabel("angular rate (deg/s)")
    ax[1].set_xlabel("scan time (s)")
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.output, dpi=110)


def plot_ablation(args):
    rows = read_csv(args.input)
    names = sorted({r["imperfection"] for r in rows}, key=lambda n: [r["imperfection"] for r in rows].index(n))
    ang = [np.mean([abs(float(r["angle_err_deg"])) for r in rows if r["imperfection"] == n]) for n in names]
    axs = [np.mean([float(r["axis_err_deg"]) for r in rows if r["imperfection"] == n]) for n in names]
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(9, 4.5))
    ax.bar(x - 0.2, ang, 0.4, label="|angle error| (deg)")
    ax.bar(x + 0.2, axs, 0.4, label="axis error (deg)")
    ax.set_xticks(x, names, rotation=30, ha="right")
    ax.set_ylabel("sensor vs truth, mean over Table I tests (deg)")
    ax.set_title("Ablation: one device imperfection at a time")
    ax.legend()
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.output, dpi=110)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("kind", choices=["scanlog", "motion", "ablation"])
    p.add_argument("input")
    p.add_argument("output")
    p.add_argument("--title")
    args = p.parse_args()
    {"scanlog": plot_scanlog, "motion": plot_motion, "ablation": plot_ablation}[args.kind](args)


if __name__ == "__main__":
    main()
