"""The robots that the sweeps, the bench and the report know, as data: one
``Robot`` entry each, with its built-in scenarios, the base run of each
sweep it takes part in and its settings per report preset. The command
line's ``--robot`` choices are the robots with that sweep's base; the first
of them is the default.

Adding a robot: its scenarios (YAML files in drake_ivc/scenarios/), then one
``Robot(...)`` in ROBOTS below."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from drake_ivc.errors import DrakeIvcError
from drake_ivc.experiments.declarations import SEVEN_DOF, Variant
from drake_ivc.scenario import PushConfig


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


@dataclass(frozen=True)
class RobustnessPreset:
    """The report's robustness study of a robot ("On a real robot",
    experiments/robustness.py): seeds per (level, margin), each run's
    duration (s), the levels (robustness.LEVELS names) and the margins (m)."""

    seeds: int
    duration_s: float
    levels: tuple[str, ...] = ("L0", "L1", "L2", "L3")
    margins_m: tuple[float, ...] = (0.0, 0.01, 0.02)


@dataclass(frozen=True)
class RobotPreset:
    """A robot's settings in one report preset: its push envelope's
    directions and bisection tolerance (N·s), the limit of balance's
    push table: its directions (deg; none: no table) and tolerance (N·s),
    and its robustness study (None: not in this preset)."""

    push_directions: int = 0
    push_tolerance_Ns: float = 0.0
    limit_angles_deg: tuple[float, ...] = ()
    limit_tolerance_Ns: float = 0.0
    robustness: RobustnessPreset | None = None


@dataclass(frozen=True)
class Robot:
    """One robot: ``model`` is its scenarios' ``robot.name``; ``changes``
    what makes the built-in scenarios this robot's (e.g. the ground); each
    base below is None where the robot takes no part."""

    name: str
    model: str
    scenarios: tuple[str, ...]  # its built-in scenarios
    changes: Mapping = field(default_factory=dict)
    bench: Variant | None = None  # what bench times against Drake's C++ floor
    bench_ground: Variant | None = None  # bench: the ground's cost over welded
    basin: Variant | None = None  # sweep basin's upright start
    envelope: EnvelopeBase | None = None  # sweep push
    limit_basin: Variant | None = None  # the limit of balance's slices
    limit_push: tuple[Variant, int] | None = None  # its push table: (run, which push)
    figures: str | None = None  # the report experiment ``drake-ivc figures NAME`` draws
    one_leg: Variant | None = None  # its one-leg scenario (the report's "Robots")
    robustness: Variant | None = None  # "On a real robot": the study's base run
    presets: Mapping[str, RobotPreset] = field(default_factory=dict)  # by preset name

    def preset(self, preset) -> RobotPreset:
        """Its settings in ``preset`` (a declarations.Preset)."""
        if preset.name not in self.presets:
            raise DrakeIvcError(f"robot {self.name!r} has no settings for preset {preset.name!r}")
        return self.presets[preset.name]


_EIGHT = tuple(range(0, 360, 45))
# The 2-DOF pushed at its mass from rest upright (the limit's push table).
_TWO_DOF_PUSH = Variant(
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
)
# G1 standing on one foot in the dance's mean posture, pushed at 0.3 s and
# watched for 4 s (a fall after 9 N·s backwards comes 2.0 s after the push):
# at rest, as the LIP bound assumes (under the dance, nominal control's ZMP
# leaves the sole with no push at all).
_G1_STANDING_PUSH = Variant(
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
)

ROBOTS = (
    # Thesis 4.1: the 2-DOF pendulum on a welded foot.
    Robot(
        "two_dof",
        model="two_dof",
        scenarios=("two_dof_sine", "two_dof_upright"),
        bench=Variant("two_dof_sine"),
        basin=Variant("two_dof_upright"),
        limit_basin=Variant("two_dof_upright"),
        limit_push=(_TWO_DOF_PUSH, 0),
        figures="two_dof_runs",
        presets={
            "full": RobotPreset(limit_angles_deg=_EIGHT, limit_tolerance_Ns=0.01),
            # The toe and the side (y is symmetric); the heel in full.
            "default": RobotPreset(limit_angles_deg=(0, 90), limit_tolerance_Ns=0.05),
            "quick": RobotPreset(limit_angles_deg=(0,), limit_tolerance_Ns=0.5),
        },
    ),
    # The same pendulum with its stance foot on the ground (robot.contact).
    Robot(
        "two_dof_ground",
        model="two_dof",
        scenarios=("two_dof_sine", "two_dof_upright"),
        changes={"robot.contact": "ground"},
        basin=Variant("two_dof_upright", {"robot.contact": "ground"}),
    ),
    # Thesis 4.2: the reconstructed 7-DOF humanoid; the limit's push is the
    # thesis's second (3 s, after the first).
    Robot(
        "seven_dof",
        model="seven_dof",
        scenarios=tuple(SEVEN_DOF),
        bench=SEVEN_DOF["seven_dof_two_pushes"],
        bench_ground=SEVEN_DOF["seven_dof_dance"],
        envelope=EnvelopeBase(SEVEN_DOF["seven_dof_strong_push"], 4.0, hi_Ns=6.0),
        limit_push=(SEVEN_DOF["seven_dof_two_pushes"], 1),
        figures="seven_dof_runs",
        robustness=Variant("seven_dof_dance", {"robot.contact": "ground"}),
        presets={
            "full": RobotPreset(16, 0.05, limit_angles_deg=_EIGHT, limit_tolerance_Ns=0.05,
                                robustness=RobustnessPreset(20, 5.0)),
            "default": RobotPreset(8, 0.05, limit_tolerance_Ns=0.1,
                                   robustness=RobustnessPreset(10, 2.0)),
            "quick": RobotPreset(2, 0.5, limit_tolerance_Ns=0.5,
                                 robustness=RobustnessPreset(2, 0.2, ("L0", "L2"), (0.0,))),
        },
    ),
    # Unitree G1 as published: 29 DOF, real inertias (wrench ZMP), torque
    # limits. Its LIP bounds run from 3 to 11 N·s; its envelope over 8
    # directions (16 in full) was half the report's time.
    Robot(
        "g1",
        model="g1",
        scenarios=("g1_one_leg_dance", "g1_push_forward", "g1_push_lateral"),
        bench=Variant("g1_one_leg_dance"),
        bench_ground=Variant("g1_one_leg_dance"),
        envelope=EnvelopeBase(_G1_STANDING_PUSH, 4.3, hi_lip_multiple=2.0),
        limit_push=(Variant("g1_push_lateral"), 0),
        one_leg=Variant("g1_one_leg"),
        # On the ground a G1 run costs about 7 s of wall time per simulated
        # second: the default study is 5 seeds of 1 s at L0-L2 and two
        # margins (54 runs, 3 min 5 s on 2 shared workers, measured), none
        # in quick.
        robustness=Variant("g1_one_leg_dance", {"robot.contact": "ground"}),
        presets={
            "full": RobotPreset(16, 0.1, limit_angles_deg=(0, 90, 180, 270),
                                limit_tolerance_Ns=0.25, robustness=RobustnessPreset(10, 2.0)),
            "default": RobotPreset(8, 0.5, limit_tolerance_Ns=0.5, robustness=RobustnessPreset(
                5, 1.0, ("L0", "L1", "L2"), (0.0, 0.01))),
            "quick": RobotPreset(2, 2.0, limit_tolerance_Ns=1.0),
        },
    ),
    # The other published humanoids of example-robot-data, each on one foot
    # (scripts/make_robot_scenarios.py wrote their scenarios).
    *(
        Robot(name, model=name, scenarios=(f"{name}_one_leg",), one_leg=Variant(f"{name}_one_leg"))
        for name in ("talos", "romeo", "icub", "human_description", "alexander")
    ),
)  # fmt: skip

# Published legged models that cannot stand on one flat foot, refused by
# name (the report's "Robots" shows each one's line).
_ERD = "package://example-robot-data/robots/"


def _refused(model_file: str, foot: str, sole=()) -> Variant:
    return Variant(
        "two_dof_sine",
        {
            "robot.model_file": _ERD + model_file,
            "robot.stance_foot_body": foot,
            "robot.sole_polygon": [list(v) for v in sole],
            "robot.fall_rule": "link_below_ground",
            "reference.amplitude_deg": {},
            "reference.frequency_hz": {},
            "reference.offset_deg": {},
            "initial_q_deg": {},
            "controller.weights": [],
        },
    )


REFUSED = {
    # Point feet.
    "bolt": _refused("bolt_description/robots/bolt.urdf", "FL_FOOT"),
    "solo12": _refused("solo_description/robots/solo12.urdf", "FL_FOOT"),
    # No legs: the foot named is the base.
    "alex": _refused("alex_description/urdf/alex_nub_hands.urdf", "Pelvis"),
    # No geometry, and the other ankle's mass centre 0.2 m below its ankle.
    "simple_humanoid": _refused(
        "simple_humanoid_description/urdf/simple_humanoid.urdf", "l_ankle",
        sole=((-0.05, 0.04), (0.15, 0.04), (0.15, -0.04), (-0.05, -0.04)),
    ),
}  # fmt: skip


def get(name: str) -> Robot:
    for robot in ROBOTS:
        if robot.name == name:
            return robot
    raise DrakeIvcError(f"unknown robot {name!r}; robots: {', '.join(r.name for r in ROBOTS)}")


def having(base: str) -> dict:
    """Robot name -> its ``base`` (a Robot field: "basin", "envelope",
    "bench", ...), for the robots that have one, in the registry's order."""
    return {r.name: getattr(r, base) for r in ROBOTS if getattr(r, base) is not None}


# Per robot, by role (the registry's order), for the bench and the tests.
BENCH = having("bench")
BENCH_GROUND = having("bench_ground")
LIMIT_PUSHES = having("limit_push")
ONE_LEG = having("one_leg")
ROBUSTNESS = having("robustness")
