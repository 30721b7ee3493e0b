#!/usr/bin/python3
"""Fig. 3 of the paper: raw and calibrated sensor samples against the unit sphere.

usage: /usr/bin/python3 scripts/plot_calibration.py POINTS.csv OUT.png
POINTS.csv is written by `pmcsim calibrate --plot OUT.png` (raw points scaled by the fitted
ellipsoid's mean radius, so both panels share the unit sphere's scale).
"""
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def main(points_csv, out_png):
    data = np.genfromtxt(points_csv, delimiter=",", names=True, dtype=None, encoding="utf-8")
    sensors = sorted(set(data["sensor"]))
    fig = plt.figure(figsize=(5 * len(sensors), 5))
    u, v = np.mgrid[0:2 * np.pi:40j, 0:np.pi:20j]
    sphere = (np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v))
    for k, name in enumerate(sensors):
        d = data[data["sensor"] == name]
        ax = fig.add_subplot(1, len(sensors), k + 1, projection="3d")
        ax.plot_wireframe(*sphere, color="0.8", linewidth=0.4)
        ax.scatter(d["raw_x"], d["raw_y"], d["raw_z"], s=2, c="tab:red", label="raw (scaled)")
        ax.scatter(d["cal_x"], d["cal_y"], d["cal_z"], s=2, c="tab:blue", label="calibrated")
        ax.set_title(name)
        ax.set_box_aspect((1, 1, 1))
        ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
