"""The reconstructed 7-DOF humanoid (thesis section 4.2): its SDF, and the
search that chose its layout.

The thesis's figures that fix the 7-DOF robot's joint axes and where each
length and point mass sits are missing; ``sdf/README.md`` reconstructs them
and leaves these numbers to a search:

- the sign of the ankle-yaw, ankle-pitch and hip-pitch axes and the two
  shoulder axes (the "structure": 72 of them, README step 6),
- a zero-posture offset per joint (a fixed rotation about the joint's axis in
  the child link's pose, so the dance values stay the thesis's),
- where each point mass sits along its link (35 %-65 % of the link).

``CHOSEN_LAYOUT`` is the search's result, and ``sdf_text(CHOSEN_LAYOUT)`` is
``sdf/seven_dof_humanoid.sdf`` byte for byte: the text comes from the template
``seven_dof_humanoid.sdf.template`` beside this script (``string.Template``
placeholders for every number that depends on the layout or on the thesis's
tables; its comments are wrapped for the committed numbers).

Criterion 1 (the thesis's dance): under perfect tracking (started on the
trajectory, q̈ = u_nom = q̈_des) the nominal ZMP at time t is the ZMP map at
(q_des(t), q̇_des(t)) evaluated at u = q̈_des(t). The dance margin is the
smallest distance of that ZMP inside the sole over the run (negative =
outside). Criterion 2 (second, among dance-feasible layouts): the thesis's
push outcomes under invariance control (survives 2.6 N·s along x at 1 s and
then 2.3 N·s along y at 3 s; falls under 3.0 N·s along x at 1 s), and the
largest x-push at 1 s survived, bisected; full simulations.

Search stages, all deterministic (seeded):
  1. every structure: ``--samples`` random sets of the 11 continuous
     parameters (the first is the box centre: no offsets, CoMs mid-link), dance
     margin of each at ``--grid`` points of one period (the dance is 1 Hz);
  2. the best ``--refine`` structures: Nelder-Mead from each one's best
     ``--starts`` samples;
  3. every optimum rebuilt from its SDF text and checked at 1 kHz over
     ``--run-s`` seconds;
  4. the best ``--screen`` dance-feasible optima: the thesis's two push
     experiments;
  5. x-push threshold by bisection for the best ``--bisect``, the thesis-like
     ones and those that outlived the 2.6 N·s x push.
The choice: among the screened dance-feasible layouts, the one matching the
most of the thesis's three push outcomes, ties broken by the dance margin.

Usage (from the repository root):
  .venv/bin/python scripts/search_seven_dof_layout.py --write sdf/seven_dof_humanoid.sdf
      writes the SDF of CHOSEN_LAYOUT (instant);
  .venv/bin/python scripts/search_seven_dof_layout.py --search
      runs the search (slow: 4-6 minutes on one core), prints the chosen
      layout and exits 1 if it differs from CHOSEN_LAYOUT.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
import string
import tempfile
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from types import MappingProxyType

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_ivc.batch.bisection import bisect
from drake_ivc.robots.point_masses import CalcPointMassZmpMap, PointMass, point_masses
from drake_ivc.robots.sole import SolePolygon
from drake_ivc.scenario import THESIS_SOLE_POLYGON, load_scenario, vary
from drake_ivc.simulation import simulate

# Thesis numbers ------------------------------------------------------------------
# Table A.3 (the 7-DOF robot): lengths, m, and the eight 1 kg point masses.
H1_SHANK_M = 0.4
H2_SHOULDER_WIDTH_M = 0.2
H3_THIGH_M = 0.4
H4_ARM_M = 0.2
H5_TORSO_M = 0.3
H_ANKLE_M = 0.025
LINK_MASS_KG = 1.0  # m0 (the stance foot) .. m7
# Table A.4 (the dance): q_des,i = A_i sin(2π f t) + c_i, joints q1..q7.
DANCE_AMPLITUDE_DEG = (2.5, 10.0, -10.0, 0.0, -10.0, 20.0, -20.0)
DANCE_OFFSET_DEG = (5.0, 20.0, -20.0, 0.0, 20.0, -90.0, -90.0)
DANCE_FREQUENCY_HZ = 1.0
# Section 4.2 (invariance control): survives 2.6 N·s along x at 1 s and then
# 2.3 N·s along y at 3 s; collapses under one 3.0 N·s along x at 1 s. Pushes
# are (time_s, impulse_Ns), at the middle of the torso (the scenarios
# seven_dof_two_pushes and seven_dof_strong_push).
TWO_PUSHES = ((1.0, (2.6, 0.0, 0.0)), (3.0, (0.0, 2.3, 0.0)))
TWO_PUSHES_RUN_S = 8.0
STRONG_PUSH = ((1.0, (3.0, 0.0, 0.0)),)
STRONG_PUSH_RUN_S = 5.0

# Reconstruction choices (sdf/README.md) -----------------------------------------
JOINT_NAMES = tuple(f"q{i}" for i in range(1, 8))
GRAVITY = (0.0, 0.0, -9.80665)  # the scenarios' default
# Search box of the zero-posture offsets, degrees (README step 6), q1..q7.
OFFSET_BOUNDS_DEG = ((-10, 10), (-30, 30), (-30, 30), (-10, 10), (-30, 30), (-45, 45), (-45, 45))
COM_FRACTION_BOUNDS = (0.35, 0.65)  # shank, thigh, torso, arms (README step 5)
N_PARAMS = len(OFFSET_BOUNDS_DEG) + 4
AXIS_VECTORS = MappingProxyType(
    {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0)}
)
# Shoulder axes with which an arm at the dance's -90° points forward, back or
# outward; "+x" on the left arm (and "-x" on the right) would point it through
# the torso to the other side, which README step 4 excludes.
LEFT_ARM_AXES = ("+y", "-y", "-x")
RIGHT_ARM_AXES = ("+y", "-y", "+x")
# The push point, the middle of the torso in its frame (README step 8), and
# the pulse's length (as in the scenarios).
P_TORSO_MIDDLE = (0.0, 0.0, H5_TORSO_M / 2)
PUSH_DURATION_S = 0.01
THRESHOLD_PUSH_TIME_S = 1.0  # the x-push bisected, and how long each run is
THRESHOLD_RUN_S = 4.0


@dataclass(frozen=True)
class Layout:
    """One reconstruction of the 7-DOF robot (README steps 2-6)."""

    # Signs of the axes: q1 about ±z (ankle yaw), q2/q3/q5 about ±y (ankle
    # pitch, knee, hip pitch); q4 (hip roll) is about +x always.
    yaw_sign: int = 1
    ankle_pitch_sign: int = 1
    knee_sign: int = 1
    hip_pitch_sign: int = 1
    left_arm_axis: str = "+y"
    right_arm_axis: str = "+y"
    # Zero-posture offsets o_i, degrees: the physical joint angle is q_i + o_i.
    offsets_deg: tuple[float, ...] = (0.0,) * 7
    # Point mass along shank, thigh, torso and arms (fraction of the length).
    com_fractions: tuple[float, ...] = (0.5, 0.5, 0.5, 0.5)

    def axes(self) -> list[tuple[int, int, int]]:
        return [
            (0, 0, self.yaw_sign),
            (0, self.ankle_pitch_sign, 0),
            (0, self.knee_sign, 0),
            (1, 0, 0),
            (0, self.hip_pitch_sign, 0),
            AXIS_VECTORS[self.left_arm_axis],
            AXIS_VECTORS[self.right_arm_axis],
        ]

    def label(self) -> str:
        sign = {1: "+", -1: "-"}
        return (
            f"yaw{sign[self.yaw_sign]}z ankle{sign[self.ankle_pitch_sign]}y "
            f"knee{sign[self.knee_sign]}y hip{sign[self.hip_pitch_sign]}y "
            f"arms L{self.left_arm_axis} R{self.right_arm_axis}"
        )


# The search's choice (sdf/README.md steps 5, 6 and 9): rank 5 of a
# `--search` with the default settings.
CHOSEN_LAYOUT = Layout(
    yaw_sign=-1,
    ankle_pitch_sign=1,
    knee_sign=1,
    hip_pitch_sign=1,
    left_arm_axis="-y",
    right_arm_axis="+y",
    offsets_deg=(-4.19, 15.44, -29.8, -1.29, -28.49, -44.57, -27.44),
    com_fractions=(0.443, 0.584, 0.393, 0.642),
)


def all_structures(*, knee_rule: bool = True) -> list[Layout]:
    """Every sign of q1, q2, q5 and every allowed pair of shoulder axes. With
    the knee rule the knee is about +y only: about -y the dance's q3 in
    [-30, -10] deg would bend it the wrong way unless its offset were >= 30 deg
    (README step 4)."""
    knee_signs = (1,) if knee_rule else (1, -1)
    return [
        Layout(yaw, ankle, knee, hip, left, right)
        for yaw, ankle, knee, hip in itertools.product((1, -1), (1, -1), knee_signs, (1, -1))
        for left, right in itertools.product(LEFT_ARM_AXES, RIGHT_ARM_AXES)
    ]


# The model as SDF text ---------------------------------------------------------

TEMPLATE_PATH = Path(__file__).with_name("seven_dof_humanoid.sdf.template")


def _num(x: float) -> str:
    """A short decimal: at most 4 places, no trailing zeros, no "-0"."""
    text = f"{x:.4f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def point_mass_heights(com_fractions) -> dict[str, float]:
    """Each link's point mass on its segment, z in the link's frame, m (the
    legs and torso run along +z from their proximal joint, the arms hang
    along -z; README step 5)."""
    f_shank, f_thigh, f_torso, f_arm = com_fractions
    return {
        "shank": f_shank * H1_SHANK_M,
        "thigh": f_thigh * H3_THIGH_M,
        "torso": f_torso * H5_TORSO_M,
        "left_arm": -f_arm * H4_ARM_M,
        "right_arm": -f_arm * H4_ARM_M,
    }


def sdf_fields(layout: Layout) -> dict[str, str]:
    """The template's placeholders for a layout, as the SDF writes them."""
    sole = np.array(THESIS_SOLE_POLYGON)
    x_min, x_max = sole[:, 0].min(), sole[:, 0].max()
    half_width = np.abs(sole[:, 1]).max()
    # The foot's mass: the sole polygon's area centroid at half the ankle
    # height (as in sdf/two_dof_pendulum.sdf; README step 1).
    centroid = SolePolygon(vertices=THESIS_SOLE_POLYGON).area_centroid()
    fields = {
        "layout_label": layout.label(),
        "mass_kg": _num(LINK_MASS_KG),
        "h1": _num(H1_SHANK_M),
        "h2": _num(H2_SHOULDER_WIDTH_M),
        "h2_half": _num(H2_SHOULDER_WIDTH_M / 2),
        "h3": _num(H3_THIGH_M),
        "h4": _num(H4_ARM_M),
        "h5": _num(H5_TORSO_M),
        "h_ankle": _num(H_ANKLE_M),
        "foot_com_x": f"{centroid[0]:.6f}",
        "foot_com_y": _num(centroid[1]),
        "foot_com_z": _num(H_ANKLE_M / 2),
        "sole_x_min": f"{x_min:.3f}",
        "sole_x_max": f"{x_max:.3f}",
        "sole_half_width": f"{half_width:.3f}",
        "sole_box_x": _num((x_min + x_max) / 2),
        "sole_box_z": _num(H_ANKLE_M / 2),
        "sole_box_length": _num(x_max - x_min),
        "sole_box_width": _num(2 * half_width),
    }
    heights = point_mass_heights(layout.com_fractions)
    segments = (  # template name, link, length along the link's z (m)
        ("shank", "shank", H1_SHANK_M),
        ("thigh", "thigh", H3_THIGH_M),
        ("torso", "torso", H5_TORSO_M),
        ("arm", "left_arm", -H4_ARM_M),  # both arms alike
    )
    for (name, link, length), fraction in zip(segments, layout.com_fractions, strict=True):
        fields[f"{name}_com_percent"] = _num(100 * fraction)
        fields[f"{name}_com_z"] = _num(heights[link])
        fields[f"{name}_mid_z"] = _num(length / 2)
    for i, (axis, offset) in enumerate(zip(layout.axes(), layout.offsets_deg, strict=True), 1):
        fields[f"q{i}_axis"] = " ".join(str(a) for a in axis)
        fields[f"q{i}_offset_deg"] = _num(offset)
        # Roll-pitch-yaw (degrees) of the rotation by the offset about the
        # signed coordinate axis: one nonzero entry, so it is exact.
        fields[f"q{i}_rpy"] = " ".join(_num(a * offset) for a in axis)
    return fields


def sdf_text(layout: Layout) -> str:
    """The layout as an SDFormat 1.9 model, every number commented."""
    template = string.Template(TEMPLATE_PATH.read_text(encoding="utf-8"))
    return template.substitute(sdf_fields(layout))


# Criterion 1: the dance margin ----------------------------------------------------


def build_plant(sdf: str) -> MultibodyPlant:
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(sdf, "sdf")
    plant.mutable_gravity_field().set_gravity_vector(GRAVITY)
    plant.Finalize()
    for i, name in enumerate(JOINT_NAMES):
        joint = plant.GetJointByName(name)
        assert joint.velocity_start() == i and joint.position_start() == i, name
    return plant


def dance_samples(times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q_des, q̇_des, q̈_des at the given times (rows), rad."""
    A = np.radians(DANCE_AMPLITUDE_DEG)
    c = np.radians(DANCE_OFFSET_DEG)
    w = 2 * math.pi * DANCE_FREQUENCY_HZ
    s, co = np.sin(w * times)[:, None], np.cos(w * times)[:, None]
    return A * s + c, A * w * co, -A * w * w * s


def thesis_sole() -> SolePolygon:
    return SolePolygon(vertices=THESIS_SOLE_POLYGON, p_WAnkle_xy=[0.0, 0.0])


def dance_margin(path, sole: SolePolygon) -> float:
    """Smallest distance inside the sole along the ZMP path, m (< 0: outside)."""
    return float(-np.max(sole.h(path)))


def zmp_path(plant, context, masses, q, v, a) -> np.ndarray:
    """The nominal ZMP (rows) at the states (q, v) and accelerations a."""
    path = np.empty((len(q), 2))
    for k in range(len(q)):
        plant.SetPositions(context, q[k])
        plant.SetVelocities(context, v[k])
        path[k] = CalcPointMassZmpMap(plant, context, masses).zmp(a[k])
    return path


def sdf_zmp_path(sdf: str, times) -> np.ndarray:
    """The nominal ZMP along the dance for a model given as SDF text, with
    the masses as the model writes them."""
    plant = build_plant(sdf)
    return zmp_path(plant, plant.CreateDefaultContext(), point_masses(plant), *dance_samples(times))


def knee_hyperextension_rad(layout: Layout, offsets_deg, q3) -> float:
    """A human knee only flexes: the thigh turns backwards relative to the
    shank, a negative rotation about the ground-fixed +y axis at zero yaw.
    Returns the largest rotation the other way over the samples q3 (rad)."""
    about_plus_y = layout.knee_sign * (np.asarray(q3) + math.radians(offsets_deg[2]))
    return float(max(0.0, np.max(about_plus_y)))


class StructureEvaluator:
    """Dance margins of one structure for any offsets and CoM fractions, on
    one plant built with zero offsets. An offset o_i is a fixed rotation about
    joint i's own axis, so the model with offsets at q is this plant at q + o
    (exact); the CoM fractions only move the PointMass list."""

    def __init__(self, structure: Layout, times, *, knee_rule: bool, sole: SolePolygon):
        self.structure = structure
        self.knee_rule = knee_rule
        self.sole = sole
        self.plant = build_plant(sdf_text(structure))
        self.context = self.plant.CreateDefaultContext()
        self.q, self.v, self.a = dance_samples(np.asarray(times))
        self._bodies = {
            self.plant.get_body(pm.body_index).name(): pm for pm in point_masses(self.plant)
        }
        self.evaluations = 0  # margins computed (the search's size)

    def masses(self, fractions) -> list[PointMass]:
        """The model's point masses, those on a segment moved to the fractions."""
        heights = point_mass_heights(fractions)
        result = []
        for name, pm in self._bodies.items():
            if name in heights:
                pm = replace(pm, p_BoBcm_B=np.array([0.0, 0.0, heights[name]]))
            result.append(pm)
        return result

    def margin(self, offsets_deg, fractions) -> float:
        """The dance margin, m; with the knee rule a layout whose knee bends
        the wrong way scores below -1 m (infeasible, README step 4), the more
        the worse."""
        self.evaluations += 1
        wrong_way = knee_hyperextension_rad(self.structure, offsets_deg, self.q[:, 2])
        if self.knee_rule and wrong_way > 0.0:
            return -1.0 - wrong_way
        q = self.q + np.radians(offsets_deg)
        path = zmp_path(self.plant, self.context, self.masses(fractions), q, self.v, self.a)
        return dance_margin(path, self.sole)


# Continuous parameters in the unit box ------------------------------------------


def to_params(x) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Offsets (deg) and CoM fractions for a point x of the unit box [0, 1]^11."""
    x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    bounds = np.array(OFFSET_BOUNDS_DEG, dtype=float)
    lo, hi = bounds[:, 0], bounds[:, 1]
    n = len(OFFSET_BOUNDS_DEG)
    offsets = lo + x[:n] * (hi - lo)
    f_lo, f_hi = COM_FRACTION_BOUNDS
    fractions = f_lo + x[n:] * (f_hi - f_lo)
    return tuple(float(v) for v in offsets), tuple(float(v) for v in fractions)


def with_params(structure: Layout, x) -> Layout:
    offsets, fractions = to_params(x)
    # Rounded to what the SDF text writes (0.01 deg, 0.1 % of a link).
    return replace(
        structure,
        offsets_deg=tuple(round(v, 2) for v in offsets),
        com_fractions=tuple(round(v, 3) for v in fractions),
    )


def nelder_mead(fun, x0, *, step: float = 0.15, iterations: int = 150):
    """Minimise fun over the unit box [0, 1]^n by Nelder-Mead; returns (x, fun(x)).

    The textbook simplex method (Nelder and Mead, 1965) with reflection 1,
    expansion 2, one inside contraction 1/2 (no outside contraction) and
    shrink 1/2 towards the best point; trial points are clipped to the box.
    The start simplex is x0 and x0 + step along each axis (- step where + would
    leave the box). A fixed number of iterations and no convergence test, so
    a run is deterministic.

    Hand-written on purpose: scipy is no dependency, the cost (a minimum over
    the dance) is non-smooth, which suits none of pydrake's gradient solvers
    (SNOPT, IPOPT), and another derivative-free method (NLopt's, through
    pydrake.solvers) would reach other optima than the committed layout.
    """
    n = len(x0)
    simplex = [np.clip(np.asarray(x0, dtype=float), 0, 1)]
    for i in range(n):
        x = simplex[0].copy()
        x[i] = x[i] + step if x[i] + step <= 1 else x[i] - step
        simplex.append(x)
    values = [fun(x) for x in simplex]
    for _ in range(iterations):
        order = np.argsort(values)
        simplex = [simplex[i] for i in order]
        values = [values[i] for i in order]
        centroid = np.mean(simplex[:-1], axis=0)
        worst = simplex[-1]
        xr = np.clip(centroid + (centroid - worst), 0, 1)  # reflection
        fr = fun(xr)
        if fr < values[0]:
            xe = np.clip(centroid + 2 * (centroid - worst), 0, 1)  # expansion
            fe = fun(xe)
            simplex[-1], values[-1] = (xe, fe) if fe < fr else (xr, fr)
        elif fr < values[-2]:
            simplex[-1], values[-1] = xr, fr
        else:
            xc = np.clip(centroid + 0.5 * (worst - centroid), 0, 1)  # contraction
            fc = fun(xc)
            if fc < values[-1]:
                simplex[-1], values[-1] = xc, fc
            else:  # shrink towards the best
                best = simplex[0]
                simplex = [best] + [best + 0.5 * (x - best) for x in simplex[1:]]
                values = [values[0]] + [fun(x) for x in simplex[1:]]
    k = int(np.argmin(values))
    return simplex[k], values[k]


# Criterion 2: pushes (full simulations) -----------------------------------------

SUMMARY_KEYS = (
    "outcome",
    "fall_time_s",
    "fall_reason",
    "zmp_left_sole",
    "final_tracking_error_deg",
)


def push_summary(model_file: str, pushes, duration_s: float) -> dict:
    """Summary of the dance under invariance control with the given pushes
    ((time_s, impulse_Ns) at the middle of the torso): the scenario
    seven_dof_strong_push with its model, pushes and duration replaced."""
    base = load_scenario("seven_dof_strong_push")
    push = base.pushes[0]  # an instance of the scenario's push type
    scenario = vary(
        base,
        {
            "robot.model_file": model_file,
            "duration_s": duration_s,
            "pushes": [
                replace(
                    push,
                    time_s=t,
                    impulse_Ns=list(J),
                    duration_s=PUSH_DURATION_S,
                    body="torso",
                    p_BoBq_B=list(P_TORSO_MIDDLE),
                )
                for t, J in pushes
            ],
        },
    )
    return simulate(scenario).summary


def thesis_push_outcomes(model_file: str) -> dict:
    two = push_summary(model_file, TWO_PUSHES, TWO_PUSHES_RUN_S)
    strong = push_summary(model_file, STRONG_PUSH, STRONG_PUSH_RUN_S)
    # The thesis's three outcomes, each matched or not: the 2.6 N·s x push is
    # outlived (the run is up past the y push at 3 s), the y push too, and the
    # 3.0 N·s push makes it fall.
    matched = [outlived_x_push(two), two["outcome"] == "balanced", strong["outcome"] == "fell"]
    return {
        "two_pushes": {k: two[k] for k in SUMMARY_KEYS},
        "strong_push": {k: strong[k] for k in SUMMARY_KEYS},
        "thesis_outcomes_matched": int(sum(matched)),
        "thesis_like": all(matched),
    }


def outlived_x_push(two_pushes: dict) -> bool:
    """Whether the two-push run was still up at the y push (3 s)."""
    return two_pushes["outcome"] == "balanced" or two_pushes["fall_time_s"] > TWO_PUSHES[1][0]


def x_push_threshold(model_file: str, *, lo: float, hi: float, tol: float) -> dict:
    """Largest x-impulse at 1 s survived over 4 s, to tol, with every run."""
    runs = []

    def survives(impulse: float) -> bool:
        s = push_summary(
            model_file, ((THRESHOLD_PUSH_TIME_S, (impulse, 0.0, 0.0)),), THRESHOLD_RUN_S
        )
        runs.append((impulse, s["outcome"], s["fall_reason"], s["fall_time_s"]))
        return s["outcome"] == "balanced"

    survived, fell = bisect(survives, lo, hi, tol, decimals=6)
    note = "" if survived is not None and fell is not None else "(not bracketed)"
    return {"threshold_Ns": survived, "first_fall_Ns": fell, "note": note, "runs": runs}


# The search ----------------------------------------------------------------------


@dataclass(frozen=True)
class Candidate:
    layout: Layout
    margin_m: float
    extra: dict = field(default_factory=dict)

    def record(self) -> dict:
        return {
            "label": self.layout.label(),
            "layout": asdict(self.layout),
            "margin_m": self.margin_m,
            **self.extra,
        }

    def describe(self) -> str:
        lay = self.layout
        return (
            f"{lay.label():44s} dance margin {1e3 * self.margin_m:7.2f} mm  "
            f"offsets {[round(v, 1) for v in lay.offsets_deg]} "
            f"com {[round(v, 3) for v in lay.com_fractions]}"
        )


@dataclass(frozen=True)
class Settings:
    """The search's size (defaults: the committed choice's run)."""

    seed: int = 20261212
    samples: int = 48
    grid: int = 50
    refine: int = 16
    starts: int = 4
    iterations: int = 200
    run_s: float = 8.0
    screen: int = 64
    bisect: int = 3
    push_lo: float = 0.5
    push_hi: float = 4.0
    push_tol: float = 0.05
    knee_rule: bool = True


def log(*args) -> None:
    print(*args, flush=True)


def sample_structures(settings: Settings, sole: SolePolygon):
    """Stage 1. Returns the structures ranked by their best sample, each with
    its samples ranked [(margin, x)], the evaluators and a row per structure."""
    rng = np.random.default_rng(settings.seed)
    times = np.arange(settings.grid) / (settings.grid * DANCE_FREQUENCY_HZ)  # one period
    structures = all_structures(knee_rule=settings.knee_rule)
    log(
        f"stage 1: {len(structures)} structures x {settings.samples} samples "
        f"(dance margin at {settings.grid} points of one period)"
    )
    unit_samples = rng.random((settings.samples, N_PARAMS))
    unit_samples[0] = 0.5  # the box centre: no offsets, CoMs mid-link
    ranked, evaluators, rows = [], {}, []
    for structure in structures:
        ev = StructureEvaluator(structure, times, knee_rule=settings.knee_rule, sole=sole)
        evaluators[structure] = ev
        margins = np.array([ev.margin(*to_params(x)) for x in unit_samples])
        order = np.argsort(-margins, kind="stable")
        ranked.append((structure, [(margins[i], unit_samples[i]) for i in order]))
        centre = ev.margin(*to_params(np.full(N_PARAMS, 0.5)))
        inside = int(np.sum(margins > 0))
        rows.append(
            {
                "label": structure.label(),
                "centre_margin_m": centre,
                "best_sample_margin_m": float(margins[order[0]]),
                "samples_inside": inside,
            }
        )
        log(
            f"  {structure.label():44s} no offsets, CoMs mid-link {1e3 * centre:8.2f} mm;"
            f" best sample {1e3 * margins[order[0]]:8.2f} mm; {inside} samples inside"
        )
    ranked.sort(key=lambda item: -item[1][0][0])
    return ranked, evaluators, rows


def refine(ranked, evaluators, settings: Settings) -> list[Candidate]:
    """Stage 2: Nelder-Mead from the best samples of the best structures."""
    log(
        f"stage 2: Nelder-Mead from the best {settings.starts} samples of the best "
        f"{settings.refine} structures"
    )
    refined = []
    for structure, samples in ranked[: settings.refine]:
        ev = evaluators[structure]
        for _, x0 in samples[: settings.starts]:
            x, value = nelder_mead(
                lambda x, ev=ev: -ev.margin(*to_params(x)), x0, iterations=settings.iterations
            )
            refined.append(Candidate(with_params(structure, x), -value))
            log(f"  {refined[-1].describe()}")
    return refined


def verify(refined: list[Candidate], settings: Settings, sole: SolePolygon) -> list[Candidate]:
    """Stage 3: each optimum rebuilt from its SDF text, checked at 1 kHz;
    sorted by margin."""
    log(f"stage 3: SDF text rebuilt, dance margin at 1 kHz over {settings.run_s} s")
    verified = []
    for cand in refined:
        path = sdf_zmp_path(sdf_text(cand.layout), np.arange(0.0, settings.run_s, 0.001))
        extra = {
            "zmp_x_range_m": [float(path[:, 0].min()), float(path[:, 0].max())],
            "zmp_y_range_m": [float(path[:, 1].min()), float(path[:, 1].max())],
        }
        verified.append(Candidate(cand.layout, dance_margin(path, sole), extra))
    verified.sort(key=lambda c: -c.margin_m)
    for rank, cand in enumerate(verified):
        log(f"  [{rank:2d}] {cand.describe()}")
    return verified


def screen_pushes(feasible: list[Candidate], settings: Settings, folder: Path) -> list[Candidate]:
    """Stages 4 and 5 on the best dance-feasible candidates (SDF files in folder)."""
    screened = feasible[: settings.screen]
    files = []
    for rank, cand in enumerate(screened):
        files.append(folder / f"candidate_{rank}.sdf")
        files[-1].write_text(sdf_text(cand.layout), encoding="utf-8")
    log(
        "stage 4: thesis pushes (2.6 N·s x at 1 s + 2.3 N·s y at 3 s; 3.0 N·s x "
        f"at 1 s) on the best {len(screened)}"
    )
    pushed = []
    for rank, (cand, path) in enumerate(zip(screened, files, strict=True)):
        cand = replace(cand, extra={**cand.extra, **thesis_push_outcomes(str(path))})
        pushed.append(cand)
        two, strong = cand.extra["two_pushes"], cand.extra["strong_push"]
        log(
            f"  [{rank:2d}] {cand.layout.label():44s} {1e3 * cand.margin_m:6.2f} mm"
            f"  two pushes: {two['outcome']:8s} ({two['fall_reason']} at "
            f"{two['fall_time_s']} s)  3.0 N·s: {strong['outcome']:8s} "
            f"({strong['fall_reason']} at {strong['fall_time_s']} s)"
            + ("  THESIS-LIKE" if cand.extra["thesis_like"] else "")
        )
    # Stage 5: the best few by dance margin, the thesis-like ones, and those
    # whose two-push run outlived the 2.6 N·s x push (fell only after the y push).
    to_bisect = sorted(
        set(range(min(settings.bisect, len(pushed))))
        | {r for r, c in enumerate(pushed) if c.extra["thesis_like"]}
        | {r for r, c in enumerate(pushed) if outlived_x_push(c.extra["two_pushes"])}
    )
    log(
        f"stage 5: x-push threshold (bisection in [{settings.push_lo}, {settings.push_hi}] "
        f"to {settings.push_tol} N·s) for ranks {to_bisect}"
    )
    for rank in to_bisect:
        cand = pushed[rank]
        xp = x_push_threshold(
            str(files[rank]), lo=settings.push_lo, hi=settings.push_hi, tol=settings.push_tol
        )
        pushed[rank] = replace(cand, extra={**cand.extra, "x_push": xp})
        log(
            f"  [{rank:2d}] {cand.layout.label():44s} {1e3 * cand.margin_m:6.2f} mm"
            f"  largest x-push survived {xp['threshold_Ns']} N·s, first fall "
            f"{xp['first_fall_Ns']} N·s {xp['note']}"
        )
    return pushed


def choose(screened: list[Candidate], verified: list[Candidate]) -> tuple[Candidate, str]:
    """Most of the thesis's push outcomes matched (criterion 2 among the
    dance-feasible), then the best dance margin (criterion 1)."""
    if not screened:
        return verified[0], "best dance margin (none keeps the dance inside)"
    chosen = max(screened, key=lambda c: (c.extra["thesis_outcomes_matched"], c.margin_m))
    matched = chosen.extra["thesis_outcomes_matched"]
    return chosen, (
        f"{matched} of the thesis's 3 push outcomes matched (the most of any screened), "
        "then the best dance margin"
    )


def search(settings: Settings) -> tuple[Layout, dict]:
    """All five stages; returns the chosen layout and every result (JSON-ready)."""
    start = time.perf_counter()

    def clock() -> str:
        return f"{time.perf_counter() - start:.1f} s"

    sole = thesis_sole()
    ranked, evaluators, rows = sample_structures(settings, sole)

    def evaluations() -> int:
        return sum(ev.evaluations for ev in evaluators.values())

    log(f"stage 1 done at {clock()}: {evaluations()} layouts")
    refined = refine(ranked, evaluators, settings)
    log(f"stage 2 done at {clock()}: {evaluations()} layouts in stages 1-2")
    verified = verify(refined, settings, sole)
    feasible = [c for c in verified if c.margin_m > 0]
    log(f"stage 3 done at {clock()}: {len(feasible)} of {len(verified)} inside")
    with tempfile.TemporaryDirectory() as folder:
        screened = screen_pushes(feasible, settings, Path(folder))
    log(f"stages 4-5 done at {clock()}")
    chosen, why = choose(screened, verified)
    simulations = sum(2 + len(c.extra.get("x_push", {}).get("runs", ())) for c in screened)
    log(f"chosen: {why}:\n  {chosen.describe()}")
    log(json.dumps(chosen.record()))
    log(
        f"total {clock()}: {evaluations()} layouts' dance margins, "
        f"{len(verified)} optima rebuilt, {simulations} full simulations"
    )
    return chosen.layout, {
        "settings": asdict(settings),
        "wall_s": time.perf_counter() - start,
        "structures": rows,
        "candidates": [c.record() for c in verified],
        "screened": [c.record() for c in screened],
        "chosen": {"why": why, **chosen.record()},
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--write", type=Path, metavar="PATH", help="write CHOSEN_LAYOUT's SDF")
    parser.add_argument("--search", action="store_true", help="run the search (slow)")
    defaults = Settings()
    group = parser.add_argument_group("search settings (with --search; stage numbers)")
    group.add_argument("--seed", type=int, default=defaults.seed)
    group.add_argument("--samples", type=int, default=defaults.samples, help="per structure (1)")
    group.add_argument("--grid", type=int, default=defaults.grid, help="dance points/period (1-2)")
    group.add_argument("--refine", type=int, default=defaults.refine, help="structures (2)")
    group.add_argument("--starts", type=int, default=defaults.starts, help="Nelder-Mead each (2)")
    group.add_argument("--iterations", type=int, default=defaults.iterations, help="Nelder-Mead")
    group.add_argument("--run-s", type=float, default=defaults.run_s, help="run checked (3), s")
    group.add_argument("--screen", type=int, default=defaults.screen, help="candidates pushed (4)")
    group.add_argument("--bisect", type=int, default=defaults.bisect, help="best bisected (5)")
    group.add_argument("--push-lo", type=float, default=defaults.push_lo)
    group.add_argument("--push-hi", type=float, default=defaults.push_hi)
    group.add_argument("--push-tol", type=float, default=defaults.push_tol)
    group.add_argument(
        "--any-knee", action="store_true", help="allow a knee that bends backwards (not chosen)"
    )
    group.add_argument("--json-out", type=Path, help="write all results here (JSON)")
    args = parser.parse_args(argv)
    if not (args.write or args.search):
        parser.error("give --write PATH and/or --search")
    if args.write:
        args.write.write_text(sdf_text(CHOSEN_LAYOUT), encoding="utf-8")
        print(f"wrote {args.write} ({CHOSEN_LAYOUT.label()})")
    if not args.search:
        return 0
    settings = Settings(
        **{
            f.name: getattr(args, f.name)
            for f in dataclasses.fields(Settings)
            if f.name != "knee_rule"
        },
        knee_rule=not args.any_knee,
    )
    chosen, result = search(settings)
    if args.json_out:
        args.json_out.write_text(json.dumps(result, indent=1))
    print(f"chosen layout:\n  {chosen!r}")
    if chosen == CHOSEN_LAYOUT:
        print("= CHOSEN_LAYOUT (the committed sdf/seven_dof_humanoid.sdf)")
        return 0
    print("differs from CHOSEN_LAYOUT: paste it there to commit it, then --write the SDF")
    return 1


if __name__ == "__main__":
    raise SystemExit(main())
