"""Search the layout of the reconstructed 7-DOF humanoid (thesis section 4.2).

The thesis's figures that fix the 7-DOF robot's joint axes and where each
length and point mass sits are missing; ``sdf/README.md`` reconstructs them.
This script re-derives the choices that README leaves to numbers:

- the sign of every joint axis (which way each joint turns for a positive
  dance angle) and the shoulder joints' axes,
- a constant zero-posture offset per joint (built into the model as a fixed
  rotation, so the dance values q_des stay exactly the thesis's),
- where each point mass sits along its link (35 %–65 % of the link).

Criterion 1 (the thesis's dance): under perfect tracking (started on the
trajectory, q̈ = u_nom = q̈_des) the nominal ZMP at time t is the ZMP map at
(q_des(t), q̇_des(t)) evaluated at u = q̈_des(t). The dance margin is the
smallest distance of that ZMP inside the sole over the run (negative =
outside). Criterion 2 (second, among dance-feasible layouts): the largest
x-push at the middle of the torso at t = 1 s that the invariance controller
survives, bisected with full simulations.

Stages, all deterministic (seeded):
  1. every discrete structure (axis signs x shoulder axes): ``--samples``
     random continuous parameter sets, dance margin of each;
  2. the best ``--refine`` structures: Nelder–Mead from their best samples;
  3. the best candidates rebuilt from their SDF text and re-checked at the
     control period over the whole run;
  4. the best ``--push-candidates`` distinct structures: x-push threshold
     (bisection), then the thesis's two pushes and its strong push.

Usage:
  .venv/bin/python scripts/search_seven_dof_layout.py              # full search
  .venv/bin/python scripts/search_seven_dof_layout.py --write sdf/seven_dof_humanoid.sdf
      (writes the chosen layout's SDF; --choose RANK picks another row of stage 4)
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import tempfile
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_ivc.scenario import THESIS_SOLE_POLYGON
from drake_ivc.sole import SolePolygon
from drake_ivc.zmp import CalcZmpAffineMap, PointMass, point_masses

# Thesis numbers (reference/thesis_parameters.yaml, seven_dof block). -----------
H1_SHANK_M = 0.4  # h1
H2_SHOULDER_WIDTH_M = 0.2  # h2
H3_THIGH_M = 0.4  # h3
H4_ARM_M = 0.2  # h4
H5_TORSO_M = 0.3  # h5
H_ANKLE_M = 0.025  # h_ankle
LINK_MASS_KG = 1.0  # m0 .. m7
DANCE_AMPLITUDE_DEG = np.array([2.5, 10, -10, 0, -10, 20, -20])
DANCE_OFFSET_DEG = np.array([5, 20, -20, 0, 20, -90, -90])
DANCE_FREQUENCY_HZ = 1.0
GRAVITY = [0.0, 0.0, -9.80665]
# The foot's mass: the sole polygon's area centroid at half the ankle height
# (as in sdf/two_dof_pendulum.sdf).
FOOT_COM = (0.069696, 0.0, 0.0125)

JOINT_NAMES = [f"q{i}" for i in range(1, 8)]
# Search box of the continuous parameters (README step 5 and 6).
OFFSET_BOUNDS_DEG = np.array(
    [
        [-10, 10],  # o1 ankle yaw
        [-30, 30],  # o2 ankle pitch
        [-30, 30],  # o3 knee
        [-10, 10],  # o4 hip roll
        [-30, 30],  # o5 hip pitch
        [-45, 45],  # o6 left shoulder
        [-45, 45],  # o7 right shoulder
    ],
    dtype=float,
)
COM_FRACTION_BOUNDS = (0.35, 0.65)  # of each link with a length
COM_NAMES = ("shank", "thigh", "torso", "arm")
AXIS_VECTORS = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0)}
# Shoulder axes with which an arm at the dance's -90° points forward, back or
# outward; "+x" on the left arm (and "-x" on the right) would point it through
# the torso to the other side, which README step 4 excludes.
LEFT_ARM_AXES = ("+y", "-y", "-x")
RIGHT_ARM_AXES = ("+y", "-y", "+x")


@dataclass(frozen=True)
class Layout:
    """One reconstruction of the 7-DOF robot (README steps 2–6)."""

    # Signs of the axes: q1 about ±z (ankle yaw), q2/q3/q5 about ±y (ankle
    # pitch, knee, hip pitch); q4 (hip roll) is about +x always.
    yaw_sign: int = 1
    ankle_pitch_sign: int = 1
    knee_sign: int = 1
    hip_pitch_sign: int = 1
    left_arm_axis: str = "+y"
    right_arm_axis: str = "+y"
    # Zero-posture offsets o_i, degrees: the physical joint angle is q_i + o_i.
    offsets_deg: tuple = (0.0,) * 7
    # Point mass along shank, thigh, torso and arms (fraction of the length).
    com_fractions: tuple = (0.5, 0.5, 0.5, 0.5)

    def structure(self) -> tuple:
        return (
            self.yaw_sign,
            self.ankle_pitch_sign,
            self.knee_sign,
            self.hip_pitch_sign,
            self.left_arm_axis,
            self.right_arm_axis,
        )

    def axes(self) -> list[tuple]:
        s = self
        return [
            (0, 0, s.yaw_sign),
            (0, s.ankle_pitch_sign, 0),
            (0, s.knee_sign, 0),
            (1, 0, 0),
            (0, s.hip_pitch_sign, 0),
            AXIS_VECTORS[s.left_arm_axis],
            AXIS_VECTORS[s.right_arm_axis],
        ]

    def label(self) -> str:
        sign = {1: "+", -1: "-"}
        return (
            f"yaw{sign[self.yaw_sign]}z ankle{sign[self.ankle_pitch_sign]}y "
            f"knee{sign[self.knee_sign]}y hip{sign[self.hip_pitch_sign]}y "
            f"arms L{self.left_arm_axis} R{self.right_arm_axis}"
        )


def all_structures() -> list[Layout]:
    out = []
    for yaw, ankle, knee, hip in itertools.product((1, -1), repeat=4):
        for left, right in itertools.product(LEFT_ARM_AXES, RIGHT_ARM_AXES):
            out.append(Layout(yaw, ankle, knee, hip, left, right))
    return out


# The model as SDF text ---------------------------------------------------------

_ZERO_INERTIA = (
    "<inertia><ixx>0</ixx><ixy>0</ixy><ixz>0</ixz>"
    "<iyy>0</iyy><iyz>0</iyz><izz>0</izz></inertia>"
)


def _num(x: float) -> str:
    """A short exact-enough decimal (offsets are printed to 1e-4 degree)."""
    text = f"{x:.4f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _rotation_about(axis, angle_deg: float) -> str:
    """Roll-pitch-yaw (degrees) of a rotation by angle about a signed
    coordinate axis (one nonzero entry of rpy, so it is exact)."""
    rpy = [a * angle_deg for a in axis]
    return " ".join(_num(v) for v in rpy)


def _axis_text(axis) -> str:
    return " ".join(str(int(a)) for a in axis)


def sdf_text(layout: Layout) -> str:
    """The layout as an SDFormat 1.9 model, every number commented."""
    o = layout.offsets_deg
    f_shank, f_thigh, f_torso, f_arm = layout.com_fractions
    ax = layout.axes()
    half_width = H2_SHOULDER_WIDTH_M / 2

    def point_mass(xyz: str, comment: str) -> str:
        return f"""      <inertial>
        <!-- {comment} -->
        <pose>{xyz} 0 0 0</pose>
        <mass>{LINK_MASS_KG:g}</mass>
        {_ZERO_INERTIA}
      </inertial>"""

    def segment(name: str, length: float, down: bool, radius: float = 0.012) -> str:
        z = -length / 2 if down else length / 2
        return f"""      <visual name="{name}">
        <pose>0 0 {_num(z)} 0 0 0</pose>
        <geometry><cylinder><radius>{radius}</radius><length>{_num(length)}</length></cylinder></geometry>
      </visual>"""

    def mass_sphere(xyz: str) -> str:
        return f"""      <visual name="mass">
        <pose>{xyz} 0 0 0</pose>
        <geometry><sphere><radius>0.03</radius></sphere></geometry>
      </visual>"""

    def joint(name, parent, child, axis, comment) -> str:
        return f"""    <!-- {comment} -->
    <joint name="{name}" type="revolute">
      <parent>{parent}</parent>
      <child>{child}</child>
      <axis>
        <xyz>{_axis_text(axis)}</xyz>
        <dynamics><damping>0</damping></dynamics>
      </axis>
    </joint>"""

    def pose(parent, xyz, axis, offset_deg, what) -> str:
        return f"""      <!-- {what}; rotated by the zero-posture offset
           {_num(offset_deg)} deg about the joint axis (reconstruction choice,
           see README step 6), so the joint angle is the dance's q_des. -->
      <pose relative_to="{parent}" degrees="true">{xyz} {_rotation_about(axis, offset_deg)}</pose>"""

    zs, zt, ztor, za = (
        _num(f_shank * H1_SHANK_M),
        _num(f_thigh * H3_THIGH_M),
        _num(f_torso * H5_TORSO_M),
        _num(-f_arm * H4_ARM_M),
    )
    return f"""<?xml version="1.0"?>
<!--
  The 7-DOF humanoid-like robot of the thesis, section 4.2 (tables A.3/A.4),
  RECONSTRUCTED: the thesis's figures that fix its joint axes and where each
  length and mass sits are not available. sdf/README.md derives every choice
  in numbered steps; scripts/search_seven_dof_layout.py re-derives the numeric
  ones (generated by it: {layout.label()}).

  Tree (README step 2): foot =q1 ankle yaw= ankle_yaw_link =q2 ankle pitch=
  shank =q3 knee= thigh =q4 hip roll= pelvis =q5 hip pitch= torso, and on the
  torso =q6= left_arm, =q7= right_arm. Joints q1..q7 in the dance's order.

  Ground frame = world: origin on the ground, z up, x forward (towards the
  toe), y to the left. The stance foot is welded to the world (the thesis
  watches the ZMP instead of simulating contact).

  Point masses: each <inertial> writes its rotational inertia out as zero,
  because SDFormat defaults a missing inertia to 1 kg·m² (the thesis treats
  every link as a point mass). Link poses are relative to the parent link;
  angles in poses are in degrees (degrees="true").
-->
<sdf version="1.9">
  <model name="seven_dof_humanoid">
    <link name="foot">
      <inertial>
        <!-- m0 = 1 kg (table A.3). The thesis does not say where the foot's
             mass sits; as for the 2-DOF model, at the sole polygon's area
             centroid (x = 0.069696 m, y = 0; table A.1, shoelace formula) at
             half the ankle height (0.025 / 2 m). See README step 1. -->
        <pose>{FOOT_COM[0]} {_num(FOOT_COM[1])} {FOOT_COM[2]} 0 0 0</pose>
        <mass>{LINK_MASS_KG:g}</mass>
        {_ZERO_INERTIA}
      </inertial>
      <visual name="sole">
        <!-- Drawing only: a box spanning the sole polygon's extent
             (x from -0.050 to 0.197 m, y ±0.050 m, table A.1). -->
        <pose>0.0735 0 0.0125 0 0 0</pose>
        <geometry><box><size>0.247 0.1 0.025</size></box></geometry>
      </visual>
    </link>

    <joint name="stance_weld" type="fixed">
      <parent>world</parent>
      <child>foot</child>
    </joint>

    <link name="ankle_yaw_link">
      <!-- The ankle, h_ankle = 0.025 m above the ground origin (table A.3);
           no offset (README step 6). -->
      <pose relative_to="foot" degrees="true">0 0 {H_ANKLE_M} {_rotation_about(ax[0], o[0])}</pose>
{point_mass("0 0 0", "m1 = 1 kg (table A.3). This link has no length (q1 and q2 meet at the ankle, README step 3): its point mass sits at the ankle (README step 5).")}
{mass_sphere("0 0 0")}
    </link>

{joint("q1", "foot", "ankle_yaw_link", ax[0], "q1: ankle yaw, about the vertical axis (reconstruction choice, see README step 2; sign: step 6).")}

    <link name="shank">
{pose("ankle_yaw_link", "0 0 0", ax[1], o[1], "At the ankle")}
{point_mass(f"0 0 {zs}", f"m2 = 1 kg (table A.3) at {_num(100 * f_shank)} % of the shank h1 = 0.4 m (reconstruction choice, see README step 5).")}
{segment("shank", H1_SHANK_M, down=False)}
{mass_sphere(f"0 0 {zs}")}
    </link>

{joint("q2", "ankle_yaw_link", "shank", ax[1], "q2: ankle pitch (reconstruction choice, see README step 2; sign: step 6).")}

    <link name="thigh">
{pose("shank", f"0 0 {H1_SHANK_M}", ax[2], o[2], "The knee, at the shank's end h1 = 0.4 m (table A.3, README step 3)")}
{point_mass(f"0 0 {zt}", f"m3 = 1 kg (table A.3) at {_num(100 * f_thigh)} % of the thigh h3 = 0.4 m (reconstruction choice, see README step 5).")}
{segment("thigh", H3_THIGH_M, down=False)}
{mass_sphere(f"0 0 {zt}")}
    </link>

{joint("q3", "shank", "thigh", ax[2], "q3: knee pitch (reconstruction choice, see README step 2; sign: step 6).")}

    <link name="pelvis">
{pose("thigh", f"0 0 {H3_THIGH_M}", ax[3], o[3], "The hip, at the thigh's end h3 = 0.4 m (table A.3, README step 3)")}
{point_mass("0 0 0", "m4 = 1 kg (table A.3). This link has no length (q4 and q5 meet at the hip, README step 3): its point mass sits at the hip (README step 5).")}
{mass_sphere("0 0 0")}
    </link>

{joint("q4", "thigh", "pelvis", ax[3], "q4: hip roll, about the pelvis's x axis (reconstruction choice, see README step 2).")}

    <link name="torso">
{pose("pelvis", "0 0 0", ax[4], o[4], "The torso frame's origin is the hip; the torso runs along its +z for h5 = 0.3 m, so its middle is (0, 0, 0.15) in this frame, where the scenarios push (README step 8)")}
{point_mass(f"0 0 {ztor}", f"m5 = 1 kg (table A.3) at {_num(100 * f_torso)} % of the torso h5 = 0.3 m (reconstruction choice, see README step 5).")}
{segment("torso", H5_TORSO_M, down=False, radius=0.02)}
      <visual name="shoulders">
        <!-- Drawing only: the shoulder bar, width h2 = 0.2 m (table A.3),
             at the torso's top h5 = 0.3 m, along y (rolled 90 deg). -->
        <pose degrees="true">0 0 {H5_TORSO_M} 90 0 0</pose>
        <geometry><cylinder><radius>0.012</radius><length>{H2_SHOULDER_WIDTH_M}</length></cylinder></geometry>
      </visual>
{mass_sphere(f"0 0 {ztor}")}
    </link>

{joint("q5", "pelvis", "torso", ax[4], "q5: hip pitch (reconstruction choice, see README step 2; sign: step 6).")}

    <link name="left_arm">
{pose("torso", f"0 {_num(half_width)} {H5_TORSO_M}", ax[5], o[5], "The left shoulder, at the torso's top h5 = 0.3 m and half the shoulder width h2 / 2 = 0.1 m to the left (table A.3, README step 3); at zero posture the arm hangs along -z (README step 4)")}
{point_mass(f"0 0 {za}", f"m6 = 1 kg (table A.3) at {_num(100 * f_arm)} % of the arm h4 = 0.2 m (reconstruction choice, see README step 5).")}
{segment("arm", H4_ARM_M, down=True)}
{mass_sphere(f"0 0 {za}")}
    </link>

{joint("q6", "torso", "left_arm", ax[5], "q6: left shoulder (reconstruction choice, see README step 4).")}

    <link name="right_arm">
{pose("torso", f"0 {_num(-half_width)} {H5_TORSO_M}", ax[6], o[6], "The right shoulder, at the torso's top h5 = 0.3 m and h2 / 2 = 0.1 m to the right (table A.3, README step 3); at zero posture the arm hangs along -z (README step 4)")}
{point_mass(f"0 0 {za}", f"m7 = 1 kg (table A.3) at {_num(100 * f_arm)} % of the arm h4 = 0.2 m (reconstruction choice, see README step 5).")}
{segment("arm", H4_ARM_M, down=True)}
{mass_sphere(f"0 0 {za}")}
    </link>

{joint("q7", "torso", "right_arm", ax[6], "q7: right shoulder (reconstruction choice, see README step 4).")}
  </model>
</sdf>
"""


# Plants and the dance margin ---------------------------------------------------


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
    """q_des, q̇_des, q̈_des at the given times (rows)."""
    A = np.radians(DANCE_AMPLITUDE_DEG)
    c = np.radians(DANCE_OFFSET_DEG)
    w = 2 * math.pi * DANCE_FREQUENCY_HZ
    s, co = np.sin(w * times)[:, None], np.cos(w * times)[:, None]
    return A * s + c, A * w * co, -A * w * w * s


SOLE = SolePolygon(vertices=THESIS_SOLE_POLYGON, p_WAnkle_xy=[0.0, 0.0])


class StructureEvaluator:
    """Dance margins of one discrete structure for any offsets and CoM
    fractions, on one plant built with zero offsets. An offset o_i is a fixed
    rotation about joint i's own axis, so the model with offsets at q is this
    plant at q + o (exact); the CoM fractions only move the PointMass list."""

    def __init__(self, structure: Layout, times):
        self.structure = structure
        self.plant = build_plant(sdf_text(structure))
        self.context = self.plant.CreateDefaultContext()
        self.q, self.v, self.a = dance_samples(np.asarray(times))
        base = point_masses(self.plant)
        self._bodies = {self.plant.get_body(pm.body_index).name(): pm for pm in base}

    def masses(self, fractions) -> list[PointMass]:
        f_shank, f_thigh, f_torso, f_arm = fractions
        place = {
            "shank": (0, 0, f_shank * H1_SHANK_M),
            "thigh": (0, 0, f_thigh * H3_THIGH_M),
            "torso": (0, 0, f_torso * H5_TORSO_M),
            "left_arm": (0, 0, -f_arm * H4_ARM_M),
            "right_arm": (0, 0, -f_arm * H4_ARM_M),
        }
        out = []
        for name, pm in self._bodies.items():
            p = np.array(place.get(name, pm.p_BoBcm_B), dtype=float)
            out.append(PointMass(pm.body_index, pm.mass, p))
        return out

    def zmp_path(self, offsets_deg, fractions) -> np.ndarray:
        masses = self.masses(fractions)
        o = np.radians(offsets_deg)
        path = np.empty((len(self.q), 2))
        for k in range(len(self.q)):
            self.plant.SetPositions(self.context, self.q[k] + o)
            self.plant.SetVelocities(self.context, self.v[k])
            path[k] = CalcZmpAffineMap(self.plant, self.context, masses).zmp(self.a[k])
        return path

    def margin(self, offsets_deg, fractions) -> float:
        return dance_margin(self.zmp_path(offsets_deg, fractions))


def sdf_zmp_path(sdf: str, times) -> np.ndarray:
    """The nominal ZMP along the dance for a model given as SDF text, with
    the masses as the model writes them (no offsets added)."""
    plant = build_plant(sdf)
    context = plant.CreateDefaultContext()
    masses = point_masses(plant)
    q, v, a = dance_samples(np.asarray(times))
    path = np.empty((len(q), 2))
    for k in range(len(q)):
        plant.SetPositions(context, q[k])
        plant.SetVelocities(context, v[k])
        path[k] = CalcZmpAffineMap(plant, context, masses).zmp(a[k])
    return path


def dance_margin(path) -> float:
    """Smallest distance inside the sole along the ZMP path, m (< 0: outside)."""
    return float(-np.max(SOLE.h(path)))


# Continuous parameters in the unit box ------------------------------------------


def to_params(x) -> tuple[tuple, tuple]:
    x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    lo, hi = OFFSET_BOUNDS_DEG[:, 0], OFFSET_BOUNDS_DEG[:, 1]
    offsets = lo + x[:7] * (hi - lo)
    f_lo, f_hi = COM_FRACTION_BOUNDS
    fractions = f_lo + x[7:] * (f_hi - f_lo)
    return tuple(float(v) for v in offsets), tuple(float(v) for v in fractions)


N_PARAMS = 7 + len(COM_NAMES)


def nelder_mead(fun, x0, *, step=0.15, iterations=150):
    """Minimise fun on the unit box (clipped), deterministic."""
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
        xr = np.clip(centroid + (centroid - worst), 0, 1)
        fr = fun(xr)
        if fr < values[0]:
            xe = np.clip(centroid + 2 * (centroid - worst), 0, 1)
            fe = fun(xe)
            simplex[-1], values[-1] = (xe, fe) if fe < fr else (xr, fr)
        elif fr < values[-2]:
            simplex[-1], values[-1] = xr, fr
        else:
            xc = np.clip(centroid + 0.5 * (worst - centroid), 0, 1)
            fc = fun(xc)
            if fc < values[-1]:
                simplex[-1], values[-1] = xc, fc
            else:
                best = simplex[0]
                simplex = [best] + [best + 0.5 * (x - best) for x in simplex[1:]]
                values = [values[0]] + [fun(x) for x in simplex[1:]]
    k = int(np.argmin(values))
    return simplex[k], values[k]


# Pushes (full simulations) -------------------------------------------------------


def push_outcome(model_file: str, pushes: str, duration_s: float) -> dict:
    from drake_ivc.scenario import load_scenario
    from drake_ivc.simulation import simulate

    scenario = load_scenario(
        "seven_dof_strong_push",
        [f"robot.model_file={model_file}", f"pushes={pushes}", f"duration_s={duration_s}"],
    )
    return simulate(scenario).summary


def x_push(impulse: float) -> str:
    return (
        f"[{{time_s: 1.0, impulse_Ns: [{impulse}, 0, 0], duration_s: 0.01, "
        "body: torso, p_BoBq_B: [0, 0, 0.15]}]"
    )


THESIS_TWO_PUSHES = (
    "[{time_s: 1.0, impulse_Ns: [2.6, 0, 0], duration_s: 0.01, body: torso, "
    "p_BoBq_B: [0, 0, 0.15]}, {time_s: 3.0, impulse_Ns: [0, 2.3, 0], duration_s: 0.01, "
    "body: torso, p_BoBq_B: [0, 0, 0.15]}]"
)


def bisect_x_push(model_file: str, *, lo: float, hi: float, tol: float) -> dict:
    """Largest x-impulse survived (to tol), assuming one transition in [lo, hi]."""
    runs = []

    def survives(J):
        s = push_outcome(model_file, x_push(J), 4.0)
        runs.append((J, s["outcome"], s["fall_time_s"]))
        return s["outcome"] == "balanced"

    if not survives(lo):
        return {"threshold_Ns": None, "note": f"falls already at {lo}", "runs": runs}
    if survives(hi):
        return {"threshold_Ns": None, "note": f"survives even {hi}", "runs": runs}
    while hi - lo > tol + 1e-12:
        mid = round(0.5 * (lo + hi), 6)
        if survives(mid):
            lo = mid
        else:
            hi = mid
    return {"threshold_Ns": lo, "first_fall_Ns": hi, "runs": runs}


# The search ----------------------------------------------------------------------


@dataclass
class Candidate:
    layout: Layout
    margin_m: float
    stage: str
    extra: dict = field(default_factory=dict)


def with_params(structure: Layout, x) -> Layout:
    offsets, fractions = to_params(x)
    # Rounded to what the SDF text writes (0.01 deg, 0.1 % of a link).
    offsets = tuple(round(v, 2) for v in offsets)
    fractions = tuple(round(v, 3) for v in fractions)
    return replace(structure, offsets_deg=offsets, com_fractions=fractions)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--seed", type=int, default=20261212)
    parser.add_argument("--samples", type=int, default=48, help="random sets per structure (stage 1)")
    parser.add_argument("--grid", type=int, default=50, help="dance samples per period (stages 1-2)")
    parser.add_argument("--refine", type=int, default=24, help="structures refined (stage 2)")
    parser.add_argument("--starts", type=int, default=2, help="Nelder-Mead starts per structure")
    parser.add_argument("--iterations", type=int, default=200, help="Nelder-Mead iterations")
    parser.add_argument("--push-candidates", type=int, default=4, help="stage 4 size (0 = skip)")
    parser.add_argument("--push-lo", type=float, default=0.5)
    parser.add_argument("--push-hi", type=float, default=4.0)
    parser.add_argument("--push-tol", type=float, default=0.05)
    parser.add_argument("--run-s", type=float, default=8.0, help="run checked in stage 3, s")
    parser.add_argument("--json-out", type=Path, help="write all results here")
    parser.add_argument("--write", type=Path, help="write the chosen layout's SDF here")
    parser.add_argument("--choose", type=int, default=None, help="stage-4 rank to write")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    rng = np.random.default_rng(args.seed)
    times = np.arange(args.grid) / (args.grid * DANCE_FREQUENCY_HZ)  # one period
    structures = all_structures()

    # Stage 1: random samples in every structure. ---------------------------------
    print(f"stage 1: {len(structures)} structures x {args.samples} samples", flush=True)
    unit_samples = rng.random((args.samples, N_PARAMS))
    unit_samples[0] = 0.5  # the box centre: no offsets, CoMs mid-link
    stage1 = []
    evaluators = {}
    for structure in structures:
        ev = StructureEvaluator(structure, times)
        evaluators[structure.structure()] = ev
        margins = [ev.margin(*to_params(x)) for x in unit_samples]
        order = np.argsort(margins)[::-1]
        stage1.append((structure, [(margins[i], unit_samples[i]) for i in order]))
        best = margins[order[0]]
        print(
            f"  {structure.label():44s} no-offset {1e3 * margins[0]:8.2f} mm"
            f"  best sample {1e3 * best:8.2f} mm",
            flush=True,
        )
    stage1.sort(key=lambda item: -item[1][0][0])
    print(f"stage 1 done at {time.perf_counter() - start:.1f} s", flush=True)

    # Stage 2: refine the best structures. -----------------------------------------
    refined: list[Candidate] = []
    print(f"stage 2: Nelder-Mead on the best {args.refine} structures", flush=True)
    for structure, ranked in stage1[: args.refine]:
        ev = evaluators[structure.structure()]
        best_here = None
        for margin0, x0 in ranked[: args.starts]:
            x, value = nelder_mead(
                lambda x, ev=ev: -ev.margin(*to_params(x)), x0, iterations=args.iterations
            )
            if best_here is None or -value > best_here.margin_m:
                best_here = Candidate(with_params(structure, x), -value, "refined")
        refined.append(best_here)
        lay = best_here.layout
        print(
            f"  {structure.label():44s} margin {1e3 * best_here.margin_m:7.2f} mm  "
            f"offsets {np.round(lay.offsets_deg, 1).tolist()} "
            f"com {np.round(lay.com_fractions, 3).tolist()}",
            flush=True,
        )
    refined.sort(key=lambda c: -c.margin_m)
    print(f"stage 2 done at {time.perf_counter() - start:.1f} s", flush=True)

    # Stage 3: rebuild from the SDF text (rounded as written), check at 1 kHz. -----
    fine_times = np.arange(0.0, args.run_s, 0.001)
    print(f"stage 3: SDF rebuilt, dance margin at 1 kHz over {args.run_s} s", flush=True)
    verified: list[Candidate] = []
    for cand in refined:
        path = sdf_zmp_path(sdf_text(cand.layout), fine_times)
        margin = dance_margin(path)
        cand = Candidate(
            cand.layout,
            margin,
            "verified",
            {
                "zmp_x_range_m": [float(path[:, 0].min()), float(path[:, 0].max())],
                "zmp_y_range_m": [float(path[:, 1].min()), float(path[:, 1].max())],
            },
        )
        verified.append(cand)
        print(f"  {cand.layout.label():44s} dance margin {1e3 * margin:7.2f} mm", flush=True)
    verified.sort(key=lambda c: -c.margin_m)
    print(f"stage 3 done at {time.perf_counter() - start:.1f} s", flush=True)

    # Stage 4: pushes for the best few dance-feasible candidates. -------------------
    pushed: list[Candidate] = []
    feasible = [c for c in verified if c.margin_m > 0]
    if args.push_candidates > 0:
        print(f"stage 4: x-push threshold for the best {args.push_candidates}", flush=True)
    with tempfile.TemporaryDirectory() as folder:
        for rank, cand in enumerate(feasible[: args.push_candidates]):
            model = Path(folder) / f"cand{rank}.sdf"
            model.write_text(sdf_text(cand.layout))
            t0 = time.perf_counter()
            threshold = bisect_x_push(
                str(model), lo=args.push_lo, hi=args.push_hi, tol=args.push_tol
            )
            two = push_outcome(str(model), THESIS_TWO_PUSHES, 8.0)
            strong = push_outcome(str(model), x_push(3.0), 5.0)
            cand.extra.update(
                {
                    "x_push": threshold,
                    "two_pushes": {k: two[k] for k in ("outcome", "fall_time_s", "zmp_left_sole")},
                    "strong_push": {
                        k: strong[k] for k in ("outcome", "fall_time_s", "zmp_left_sole")
                    },
                    "push_wall_s": time.perf_counter() - t0,
                }
            )
            pushed.append(cand)
            print(
                f"  [{rank}] {cand.layout.label():44s} dance margin {1e3 * cand.margin_m:6.2f} mm"
                f"  x-push threshold {threshold.get('threshold_Ns')} N·s"
                f"  two pushes: {two['outcome']}  3.0 N·s: {strong['outcome']}"
                f" (fall {strong['fall_time_s']})",
                flush=True,
            )

    # Choice: survives the two pushes and falls under 3.0 N·s, best margin;
    # otherwise the best dance margin. ------------------------------------------------
    thesis_like = [
        c
        for c in pushed
        if c.extra["two_pushes"]["outcome"] == "balanced"
        and c.extra["strong_push"]["outcome"] == "fell"
    ]
    if args.choose is not None:
        chosen, why = pushed[args.choose], f"stage-4 rank {args.choose} (--choose)"
    elif thesis_like:
        chosen, why = thesis_like[0], "survives both thesis pushes, falls under 3.0 N·s"
    else:
        chosen, why = (feasible or verified)[0], "best dance margin (no thesis-like push outcome)"
    elapsed = time.perf_counter() - start
    print(f"chosen ({why}): {chosen.layout.label()}")
    print(json.dumps({"layout": asdict(chosen.layout), "margin_m": chosen.margin_m, **chosen.extra}))
    print(f"total {elapsed:.1f} s")
    if args.json_out:
        args.json_out.write_text(
            json.dumps(
                {
                    "args": {k: str(v) for k, v in vars(args).items()},
                    "wall_s": elapsed,
                    "verified": [
                        {"layout": asdict(c.layout), "margin_m": c.margin_m, **c.extra}
                        for c in verified
                    ],
                    "chosen": {"why": why, "layout": asdict(chosen.layout)},
                },
                indent=1,
            )
        )
    if args.write:
        args.write.write_text(sdf_text(chosen.layout))
        print(f"wrote {args.write}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
