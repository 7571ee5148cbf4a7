"""Thesis 4.2 on the reconstructed 7-DOF robot: the dance, the two pushes and
the strong push, each pushed run also under nominal control and under the
thesis's fall rule alone, with figs 4.19-4.25 and 3D replays."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_ivc.experiments import declarations
from drake_ivc.experiments.experiment import Experiment, RunSummary
from drake_ivc.report.claims import Claim
from drake_ivc.report.figures import draw_sole, plot_zmp_path, plt, save
from drake_ivc.simulation import corrective_episode_starts, simulate

# Fall only by the thesis's rules (the foot may need to pull on the ground).
THESIS_FALL_RULE = {"robot.stop_on_foot_unloaded": False}
PUSHED = ("seven_dof_two_pushes", "seven_dof_strong_push")


@dataclass
class ThesisRuleRun:
    summary: RunSummary
    foot_unloaded_s: float | None  # when the foot would have unloaded (D(u) <= 0)


@dataclass
class PushedRun:
    """What a pushed scenario adds to its invariance-controlled run."""

    nominal: RunSummary
    thesis_rule: ThesisRuleRun
    invariance_foot_unloaded_s: float | None
    corrective_episode_starts_s: list[float]


@dataclass
class SevenDofRuns:
    runs: dict[str, RunSummary]  # by scenario (declarations.SEVEN_DOF), invariance control
    dance_min_margin_m: float  # the dance's nominal ZMP, nearest the sole's edge
    pushed: dict[str, PushedRun]  # by scenario (PUSHED)


def compute() -> tuple[SevenDofRuns, dict]:
    runs = {name: simulate(variant.build()) for name, variant in declarations.SEVEN_DOF.items()}
    pushed = {}
    for name in PUSHED:
        variant = declarations.SEVEN_DOF[name]
        nominal = simulate(variant.build({"controller.mode": "nominal"}))
        thesis = simulate(variant.build(THESIS_FALL_RULE))
        logs = runs[name].logs
        pushed[name] = PushedRun(
            nominal=RunSummary.of(nominal.summary),
            thesis_rule=ThesisRuleRun(
                RunSummary.of(thesis.summary), thesis.details["foot_unloaded_s"]
            ),
            invariance_foot_unloaded_s=runs[name].details["foot_unloaded_s"],
            corrective_episode_starts_s=[
                float(logs["t"][k]) for k in corrective_episode_starts(logs)
            ],
        )
    result = SevenDofRuns(
        runs={name: RunSummary.of(r.summary) for name, r in runs.items()},
        dance_min_margin_m=float(-np.max(runs["seven_dof_dance"].logs["max_h_nominal"])),
        pushed=pushed,
    )
    return result, runs


def _dance_and_pushes(r: SevenDofRuns) -> list[Claim]:
    dance, two = r.runs["seven_dof_dance"], r.runs["seven_dof_two_pushes"]
    e2 = r.pushed["seven_dof_two_pushes"]
    margin = r.dance_min_margin_m
    survived = (
        two.outcome == "balanced"
        and len(e2.corrective_episode_starts_s) >= 2
        and two.final_tracking_error_deg < 1.0
    )
    return [
        Claim(
            "4.2",
            "Dance on one foot: the nominal ZMP stays inside the sole, along an arc.",
            {"smallest margin (mm)": 1000 * margin, "corrective_steps": dance.corrective_steps},
            ["fig/fig_4_19_dance_zmp.png", "replay_seven_dof_dance.html"],
            "reproduced" if margin > 0 else "differs",
            "the reconstructed model was chosen for this (sdf/README.md): not independent",
        ),
        Claim(
            "4.2",
            "Two pushes (2.6 N·s along x at 1 s, 2.3 N·s along y at 3 s) under invariance "
            "control: the ZMP reaches the boundary twice, is held there, and the tracking "
            "errors die out.",
            {
                "outcome": two.outcome,
                "fall_reason": two.fall_reason,
                "fall_time_s": two.fall_time_s,
                "corrective episodes start at (s)": e2.corrective_episode_starts_s,
                "final_tracking_error_deg": two.final_tracking_error_deg,
                "max_zmp_violation_m": two.max_zmp_violation_m,
                "thesis fall rule only: outcome": e2.thesis_rule.summary.outcome,
                "thesis fall rule only: fall_reason": e2.thesis_rule.summary.fall_reason,
                "thesis fall rule only: fall_time_s": e2.thesis_rule.summary.fall_time_s,
                "foot would unload at (s)": e2.thesis_rule.foot_unloaded_s,
            },
            [
                "fig/fig_4_2x_two_pushes_zmp.png",
                "fig/fig_4_2x_two_pushes_errors.png",
                "replay_seven_dof_two_pushes.html",
            ],
            "reproduced" if survived else "differs",
            "outcomes were a secondary criterion of the model choice (sdf/README.md)",
        ),
    ]


def _nominal_and_collapse(r: SevenDofRuns) -> list[Claim]:
    strong = r.runs["seven_dof_strong_push"]
    nominal = r.pushed["seven_dof_two_pushes"].nominal
    thesis_strong = r.pushed["seven_dof_strong_push"].thesis_rule
    collapse = (
        strong.outcome == "fell"
        and not strong.zmp_left_sole
        and thesis_strong.summary.fall_reason == "link_below_ground"
    )
    return [
        Claim(
            "4.2",
            "Under the same pushes the nominal controller alone lets the ZMP leave the sole.",
            {
                "nominal zmp_left_sole": nominal.zmp_left_sole,
                "nominal first_zmp_exit_s": nominal.first_zmp_exit_s,
                "nominal max_zmp_violation_m": nominal.max_zmp_violation_m,
            },
            [],
            "reproduced" if nominal.zmp_left_sole else "differs",
        ),
        Claim(
            "4.2",
            "One 3.0 N·s push along x at 1 s: the robot collapses (a link reaches the ground, "
            "about 1.7 s after the push) although the ZMP never leaves the sole.",
            {
                "outcome": strong.outcome,
                "fall_reason": strong.fall_reason,
                "fall_time_s": strong.fall_time_s,
                "zmp_left_sole": strong.zmp_left_sole,
                "thesis fall rule only: fall_reason": thesis_strong.summary.fall_reason,
                "thesis fall rule only: fall_time_s": thesis_strong.summary.fall_time_s,
                "foot would unload at (s)": thesis_strong.foot_unloaded_s,
            },
            [
                "fig/fig_4_2x_collapse_3d.png",
                "fig/fig_4_2x_strong_push_zmp.png",
                "fig/fig_4_2x_strong_push_errors.png",
                "replay_seven_dof_strong_push.html",
            ],
            "reproduced" if collapse else "differs",
        ),
    ]


def claims(r: SevenDofRuns, needed) -> list[Claim]:
    return [*_dance_and_pushes(r), *_nominal_and_collapse(r)]


def figures(r: SevenDofRuns, runs: dict, folder) -> None:
    """Thesis figs 4.19-4.25 (``drake-ivc figures seven_dof`` too), and a
    replay of each run beside the folder."""
    from drake_ivc.report.replay import write_replay

    folder = Path(folder)
    _dance_figure(runs["seven_dof_dance"], folder)
    for tag in ("two_pushes", "strong_push"):
        _push_figures(tag, runs[f"seven_dof_{tag}"], folder)
    _collapse_figure(runs["seven_dof_strong_push"], folder)
    for name, result in runs.items():
        write_replay(result, folder.parent / f"replay_{name}.html")


def _dance_figure(dance, folder):
    margin_m = float(-np.max(dance.logs["max_h_nominal"]))
    fig, ax = plt.subplots(figsize=(6, 3.5))
    draw_sole(ax, dance.balance.sole)
    ax.plot(*dance.logs["zmp_nominal"].T, lw=1.0, label="nominal ZMP (dance)")
    ax.set_title(f"Dance: ZMP on the sole (min margin {1000 * margin_m:.1f} mm)")
    ax.legend(fontsize=7)
    save(fig, folder / "fig_4_19_dance_zmp.png")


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
    save(fig, folder / f"fig_4_2x_{tag}_zmp.png")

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
    save(fig, folder / f"fig_4_2x_{tag}_errors.png")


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
            ax, strong.balance.plant, strong.logs["q"][k], colour=colour, label=f"t = {t[k]:.2f} s"
        )
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_zlim(-0.1, 1.5)
    ax.set_xlim(-0.6, 0.8)
    ax.set_ylim(-0.7, 0.7)
    ax.legend(fontsize=7)
    ax.set_title("strong push: the collapse")
    save(fig, folder / "fig_4_2x_collapse_3d.png")


def _stick_figure(ax, plant, q, *, colour, label=None):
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


EXPERIMENT = Experiment(
    name="seven_dof_runs",
    scenarios=tuple(declarations.SEVEN_DOF),
    settings=lambda preset, needed: {},
    compute=compute,
    result=SevenDofRuns,
    claims=claims,
    figures=figures,
)
