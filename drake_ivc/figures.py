"""Figures: per run, and the thesis's section 4.1 set (``figures two_dof``)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from drake_ivc.io import save_figure, write_json  # noqa: E402
from drake_ivc.scenario import load_scenario  # noqa: E402
from drake_ivc.simulation import simulate  # noqa: E402

MODE_COLOURS = {0: "tab:blue", 1: "tab:green", 2: "tab:red"}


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
    corrective = logs["mode"] != 0
    ax.plot(*logs["zmp_applied"][corrective].T, ".", color="tab:red", ms=2, label="corrective")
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
    axes[2].set_yticks([0, 1, 2], ["nominal", "line", "point"])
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


def two_dof_figures(folder, *, falling_start_deg=None) -> dict:
    """Thesis section 4.1's figures; returns the numbers they show."""
    folder = Path(folder)
    numbers = {}
    options = {
        "nominal": ["controller.mode=nominal"],
        "least_norm": ["controller.solution=least_norm"],
        "least_deviation": ["controller.solution=least_deviation"],
        "weighted": ["controller.solution=weighted"],
    }
    results = {
        name: simulate(load_scenario("two_dof_sine", sets)) for name, sets in options.items()
    }
    for name, r in results.items():
        zmp_step = np.linalg.norm(np.diff(r.logs["zmp_applied"], axis=0), axis=1)
        numbers[f"sine_{name}"] = {**r.summary, "max_zmp_step_m": float(zmp_step.max())}

    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True, sharey=True)
    for ax, (name, r) in zip(axes.ravel(), results.items(), strict=True):
        plot_zmp_path(ax, r, title=name, show_nominal=name != "nominal")
    fig.suptitle("Sine task (4.1.1): ZMP path on the sole")
    save_figure(fig, folder / "fig_4_1_zmp_paths.png")
    plt.close(fig)

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for name, r in results.items():
        plot_zmp_time(axes, r, label=name)
    axes[0].legend(fontsize=7)
    fig.suptitle("Sine task: ZMP against time")
    save_figure(fig, folder / "fig_4_1_zmp_time.png")
    plt.close(fig)

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for name in ("least_norm", "least_deviation", "weighted"):
        r = results[name]
        plot_series(axes, r.logs["t"], r.logs["tau"], label=name, unit="(N·m)", name="τ")
    axes[0].legend(fontsize=7)
    fig.suptitle("Sine task: torques (option 1 jumps; 2 and 3 continuous)")
    save_figure(fig, folder / "fig_4_1_torques_options.png")
    plt.close(fig)

    weightings = {
        "W=diag(1,1)": [1.0, 1.0],
        "W=diag(1,10)": [1.0, 10.0],
        "W=diag(10,1)": [10.0, 1.0],
    }
    weighted = {}
    for label, w in weightings.items():
        weighted[label] = simulate(load_scenario("two_dof_sine", [f"controller.weights={w}"]))
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for label, r in weighted.items():
        plot_series(axes, r.logs["t"], r.logs["tau"], label=label, unit="(N·m)", name="τ")
        deviation = np.abs(r.logs["u"] - r.logs["u_nom"]).max(axis=0)
        numbers[f"weights_{label}"] = {
            "max_abs_u_minus_u_nom": deviation.tolist(),
            **r.summary,
        }
    axes[0].legend(fontsize=7)
    fig.suptitle("Weighted option: raising w22 against w11 moves the correction to joint 2")
    save_figure(fig, folder / "fig_4_1_torques_weights.png")
    plt.close(fig)

    falling = falling_start_deg if falling_start_deg is not None else 12.0
    upright = {
        "recovering (8°, 8°)": simulate(load_scenario("two_dof_upright")),
        f"falling ({falling}°, {falling}°)": simulate(
            load_scenario("two_dof_upright", [f"initial_q_deg=[{falling}, {falling}]"])
        ),
    }
    fig, axes = plt.subplots(2, 2, figsize=(10, 5), sharex="col")
    for col, (label, r) in enumerate(upright.items()):
        plot_series(axes[:, col], r.logs["t"], np.degrees(r.logs["q"]), unit="(deg)", name="q")
        axes[0, col].set_title(label)
        numbers[f"upright_{label}"] = r.summary
    fig.suptitle("Upright task (4.1.2): joint angles")
    save_figure(fig, folder / "fig_4_1_upright_joints.png")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 3.5))
    plot_zmp_path(ax, list(upright.values())[1], title=list(upright)[1])
    save_figure(fig, folder / "fig_4_1_upright_falling_zmp.png")
    plt.close(fig)
    write_json(folder / "numbers.json", numbers)
    return numbers
