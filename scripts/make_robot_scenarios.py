"""Writes each published humanoid's built-in scenario ``<robot>_one_leg``
(drake_ivc/scenarios/), by the same search for every robot, and records
that search in the file's header:

1. the posture: the statically balanced one nearest the lifted-leg guess
   (robots/pose.balanced_posture: the CoM over the sole's centroid, the
   swing leg's hip and knee held), as ``drake-ivc pose`` finds it; where no
   motion of step 2 works from it, the spec's next posture (more joints
   held, e.g. the trunk leaned), with every motion again;
2. the motion: the moving joints swing in phase at a frequency about that
   posture; the amplitude is the smallest whole degree (from 2°, up to the
   joints' limits) at which nominal control's ZMP leaves the sole by at
   least EXIT_MM welded, found by doubling and then bisection; where the
   joints' limits do not allow it, the spec's next frequency (slow
   first), then its next motion;
3. the check: under invariance control the welded ZMP stays on the sole,
   and on the ground the foot stays flat (tilt below FLAT_DEG).

Every run uses a real servo's gains (controller.bandwidth_rad_s, kp = ω²,
kd = 2ζω; BANDWIDTH_RAD_S unless --bandwidth-rad-s, 0 for the thesis's kp 5,
kd 2.5): the amplitude found depends on them, a soft servo lagging the
reference. GAINS_MEASURED records, per robot, the measurement that chose
the bandwidth; the file's header repeats it.

An exit beyond MODERATE_MM is the nominal run coming apart, not a tip: the
file names the first joint whose effort limit (torque_limits: model) cut
the command there, when one did.

Every number of a file comes from this script's run, printed as it goes.
Run: ``.venv/bin/python scripts/make_robot_scenarios.py [--bandwidth-rad-s W] [ROBOT ...]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import tempfile
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from drake_ivc.robots.builder import add_robot
from drake_ivc.robots.pose import balanced_posture
from drake_ivc.scenario import bind, load_scenario, vary
from drake_ivc.simulation import simulate

SCENARIO_DIR = Path(__file__).resolve().parent.parent / "drake_ivc" / "scenarios"
# Nominal control's ZMP must leave the sole by at least this, mm (welded).
EXIT_MM = 5.0
# On the ground under invariance control the foot must stay this flat, deg.
FLAT_DEG = 0.5
# The ZMP kept this far inside the sole (controller.margin_m), the first of
# these with which invariance control holds both welded and on the ground:
# holding it on the very edge rocks a real foot (README "On real ground"),
# but a narrow sole may leave no room for more.
MARGINS_M = (0.003, 0.0)
DURATION_S = 4.0
# An exit beyond this, mm, is the foot unloading (D -> 0), not a tip.
MODERATE_MM = 50.0
ERD = "package://example-robot-data/robots"
# A joint servo's bandwidth, rad/s, and damping ratio (controller.
# bandwidth_rad_s, damping_ratio): humanoids' servos run at 10-30 rad/s.
BANDWIDTH_RAD_S = 20.0
DAMPING_RATIO = 1.0


@dataclass(frozen=True)
class Spec:
    """A robot as its scenario needs it: the model as published, the stance
    foot (a body or its sole frame), the swing leg's hip and knee held to
    lift it (deg), the joints that swing (in phase, sign ±1)."""

    robot: str
    title: str
    model_file: str
    stance_foot_body: str
    lift_deg: dict
    motion: dict
    frequency_hz: float = 0.5
    # Motions to try, in turn, where ``motion`` cannot move the ZMP enough.
    alternatives: tuple[dict, ...] = ()
    frequencies_hz: tuple[float, ...] = (0.5, 1.0)  # tried in turn, Hz
    notes: tuple[str, ...] = ()
    extra: dict = field(default_factory=dict)
    # Further joints held by the posture search, tried in turn (after none)
    # where no motion works from the posture before.
    postures: tuple[dict, ...] = ()
    # The servo gains (0: the thesis's kp 5, kd 2.5).
    bandwidth_rad_s: float = BANDWIDTH_RAD_S
    damping_ratio: float = DAMPING_RATIO


SPECS = {
    "g1": Spec(
        "g1",
        "Unitree G1 (29 DOF)",
        f"{ERD}/g1_description/urdf/g1_29dof_rev_1_0.urdf",
        "left_ankle_roll_link",
        {"right_knee_joint": 60, "right_hip_pitch_joint": -40},
        {"left_shoulder_roll_joint": 1, "right_shoulder_roll_joint": 1},
        alternatives=({"waist_roll_joint": 1},),
    ),
    "talos": Spec(
        "talos",
        "PAL Talos (full v2)",
        f"{ERD}/talos_data/robots/talos_full_v2.urdf",
        "left_sole_link",
        {"leg_right_4_joint": 60, "leg_right_3_joint": -40},
        {"leg_right_2_joint": 1},
        frequencies_hz=(0.5, 1.0, 1.5),
        alternatives=({"torso_1_joint": 1}, {"torso_2_joint": 1}),
        notes=("the grippers' mimic joints locked (robot.locked_joints)",),
    ),
    "romeo": Spec(
        "romeo",
        "Aldebaran Romeo (small)",
        f"{ERD}/romeo_description/urdf/romeo_small.urdf",
        "l_sole",
        {"RKneePitch": 60, "RHipPitch": -40},
        {"RHipRoll": -1},
        alternatives=({"LShoulderPitch": 1, "RShoulderPitch": 1}, {"TrunkYaw": 1}),
    ),
    "icub": Spec(
        "icub",
        "iCub (reduced)",
        f"{ERD}/icub_description/robots/icub_reduced.urdf",
        "l_sole",
        {"r_knee": -60, "r_hip_pitch": 40},
        {"torso_roll": 1},
        alternatives=({"r_hip_roll": 1}, {"torso_pitch": 1}),
    ),
    "simple_humanoid": Spec(
        "simple_humanoid",
        "simple_humanoid",
        f"{ERD}/simple_humanoid_description/urdf/simple_humanoid.urdf",
        "LLEG_LINK6",
        {"RLEG_KNEE": 60, "RLEG_HIP_P": -30},
        {"WAIST_R": 1},
        alternatives=({"RLEG_HIP_R": 1}, {"WAIST_P": 1}),
    ),
    "human_description": Spec(
        "human_description",
        "human_description (y-up)",
        f"{ERD}/human_description/robots/human.urdf",
        "left_foot",
        {"right_knee_Z": 60, "right_hip_Z": 40},
        {"middle_lumbar_X": 1},
        alternatives=({"right_hip_X": 1}, {"middle_lumbar_Z": 1}),
        # The trunk leaned forward: a sway about it moves the ZMP further
        # towards the heel than towards the toe, which the stance ankle's
        # pitch effort limit (126 N·m) cannot reach.
        postures=({"middle_lumbar_Z": 30},),
        notes=(
            "the stance ankle's effort limits in the URDF (left_ankle_X, roll: 20 N·m; "
            "left_ankle_Z, pitch: 126 N·m) bound the ZMP the applied torque can reach: "
            "each motion's runs above that did not exit moderately cut one of them and came "
            "apart (the foot unloaded)",
            "the sole is from the foot's visual mesh: the model has no collision geometry",
        ),
    ),
    "alexander": Spec(
        "alexander",
        "Alexander v1 (lower body)",
        f"{ERD}/alexander_description/urdf/alexander_v1.lowerBodyOnly.urdf",
        "LEFT_FOOT",
        {"RIGHT_KNEE_Y": 60, "RIGHT_HIP_Y": -40},
        {"RIGHT_HIP_X": -1},
        notes=("no upper body: the swing leg's abduction is the motion",),
    ),
}


# Per robot: what chose BANDWIDTH_RAD_S, measured on the scenario as it was
# (the thesis's gains' amplitude) with `drake-ivc run <robot>_one_leg --set
# controller.bandwidth_rad_s=W --set controller.damping_ratio=1 --json`,
# welded and on the ground.
GAINS_MEASURED: dict[str, str] = {
    "g1": "at 42°, W 10/20/30 rad/s: nominal's ZMP 5.1 mm off at each (the computed "
    "torque's feedforward tracks at any gains); invariance welded fell (link_below_ground "
    "at 3.31/2.63/2.53 s, 90% corrective steps), on the ground fell (foot_tipped 3.86 s, "
    "foot_tipped 2.48 s, foot_unloaded 1.41 s).",
    "talos": "at 19°, W 10/20/30 rad/s: nominal's ZMP 7.1/7.0/7.0 mm off; invariance "
    "welded balanced at each (corrective steps 21/24/26%), on the ground balanced, tilt "
    "0.036/0.037/0.038°, final tracking error 0.09/0.05/0.03°.",
    "romeo": "at 22°, W 10/20/30 rad/s: nominal's ZMP 5.1 mm off at each; invariance welded "
    "balanced/balanced/would_tip (1.70 s), on the ground fell (foot_tipped 3.81 s, "
    "foot_unloaded 2.46 s, 0.56 s).",
    "icub": "at 35°, W 10/20/30 rad/s: nominal's ZMP 5.5 mm off at each; invariance welded "
    "fell (link_below_ground at 2.56/2.34/2.35 s), on the ground fell (foot_tipped 1.87 s, "
    "foot_unloaded 1.28 s, 1.29 s).",
    "alexander": "at 15°, W 10/20/30 rad/s: nominal's ZMP 6.9 mm off at each; invariance "
    "welded balanced (final tracking error 31°)/fell 3.52 s/fell 3.41 s (link_below_ground), "
    "on the ground fell (3.97 s, 1.06 s, 1.57 s).",
    "human_description": "at 27°, W 10/20/30 rad/s: nominal's ZMP 9.0 mm off at each; "
    "invariance welded balanced at each (corrective steps 21/24/25%), on the ground "
    "balanced, balanced, fell (foot_unloaded 1.92 s); tilt 0.037/0.037/0.82°, final "
    "tracking error 0.10/0.04/0.94°.",
}
# 20 rad/s: every robot that holds at 10 holds at 20 with half the tracking
# error; at 30 human_description's foot unloads on the ground.


def _base_yaml(spec: Spec, posture: dict | None, amplitude_deg: float, margin_m=0.0) -> str:
    """The scenario as YAML text (posture None: zero, for the pose search)."""
    lines = [
        f"name: {spec.robot}_one_leg",
        "robot:",
        f"  name: {spec.robot}",
        f"  model_file: {spec.model_file}",
        f"  stance_foot_body: {spec.stance_foot_body}",
        "  sole_polygon: []                 # from the foot's collision geometry",
        "  fall_rule: link_below_ground",
        "  torque_limits: model             # the URDF's <limit effort>",
        "zmp:",
        "  method: wrench                   # the links' real inertias",
        "controller:",
        f"  margin_m: {margin_m:g}                  # kept inside every edge, m",
    ]
    if spec.bandwidth_rad_s > 0:
        w, zeta = spec.bandwidth_rad_s, spec.damping_ratio
        lines += [
            f"  bandwidth_rad_s: {w:g}".ljust(35)
            + f"# a servo's: kp = ω² = {w * w:g}, kd = 2ζω = {2 * zeta * w:g}",
            f"  damping_ratio: {zeta:g}",
        ]
    if posture is not None:
        amplitude = {j: round(s * amplitude_deg, 3) for j, s in spec.motion.items()}
        frequency = dict.fromkeys(spec.motion, spec.frequency_hz)
        lines += [
            "reference:                         # q_des,i = A_i sin(2π f_i t) + c_i",
            f"  amplitude_deg: {_flow(amplitude)}",
            f"  frequency_hz: {_flow(frequency)}",
            f"  offset_deg: &posture {_flow(posture)}",
            "start_on_reference: true",
            "initial_q_deg: *posture",
        ]
    lines += [f"duration_s: {DURATION_S}"]
    return "\n".join(lines) + "\n"


def _flow(mapping: dict) -> str:
    return "{" + ", ".join(f"{k}: {v:g}" for k, v in mapping.items()) + "}"


def _load(text: str):
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
        f.write(text)
    try:
        return load_scenario(f.name)
    finally:
        Path(f.name).unlink()


def find_posture(spec: Spec) -> tuple[dict, object]:
    scenario = _load(_base_yaml(spec, None, 0.0))
    robot = add_robot(DiagramBuilder(), robot=scenario.robot, gravity=scenario.gravity)
    guess = bind(scenario, robot.plant).q0
    posture = balanced_posture(robot, guess_q=guess, fixed_deg=spec.lift_deg, tolerance_m=1e-3)
    named = {k: v for k, v in posture.by_joint_deg.items() if abs(v) > 1e-6}
    return named, posture


def _limit_room_deg(spec: Spec, posture: dict, scenario) -> float:
    """The largest amplitude that keeps every moving joint inside its limits."""
    robot = add_robot(DiagramBuilder(), robot=scenario.robot, gravity=scenario.gravity)
    plant = robot.plant
    room = math.inf
    for name in spec.motion:
        joint = plant.GetJointByName(name)
        c = posture.get(name, 0.0)
        lo, hi = (
            np.degrees(joint.position_lower_limits()[0]),
            np.degrees(joint.position_upper_limits()[0]),
        )
        room = min(room, c - lo, hi - c)
    return float(room)


def nominal_exit_mm(spec: Spec, posture: dict, amplitude: float) -> tuple[float, str | None]:
    """How far nominal control's ZMP leaves the sole, welded, mm (≤ 0:
    inside), and the first joint whose effort limit cut the command (None)."""
    scenario = vary(_load(_base_yaml(spec, posture, amplitude)), {"controller.mode": "nominal"})
    run = simulate(scenario)
    violation = run.summary["max_zmp_violation_m"]
    cut = np.abs(np.asarray(run.logs["tau"]) - np.asarray(run.logs["tau_applied"])) > 1e-9
    steps = np.nonzero(cut.any(axis=1))[0]
    first = None
    if steps.size:
        k = steps[0]
        joint = int(np.argmax(np.abs(run.logs["tau"][k] - run.logs["tau_applied"][k])))
        first = f"{run.details['joint_names'][joint]} at {run.logs['t'][k]:.3f} s"
    return (1000.0 * violation if violation is not None else math.inf), first


def find_amplitude(spec: Spec, posture: dict, log) -> tuple[float | None, list]:
    """The smallest whole-degree amplitude with the nominal exit ≥ EXIT_MM."""
    room = _limit_room_deg(spec, posture, _load(_base_yaml(spec, posture, 0.0)))
    tried = []

    def exits(a):
        mm, cut = nominal_exit_mm(spec, posture, a)
        tried.append((a, mm, cut))
        log(f"  {spec.robot}: amplitude {a:g} deg -> nominal ZMP {mm:+.1f} mm off the sole"
            + (f" (effort limit of {cut})" if cut else ""))  # fmt: skip
        return mm >= EXIT_MM

    lo, hi = 0.0, 2.0
    while hi <= room and not exits(hi):
        lo, hi = hi, 2.0 * hi
    if hi > room:
        hi = math.floor(room)
        if hi <= lo or not exits(hi):
            return None, tried
    while hi - lo > 1.0:
        mid = math.floor(0.5 * (lo + hi))
        if mid <= lo:
            break
        if exits(mid):
            hi = mid
        else:
            lo = mid
    return hi, tried


def find_motion(spec: Spec, posture: dict, log):
    """The first (motion, frequency) whose amplitude search succeeds with a
    moderate exit (at most MODERATE_MM: beyond it the nominal run is
    unloading the foot, not tipping it) and under which invariance control
    holds (check): the spec with it, the amplitude, its tries, the check,
    and what failed before it."""
    failed = []
    for motion in (spec.motion, *spec.alternatives):
        for frequency in spec.frequencies_hz:
            candidate = dataclasses.replace(spec, motion=motion, frequency_hz=frequency)
            amplitude, tried = find_amplitude(candidate, posture, log)
            what = f"{', '.join(motion)} at {frequency:g} Hz"
            if amplitude is None:
                best = max(tried, key=lambda t: t[1], default=(0.0, -math.inf))
                failed.append(f"{what} reached {best[1]:+.1f} mm (at {best[0]:g}°, the limits)")
                continue
            exit_mm, cut = next((mm, c) for a, mm, c in tried if a == amplitude)
            if exit_mm > MODERATE_MM:
                inside = [(a, mm) for a, mm, _ in tried if mm < EXIT_MM]
                widest = max(inside, key=lambda t: t[1], default=None)
                failed.append(
                    f"{what}: {exit_mm:+.0f} mm at {amplitude:g}° (not moderate"
                    + (f": the effort limit of {cut} cut the command" if cut else "")
                    + (f"; at {widest[0]:g}° {widest[1]:+.1f} mm" if widest else "")
                    + ")"
                )
                continue
            checked = check(candidate, posture, amplitude)
            if checked["holds"]:
                return candidate, amplitude, tried, checked, failed
            _, w, g = checked["tried"][-1]
            failed.append(
                f"{what}, {amplitude:g}°: invariance control welded {w['outcome']} "
                f"({w['fall_reason']}), ground {g['outcome']} ({g['fall_reason']})"
            )
    return spec, None, [], None, failed


def check(spec: Spec, posture: dict, amplitude: float) -> dict:
    """Invariance control at each margin in turn, welded and on the ground,
    until one holds both (the ZMP on the sole, the foot flat)."""
    tried = []
    for margin in MARGINS_M:
        scenario = _load(_base_yaml(spec, posture, amplitude, margin))
        welded = simulate(scenario).summary
        ground = simulate(vary(scenario, {"robot.contact": "ground"})).summary
        tried.append((margin, welded, ground))
        flat = ground["max_foot_tilt_deg"] is not None and ground["max_foot_tilt_deg"] < FLAT_DEG
        holds = welded["outcome"] == "balanced" and ground["outcome"] == "balanced" and flat
        if holds:
            break
    return {"margin_m": margin, "welded": welded, "ground": ground, "tried": tried,
            "holds": holds}  # fmt: skip


def write(spec: Spec, posture_result, posture, amplitude, tried, checked, failed) -> Path:
    w, g = checked["welded"], checked["ground"]
    fixes = " ".join(f"--fix {k}={v:g}" for k, v in spec.lift_deg.items())
    tried_text = ", ".join(f"{a:g}° -> {mm:+.1f} mm" for a, mm, _ in tried)
    if spec.bandwidth_rad_s > 0:
        w = spec.bandwidth_rad_s
        gains = (
            f"Gains: a real servo's, bandwidth {w:g} rad/s, damping ratio "
            f"{spec.damping_ratio:g} (kp {w * w:g}, kd {2 * spec.damping_ratio * w:g}); every "
            "number below is at these gains."
        )
        if GAINS_MEASURED.get(spec.robot):
            gains += " Chosen by measurement: " + GAINS_MEASURED[spec.robot]
    else:
        gains = "Gains: the thesis's, kp 5, kd 2.5 (a bandwidth of 2.2 rad/s)."
    paragraphs = [
        f"{spec.title} as published, on one foot ({spec.stance_foot_body}), the other leg "
        "lifted, a slow motion; written by scripts/make_robot_scenarios.py.",
        gains,
        f"Posture: `drake-ivc pose` with {fixes} (CoM {1000 * posture_result.com_offset_m:.1f} "
        f"mm from the sole's centroid, lowest moving link "
        f"{1000 * posture_result.lowest_link_z_m:.0f} mm up).",
        f"Motion: {', '.join(spec.motion)} in phase at {spec.frequency_hz:g} Hz; the amplitude "
        f"is the smallest whole degree with nominal control's ZMP at least {EXIT_MM:g} mm off "
        f"the sole, welded (doubling from 2°, then bisection). Tried: {tried_text}.",
        *(f"Not enough: {f}." for f in failed),
        *(
            f"At margin {1000 * m:g} mm invariance control did not hold: welded "
            f"{tw['outcome']} ({tw['fall_reason']}), ground {tg['outcome']} "
            f"({tg['fall_reason']}, tilt {tg['max_foot_tilt_deg']:.2f}°)."
            for m, tw, tg in checked["tried"][:-1]
        ),
        f"Checked (margin {1000 * checked['margin_m']:g} mm): invariance control welded: "
        f"{w['outcome']}, "
        f"ZMP left the sole: {w['zmp_left_sole']}; on the ground: {g['outcome']}, max tilt "
        f"{g['max_foot_tilt_deg']:.3f}° (asked < {FLAT_DEG:g}°), CoP within "
        f"{1000 * g['max_cop_error_m']:.1f} mm of the ZMP, final tracking error "
        f"{g['final_tracking_error_deg']:.2f}°.",
        *(f"Note: {n}." for n in spec.notes),
    ]
    header = []
    for paragraph in paragraphs:
        header += ["# " + line for line in textwrap.wrap(paragraph, 86)] + ["#"]
    header = header[:-1]
    text = "\n".join(header) + "\n" + _base_yaml(spec, posture, amplitude, checked["margin_m"])
    path = SCENARIO_DIR / f"{spec.robot}_one_leg.yaml"
    path.write_text(text)
    return path


def find_posture_and_motion(spec: Spec, log):
    """find_motion from each posture in turn (the spec's lift, then with each
    of its ``postures`` held too) until one works; every failure recorded,
    named by its posture where there are several."""
    failed_all = []
    for extra in ({}, *spec.postures):
        candidate = dataclasses.replace(spec, lift_deg={**spec.lift_deg, **extra})
        log(f"{spec.robot}: posture {_flow(candidate.lift_deg)} ...")
        posture, found = find_posture(candidate)
        candidate, amplitude, tried, checked, failed = find_motion(candidate, posture, log)
        where = f"posture {_flow(candidate.lift_deg)}, " if spec.postures else ""
        failed_all += [where + f for f in failed]
        if amplitude is not None:
            return candidate, found, posture, amplitude, tried, checked, failed_all
    return spec, None, None, None, [], None, failed_all


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robots", nargs="*", help=f"default: all of {', '.join(SPECS)}")
    parser.add_argument("--bandwidth-rad-s", type=float, default=BANDWIDTH_RAD_S,
                        help=f"the servos' bandwidth, rad/s (default {BANDWIDTH_RAD_S:g}; "
                        "0: the thesis's kp 5, kd 2.5)")  # fmt: skip
    parser.add_argument("--damping-ratio", type=float, default=DAMPING_RATIO)
    args = parser.parse_args(argv)
    unknown = [r for r in args.robots if r not in SPECS]
    if unknown:
        parser.error(f"unknown robots {unknown}; robots: {', '.join(SPECS)}")
    status = 0
    for name in args.robots or list(SPECS):
        try:
            spec, found, posture, amplitude, tried, checked, failed = find_posture_and_motion(
                dataclasses.replace(
                    SPECS[name],
                    bandwidth_rad_s=args.bandwidth_rad_s,
                    damping_ratio=args.damping_ratio,
                ),
                print,
            )
        except Exception as e:  # noqa: BLE001 - report every robot, then fail
            print(f"{name}: FAILED: {e}", file=sys.stderr)
            status = 1
            continue
        if amplitude is None:
            print(f"{name}: no motion found: " + "; ".join(failed))
            status = 1
            continue
        path = write(spec, found, posture, amplitude, tried, checked, failed)
        g = checked["ground"]
        print(
            f"{name}: amplitude {amplitude:g} deg; welded {checked['welded']['outcome']}, "
            f"ground {g['outcome']} tilt {g['max_foot_tilt_deg']:.3f} deg; wrote {path}"
        )
    return status


if __name__ == "__main__":
    sys.exit(main())
