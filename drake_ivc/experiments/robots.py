"""Beyond the thesis: every published humanoid of the robot registry on one
foot ("Robots"): its one-leg scenario under nominal, invariance, qp and
capture control, welded and on real ground, with its size, and a picture of
it standing. The section is a regression test of its own: every robot of
the registry with a one-leg scenario is in it, and the models that cannot
stand are refused by name."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from drake_ivc.batch.runner import run_scenarios
from drake_ivc.diagram import build_diagram
from drake_ivc.errors import DrakeIvcError
from drake_ivc.experiments import robot_registry
from drake_ivc.experiments.experiment import Experiment, picked
from drake_ivc.report.claims import Claim
from drake_ivc.report.figures import plt, save
from drake_ivc.robots.builder import add_robot
from drake_ivc.robots.start import check_start
from drake_ivc.scenario import bind

MODES = ("nominal", "invariance", "qp", "capture")
CONTACTS = ("welded", "ground")
SECTION = "Robots"
# "Flat": the foot's largest tilt on the ground under invariance control, deg.
FLAT_DEG = 0.5


@dataclass
class RobotRun:
    """What the table shows of one run (its summary's values)."""

    outcome: str
    fall_reason: str | None
    zmp_left_sole: bool
    max_zmp_violation_m: float | None
    max_foot_tilt_deg: float | None
    max_cop_error_m: float | None
    realtime_factor: float | None


@dataclass
class RobotRow:
    robot: str
    scenario: str
    dof: int
    mass_kg: float
    sole_length_m: float  # the sole's extent along the foot's x and y
    sole_width_m: float
    runs: dict[str, dict[str, RobotRun]]  # mode -> contact -> run


@dataclass
class RobotsResult:
    rows: list[RobotRow]
    refused: dict[str, str]  # model -> the one line it is refused with


def _size(scenario) -> tuple[int, float, float, float]:
    robot = add_robot(DiagramBuilder(), robot=scenario.robot, gravity=scenario.gravity)
    plant = robot.plant
    context = plant.CreateDefaultContext()
    extent = np.ptp(robot.sole.vertices, axis=0)
    return plant.num_velocities(), plant.CalcTotalMass(context), *map(float, extent)


def _refusals() -> dict[str, str]:
    """Each refused model's error line ("" where it was not refused: the
    claim then fails)."""
    lines = {}
    for name, variant in robot_registry.REFUSED.items():
        try:
            scenario = variant.build({"duration_s": 0.01})
            balance = build_diagram(scenario)  # the model and its stance foot
            check_start(balance.robot, bind(scenario, balance.plant).q0)  # as `run` does
        except DrakeIvcError as e:
            lines[name] = str(e).splitlines()[0]
        else:
            lines[name] = ""
    return lines


def compute(*, duration_s: float | None, store, workers=None) -> RobotsResult:
    robots = robot_registry.having("one_leg")
    cases = [(name, mode, contact) for name in robots for mode in MODES for contact in CONTACTS]
    changes = {"duration_s": duration_s} if duration_s else {}
    scenarios = [
        robots[name].build({**changes, "controller.mode": mode, "robot.contact": contact})
        for name, mode, contact in cases
    ]
    summaries = run_scenarios(scenarios, store=store, workers=workers, description="robots")
    runs: dict[str, dict] = {name: {m: {} for m in MODES} for name in robots}
    for (name, mode, contact), summary in zip(cases, summaries, strict=True):
        runs[name][mode][contact] = picked(RobotRun, summary)
    rows = []
    for name, variant in robots.items():
        scenario = variant.build()
        dof, mass, length, width = _size(scenario)
        rows.append(RobotRow(name, variant.scenario, dof, mass, length, width, runs[name]))
    return RobotsResult(rows=rows, refused=_refusals())


def _holds(row: RobotRow) -> bool:
    """Invariance control: the welded ZMP on the sole and the foot flat on
    the ground; nominal control's welded ZMP off it."""
    inv = row.runs["invariance"]
    tilt = inv["ground"].max_foot_tilt_deg
    return (
        inv["welded"].outcome == "balanced"
        and not inv["welded"].zmp_left_sole
        and inv["ground"].outcome == "balanced"
        and tilt is not None
        and tilt < FLAT_DEG
        and row.runs["nominal"]["welded"].zmp_left_sole
    )


def _cell(run: RobotRun, contact: str) -> str:
    text = run.outcome if run.fall_reason is None else f"{run.outcome} ({run.fall_reason})"
    if contact == "ground" and run.max_foot_tilt_deg is not None:
        text += f", tilt {run.max_foot_tilt_deg:.2f}°"
        if run.max_cop_error_m is not None:
            text += f", CoP {1000 * run.max_cop_error_m:.1f} mm"
    elif run.zmp_left_sole:
        text += f", ZMP {1000 * (run.max_zmp_violation_m or 0.0):.1f} mm off"
    if run.realtime_factor is not None:
        text += f", {run.realtime_factor:.1f}× real time"
    return text


def claims(result: RobotsResult, needed) -> list[Claim]:
    numbers = {}
    for row in result.rows:
        numbers[f"{row.robot}: DOF, mass, sole"] = (
            f"{row.dof}, {row.mass_kg:.1f} kg, {1000 * row.sole_length_m:.0f} × "
            f"{1000 * row.sole_width_m:.0f} mm"
        )
        for mode in MODES:
            for contact in CONTACTS:
                numbers[f"{row.robot} / {mode} / {contact}"] = _cell(
                    row.runs[mode][contact], contact
                )
    for name, line in result.refused.items():
        numbers[f"{name}: refused"] = line or "NOT refused"
    registry = set(robot_registry.having("one_leg"))
    every = {row.robot for row in result.rows} == registry
    holding = [row.robot for row in result.rows if _holds(row)]
    refused = all(result.refused.values())
    key = "robots where invariance holds (ZMP on the sole, foot flat) and nominal's leaves"
    numbers[key] = f"{len(holding)} of {len(result.rows)}: {holding}"
    return [
        Claim(
            SECTION,
            "Every published humanoid of the registry stands on one foot under invariance "
            "control, welded and on real ground (foot tilt < 0.5°), in a motion where "
            "nominal control's welded ZMP leaves the sole; models that cannot stand are "
            "refused by name.",
            numbers,
            [f"fig/fig_robot_{row.robot}.png" for row in result.rows],
            "new" if every and refused and len(holding) == len(result.rows) else "differs",
            "" if len(holding) == len(result.rows) else
            f"holds on {len(holding)} of {len(result.rows)} robots",
        )
    ]  # fmt: skip


def _stick(ax, plant, context, axes) -> None:
    """Every body's origin joined to its parent's, projected on ``axes``."""
    world = plant.world_body()
    for joint_index in plant.GetJointIndices():
        joint = plant.get_joint(joint_index)
        parent, child = joint.parent_body(), joint.child_body()
        if parent.index() == world.index():
            continue
        a = plant.EvalBodyPoseInWorld(context, parent).translation()
        b = plant.EvalBodyPoseInWorld(context, child).translation()
        ax.plot([a[axes[0]], b[axes[0]]], [a[axes[1]], b[axes[1]]], "-", color="tab:blue", lw=1.2)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_aspect("equal")


def figures(result: RobotsResult, runs, folder) -> None:
    robots = robot_registry.having("one_leg")
    for row in result.rows:
        scenario = robots[row.robot].build()
        robot = add_robot(DiagramBuilder(), robot=scenario.robot, gravity=scenario.gravity)
        plant = robot.plant
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, bind(scenario, plant).q0)
        fig, (side, front) = plt.subplots(1, 2, figsize=(6, 4))
        _stick(side, plant, context, (0, 2))
        _stick(front, plant, context, (1, 2))
        side.set(xlabel="x (m)", ylabel="z (m)", title="side")
        front.set(xlabel="y (m)", title="front")
        fig.suptitle(f"{row.robot}: {row.dof} DOF, {row.mass_kg:.1f} kg, at t = 0")
        save(fig, Path(folder) / f"fig_robot_{row.robot}.png")


def _scenarios() -> tuple[str, ...]:
    return tuple(v.scenario for v in robot_registry.having("one_leg").values())


# The quick preset's runs, s: long enough for every robot's nominal welded
# ZMP to leave the sole (human_description's first exit, towards the heel on
# its first backward swing, is at 1.385 s; the others' before 0.5 s).
QUICK_S = 1.5

EXPERIMENT = Experiment(
    name="robots",
    scenarios=_scenarios(),
    settings=lambda preset, needed: {"duration_s": QUICK_S if preset.name == "quick" else None},
    compute=compute,
    result=RobotsResult,
    claims=claims,
    figures=figures,
    sweeps=True,
)
