"""Search the layout of the reconstructed 7-DOF humanoid (thesis section 4.2).

The thesis's figures that fix the 7-DOF robot's joint axes and where each
length and point mass sits are missing; ``sdf/README.md`` reconstructs them.
This script re-derives the choices that README leaves to numbers:

- the sign of the ankle-yaw, ankle-pitch and hip-pitch axes (which way each
  joint turns for a positive dance angle) and the two shoulder axes,
- a constant zero-posture offset per joint (built into the model as a fixed
  rotation about the joint's axis, so the dance values stay the thesis's),
- where each point mass sits along its link (35 %-65 % of the link).

Criterion 1 (the thesis's dance): under perfect tracking (started on the
trajectory, q̈ = u_nom = q̈_des) the nominal ZMP at time t is the ZMP map at
(q_des(t), q̇_des(t)) evaluated at u = q̈_des(t). The dance margin is the
smallest distance of that ZMP inside the sole over the run (negative =
outside). Criterion 2 (second, among dance-feasible layouts): the thesis's
push outcomes under invariance control (survives 2.6 N·s along x at 1 s and
then 2.3 N·s along y at 3 s; falls under 3.0 N·s along x at 1 s), and the
largest x-push at 1 s survived, bisected; full simulations.

Stages, all deterministic (seeded):
  1. every discrete structure (72: axis signs x shoulder axes): ``--samples``
     random sets of the 11 continuous parameters (plus the box centre: no
     offsets, CoMs mid-link), dance margin of each at ``--grid`` points of one
     period (the dance is 1 Hz periodic);
  2. the best ``--refine`` structures: Nelder-Mead from each one's best
     ``--starts`` samples;
  3. every optimum rebuilt from its SDF text and checked at 1 kHz over
     ``--run-s`` seconds;
  4. the best ``--screen`` dance-feasible optima: the thesis's two push
     experiments;
  5. x-push threshold by bisection for the best ``--bisect``, the thesis-like
     ones and those that outlived the 2.6 N·s x push.
The choice: among the screened dance-feasible layouts, the one matching the
most of the thesis's three push outcomes (outlives the 2.6 N·s x push,
outlives the 2.3 N·s y push, falls under 3.0 N·s), ties broken by the dance
margin (said so in the output).

Usage (from the repository root; about 4 minutes on one core):
  .venv/bin/python scripts/search_seven_dof_layout.py --write sdf/seven_dof_humanoid.sdf
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
import tempfile
import textwrap
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_ivc.robots.point_masses import CalcPointMassZmpMap, PointMass, point_masses
from drake_ivc.robots.sole import SolePolygon
from drake_ivc.scenario import THESIS_SOLE_POLYGON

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


# Whether the knee must bend like a human's (README step 4); --any-knee drops
# the rule to show what it costs.
KNEE_RULE = True


def all_structures() -> list[Layout]:
    """Every sign of q1, q2, q5 and every allowed pair of shoulder axes. The
    knee is about +y only: about -y the dance's q3 in [-30, -10] deg would bend
    it the wrong way unless its offset were >= 30 deg (README step 4)."""
    out = []
    knee_signs = (1,) if KNEE_RULE else (1, -1)
    for yaw, ankle, knee, hip in itertools.product((1, -1), (1, -1), knee_signs, (1, -1)):
        for left, right in itertools.product(LEFT_ARM_AXES, RIGHT_ARM_AXES):
            out.append(Layout(yaw, ankle, knee, hip, left, right))
    return out


# The model as SDF text ---------------------------------------------------------

_ZERO_INERTIA = (
    "<inertia><ixx>0</ixx><ixy>0</ixy><ixz>0</ixz><iyy>0</iyy><iyz>0</iyz><izz>0</izz></inertia>"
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


def _comment(text: str, indent: int) -> str:
    """An XML comment wrapped to the file's width, at the given indent."""
    pad = " " * indent
    lines = textwrap.wrap(text, width=88 - indent, break_on_hyphens=False)
    if len(lines) == 1:
        return f"{pad}<!-- {lines[0]} -->"
    body = "\n".join(f"{pad}     {line}" for line in lines[1:])
    return f"{pad}<!-- {lines[0]}\n{body} -->"


def sdf_text(layout: Layout) -> str:
    """The layout as an SDFormat 1.9 model, every number commented."""
    o = layout.offsets_deg
    f_shank, f_thigh, f_torso, f_arm = layout.com_fractions
    ax = layout.axes()
    half_width = H2_SHOULDER_WIDTH_M / 2

    def point_mass(name: str, xyz: str, where: str) -> str:
        return f"""      <inertial>
{_comment(f"{name} = 1 kg (table A.3) {where}", 8)}
        <pose>{xyz} 0 0 0</pose>
        <mass>{LINK_MASS_KG:g}</mass>
        {_ZERO_INERTIA}
      </inertial>"""

    def along(fraction: float, segment: str) -> str:
        return (
            f"at {_num(100 * fraction)} % of the {segment} from its proximal joint "
            "(reconstruction choice, see README step 5)."
        )

    def segment(length: float, *, down: bool, radius: float = 0.012) -> str:
        z = -length / 2 if down else length / 2
        return f"""      <visual name="segment">
        <pose>0 0 {_num(z)} 0 0 0</pose>
        <geometry><cylinder><radius>{radius}</radius><length>{_num(length)}</length></cylinder></geometry>
      </visual>"""

    def mass_sphere(xyz: str) -> str:
        return f"""      <visual name="point_mass">
        <pose>{xyz} 0 0 0</pose>
        <geometry><sphere><radius>0.03</radius></sphere></geometry>
      </visual>"""

    def joint(name, parent, child, axis, comment) -> str:
        return f"""{_comment(comment, 4)}
    <joint name="{name}" type="revolute">
      <parent>{parent}</parent>
      <child>{child}</child>
      <axis>
        <xyz>{_axis_text(axis)}</xyz>
        <dynamics><damping>0</damping></dynamics>
      </axis>
    </joint>"""

    def pose(parent, xyz, axis, offset_deg, where) -> str:
        text = (
            f"{where} Rotated by the zero-posture offset {_num(offset_deg)} deg about the "
            "joint axis (reconstruction choice, see README step 6), so that the joint angle "
            "is the dance's q_des itself."
        )
        rpy = _rotation_about(axis, offset_deg)
        return f"""{_comment(text, 6)}
      <pose relative_to="{parent}" degrees="true">{xyz} {rpy}</pose>"""

    def arm(side: str, y: float, axis, offset_deg, mass_name: str) -> str:
        za = _num(-f_arm * H4_ARM_M)
        return f"""    <link name="{side}_arm">
{
            pose(
                "torso",
                f"0 {_num(y)} {H5_TORSO_M}",
                axis,
                offset_deg,
                f"The {side} shoulder: at the torso's top (h5 = 0.3 m) and half the shoulder "
                f"width (h2/2 = 0.1 m) to the {side} (table A.3, README step 3). At zero "
                "posture the arm hangs along -z (README step 4).",
            )
        }
{point_mass(mass_name, f"0 0 {za}", along(f_arm, "arm h4 = 0.2 m"))}
{segment(H4_ARM_M, down=True)}
{mass_sphere(f"0 0 {za}")}
    </link>"""

    zs, zt, ztor = (
        _num(f_shank * H1_SHANK_M),
        _num(f_thigh * H3_THIGH_M),
        _num(f_torso * H5_TORSO_M),
    )
    sign_note = "sign: README step 6"
    return f"""<?xml version="1.0"?>
<!--
  The 7-DOF humanoid-like robot of the thesis, section 4.2 (tables A.3/A.4),
  RECONSTRUCTED: the thesis's figures that fix its joint axes and where each
  length and mass sits are not available. sdf/README.md derives every choice
  in numbered steps. Generated by scripts/search_seven_dof_layout.py --write
  (layout: {layout.label()}).

  Tree (README step 2): foot -q1 ankle yaw- ankle_yaw_link -q2 ankle pitch-
  shank -q3 knee- thigh -q4 hip roll- pelvis -q5 hip pitch- torso; on the
  torso -q6- left_arm and -q7- right_arm. Joints q1..q7 in the dance's order.

  Ground frame = world: origin on the ground, z up, x forward (towards the
  toe), y to the left. The stance foot is welded to the world (the thesis
  watches the ZMP instead of simulating contact).

  Point masses: each <inertial> writes its rotational inertia out as zero,
  because SDFormat defaults a missing inertia to 1 kg·m² (the thesis treats
  every link as a point mass). Link poses are relative to the parent link;
  pose angles are in degrees (degrees="true"). Visuals are drawing only:
  cylinders of radius 0.012 m (torso 0.02 m) along the segments, spheres of
  radius 0.03 m at the point masses.
-->
<sdf version="1.9">
  <model name="seven_dof_humanoid">
    <link name="foot">
      <inertial>
        <!-- m0 = 1 kg (table A.3). The thesis does not say where the foot's
             mass sits; as for the 2-DOF model, at the sole polygon's area
             centroid (x = 0.069696 m, y = 0; table A.1, shoelace formula) at
             half the ankle height (0.025 / 2 m). README step 1. -->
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
{
        pose(
            "foot",
            f"0 0 {H_ANKLE_M}",
            ax[0],
            o[0],
            "The ankle, h_ankle = 0.025 m above the ground origin (table A.3, README step 1).",
        )
    }
{
        point_mass(
            "m1",
            "0 0 0",
            "at the ankle: this link has no length, q1 and q2 meet at the ankle "
            "(README steps 3 and 5).",
        )
    }
{mass_sphere("0 0 0")}
    </link>

{
        joint(
            "q1",
            "foot",
            "ankle_yaw_link",
            ax[0],
            f"q1: ankle yaw, about the vertical (reconstruction choice, README step 2; "
            f"{sign_note}).",
        )
    }

    <link name="shank">
{pose("ankle_yaw_link", "0 0 0", ax[1], o[1], "At the ankle.")}
{point_mass("m2", f"0 0 {zs}", along(f_shank, "shank h1 = 0.4 m"))}
{segment(H1_SHANK_M, down=False)}
{mass_sphere(f"0 0 {zs}")}
    </link>

{
        joint(
            "q2",
            "ankle_yaw_link",
            "shank",
            ax[1],
            f"q2: ankle pitch (reconstruction choice, README step 2; {sign_note}).",
        )
    }

    <link name="thigh">
{
        pose(
            "shank",
            f"0 0 {H1_SHANK_M}",
            ax[2],
            o[2],
            "The knee, at the shank's end h1 = 0.4 m (table A.3, README step 3).",
        )
    }
{point_mass("m3", f"0 0 {zt}", along(f_thigh, "thigh h3 = 0.4 m"))}
{segment(H3_THIGH_M, down=False)}
{mass_sphere(f"0 0 {zt}")}
    </link>

{
        joint(
            "q3",
            "shank",
            "thigh",
            ax[2],
            "q3: knee pitch (reconstruction choice, README step 2; sign: README step 4).",
        )
    }

    <link name="pelvis">
{
        pose(
            "thigh",
            f"0 0 {H3_THIGH_M}",
            ax[3],
            o[3],
            "The hip, at the thigh's end h3 = 0.4 m (table A.3, README step 3).",
        )
    }
{
        point_mass(
            "m4",
            "0 0 0",
            "at the hip: this link has no length, q4 and q5 meet at the hip "
            "(README steps 3 and 5).",
        )
    }
{mass_sphere("0 0 0")}
    </link>

{
        joint(
            "q4",
            "thigh",
            "pelvis",
            ax[3],
            "q4: hip roll, about the pelvis's x axis (reconstruction choice, README step 2).",
        )
    }

    <link name="torso">
{
        pose(
            "pelvis",
            "0 0 0",
            ax[4],
            o[4],
            "The torso frame's origin is the hip and the torso runs along its +z for "
            "h5 = 0.3 m (table A.3), so its middle is (0, 0, 0.15) in this frame: the "
            "scenarios' push point (README step 8).",
        )
    }
{point_mass("m5", f"0 0 {ztor}", along(f_torso, "torso h5 = 0.3 m"))}
{segment(H5_TORSO_M, down=False, radius=0.02)}
      <visual name="shoulders">
        <!-- Drawing only: the shoulder bar, width h2 = 0.2 m (table A.3),
             at the torso's top (h5 = 0.3 m), along y (rolled 90 deg). -->
        <pose degrees="true">0 0 {H5_TORSO_M} 90 0 0</pose>
        <geometry><cylinder><radius>0.012</radius><length>{
        H2_SHOULDER_WIDTH_M
    }</length></cylinder></geometry>
      </visual>
{mass_sphere(f"0 0 {ztor}")}
    </link>

{
        joint(
            "q5",
            "pelvis",
            "torso",
            ax[4],
            f"q5: hip pitch (reconstruction choice, README step 2; {sign_note}).",
        )
    }

{arm("left", half_width, ax[5], o[5], "m6")}

{
        joint(
            "q6",
            "torso",
            "left_arm",
            ax[5],
            "q6: left shoulder (reconstruction choice, README steps 4 and 6).",
        )
    }

{arm("right", -half_width, ax[6], o[6], "m7")}

{
        joint(
            "q7",
            "torso",
            "right_arm",
            ax[6],
            "q7: right shoulder (reconstruction choice, README steps 4 and 6).",
        )
    }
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
            out.append(dataclasses.replace(pm, p_BoBcm_B=p))
        return out

    def zmp_path(self, offsets_deg, fractions) -> np.ndarray:
        masses = self.masses(fractions)
        o = np.radians(offsets_deg)
        path = np.empty((len(self.q), 2))
        for k in range(len(self.q)):
            self.plant.SetPositions(self.context, self.q[k] + o)
            self.plant.SetVelocities(self.context, self.v[k])
            path[k] = CalcPointMassZmpMap(self.plant, self.context, masses).zmp(self.a[k])
        return path

    def knee_hyperextension_rad(self, offsets_deg) -> float:
        """How far the knee bends the wrong way (> 0) at worst over the dance."""
        return knee_hyperextension_rad(self.structure, offsets_deg, self.q[:, 2])

    evaluations = 0  # margins computed, all evaluators (the search's size)

    def margin(self, offsets_deg, fractions) -> float:
        """The dance margin, m; a layout whose knee bends the wrong way scores
        below -1 m (infeasible, README step 4), the more the worse."""
        StructureEvaluator.evaluations += 1
        wrong_way = self.knee_hyperextension_rad(offsets_deg)
        if KNEE_RULE and wrong_way > 0.0:
            return -1.0 - wrong_way
        return dance_margin(self.zmp_path(offsets_deg, fractions))


def knee_hyperextension_rad(layout: Layout, offsets_deg, q3) -> float:
    """A human knee only flexes: the thigh turns backwards relative to the
    shank, a negative rotation about the ground-fixed +y axis at zero yaw.
    Returns the largest rotation the other way over the samples q3 (rad)."""
    about_plus_y = layout.knee_sign * (np.asarray(q3) + math.radians(offsets_deg[2]))
    return float(max(0.0, np.max(about_plus_y)))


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
        path[k] = CalcPointMassZmpMap(plant, context, masses).zmp(a[k])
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

# The thesis's push point, the middle of the torso (README step 8).
P_TORSO_MIDDLE = "[0, 0, 0.15]"


SIMULATIONS = 0  # full simulations run (the search's size)


def push_outcome(model_file: str, pushes: str, duration_s: float) -> dict:
    """Summary of the dance with the given pushes (scenario seven_dof_strong_push
    with its pushes and duration replaced)."""
    from drake_ivc.scenario import load_scenario
    from drake_ivc.simulation import simulate

    global SIMULATIONS
    SIMULATIONS += 1
    scenario = load_scenario(
        "seven_dof_strong_push",
        [f"robot.model_file={model_file}", f"pushes={pushes}", f"duration_s={duration_s}"],
    )
    return simulate(scenario).summary


def x_push(impulse: float) -> str:
    return (
        f"[{{time_s: 1.0, impulse_Ns: [{impulse}, 0, 0], duration_s: 0.01, "
        f"body: torso, p_BoBq_B: {P_TORSO_MIDDLE}}}]"
    )


# Thesis section 4.2 (as in drake_ivc/scenarios/seven_dof_two_pushes.yaml).
THESIS_TWO_PUSHES = (
    f"[{{time_s: 1.0, impulse_Ns: [2.6, 0, 0], duration_s: 0.01, body: torso, "
    f"p_BoBq_B: {P_TORSO_MIDDLE}}}, {{time_s: 3.0, impulse_Ns: [0, 2.3, 0], "
    f"duration_s: 0.01, body: torso, p_BoBq_B: {P_TORSO_MIDDLE}}}]"
)
THESIS_TWO_PUSHES_S = 8.0  # the scenario's duration_s
THESIS_STRONG_PUSH_S = 5.0
SUMMARY_KEYS = (
    "outcome",
    "fall_time_s",
    "fall_reason",
    "zmp_left_sole",
    "final_tracking_error_deg",
)


def thesis_push_outcomes(model_file: str) -> dict:
    two = push_outcome(model_file, THESIS_TWO_PUSHES, THESIS_TWO_PUSHES_S)
    strong = push_outcome(model_file, x_push(3.0), THESIS_STRONG_PUSH_S)
    # The thesis's three outcomes, each matched or not: the 2.6 N·s x push is
    # outlived (the run is up past the y push at 3 s), the y push too, and the
    # 3.0 N·s push makes it fall.
    outlived_x = two["outcome"] == "balanced" or two["fall_time_s"] > 3.0
    matched = [outlived_x, two["outcome"] == "balanced", strong["outcome"] == "fell"]
    return {
        "two_pushes": {k: two[k] for k in SUMMARY_KEYS},
        "strong_push": {k: strong[k] for k in SUMMARY_KEYS},
        "thesis_outcomes_matched": int(sum(matched)),
        "thesis_like": all(matched),
    }


def bisect_x_push(model_file: str, *, lo: float, hi: float, tol: float) -> dict:
    """Largest x-impulse at t = 1 s survived over 4 s (to tol), assuming one
    transition in [lo, hi]."""
    runs = []

    def survives(J):
        s = push_outcome(model_file, x_push(J), 4.0)
        runs.append((J, s["outcome"], s["fall_reason"], s["fall_time_s"]))
        return s["outcome"] == "balanced"

    if not survives(lo):
        return {"threshold_Ns": None, "note": f"falls already at {lo}", "runs": runs}
    if survives(hi):
        return {"threshold_Ns": None, "note": f"survives even {hi}", "runs": runs}
    while hi - lo > tol:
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
    extra: dict = field(default_factory=dict)

    def record(self) -> dict:
        return {
            "label": self.layout.label(),
            "layout": asdict(self.layout),
            "margin_m": self.margin_m,
            **self.extra,
        }


def with_params(structure: Layout, x) -> Layout:
    offsets, fractions = to_params(x)
    # Rounded to what the SDF text writes (0.01 deg, 0.1 % of a link).
    offsets = tuple(round(v, 2) for v in offsets)
    fractions = tuple(round(v, 3) for v in fractions)
    return replace(structure, offsets_deg=offsets, com_fractions=fractions)


def layout_from_record(record: dict) -> Layout:
    d = dict(record["layout"])
    d["offsets_deg"] = tuple(d["offsets_deg"])
    d["com_fractions"] = tuple(d["com_fractions"])
    return Layout(**d)


def describe(c: Candidate) -> str:
    lay = c.layout
    return (
        f"{lay.label():44s} dance margin {1e3 * c.margin_m:7.2f} mm  "
        f"offsets {[round(v, 1) for v in lay.offsets_deg]} "
        f"com {[round(v, 3) for v in lay.com_fractions]}"
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--seed", type=int, default=20261212)
    parser.add_argument("--samples", type=int, default=48, help="random sets per structure (1)")
    parser.add_argument("--grid", type=int, default=50, help="dance samples per period (1-2)")
    parser.add_argument("--refine", type=int, default=16, help="structures refined (2)")
    parser.add_argument("--starts", type=int, default=4, help="Nelder-Mead starts each (2)")
    parser.add_argument("--iterations", type=int, default=200, help="Nelder-Mead iterations")
    parser.add_argument("--run-s", type=float, default=8.0, help="run checked in stage 3, s")
    parser.add_argument("--screen", type=int, default=64, help="candidates pushed (4)")
    parser.add_argument("--bisect", type=int, default=3, help="best-margin ones bisected (5)")
    parser.add_argument("--push-lo", type=float, default=0.5)
    parser.add_argument("--push-hi", type=float, default=4.0)
    parser.add_argument("--push-tol", type=float, default=0.05)
    parser.add_argument("--json-out", type=Path, help="write all results here (JSON)")
    parser.add_argument("--write", type=Path, help="write the chosen layout's SDF here")
    parser.add_argument(
        "--any-knee", action="store_true", help="allow a knee that bends backwards (not chosen)"
    )
    args = parser.parse_args(argv)
    global KNEE_RULE
    KNEE_RULE = not args.any_knee
    start = time.perf_counter()

    def clock() -> str:
        return f"{time.perf_counter() - start:.1f} s"

    rng = np.random.default_rng(args.seed)
    times = np.arange(args.grid) / (args.grid * DANCE_FREQUENCY_HZ)  # one period
    structures = all_structures()

    # Stage 1: random samples in every structure. ---------------------------------
    print(
        f"stage 1: {len(structures)} structures x {args.samples} samples "
        f"(dance margin at {args.grid} points of one period)",
        flush=True,
    )
    unit_samples = rng.random((args.samples, N_PARAMS))
    unit_samples[0] = 0.5  # the box centre: no offsets, CoMs mid-link
    stage1 = []
    structure_rows = []
    evaluators = {}
    for structure in structures:
        ev = StructureEvaluator(structure, times)
        evaluators[structure.structure()] = ev
        margins = np.array([ev.margin(*to_params(x)) for x in unit_samples])
        order = np.argsort(-margins, kind="stable")
        stage1.append((structure, [(margins[i], unit_samples[i]) for i in order]))
        structure_rows.append(
            {
                "label": structure.label(),
                "centre_margin_m": None,
                "best_sample_margin_m": float(margins[order[0]]),
                "samples_inside": int(np.sum(margins > 0)),
            }
        )
        centre = ev.margin(*to_params(np.full(N_PARAMS, 0.5)))
        structure_rows[-1]["centre_margin_m"] = centre
        print(
            f"  {structure.label():44s} no offsets, CoMs mid-link {1e3 * centre:8.2f} mm;"
            f" best sample {1e3 * margins[order[0]]:8.2f} mm;"
            f" {int(np.sum(margins > 0))} samples inside",
            flush=True,
        )
    stage1.sort(key=lambda item: -item[1][0][0])
    print(f"stage 1 done at {clock()}: {StructureEvaluator.evaluations} layouts", flush=True)

    # Stage 2: Nelder-Mead from the best samples of the best structures. ------------
    print(
        f"stage 2: Nelder-Mead from the best {args.starts} samples of the best "
        f"{args.refine} structures",
        flush=True,
    )
    refined: list[Candidate] = []
    for structure, ranked in stage1[: args.refine]:
        ev = evaluators[structure.structure()]
        for _, x0 in ranked[: args.starts]:
            x, value = nelder_mead(
                lambda x, ev=ev: -ev.margin(*to_params(x)), x0, iterations=args.iterations
            )
            cand = Candidate(with_params(structure, x), -value)
            refined.append(cand)
            print(f"  {describe(cand)}", flush=True)
    print(
        f"stage 2 done at {clock()}: {StructureEvaluator.evaluations} layouts in stages 1-2",
        flush=True,
    )

    # Stage 3: each optimum rebuilt from its SDF text, checked at 1 kHz. -----------
    fine_times = np.arange(0.0, args.run_s, 0.001)
    print(f"stage 3: SDF text rebuilt, dance margin at 1 kHz over {args.run_s} s", flush=True)
    verified: list[Candidate] = []
    for cand in refined:
        path = sdf_zmp_path(sdf_text(cand.layout), fine_times)
        extra = {
            "zmp_x_range_m": [float(path[:, 0].min()), float(path[:, 0].max())],
            "zmp_y_range_m": [float(path[:, 1].min()), float(path[:, 1].max())],
        }
        verified.append(Candidate(cand.layout, dance_margin(path), extra))
    verified.sort(key=lambda c: -c.margin_m)
    for rank, cand in enumerate(verified):
        print(f"  [{rank:2d}] {describe(cand)}", flush=True)
    feasible = [c for c in verified if c.margin_m > 0]
    print(f"stage 3 done at {clock()}: {len(feasible)} of {len(verified)} inside", flush=True)

    with tempfile.TemporaryDirectory() as folder:

        def model_file(rank: int) -> str:
            path = Path(folder) / f"candidate_{rank}.sdf"
            if not path.exists():
                path.write_text(sdf_text(feasible[rank].layout))
            return str(path)

        # Stage 4: the thesis's two push experiments on the best candidates. --------
        screened = feasible[: args.screen]
        print(
            f"stage 4: thesis pushes (2.6 N·s x at 1 s + 2.3 N·s y at 3 s; 3.0 N·s x "
            f"at 1 s) on the best {len(screened)}",
            flush=True,
        )
        for rank, cand in enumerate(screened):
            cand.extra.update(thesis_push_outcomes(model_file(rank)))
            two, strong = cand.extra["two_pushes"], cand.extra["strong_push"]
            print(
                f"  [{rank:2d}] {cand.layout.label():44s} {1e3 * cand.margin_m:6.2f} mm"
                f"  two pushes: {two['outcome']:8s} ({two['fall_reason']} at "
                f"{two['fall_time_s']} s)  3.0 N·s: {strong['outcome']:8s} "
                f"({strong['fall_reason']} at {strong['fall_time_s']} s)"
                + ("  THESIS-LIKE" if cand.extra["thesis_like"] else ""),
                flush=True,
            )
        print(f"stage 4 done at {clock()}", flush=True)

        # Stage 5: x-push thresholds. -----------------------------------------------
        # The best few by dance margin, the thesis-like ones, and those whose
        # two-push run outlived the 2.6 N·s x push (fell only after the y push).
        outlived_x = {
            r
            for r, c in enumerate(screened)
            if c.extra["two_pushes"]["outcome"] == "balanced"
            or c.extra["two_pushes"]["fall_time_s"] > 3.0
        }
        to_bisect = sorted(
            set(range(min(args.bisect, len(screened))))
            | {r for r, c in enumerate(screened) if c.extra["thesis_like"]}
            | outlived_x
        )
        print(
            f"stage 5: x-push threshold (bisection in [{args.push_lo}, {args.push_hi}] "
            f"to {args.push_tol} N·s) for ranks {to_bisect}",
            flush=True,
        )
        for rank in to_bisect:
            cand = screened[rank]
            cand.extra["x_push"] = bisect_x_push(
                model_file(rank), lo=args.push_lo, hi=args.push_hi, tol=args.push_tol
            )
            xp = cand.extra["x_push"]
            print(
                f"  [{rank:2d}] {cand.layout.label():44s} {1e3 * cand.margin_m:6.2f} mm"
                f"  largest x-push survived {xp.get('threshold_Ns')} N·s, first fall "
                f"{xp.get('first_fall_Ns')} N·s {xp.get('note', '')}",
                flush=True,
            )
        print(f"stage 5 done at {clock()}", flush=True)

    # The choice: most of the thesis's push outcomes matched, then the best
    # dance margin (criterion 2 among the dance-feasible; criterion 1 breaks ties).
    if screened:
        chosen = max(screened, key=lambda c: (c.extra["thesis_outcomes_matched"], c.margin_m))
        matched = chosen.extra["thesis_outcomes_matched"]
        why = (
            f"{matched} of the thesis's 3 push outcomes matched (the most of any screened), "
            "then the best dance margin"
        )
    else:
        chosen = verified[0]
        why = "best dance margin (none keeps the dance inside)"
    print(f"chosen: {why}:\n  {describe(chosen)}")
    print(json.dumps(chosen.record()))
    print(
        f"total {clock()}: {StructureEvaluator.evaluations} layouts' dance margins, "
        f"{len(verified)} optima rebuilt, {SIMULATIONS} full simulations"
    )
    if args.json_out:
        args.json_out.write_text(
            json.dumps(
                {
                    "args": {k: str(v) for k, v in vars(args).items()},
                    "wall_s": time.perf_counter() - start,
                    "structures": structure_rows,
                    "candidates": [c.record() for c in verified],
                    "chosen": {"why": why, **chosen.record()},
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
