"""Thesis 4.1.1 and 4.1.2's single runs on the 2-DOF robot: the sine task
under each solution option and weighting, and a recovering and a falling
upright start (just past the bisected limit), with the section's figures."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_ivc.experiments import declarations
from drake_ivc.experiments.experiment import Experiment, RunSummary
from drake_ivc.report.claims import Claim
from drake_ivc.report.figures import plot_series, plot_zmp_path, plot_zmp_time, plt, save
from drake_ivc.simulation import ZMP_EXIT_TOLERANCE_M, simulate


@dataclass
class SineRun:
    summary: RunSummary
    max_zmp_step_m: float  # the largest step of the applied ZMP


@dataclass
class WeightedRun:
    summary: RunSummary
    max_abs_u_minus_u_nom: list[float]  # per joint


@dataclass
class TwoDofRuns:
    sine: dict[str, SineRun]  # by solution option (declarations.SINE_OPTIONS)
    weights: dict[str, WeightedRun]  # by weighting (declarations.SINE_WEIGHTS)
    upright: dict[str, RunSummary]  # the recovering start, then the falling one


def compute(*, falling_start_deg: float) -> tuple[TwoDofRuns, dict]:
    runs: dict = {"sine": {}, "weights": {}, "upright": {}}
    sine = {}
    for name, variant in declarations.SINE_OPTIONS.items():
        r = runs["sine"][name] = simulate(variant.build())
        zmp_step = np.linalg.norm(np.diff(r.logs["zmp_applied"], axis=0), axis=1)
        sine[name] = SineRun(RunSummary.of(r.summary), max_zmp_step_m=float(zmp_step.max()))
    weights = {}
    for label, variant in declarations.SINE_WEIGHTS.items():
        r = runs["weights"][label] = simulate(variant.build())
        deviation = np.abs(r.logs["u"] - r.logs["u_nom"]).max(axis=0)
        weights[label] = WeightedRun(RunSummary.of(r.summary), deviation.tolist())
    a = falling_start_deg
    upright = {
        "recovering (8°, 8°)": declarations.UPRIGHT.build(),
        f"falling ({a}°, {a}°)": declarations.UPRIGHT.build({"initial_q_deg": [a, a]}),
    }
    for label, scenario in upright.items():
        runs["upright"][label] = simulate(scenario)
    summaries = {label: RunSummary.of(r.summary) for label, r in runs["upright"].items()}
    return TwoDofRuns(sine=sine, weights=weights, upright=summaries), runs


def _option_claims(r: TwoDofRuns) -> list[Claim]:
    fig = "fig/"
    nom, opt1 = r.sine["nominal"].summary, r.sine["least_norm"]
    opt2, opt3 = r.sine["least_deviation"].summary, r.sine["weighted"].summary
    claims = [
        Claim(
            "4.1.1",
            "Nominal control alone: the ZMP leaves the sole within the first second.",
            {
                "first_zmp_exit_s": nom.first_zmp_exit_s,
                "max_zmp_violation_m": nom.max_zmp_violation_m,
            },
            [fig + "fig_4_1_zmp_paths.png", fig + "fig_4_1_zmp_time.png"],
            "reproduced" if nom.zmp_left_sole and nom.first_zmp_exit_s < 1.0 else "differs",
        )
    ]
    continuous_jump = max(opt2.max_torque_jump_Nm, opt3.max_torque_jump_Nm)
    ok1 = (
        opt1.summary.max_zmp_violation_m <= ZMP_EXIT_TOLERANCE_M
        and opt1.summary.max_torque_jump_Nm > 5 * continuous_jump
    )
    claims.append(
        Claim(
            "4.1.1",
            "Option 1 (least norm) holds the ZMP on the boundary, but the ZMP and the torques "
            "jump.",
            {
                "max_zmp_violation_m": opt1.summary.max_zmp_violation_m,
                "max_torque_jump_Nm": opt1.summary.max_torque_jump_Nm,
                "max_zmp_step_m": opt1.max_zmp_step_m,
                "continuous_options_max_torque_jump_Nm": continuous_jump,
            },
            [fig + "fig_4_1_torques_options.png"],
            "reproduced" if ok1 else "differs",
            "torque jump compared with options 2/3, whose largest step change is the 1 ms "
            "sampling of a continuous torque",
        )
    )
    return claims


def _continuous_claim(r: TwoDofRuns) -> Claim:
    nom = r.sine["nominal"].summary
    opt2, opt3 = r.sine["least_deviation"], r.sine["weighted"]
    nominal_jump = nom.max_torque_jump_Nm
    ok23 = all(
        o.summary.max_zmp_violation_m <= ZMP_EXIT_TOLERANCE_M
        and o.summary.max_torque_jump_Nm <= 1.5 * nominal_jump
        for o in (opt2, opt3)
    )
    return Claim(
        "4.1.1",
        "Options 2 and 3 keep the ZMP on the sole with a continuous ZMP path and torques.",
        {
            "least_deviation_max_torque_jump_Nm": opt2.summary.max_torque_jump_Nm,
            "weighted_max_torque_jump_Nm": opt3.summary.max_torque_jump_Nm,
            "nominal_max_torque_jump_Nm": nominal_jump,
            "least_deviation_max_zmp_step_m": opt2.max_zmp_step_m,
            "weighted_max_zmp_step_m": opt3.max_zmp_step_m,
        },
        ["fig/fig_4_1_torques_options.png", "fig/fig_4_1_zmp_paths.png"],
        "reproduced" if ok23 else "differs",
        "a torque step no larger than 1.5x the nominal run's 1 ms sampling step counts "
        "as continuous",
    )


def _weights_claim(r: TwoDofRuns) -> Claim:
    opt2, opt3 = r.sine["least_deviation"].summary, r.sine["weighted"].summary
    w11 = r.weights["W=diag(1,1)"].max_abs_u_minus_u_nom
    w110 = r.weights["W=diag(1,10)"].max_abs_u_minus_u_nom
    ratio_equal, ratio_raised = w11[1] / w11[0], w110[1] / w110[0]
    return Claim(
        "4.1.1",
        "Option 3: raising w22 against w11 shifts the corrective effort from joint 1 to "
        "joint 2 (equal weights = option 2).",
        {
            "W=diag(1,1) max|u-u_nom| per joint": w11,
            "W=diag(1,10) max|u-u_nom| per joint": w110,
            "joint2/joint1 ratio, equal weights": ratio_equal,
            "joint2/joint1 ratio, w22=10": ratio_raised,
            "weighted equals least_deviation (torque jump)": opt3.max_torque_jump_Nm
            == opt2.max_torque_jump_Nm,
        },
        ["fig/fig_4_1_torques_weights.png"],
        "reproduced" if ratio_raised > 10 * ratio_equal else "differs",
    )


def claims(r: TwoDofRuns, needed) -> list[Claim]:
    return [*_option_claims(r), _continuous_claim(r), _weights_claim(r)]


def figures(r: TwoDofRuns, runs: dict, folder) -> None:
    """Thesis section 4.1's figures (``drake-ivc figures two_dof`` too)."""
    folder = Path(folder)
    options, upright = runs["sine"], runs["upright"]
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True, sharey=True)
    for ax, (name, run) in zip(axes.ravel(), options.items(), strict=True):
        plot_zmp_path(ax, run, title=name, show_nominal=name != "nominal")
    fig.suptitle("Sine task (4.1.1): ZMP path on the sole")
    save(fig, folder / "fig_4_1_zmp_paths.png")

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for name, run in options.items():
        plot_zmp_time(axes, run, label=name)
    axes[0].legend(fontsize=7)
    fig.suptitle("Sine task: ZMP against time")
    save(fig, folder / "fig_4_1_zmp_time.png")

    _torques(
        {name: options[name] for name in ("least_norm", "least_deviation", "weighted")},
        "Sine task: torques (option 1 jumps; 2 and 3 continuous)",
        folder / "fig_4_1_torques_options.png",
    )
    _torques(
        runs["weights"],
        "Weighted option: raising w22 against w11 moves the correction to joint 2",
        folder / "fig_4_1_torques_weights.png",
    )

    fig, axes = plt.subplots(2, 2, figsize=(10, 5), sharex="col")
    for col, (label, run) in enumerate(upright.items()):
        plot_series(axes[:, col], run.logs["t"], np.degrees(run.logs["q"]), unit="(deg)", name="q")
        axes[0, col].set_title(label)
    fig.suptitle("Upright task (4.1.2): joint angles")
    save(fig, folder / "fig_4_1_upright_joints.png")

    fig, ax = plt.subplots(figsize=(6, 3.5))
    plot_zmp_path(ax, list(upright.values())[1], title=list(upright)[1])
    save(fig, folder / "fig_4_1_upright_falling_zmp.png")


def _torques(runs: dict, title: str, path) -> None:
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for label, run in runs.items():
        plot_series(axes, run.logs["t"], run.logs["tau"], label=label, unit="(N·m)", name="τ")
    axes[0].legend(fontsize=7)
    fig.suptitle(title)
    save(fig, path)


def _falling_start(needed) -> float:
    # Just past the bisected limit: a start that falls (4.1.2's figure).
    return round(needed["upright_limit"].smallest_falling_a_deg + 0.5, 2)


EXPERIMENT = Experiment(
    name="two_dof_runs",
    scenarios=("two_dof_sine", "two_dof_upright"),
    settings=lambda preset, needed: {"falling_start_deg": _falling_start(needed)},
    compute=compute,
    result=TwoDofRuns,
    claims=claims,
    figures=figures,
    needs=("upright_limit",),
)
