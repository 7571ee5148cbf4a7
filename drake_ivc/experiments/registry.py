"""Every experiment the project runs, declared once, as data: the named runs
(built-in scenarios with typed changes), the reference tapes, the sweeps'
scenarios, the controller comparison's cases, and the report's experiments
with their presets. The report, figures, tapes, bench, sweeps and
``reproduce`` all read this module."""

from __future__ import annotations

from dataclasses import dataclass, field

from drake_ivc.scenario import PushConfig, Scenario, load_scenario, vary


@dataclass(frozen=True)
class Variant:
    """A built-in scenario with typed changes at dotted keys."""

    scenario: str
    changes: dict = field(default_factory=dict)

    def build(self, more: dict | None = None) -> Scenario:
        """The checked Scenario, with ``more`` changes on top."""
        return vary(load_scenario(self.scenario), {**self.changes, **(more or {})})


# Thesis 4.1.1: the sine task under each solution option and weighting.
SINE_OPTIONS = {
    "nominal": Variant("two_dof_sine", {"controller.mode": "nominal"}),
    "least_norm": Variant("two_dof_sine", {"controller.solution": "least_norm"}),
    "least_deviation": Variant("two_dof_sine", {"controller.solution": "least_deviation"}),
    "weighted": Variant("two_dof_sine", {"controller.solution": "weighted"}),
}
SINE_WEIGHTS = {
    "W=diag(1,1)": Variant("two_dof_sine", {"controller.weights": [1.0, 1.0]}),
    "W=diag(1,10)": Variant("two_dof_sine", {"controller.weights": [1.0, 10.0]}),
    "W=diag(10,1)": Variant("two_dof_sine", {"controller.weights": [10.0, 1.0]}),
}
# Thesis 4.1.2: upright from rest at (a, a); the scenario's own start is (8°, 8°).
UPRIGHT = Variant("two_dof_upright")
# Thesis 4.2: the reconstructed 7-DOF robot.
SEVEN_DOF = {
    name: Variant(name)
    for name in ("seven_dof_dance", "seven_dof_two_pushes", "seven_dof_strong_push")
}
# Fall only by the thesis's rules (the foot may need to pull on the ground).
THESIS_FALL_RULE = {"robot.stop_on_foot_unloaded": False}

# Reference tapes: name -> the run they record.
TAPES = {
    "two_dof_sine_weighted": SINE_OPTIONS["weighted"],
    "seven_dof_two_pushes": SEVEN_DOF["seven_dof_two_pushes"],
}
# What bench times, per robot, and the uncorrected dance.
BENCH = {
    "two_dof": Variant("two_dof_sine"),
    "seven_dof": SEVEN_DOF["seven_dof_two_pushes"],
    # Published, 29 DOF, real inertias (wrench ZMP), torque limits.
    "g1": Variant("g1_one_leg_dance"),
}
BENCH_DANCE = SEVEN_DOF["seven_dof_dance"]
# The ground's cost over the welded run (bench.ground_benchmark).
BENCH_GROUND = {"seven_dof": SEVEN_DOF["seven_dof_dance"], "g1": Variant("g1_one_leg_dance")}

# The sweeps' base scenarios, per robot.
BASIN = {
    "two_dof": Variant("two_dof_upright"),
    "two_dof_ground": Variant("two_dof_upright", {"robot.contact": "ground"}),
}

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


# Beyond the thesis: the limit of balance (experiments.how_close). The 2-DOF
# slices' scenario, and per model the push examined (scenario, which push):
# the 2-DOF pushed at its mass from rest upright, the 7-DOF at the thesis's
# second push (3 s, after the first), G1 at its lateral push (1 s).
LIMIT_BASIN = Variant("two_dof_upright")
LIMIT_PUSHES = {
    "two_dof": (
        Variant(
            "two_dof_upright",
            {
                "initial_q_deg": [0.0, 0.0],
                "pushes": [
                    PushConfig(
                        time_s=0.05,
                        impulse_Ns=[0.1, 0.0, 0.0],
                        duration_s=0.01,
                        body="pendulum",
                        p_BoBq_B=[0.0, 0.0, 0.4],
                    )
                ],
            },
        ),
        0,
    ),
    "seven_dof": (SEVEN_DOF["seven_dof_two_pushes"], 1),
    "g1": (Variant("g1_push_lateral"), 0),
}
# The thesis's 2.3 N·s lateral push (its second): the verdict revisited.
LIMIT_THESIS_PUSH = {"model": "seven_dof", "angle_deg": 90.0, "impulse_Ns": 2.3}
LIMIT_MODES = ("invariance", "capture")


@dataclass(frozen=True)
class EnvelopeBase:
    """A push envelope's base run: the scenario (its first push gives the
    body, point and time), how long each run lasts, and the bisection
    bracket's upper end: a fixed impulse, or a multiple of the LIP bound in
    each direction (robots whose bounds differ by tens of N·s)."""

    variant: Variant
    duration_s: float
    hi_Ns: float | None = None
    hi_lip_multiple: float | None = None


PUSH_ENVELOPE = {
    "seven_dof": EnvelopeBase(SEVEN_DOF["seven_dof_strong_push"], 4.0, hi_Ns=6.0),
    # G1 standing on one foot in the dance's mean posture, pushed at 0.3 s
    # and watched for 4 s (a fall after 9 N·s backwards comes 2.0 s after the
    # push): at rest, as the LIP bound assumes (under the dance, nominal
    # control's ZMP leaves the sole with no push at all).
    "g1": EnvelopeBase(
        Variant(
            "g1_push_lateral",
            {
                "reference.amplitude_deg": {},
                "reference.frequency_hz": {},
                "pushes": [
                    PushConfig(
                        time_s=0.3,
                        impulse_Ns=[0.0, 1.0, 0.0],
                        duration_s=0.01,
                        body="torso_link",
                        p_BoBq_B=[0.0, 0.0, 0.2],
                    )
                ],
            },
        ),
        4.3,
        hi_lip_multiple=2.0,
    ),
}
# Basin runs stop once settled this close (deg, deg/s) with the ZMP 10 mm
# inside: the class is decided by then (tests/test_sweeps.py checks it).
BASIN_SETTLED_DEG = 0.5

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
class Preset:
    """How fine the report's sweeps are."""

    basin_grid: int
    comparison_grid: int
    push_directions: int
    upright_tolerance_deg: float
    push_tolerance_Ns: float
    # G1's envelope: its LIP bounds run from 3 to 11 N·s.
    g1_push_directions: int
    g1_push_tolerance_Ns: float
    # The limit of balance: the 2-DOF slices' cells per axis; per model the
    # push directions (deg; none: no table) and bisection tolerance (N·s).
    limit_grid: int = 5
    limit_angles_deg: dict = field(default_factory=dict)
    limit_tolerance_Ns: dict = field(default_factory=dict)


_EIGHT = tuple(range(0, 360, 45))
PRESETS = {
    "full": Preset(
        41, 21, 16, 0.01, 0.05, 16, 0.1,
        limit_grid=21,
        limit_angles_deg={"two_dof": _EIGHT, "seven_dof": _EIGHT, "g1": (0, 90, 180, 270)},
        limit_tolerance_Ns={"two_dof": 0.01, "seven_dof": 0.05, "g1": 0.25},
    ),
    # G1's envelope over 8 directions (16 in full): it was half the report's time.
    "default": Preset(
        21, 11, 8, 0.01, 0.05, 8, 0.5,
        limit_grid=5,
        # The 2-DOF's toe and side (y is symmetric); the heel in full.
        limit_angles_deg={"two_dof": (0, 90), "seven_dof": (), "g1": ()},
        limit_tolerance_Ns={"two_dof": 0.05, "seven_dof": 0.1, "g1": 0.5},
    ),
    # For the browser test of the page: every experiment, coarsely.
    "quick": Preset(
        3, 3, 2, 1.0, 0.5, 2, 2.0,
        limit_grid=3,
        limit_angles_deg={"two_dof": (0,), "seven_dof": (), "g1": ()},
        limit_tolerance_Ns={"two_dof": 0.5, "seven_dof": 0.5, "g1": 1.0},
    ),
}  # fmt: skip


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
        lambda p, n: {"directions": p.push_directions, "tolerance_Ns": p.push_tolerance_Ns},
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
            "directions": p.g1_push_directions,
            "tolerance_Ns": p.g1_push_tolerance_Ns,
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
            "angles_deg": {k: list(v) for k, v in p.limit_angles_deg.items()},
            "tolerance_Ns": dict(p.limit_tolerance_Ns),
        },
        ("two_dof_upright", "seven_dof_two_pushes", "g1_push_lateral"),
        sweeps=True,
        module="how_close",
    ),
)
