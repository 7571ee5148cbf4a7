"""Plot a log: the applied ZMP's path over the sole polygon and the ZMP against
time, as a PNG. Runs a scenario, or loads the logs.npz written by
``scripts/example_run.py --output DIR`` or ``drake-ivc run --output DIR``.

    .venv/bin/python scripts/example_plot.py [--logs DIR/logs.npz] --output zmp.png
"""

import argparse
import sys
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from drake_ivc.scenario import THESIS_SOLE_POLYGON, load_scenario, vary
from drake_ivc.simulation import simulate

matplotlib.use("Agg")  # files only, no window


def plot(t, zmp, vertices):
    """ZMP path on the sole (left), ZMP x and y against t (right)."""
    fig, (path_ax, time_ax) = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
    closed = np.vstack([vertices, vertices[:1]])
    path_ax.fill(closed[:, 0], closed[:, 1], color="0.9", label="sole")
    path_ax.plot(zmp[:, 0], zmp[:, 1], lw=1.0, label="applied ZMP")
    path_ax.set(aspect="equal", xlabel="x (m)", ylabel="y (m)")
    time_ax.plot(t, zmp[:, 0], label="x")
    time_ax.plot(t, zmp[:, 1], label="y")
    time_ax.set(xlabel="t (s)", ylabel="ZMP (m)")
    for ax in (path_ax, time_ax):
        ax.legend()
    return fig


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--logs", type=Path, help="a logs.npz or its folder (default: run)")
    parser.add_argument("--scenario", default="two_dof_sine", help="the scenario to run")
    parser.add_argument("--duration", type=float, default=2.0, help="simulated time, s")
    parser.add_argument("--output", type=Path, default=Path("zmp.png"), help="the PNG")
    args = parser.parse_args(argv)

    if args.logs is not None:
        path = args.logs / "logs.npz" if args.logs.is_dir() else args.logs
        with np.load(path) as logs:
            t, zmp = logs["t"], logs["zmp_applied"]
        vertices = np.array(THESIS_SOLE_POLYGON)
    else:
        result = simulate(vary(load_scenario(args.scenario), {"duration_s": args.duration}))
        t, zmp = result.logs["t"], result.logs["zmp_applied"]
        vertices = result.balance.sole.vertices
    fig = plot(t, zmp, vertices)
    fig.savefig(args.output, dpi=100)
    plt.close(fig)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
