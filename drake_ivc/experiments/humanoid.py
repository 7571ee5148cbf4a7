"""Beyond the thesis: a real humanoid, Unitree G1 as published (29 DOF, real
inertias, the URDF's torque limits), under the same controllers: its one-leg
dance, what its torque limits change after a forward push, and its push
envelope against the LIP bound. The report's section "A real humanoid"."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_ivc.batch.runner import run_scenarios
from drake_ivc.experiments import robot_registry
from drake_ivc.experiments.declarations import Variant
from drake_ivc.experiments.envelope import along
from drake_ivc.experiments.envelope import draw as draw_envelope
from drake_ivc.experiments.experiment import Experiment, picked
from drake_ivc.experiments.sweeps import PushEnvelope, push_envelope
from drake_ivc.report.claims import Claim, median_ratio, mm
from drake_ivc.report.figures import draw_sole, plt, save
from drake_ivc.robots.zmp_model import ZmpModel
from drake_ivc.scenario import PushConfig
from drake_ivc.simulation import simulate

# The published humanoid this section shows.
ROBOT = robot_registry.get("g1")
DANCE = Variant("g1_one_leg_dance")
MODES = ("nominal", "invariance", "qp")
PUSH_FORWARD = Variant("g1_push_forward")
# The forward push at 6 and 8 N·s, with the URDF's torque limits and without.
TORQUE_LIMIT_CASES = {
    f"{J:g} N·s, {mode}, limits {limits}": Variant(
        "g1_push_forward",
        {
            "controller.mode": mode,
            "robot.torque_limits": limits,
            "pushes": [
                PushConfig(
                    time_s=1.0,
                    impulse_Ns=[J, 0.0, 0.0],
                    duration_s=0.01,
                    body="torso_link",
                    p_BoBq_B=[0.0, 0.0, 0.2],
                )
            ],
        },
    )
    for J in (6.0, 8.0)
    for mode in ("invariance", "qp")
    for limits in ("model", "none")
}


@dataclass
class HumanoidRun:
    """What the section shows of a run (its summary's values)."""

    outcome: str
    fall_reason: str | None
    fall_time_s: float | None
    zmp_left_sole: bool
    first_zmp_exit_s: float | None
    max_zmp_violation_m: float | None
    corrective_steps: int
    torque_limited_steps: int
    qp_infeasible_steps: int
    joint_limit_steps: int
    realtime_factor: float | None


@dataclass
class Humanoid:
    dance: dict[str, HumanoidRun]  # by mode (MODES)
    dance_point_mass_zmp_error_m: float
    torque_limits: dict[str, HumanoidRun]  # by TORQUE_LIMIT_CASES label
    envelope: PushEnvelope


def _point_mass_error_m(result, every: int = 10) -> float:
    """Largest distance between the point-mass and the wrench ZMP of the
    applied command over a run (every ``every``-th step): how far the
    thesis's formula is off on a robot with real link inertias."""
    plant, robot = result.balance.plant, result.scenario.robot
    models = [
        ZmpModel(plant=plant, stance_foot_body=robot.stance_foot_body, method=m)
        for m in ("point_mass", "wrench")
    ]
    logs = result.logs
    worst = 0.0
    for k in range(0, len(logs["t"]), every):
        x = np.concatenate([logs["q"][k], logs["qdot"][k]])
        point_mass, wrench = (m.calc(x).zmp(logs["u"][k]) for m in models)
        worst = max(worst, float(np.linalg.norm(point_mass - wrench)))
    return worst


def compute(*, directions: int, tolerance_Ns: float, store, workers=None) -> tuple:
    runs = {mode: simulate(DANCE.build({"controller.mode": mode})) for mode in MODES}
    dance = {mode: picked(HumanoidRun, r.summary) for mode, r in runs.items()}
    error_m = _point_mass_error_m(runs["invariance"])
    runs["push_forward"] = simulate(PUSH_FORWARD.build())
    labels = list(TORQUE_LIMIT_CASES)
    summaries = run_scenarios(
        [TORQUE_LIMIT_CASES[label].build() for label in labels],
        store=store / "torque_limits",
        workers=workers,
        description="G1 torque limits",
    )
    envelope = push_envelope(
        robot=ROBOT.name, directions=directions, tol=tolerance_Ns, store=store / "envelope",
        workers=workers,
    )  # fmt: skip
    result = Humanoid(
        dance=dance,
        dance_point_mass_zmp_error_m=error_m,
        torque_limits={
            label: picked(HumanoidRun, s) for label, s in zip(labels, summaries, strict=True)
        },
        envelope=PushEnvelope(**envelope),
    )
    return result, runs


SECTION = "A real humanoid"


def _dance_claim(g: Humanoid) -> Claim:
    nominal, invariance, qp = g.dance["nominal"], g.dance["invariance"], g.dance["qp"]
    held = all(
        d.outcome == "balanced" and not d.zmp_left_sole and d.torque_limited_steps == 0
        for d in (invariance, qp)
    )
    left = nominal.zmp_left_sole and nominal.max_zmp_violation_m >= 0.005
    return Claim(
        SECTION,
        "Unitree G1 as published (29 DOF, URDF unedited, the file's torque limits): "
        "invariance control and the QP keep the ZMP of the applied torque on the sole "
        "through the one-leg dance; nominal control's leaves it by at least 5 mm.",
        {
            "nominal: ZMP beyond the sole (mm)": mm(nominal.max_zmp_violation_m),
            "nominal: first exit (s)": nominal.first_zmp_exit_s,
            "invariance: max ZMP violation (mm)": mm(invariance.max_zmp_violation_m),
            "invariance: corrective steps": invariance.corrective_steps,
            "qp: max ZMP violation (mm)": mm(qp.max_zmp_violation_m),
            "torque-limited steps (invariance, qp)": [
                invariance.torque_limited_steps,
                qp.torque_limited_steps,
            ],
            "point-mass ZMP off the exact (wrench) one by, max (mm)": mm(
                g.dance_point_mass_zmp_error_m
            ),
            "realtime factor (invariance)": invariance.realtime_factor,
        },
        ["fig/fig_g1_dance_zmp.png", "replay_g1_push_forward.html"],
        "new" if held and left else "differs",
        "the method's guarantee carried to a published robot with real inertias (wrench "
        "ZMP); 'differs' would mean it does not hold there. Arms 20° at 1 Hz, waist yaw 20° "
        "at 0.5 Hz, waist roll 2° at 1 Hz about a posture from drake-ivc pose (CoM 1 mm "
        "from the sole's centroid). The replay is the forward push.",
    )


def _torque_limits_claim(g: Humanoid) -> Claim:
    limits = g.torque_limits
    qp_within = all(
        r.torque_limited_steps <= r.qp_infeasible_steps
        for label, r in limits.items()
        if "qp, limits model" in label
    )
    return Claim(
        SECTION,
        "What G1's torque limits change after a forward push: Algorithm 2 cannot see them "
        "and is cut; the QP's rows |M u + n| <= τ_max keep every step within them.",
        {
            label: f"{r.outcome}"
            + (f" ({r.fall_reason} at {r.fall_time_s:.2f} s)" if r.fall_reason else "")
            + f", torque-limited {r.torque_limited_steps}, ZMP violation "
            f"{mm(r.max_zmp_violation_m):.3g} mm, joint-limit steps "
            f"{r.joint_limit_steps}"
            for label, r in limits.items()
        },
        ["fig/fig_g1_torque_limits.png"],
        "new" if qp_within else "differs",
        "g1_push_forward (the dance, pushed forward at the chest at 1 s); the figure is the "
        "6 N·s push under invariance control with the limits. Joint position limits are "
        "counted, not enforced (a continuous plant ignores them).",
    )


def _envelope_claim(env: PushEnvelope) -> Claim:
    theta = env.theta_deg
    series = (env.invariance_Ns, env.nominal_zmp_inside_Ns, env.lip_bound_Ns)
    return Claim(
        SECTION,
        "G1's push envelope at the chest, standing still on one foot: impulse survived per "
        "direction against the LIP ankle bound m·ω·d(θ).",
        {
            "directions": len(theta),
            "+x: invariance / nominal ZMP inside / LIP (N·s)": [
                along(values, theta, 0.0) for values in series
            ],
            "+y: invariance / nominal ZMP inside / LIP (N·s)": [
                along(values, theta, 90.0) for values in series
            ],
            "invariance / LIP bound, median": median_ratio(env.invariance_Ns, env.lip_bound_Ns),
            "bisection tolerance (N·s)": env.tolerance_Ns,
            "sweep wall time (s)": env.wall_s,
        },
        ["fig/fig_g1_push_envelope.png"],
        "new",
        "in the dance's mean posture with the dance stopped (under the dance nominal "
        "control's ZMP leaves the sole with no push); push at 0.3 s, 10 ms, runs to 4.3 s; "
        "the bracket per direction is [0, 2 × LIP bound].",
    )


def claims(g: Humanoid, needed) -> list[Claim]:
    return [_dance_claim(g), _torque_limits_claim(g), _envelope_claim(g.envelope)]


def figures(g: Humanoid, runs: dict, folder) -> None:
    """The dance's ZMP under each controller, the push envelope against the
    LIP bound, the forward push's torques against the URDF's limits, and a
    replay with G1's meshes beside the folder."""
    from drake_ivc.report.replay import write_replay

    folder = Path(folder)
    _dance_figure({m: runs[m] for m in MODES}, folder / "fig_g1_dance_zmp.png")
    draw_envelope(g.envelope, folder / "fig_g1_push_envelope.png")
    _torque_figure(runs["push_forward"], folder / "fig_g1_torque_limits.png")
    write_replay(runs["push_forward"], folder.parent / "replay_g1_push_forward.html")


def _dance_figure(runs: dict, path) -> None:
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
    save(fig, path)


def _torque_figure(r, path) -> None:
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
    save(fig, path)


EXPERIMENT = Experiment(
    name="g1",
    scenarios=ROBOT.scenarios,
    settings=lambda preset, needed: {
        "directions": ROBOT.preset(preset).push_directions,
        "tolerance_Ns": ROBOT.preset(preset).push_tolerance_Ns,
    },
    compute=compute,
    result=Humanoid,
    claims=claims,
    figures=figures,
    sweeps=True,
)
