"""The report's experiments, declared once, as data, with the runs only one
of them makes (the shared ones: declarations.py; the robots:
robot_registry.py)."""

from __future__ import annotations

from dataclasses import dataclass

from drake_ivc.experiments import robot_registry
from drake_ivc.experiments.declarations import (  # noqa: F401 (tapes and bench read them here)
    PRESETS,
    SEVEN_DOF,
    TAPES,
    Variant,
)
from drake_ivc.scenario import PushConfig

# Fall only by the thesis's rules (the foot may need to pull on the ground).
THESIS_FALL_RULE = {"robot.stop_on_foot_unloaded": False}

# Beyond the thesis: Unitree G1 as published (experiments.humanoid).
G1_DANCE = Variant("g1_one_leg_dance")
G1_MODES = ("nominal", "invariance", "qp")
G1_PUSH_FORWARD = Variant("g1_push_forward")
# The forward push at 6 and 8 N·s, with the URDF's torque limits and without.
G1_TORQUE_LIMIT_CASES = {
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

# Beyond the thesis: the stance foot on real ground (experiments.on_real_ground).
GROUND_SCENARIOS = (
    "two_dof_sine",
    "two_dof_upright",
    "seven_dof_dance",
    "seven_dof_two_pushes",
    "seven_dof_strong_push",
)
GROUND_MODES = ("nominal", "invariance", "qp")
# Algorithm 2 holding the sine's ZMP on the sole, at these margins (m).
GROUND_SINE = Variant("two_dof_sine", {"robot.contact": "ground"})
GROUND_MARGINS_M = (0.0, 0.002, 0.005)
# A nominal run whose ZMP leaves the sole and tips the foot.
GROUND_TIPPING = Variant(
    "two_dof_upright",
    {"robot.contact": "ground", "controller.mode": "nominal", "initial_q_deg": [9.0, 9.0]},
)
GROUND_DANCE_PLANTS = {
    "continuous": {"duration_s": 2.0},
    "discrete": {"duration_s": 2.0, "robot.time_step_s": 0.001},
    "ground": {"duration_s": 2.0, "robot.contact": "ground"},
}


# Beyond the thesis: the limit of balance (experiments.how_close): per robot
# the push examined (robot_registry.LIMIT_PUSHES); the thesis's 2.3 N·s
# lateral push (its second): the verdict revisited.
LIMIT_THESIS_PUSH = {"model": "seven_dof", "angle_deg": 90.0, "impulse_Ns": 2.3}
LIMIT_MODES = ("invariance", "capture")


# Algorithm 1, Algorithm 2 and the QP side by side: (label, run).
COMPARISON_MODES = ("basic", "invariance", "qp")
COMPARISON_CASES = (
    ("two_dof_sine", Variant("two_dof_sine")),
    ("upright (8, 8)", Variant("two_dof_upright", {"initial_q_deg": [8.0, 8.0]})),
    ("upright (-7, -3)", Variant("two_dof_upright", {"initial_q_deg": [-7.0, -3.0]})),
    ("upright (5, -8), corner", Variant("two_dof_upright", {"initial_q_deg": [5.0, -8.0]})),
    ("seven_dof_two_pushes", SEVEN_DOF["seven_dof_two_pushes"]),
)


@dataclass(frozen=True)
class Experiment:
    """One entry of the report: ``compute`` names a function of
    experiments.<module>, called with ``settings(preset, numbers so far)``
    (plus ``store`` and ``workers`` when it sweeps); ``scenarios`` are the
    built-in scenarios it varies (their resolved contents key its cache)."""

    name: str  # report/data/<name>_<preset>.json; the claims read it by this name
    compute: str
    settings: object  # (Preset, dict of earlier numbers) -> dict of keyword arguments
    scenarios: tuple[str, ...]
    sweeps: bool = False
    module: str = "chapter4"  # in drake_ivc.experiments
    needs: tuple[str, ...] = ()  # experiments whose numbers ``settings`` reads


def _falling_start(numbers) -> float:
    # Just past the bisected limit: a start that falls (4.1.2's figure).
    return round(numbers["upright_limit"]["smallest_falling_a_deg"] + 0.5, 2)


EXPERIMENTS = (
    Experiment(
        "upright_limit",
        "upright_limit",
        lambda p, n: {"tolerance_deg": p.upright_tolerance_deg},
        ("two_dof_upright", "two_dof_sine"),
    ),
    Experiment(
        "two_dof_runs",
        "two_dof_runs",
        lambda p, n: {"falling_start_deg": _falling_start(n)},
        ("two_dof_sine", "two_dof_upright"),
        needs=("upright_limit",),
    ),
    Experiment(
        "basin",
        "basin",
        lambda p, n: {"grid": p.basin_grid, "range_deg": 20.0},
        ("two_dof_upright",),
        sweeps=True,
    ),
    Experiment("seven_dof_runs", "seven_dof_runs", lambda p, n: {}, tuple(SEVEN_DOF)),
    Experiment(
        "envelope",
        "envelope",
        lambda p, n: {
            "directions": robot_registry.get("seven_dof").preset(p).push_directions,
            "tolerance_Ns": robot_registry.get("seven_dof").preset(p).push_tolerance_Ns,
        },
        ("seven_dof_strong_push",),
        sweeps=True,
    ),
    Experiment(
        "controllers",
        "controllers",
        lambda p, n: {"grid": p.comparison_grid},
        ("two_dof_sine", "two_dof_upright", "seven_dof_two_pushes"),
        sweeps=True,
    ),
    Experiment(
        "g1",
        "g1_humanoid",
        lambda p, n: {
            "directions": robot_registry.get("g1").preset(p).push_directions,
            "tolerance_Ns": robot_registry.get("g1").preset(p).push_tolerance_Ns,
        },
        ("g1_one_leg_dance", "g1_push_forward", "g1_push_lateral"),
        sweeps=True,
        module="humanoid",
    ),
    Experiment(
        "ground",
        "on_real_ground",
        lambda p, n: {"grid": p.comparison_grid},
        ("two_dof_sine", "two_dof_upright", *SEVEN_DOF),
        sweeps=True,
        module="on_real_ground",
    ),
    Experiment(
        "limit",
        "how_close",
        lambda p, n: {
            "grid": p.limit_grid,
            "angles_deg": {
                k: list(robot_registry.get(k).preset(p).limit_angles_deg)
                for k in robot_registry.LIMIT_PUSHES
            },
            "tolerance_Ns": {
                k: robot_registry.get(k).preset(p).limit_tolerance_Ns
                for k in robot_registry.LIMIT_PUSHES
            },
        },
        ("two_dof_upright", "seven_dof_two_pushes", "g1_push_lateral"),
        sweeps=True,
        module="how_close",
    ),
)
