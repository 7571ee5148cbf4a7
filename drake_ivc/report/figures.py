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


# Section 4.2: the 7-DOF robot -------------------------------------------------


def _stick_figure(ax, plant, sole, q, *, colour, label=None):
    from drake_ivc.report.replay import robot_sketch

    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    first = True
    for body, masses, rods in robot_sketch(plant):
        X_WB = plant.EvalBodyPoseInWorld(context, body)
        for a, b in rods:
            pa, pb = X_WB @ a, X_WB @ b
            ax.plot(
                *np.column_stack([pa, pb]), color=colour, lw=1.5, label=label if first else None
            )
            first = False
        for p, _ in masses:
            ax.scatter(*(X_WB @ p), color=colour, s=12)


def _draw_ground_3d(ax, sole, half=0.5):
    closed = np.vstack([sole.vertices, sole.vertices[:1]])
    ax.plot(closed[:, 0], closed[:, 1], 0 * closed[:, 0], color="g", lw=1.5)
    xx, yy = np.meshgrid([-half, half], [-half, half])
    ax.plot_surface(xx, yy, 0 * xx, color="0.85", alpha=0.3)


def seven_dof_figures(folder, *, results=None) -> dict:
    """Thesis figs 4.19-4.25 for the reconstructed 7-DOF robot."""
    folder = Path(folder)
    if results is None:
        results = {
            name: simulate(load_scenario(name))
            for name in ("seven_dof_dance", "seven_dof_two_pushes", "seven_dof_strong_push")
        }
    dance, pushes, strong = (
        results["seven_dof_dance"],
        results["seven_dof_two_pushes"],
        results["seven_dof_strong_push"],
    )
    numbers = {name: r.summary for name, r in results.items()}
    numbers["dance_min_margin_m"] = float(-np.max(dance.logs["max_h_nominal"]))

    fig, ax = plt.subplots(figsize=(6, 3.5))
    draw_sole(ax, dance.balance.sole)
    ax.plot(*dance.logs["zmp_nominal"].T, lw=1.0, label="nominal ZMP (dance)")
    ax.set_title(
        f"Dance: ZMP on the sole (min margin {1000 * numbers['dance_min_margin_m']:.1f} mm)"
    )
    ax.legend(fontsize=7)
    save_figure(fig, folder / "fig_4_19_dance_zmp.png")
    plt.close(fig)

    for tag, r in (("two_pushes", pushes), ("strong_push", strong)):
        logs = r.logs
        fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
        plot_zmp_path(axes[0], r, title=f"{tag}: ZMP path")
        axes[1].plot(logs["t"], 1000 * logs["max_h_applied"], lw=1.0, label="applied")
        axes[1].plot(
            logs["t"], 1000 * logs["max_h_nominal"], lw=0.8, ls="--", color="0.5", label="nominal"
        )
        axes[1].axhline(0.0, color="k", lw=0.8)
        for push in r.scenario.pushes:
            axes[1].axvline(push.time_s, color="tab:orange", lw=0.8)
        axes[1].set_ylim(-60, 30)
        axes[1].set_xlabel("t (s)")
        axes[1].set_ylabel("max_i h_i (mm; 0 = on the edge)")
        axes[1].legend(fontsize=7)
        save_figure(fig, folder / f"fig_4_2x_{tag}_zmp.png")
        plt.close(fig)

        fig, ax = plt.subplots(figsize=(8, 3.5))
        error = np.degrees(logs["q_des"] - logs["q"])
        for k in range(error.shape[1]):
            ax.plot(logs["t"], error[:, k], lw=0.9, label=f"q{k + 1}")
        for push in r.scenario.pushes:
            ax.axvline(push.time_s, color="tab:orange", lw=0.8)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("q_des − q (deg)")
        ax.legend(fontsize=7, ncol=7)
        ax.set_title(f"{tag}: tracking errors")
        save_figure(fig, folder / f"fig_4_2x_{tag}_errors.png")
        plt.close(fig)

    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    _draw_ground_3d(ax, strong.balance.sole)
    t = strong.logs["t"]
    end = t[-1]
    instants = np.linspace(0.9, end, 5) if end > 0.9 else [end]
    colours = plt.cm.viridis(np.linspace(0, 1, len(instants)))
    for time_s, colour in zip(instants, colours, strict=True):
        k = min(int(np.searchsorted(t, time_s)), len(t) - 1)
        _stick_figure(
            ax,
            strong.balance.plant,
            strong.balance.sole,
            strong.logs["q"][k],
            colour=colour,
            label=f"t = {t[k]:.2f} s",
        )
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_zlim(-0.1, 1.5)
    ax.set_xlim(-0.6, 0.8)
    ax.set_ylim(-0.7, 0.7)
    ax.legend(fontsize=7)
    ax.set_title("strong push: the collapse")
    save_figure(fig, folder / "fig_4_2x_collapse_3d.png")
    plt.close(fig)
    write_json(folder / "numbers_seven_dof.json", numbers)
    return numbers
