"""Plotting that several figures share: the sole, a run's ZMP path and
series, a run's own figures (``run --output``), the basin map and the push
envelope (the sweeps' and the report's). Each experiment's module draws its
own figures with these."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (pyplot on Agg: figures import it from here)
import numpy as np  # noqa: E402

from drake_ivc.io import save_figure  # noqa: E402
from drake_ivc.systems.switch import MODE_LINE, MODE_NOMINAL, MODE_POINT  # noqa: E402


def save(fig, path) -> Path:
    """Writes the figure (atomically) and closes it."""
    written = save_figure(fig, path)
    plt.close(fig)
    return written


def draw_sole(ax, sole, *, ankle=(0.0, 0.0)):
    closed = np.vstack([sole.vertices, sole.vertices[:1]])
    ax.fill(closed[:, 0], closed[:, 1], color="0.92", zorder=0)
    ax.plot(closed[:, 0], closed[:, 1], color="0.3", lw=1.0)
    ax.plot(*ankle, marker="+", color="k", ms=12, mew=2, label="ankle")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def plot_zmp_path(ax, result, *, title="", show_nominal=True):
    logs = result.logs
    draw_sole(ax, result.balance.sole)
    if show_nominal:
        ax.plot(*logs["zmp_nominal"].T, color="0.6", lw=0.8, ls="--", label="nominal ZMP")
    ax.plot(*logs["zmp_applied"].T, color="tab:blue", lw=1.0, label="applied ZMP")
    corrective = logs["mode"] != MODE_NOMINAL
    ax.plot(*logs["zmp_applied"][corrective].T, ".", color="tab:red", ms=2, label="corrective")
    # Frame the sole: a nominal ZMP far outside would shrink it to a dot.
    v = result.balance.sole.vertices
    ax.set_xlim(v[:, 0].min() - 0.05, v[:, 0].max() + 0.05)
    ax.set_ylim(v[:, 1].min() - 0.04, v[:, 1].max() + 0.04)
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=7)


def plot_zmp_time(axes, result, *, label=""):
    logs = result.logs
    for k, ax in enumerate(axes):
        ax.plot(logs["t"], logs["zmp_applied"][:, k], lw=1.0, label=label or "applied")
        ax.set_ylabel(f"ZMP {'xy'[k]} (m)")
    axes[-1].set_xlabel("t (s)")


def plot_series(axes, t, values, *, label="", unit="", name=""):
    for k, ax in enumerate(axes):
        ax.plot(t, values[:, k], lw=1.0, label=label)
        ax.set_ylabel(f"{name}{k + 1} {unit}")
    axes[-1].set_xlabel("t (s)")


def run_figures(result, folder) -> list[Path]:
    """The figures written by ``run --output``."""
    folder = Path(folder)
    logs = result.logs
    nv = logs["q"].shape[1]
    written = []
    fig, ax = plt.subplots(figsize=(6, 3.5))
    plot_zmp_path(ax, result, title=result.summary["scenario"])
    written.append(save_figure(fig, folder / "zmp_path.png"))
    plt.close(fig)

    fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    plot_zmp_time(axes[:2], result)
    for k in range(2):
        axes[k].plot(logs["t"], logs["zmp_nominal"][:, k], color="0.6", ls="--", lw=0.8)
    axes[2].plot(logs["t"], logs["mode"], drawstyle="steps-post")
    axes[2].set_ylabel("mode")
    axes[2].set_yticks([MODE_NOMINAL, MODE_LINE, MODE_POINT], ["nominal", "line", "point"])
    axes[2].set_xlabel("t (s)")
    written.append(save_figure(fig, folder / "zmp_time.png"))
    plt.close(fig)

    fig, axes = plt.subplots(nv, 2, figsize=(9, 1.8 * nv + 1), sharex=True, squeeze=False)
    plot_series(axes[:, 0], logs["t"], np.degrees(logs["q"]), label="q", unit="(deg)", name="q")
    plot_series(axes[:, 0], logs["t"], np.degrees(logs["q_des"]), label="q_des", name="q")
    axes[0, 0].legend(fontsize=7)
    plot_series(axes[:, 1], logs["t"], logs["tau"], unit="(N·m)", name="τ")
    written.append(save_figure(fig, folder / "joints_torques.png"))
    plt.close(fig)
    return written


# Sweeps ------------------------------------------------------------------------

# The basin's classes (experiments.sweeps.BASIN_CLASSES), in order, and their colours.
BASIN_COLOURS = {"nominal_ok": "tab:blue", "corrected_ok": "tab:green", "fell": "tab:red"}


def basin_figure(q1_deg, q2_deg, classes, path, *, title="Basin of balance (thesis fig. 4.17)"):
    """The basin map: ``classes[i][j]`` is the class of the start (q1_deg[i], q2_deg[j])."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    names = tuple(BASIN_COLOURS)
    q1, q2 = np.array(q1_deg), np.array(q2_deg)
    index = np.array([[names.index(c) for c in row] for row in classes])
    step = (q1[1] - q1[0]) if len(q1) > 1 else 1.0
    extent = [q1[0] - step / 2, q1[-1] + step / 2, q2[0] - step / 2, q2[-1] + step / 2]
    fig, ax = plt.subplots(figsize=(5.5, 5))
    cmap = ListedColormap([BASIN_COLOURS[c] for c in names])
    # class[i][j] is q1[i], q2[j]: put q1 on x, q2 on y.
    ax.imshow(index.T, origin="lower", extent=extent, cmap=cmap, vmin=-0.5, vmax=2.5)
    if len(q1) > 1:
        ax.contour(q1, q2, (index == 0).T.astype(float), levels=[0.5], colors="k", linewidths=1.2)
    ax.set_xlabel("q1(0) (deg)")
    ax.set_ylabel("q2(0) (deg)")
    ax.set_title(title, fontsize=10)
    ax.legend(
        handles=[Patch(color=BASIN_COLOURS[c], label=c) for c in names]
        + [Patch(facecolor="none", edgecolor="k", label="nominal-only basin")],
        loc="upper right",
        fontsize=7,
    )
    save_figure(fig, path)
    plt.close(fig)


def push_envelope_figure(theta_deg, invariance_Ns, nominal_zmp_inside_Ns, lip_bound_Ns, path):
    """The push envelope (experiments.sweeps.push_envelope), polar: per
    direction θ (deg) the impulses survived and the LIP bound (N·s)."""
    theta = np.radians(list(theta_deg) + list(theta_deg[:1]))

    def closed(values):
        values = [np.nan if v is None else v for v in values]
        return values + values[:1]

    fig = plt.figure(figsize=(5.5, 5.5))
    ax = fig.add_subplot(projection="polar")
    ax.plot(theta, closed(invariance_Ns), "o-", label="survived, invariance control")
    ax.plot(theta, closed(nominal_zmp_inside_Ns), "s-", label="ZMP inside, nominal control")
    ax.plot(theta, closed(lip_bound_Ns), "k--", label="LIP ankle bound m·ω·d(θ)")
    ax.set_title("Push envelope at the torso (N·s); θ = 0 is +x", fontsize=10)
    ax.legend(loc="lower left", fontsize=7, bbox_to_anchor=(-0.1, -0.15))
    save_figure(fig, path)
    plt.close(fig)
