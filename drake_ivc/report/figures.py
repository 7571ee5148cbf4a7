"""Figures: per run, and the thesis's section 4.1 set (``figures two_dof``)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from drake_ivc.io import save_figure  # noqa: E402
from drake_ivc.systems.switch import MODE_LINE, MODE_NOMINAL, MODE_POINT  # noqa: E402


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


def two_dof_figures(results: dict, folder) -> list[Path]:
    """Thesis section 4.1's figures, from experiments.chapter4.two_dof_runs."""
    folder = Path(folder)
    written = []
    options = {name[len("sine_") :]: r for name, r in results.items() if name.startswith("sine_")}
    weighted = {
        name[len("weights_") :]: r for name, r in results.items() if name.startswith("weights_")
    }
    upright = {
        name[len("upright_") :]: r for name, r in results.items() if name.startswith("upright_")
    }
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True, sharey=True)
    for ax, (name, r) in zip(axes.ravel(), options.items(), strict=True):
        plot_zmp_path(ax, r, title=name, show_nominal=name != "nominal")
    fig.suptitle("Sine task (4.1.1): ZMP path on the sole")
    save_figure(fig, folder / "fig_4_1_zmp_paths.png")
    plt.close(fig)

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for name, r in options.items():
        plot_zmp_time(axes, r, label=name)
    axes[0].legend(fontsize=7)
    fig.suptitle("Sine task: ZMP against time")
    save_figure(fig, folder / "fig_4_1_zmp_time.png")
    plt.close(fig)

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for name in ("least_norm", "least_deviation", "weighted"):
        r = options[name]
        plot_series(axes, r.logs["t"], r.logs["tau"], label=name, unit="(N·m)", name="τ")
    axes[0].legend(fontsize=7)
    fig.suptitle("Sine task: torques (option 1 jumps; 2 and 3 continuous)")
    save_figure(fig, folder / "fig_4_1_torques_options.png")
    plt.close(fig)

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for label, r in weighted.items():
        plot_series(axes, r.logs["t"], r.logs["tau"], label=label, unit="(N·m)", name="τ")
    axes[0].legend(fontsize=7)
    fig.suptitle("Weighted option: raising w22 against w11 moves the correction to joint 2")
    save_figure(fig, folder / "fig_4_1_torques_weights.png")
    plt.close(fig)

    fig, axes = plt.subplots(2, 2, figsize=(10, 5), sharex="col")
    for col, (label, r) in enumerate(upright.items()):
        plot_series(axes[:, col], r.logs["t"], np.degrees(r.logs["q"]), unit="(deg)", name="q")
        axes[0, col].set_title(label)
    fig.suptitle("Upright task (4.1.2): joint angles")
    save_figure(fig, folder / "fig_4_1_upright_joints.png")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 3.5))
    plot_zmp_path(ax, list(upright.values())[1], title=list(upright)[1])
    written.append(save_figure(fig, folder / "fig_4_1_upright_falling_zmp.png"))
    plt.close(fig)
    return written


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


def seven_dof_figures(results: dict, folder) -> None:
    """Thesis figs 4.19-4.25 for the reconstructed 7-DOF robot, from
    experiments.chapter4.seven_dof_runs (replays included)."""
    from drake_ivc.report.replay import write_replay

    folder = Path(folder)
    _dance_figure(results["seven_dof_dance"], folder)
    for tag in ("two_pushes", "strong_push"):
        _push_figures(tag, results[f"seven_dof_{tag}"], folder)
    _collapse_figure(results["seven_dof_strong_push"], folder)
    for name, result in results.items():
        write_replay(result, folder.parent / f"replay_{name}.html")


def _dance_figure(dance, folder):
    margin_m = float(-np.max(dance.logs["max_h_nominal"]))
    fig, ax = plt.subplots(figsize=(6, 3.5))
    draw_sole(ax, dance.balance.sole)
    ax.plot(*dance.logs["zmp_nominal"].T, lw=1.0, label="nominal ZMP (dance)")
    ax.set_title(f"Dance: ZMP on the sole (min margin {1000 * margin_m:.1f} mm)")
    ax.legend(fontsize=7)
    save_figure(fig, folder / "fig_4_19_dance_zmp.png")
    plt.close(fig)


def _push_figures(tag, r, folder):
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


def _collapse_figure(strong, folder):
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


# Sweeps ------------------------------------------------------------------------

_BASIN_COLOURS = {"nominal_ok": "tab:blue", "corrected_ok": "tab:green", "fell": "tab:red"}


def basin_figure(basin: dict, path, *, title="Basin of balance (thesis fig. 4.17)"):
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    from drake_ivc.experiments.sweeps import BASIN_CLASSES

    q1, q2 = np.array(basin["q1_deg"]), np.array(basin["q2_deg"])
    index = np.array([[BASIN_CLASSES.index(c) for c in row] for row in basin["class"]])
    step = (q1[1] - q1[0]) if len(q1) > 1 else 1.0
    extent = [q1[0] - step / 2, q1[-1] + step / 2, q2[0] - step / 2, q2[-1] + step / 2]
    fig, ax = plt.subplots(figsize=(5.5, 5))
    cmap = ListedColormap([_BASIN_COLOURS[c] for c in BASIN_CLASSES])
    # class[i][j] is q1[i], q2[j]: put q1 on x, q2 on y.
    ax.imshow(index.T, origin="lower", extent=extent, cmap=cmap, vmin=-0.5, vmax=2.5)
    if len(q1) > 1:
        ax.contour(q1, q2, (index == 0).T.astype(float), levels=[0.5], colors="k", linewidths=1.2)
    ax.set_xlabel("q1(0) (deg)")
    ax.set_ylabel("q2(0) (deg)")
    ax.set_title(title, fontsize=10)
    ax.legend(
        handles=[Patch(color=_BASIN_COLOURS[c], label=c) for c in BASIN_CLASSES]
        + [Patch(facecolor="none", edgecolor="k", label="nominal-only basin")],
        loc="upper right",
        fontsize=7,
    )
    save_figure(fig, path)
    plt.close(fig)


def push_envelope_figure(envelope: dict, path):
    theta = np.radians(envelope["theta_deg"] + envelope["theta_deg"][:1])

    def closed(key):
        values = [np.nan if v is None else v for v in envelope[key]]
        return values + values[:1]

    fig = plt.figure(figsize=(5.5, 5.5))
    ax = fig.add_subplot(projection="polar")
    ax.plot(theta, closed("invariance_Ns"), "o-", label="survived, invariance control")
    ax.plot(theta, closed("nominal_zmp_inside_Ns"), "s-", label="ZMP inside, nominal control")
    ax.plot(theta, closed("lip_bound_Ns"), "k--", label="LIP ankle bound m·ω·d(θ)")
    ax.set_title("Push envelope at the torso (N·s); θ = 0 is +x", fontsize=10)
    ax.legend(loc="lower left", fontsize=7, bbox_to_anchor=(-0.1, -0.15))
    save_figure(fig, path)
    plt.close(fig)


def comparison_figure(result, path):
    from drake_ivc.experiments.registry import COMPARISON_MODES

    labels = list(result["runs"])
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    x = np.arange(len(labels))
    for k, controller in enumerate(COMPARISON_MODES):
        rows = [result["runs"][label][controller] for label in labels]
        axes[0].bar(
            x + 0.27 * (k - 1),
            [max(r["max_torque_jump_Nm"], 1e-4) for r in rows],
            0.27,
            label=controller,
        )
        axes[1].bar(
            x + 0.27 * (k - 1),
            [max(r["switches_per_s"], 1e-2) for r in rows],
            0.27,
            label=controller,
        )
    for ax, title in zip(axes, ("max torque jump (N·m)", "mode/edge switches per s"), strict=True):
        ax.set_yscale("log")
        ax.set_xticks(x, labels, rotation=20, fontsize=7)
        ax.set_title(title, fontsize=9)
    axes[0].legend(fontsize=7)
    save_figure(fig, path)
    plt.close(fig)


def g1_figures(results: dict, numbers: dict, folder) -> None:
    """The 'A real humanoid' section (experiments.humanoid.g1_humanoid): the
    dance's ZMP under each controller, the push envelope against the LIP
    bound, the forward push's torques against the URDF's limits, and a
    replay with G1's meshes."""
    from drake_ivc.report.replay import write_replay

    folder = Path(folder)
    _g1_dance_figure({m: results[m] for m in ("nominal", "invariance", "qp")}, folder)
    push_envelope_figure(numbers["envelope"], folder / "fig" / "fig_g1_push_envelope.png")
    _g1_torque_figure(results["push_forward"], folder / "fig" / "fig_g1_torque_limits.png")
    write_replay(results["push_forward"], folder / "replay_g1_push_forward.html")


def _g1_dance_figure(runs: dict, folder) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    draw_sole(axes[0], runs["nominal"].balance.sole)
    for mode, r in runs.items():
        axes[0].plot(*r.logs["zmp_applied"].T, lw=0.8, label=mode)
        axes[1].plot(r.logs["t"], 1000 * r.logs["max_h_applied"], lw=0.8, label=mode)
    axes[0].set_title("G1 one-leg dance: ZMP of the applied torque", fontsize=9)
    axes[0].legend(fontsize=7)
    axes[1].axhline(0.0, color="k", lw=0.8)
    axes[1].set_xlabel("t (s)")
    axes[1].set_ylabel("max_i h_i (mm; 0 = on the edge)")
    axes[1].legend(fontsize=7)
    save_figure(fig, folder / "fig" / "fig_g1_dance_zmp.png")
    plt.close(fig)


def _g1_torque_figure(r, path) -> None:
    """The joint whose command the limits cut most: commanded and applied
    torque against its limit, and the ZMP margin."""
    logs, tau_max = r.logs, r.balance.tau_max
    cut = np.abs(logs["tau"] - logs["tau_applied"]).max(axis=0)
    i = int(np.argmax(cut))
    plant = r.balance.plant
    (joint,) = [
        plant.get_joint(j).name()
        for j in plant.GetJointIndices()
        if plant.get_joint(j).num_velocities() == 1 and plant.get_joint(j).velocity_start() == i
    ]
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    axes[0].plot(logs["t"], logs["tau"][:, i], lw=0.8, label="commanded")
    axes[0].plot(logs["t"], logs["tau_applied"][:, i], lw=0.8, label="applied")
    if tau_max is not None and np.isfinite(tau_max[i]):
        for sign in (-1, 1):
            axes[0].axhline(sign * tau_max[i], color="k", ls="--", lw=0.8)
    axes[0].set_title(f"{r.scenario.name}: {joint} (N·m)", fontsize=9)
    axes[0].legend(fontsize=7)
    axes[1].plot(logs["t"], 1000 * logs["max_h_applied"], lw=0.8)
    axes[1].axhline(0.0, color="k", lw=0.8)
    axes[1].set_ylabel("max_i h_i (mm), applied torque")
    for ax in axes:
        ax.set_xlabel("t (s)")
    save_figure(fig, path)
    plt.close(fig)


def ground_figures(results: dict, numbers: dict, folder) -> None:
    """The 'On real ground' section (experiments.on_real_ground): the
    foot's tilt and the CoP against the predicted ZMP over time, the basin on
    the ground, and a replay of a nominal run that tips the foot."""
    from drake_ivc.report.replay import write_replay

    folder = Path(folder)
    _ground_tilt_figure(results, folder / "fig" / "fig_ground_tilt_cop.png")
    basin_figure(
        numbers["basin"]["ground"],
        folder / "fig" / "fig_ground_basin.png",
        title="Basin of balance on the ground (fell = tipped, unloaded, past 90°)",
    )
    write_replay(results["tipping"], folder / "replay_ground_tipping.html")


def _ground_tilt_figure(results: dict, path) -> None:
    from drake_ivc.systems.foot_sensor import FootReading

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    runs = {k: r for k, r in results.items() if k.startswith("sine_margin_")}
    for label, r in runs.items():
        foot = FootReading(r.logs["foot"].T)
        axes[0].plot(r.logs["t"], foot.tilt_deg, lw=0.8, label=label.replace("sine_", ""))
    axes[0].set_xlabel("t (s)")
    axes[0].set_ylabel("foot tilt (deg)")
    axes[0].set_title("two_dof_sine on the ground, Algorithm 2", fontsize=9)
    axes[0].legend(fontsize=7)
    r = runs["sine_margin_0mm"]
    foot = FootReading(r.logs["foot"].T)
    axes[1].plot(r.logs["t"], 1000 * r.logs["zmp_applied"][:, 0], lw=1.2, label="predicted ZMP x")
    axes[1].plot(r.logs["t"], 1000 * np.asarray(foot.cop_x), lw=0.8, ls="--", label="plant CoP x")
    axes[1].plot(r.logs["t"], 1000 * r.logs["zmp_applied"][:, 1], lw=1.2, label="predicted ZMP y")
    axes[1].plot(r.logs["t"], 1000 * np.asarray(foot.cop_y), lw=0.8, ls="--", label="plant CoP y")
    axes[1].set_xlabel("t (s)")
    axes[1].set_ylabel("mm")
    axes[1].set_title("CoP from ContactResults against the predicted ZMP (margin 0)", fontsize=9)
    axes[1].legend(fontsize=7)
    save_figure(fig, path)
    plt.close(fig)


# The limit of balance --------------------------------------------------------

_LIMIT_STYLE = {
    "nominal": ("tab:gray", "nominal"),
    "invariance": ("tab:blue", "Algorithm 2"),
    "capture": ("tab:green", "capture"),
    "qp": ("tab:purple", "qp"),
}


def limit_slices_figure(basin: dict, path) -> None:
    """Each slice: the cells each controller recovers (filled markers, one
    colour per mode, drawn smallest set last) and the kernel's boundary."""
    from matplotlib.lines import Line2D

    names = list(basin["slices"])
    fig, axes = plt.subplots(1, len(names), figsize=(5.2 * len(names), 4.8), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        entry = basin["slices"][name]
        a, b = (np.array(axis["values"]) for axis in entry["axes"])
        A, B = np.meshgrid(a, b, indexing="ij")
        kernel = np.array(entry["kernel"], dtype=float)
        ax.scatter(A, B, s=4, c="0.85")
        sizes = {"nominal": 60, "capture": 38, "invariance": 18, "qp": 10}
        # Largest markers first, so every set shows.
        order = sorted(entry["recovered"], key=lambda m: -sizes.get(m, 20))
        for mode in order:
            mask = np.array(entry["recovered"][mode], dtype=bool)
            colour, label = _LIMIT_STYLE.get(mode, ("k", mode))
            ax.scatter(A[mask], B[mask], s=sizes.get(mode, 20), c=colour, label=label, alpha=0.8)
        trajopt = np.array(entry["source"]) == "trajopt"
        ax.scatter(A[trajopt], B[trajopt], s=30, marker="x", c="k", label="optimizer only")
        missed = np.array(entry["source"]) == "controller"
        ax.scatter(A[missed], B[missed], s=30, marker="+", c="r", label="controllers only")
        if len(a) > 1 and kernel.any() and not kernel.all():
            ax.contour(A, B, kernel, levels=[0.5], colors="k", linewidths=1.4)
        (xa, ya) = entry["axes"]
        ax.set_xlabel(f"{xa['name']}(0) ({xa['unit']})")
        ax.set_ylabel(f"{ya['name']}(0) ({ya['unit']})")
        ax.set_title(f"{name}: kernel {basin['kernel_cells'][name]} cells", fontsize=10)
    handles, labels = axes[0][0].get_legend_handles_labels()
    handles.append(Line2D([], [], color="k", label="kernel boundary (inner approx.)"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    save_figure(fig, path)
    plt.close(fig)


def limit_push_figure(table: dict, path) -> None:
    """Largest push per direction: bounds, kernel, controllers (bars)."""
    rows = table["directions"]
    keys = ["lip_bound_Ns", "flywheel_bound_Ns", "kernel_Ns"] + [
        k for k in rows[0] if k.endswith("_Ns") and k not in _BOUND_KEYS
    ]

    def label(key):
        if key in _BOUND_LABELS:
            return _BOUND_LABELS[key]
        rest = key.endswith("_to_rest_Ns")
        mode = key[: -len("_to_rest_Ns" if rest else "_Ns")]
        name = _LIMIT_STYLE.get(mode, ("", mode))[1]
        return f"{name}, to rest" if rest else f"{name}, survived (scenario as it is)"

    fig, ax = plt.subplots(figsize=(1.6 + 1.9 * len(rows), 4.6))
    width = 0.8 / len(keys)
    x = np.arange(len(rows))
    for i, key in enumerate(keys):
        values = [np.nan if r.get(key) is None else r[key] for r in rows]
        mode = key.replace("_to_rest_Ns", "").replace("_Ns", "")
        colour = _LIMIT_STYLE.get(mode, ("0.3",))[0] if key not in _BOUND_LABELS else None
        hatch = "//" if key.endswith("_to_rest_Ns") else None
        offset = (i - (len(keys) - 1) / 2) * width
        colour = colour or _BOUND_COLOURS[key]
        ax.bar(x + offset, values, width, label=label(key), color=colour, hatch=hatch,
               edgecolor="k", linewidth=0.4)  # fmt: skip
    ax.set_xticks(x, [f"{r['angle_deg']:g}°" for r in rows])
    ax.set_ylabel("largest impulse (N·s)")
    ax.set_title(f"{table['scenario']}: largest push per direction", fontsize=10)
    ax.legend(fontsize=7, loc="upper right")
    save_figure(fig, path)
    plt.close(fig)


_BOUND_LABELS = {
    "lip_bound_Ns": "LIP ankle bound m·ω·d",
    "flywheel_bound_Ns": "LIP + flywheel bound",
    "kernel_Ns": "kernel (inner approx.)",
}
_BOUND_COLOURS = {"lip_bound_Ns": "0.85", "flywheel_bound_Ns": "0.65", "kernel_Ns": "0.1"}
_BOUND_KEYS = ("lip_bound_Ns", "flywheel_bound_Ns", "kernel_Ns", "upper_limit_Ns")


def limit_figures(numbers: dict, folder) -> None:
    """The report's "How close to the limit": the slices and a push table per model."""
    limit_slices_figure(numbers["basin"], Path(folder) / "fig_limit_slices.png")
    for model, table in numbers["pushes"].items():
        limit_push_figure(table, Path(folder) / f"fig_limit_push_{model}.png")
