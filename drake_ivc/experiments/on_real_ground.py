"""Beyond the thesis: the stance foot on real ground (robot.contact: ground).
The thesis's scenarios welded and on the ground, the 2-DOF upright basin
both ways, Algorithm 2's tilt against the sole margin, a nominal run that
tips the foot, and the contact's cost on the dance. The report's section
"On real ground"."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_ivc.batch.runner import run_scenarios
from drake_ivc.experiments import robot_registry
from drake_ivc.experiments.declarations import SEVEN_DOF, Variant
from drake_ivc.experiments.experiment import Experiment, picked
from drake_ivc.experiments.sweeps import BasinMap, basin_map
from drake_ivc.report.claims import Claim, mm, outcome
from drake_ivc.report.figures import basin_figure, plt, save
from drake_ivc.simulation import simulate

SCENARIOS = ("two_dof_sine", "two_dof_upright", *SEVEN_DOF)
MODES = ("nominal", "invariance", "qp")
# The 2-DOF basin welded and on the ground.
WELDED, ON_GROUND = robot_registry.get("two_dof"), robot_registry.get("two_dof_ground")
# Algorithm 2 holding the sine's ZMP on the sole, at these margins (m).
SINE = Variant("two_dof_sine", {"robot.contact": "ground"})
MARGINS_M = (0.0, 0.002, 0.005)
# A nominal run whose ZMP leaves the sole and tips the foot.
TIPPING = Variant(
    "two_dof_upright",
    {"robot.contact": "ground", "controller.mode": "nominal", "initial_q_deg": [9.0, 9.0]},
)
DANCE_PLANTS = {
    "continuous": {"duration_s": 2.0},
    "discrete": {"duration_s": 2.0, "robot.time_step_s": 0.001},
    "ground": {"duration_s": 2.0, "robot.contact": "ground"},
}


@dataclass
class GroundRun:
    """What the section shows of a run (its summary's values)."""

    outcome: str
    fall_reason: str | None
    fall_time_s: float | None
    zmp_left_sole: bool
    max_zmp_violation_m: float | None
    max_foot_tilt_deg: float | None
    max_cop_error_m: float | None
    foot_slip_m: float | None


@dataclass
class DifferingCell:
    q1_deg: float
    q2_deg: float
    welded: str  # its class welded
    ground: str  # and on the ground


@dataclass
class BasinAgreement:
    agreement_percent: float  # cells classed alike
    cells: int
    differing_cells: list[DifferingCell]


@dataclass
class WeldedAndGround:
    welded: BasinMap
    ground: BasinMap


@dataclass
class DanceShares:
    """2 s of the 7-DOF dance: the integrator's share of the difference
    (continuous vs discrete welded), the contact's (discrete welded vs
    ground), and the ground run's CoP error and tilt."""

    integrator_rad: float
    contact_rad: float
    ground_max_cop_error_m: float | None
    ground_max_foot_tilt_deg: float | None
    realtime_factor: dict[str, float | None]  # by plant (DANCE_PLANTS)


@dataclass
class OnRealGround:
    side_by_side: dict[str, dict[str, dict[str, GroundRun]]]  # scenario -> mode -> contact
    basin: WeldedAndGround
    basin_agreement: BasinAgreement
    sine_tilt_by_margin: dict[str, GroundRun]  # by margin, "0 mm", ...
    tipping: GroundRun
    dance_shares: DanceShares


def _side_by_side(store, workers) -> dict:
    """Every thesis scenario under each controller, welded and on the ground."""
    cases = [
        (name, mode, contact)
        for name in SCENARIOS
        for mode in MODES
        for contact in ("welded", "ground")
    ]
    summaries = run_scenarios(
        [
            Variant(name, {"controller.mode": mode, "robot.contact": contact}).build()
            for name, mode, contact in cases
        ],
        store=store / "side_by_side",
        workers=workers,
        description="welded and on the ground",
    )
    table: dict = {}
    for (name, mode, contact), s in zip(cases, summaries, strict=True):
        table.setdefault(name, {}).setdefault(mode, {})[contact] = picked(GroundRun, s)
    return table


def _basin_agreement(welded: BasinMap, ground: BasinMap) -> BasinAgreement:
    """Cells classed alike, in %, and the cells that differ."""
    a, b = np.array(welded.classes), np.array(ground.classes)
    differ = np.argwhere(a != b)
    return BasinAgreement(
        agreement_percent=float(100.0 * np.mean(a == b)),
        cells=int(a.size),
        differing_cells=[
            DifferingCell(welded.q1_deg[i], welded.q2_deg[j], str(a[i, j]), str(b[i, j]))
            for i, j in differ
        ],
    )


def _dance_shares() -> DanceShares:
    """The contact's share and the integrator's, on 2 s of the dance."""
    dance = {
        label: simulate(Variant("seven_dof_dance", changes).build())
        for label, changes in DANCE_PLANTS.items()
    }
    q = {label: r.logs["q"] for label, r in dance.items()}
    return DanceShares(
        integrator_rad=float(np.abs(q["continuous"] - q["discrete"]).max()),
        contact_rad=float(np.abs(q["discrete"] - q["ground"]).max()),
        ground_max_cop_error_m=dance["ground"].summary["max_cop_error_m"],
        ground_max_foot_tilt_deg=dance["ground"].summary["max_foot_tilt_deg"],
        realtime_factor={label: r.summary["realtime_factor"] for label, r in dance.items()},
    )


def compute(*, grid: int, store, workers=None) -> tuple[OnRealGround, dict]:
    side_by_side = _side_by_side(store, workers)
    basins = {
        robot.name: BasinMap.of(
            basin_map(
                robot=robot.name, grid=grid, range_deg=20.0, store=store / robot.name,
                workers=workers,
            )
        )
        for robot in (WELDED, ON_GROUND)
    }  # fmt: skip
    welded, ground = basins[WELDED.name], basins[ON_GROUND.name]
    runs, margins = {}, {}
    for margin in MARGINS_M:
        r = simulate(SINE.build({"controller.margin_m": margin}))
        margins[f"{1000 * margin:g} mm"] = picked(GroundRun, r.summary)
        runs[f"sine_margin_{1000 * margin:g}mm"] = r
    runs["tipping"] = simulate(TIPPING.build())
    result = OnRealGround(
        side_by_side=side_by_side,
        basin=WeldedAndGround(welded=welded, ground=ground),
        basin_agreement=_basin_agreement(welded, ground),
        sine_tilt_by_margin=margins,
        tipping=picked(GroundRun, runs["tipping"].summary),
        dance_shares=_dance_shares(),
    )
    return result, runs


SECTION = "On real ground"


def _side_by_side_claim(g: OnRealGround) -> Claim:
    numbers, same, changed = {}, 0, []
    for name, modes in g.side_by_side.items():
        for mode, pair in modes.items():
            welded, ground = pair["welded"], pair["ground"]
            numbers[f"{name} / {mode}"] = (
                f"welded: {outcome(welded)} | ground: {outcome(ground)}, tilt "
                f"{ground.max_foot_tilt_deg:.2f}°, CoP error "
                f"{mm(ground.max_cop_error_m):.2f} mm"
            )
            if (welded.outcome == "balanced") == (ground.outcome == "balanced"):
                same += 1
            else:
                changed.append(f"{name} / {mode}")
    shares = g.dance_shares
    numbers["seven_dof_dance 2 s: integrator's share (continuous vs discrete welded), rad"] = (
        shares.integrator_rad
    )
    numbers["seven_dof_dance 2 s: contact's share (discrete welded vs ground), rad"] = (
        shares.contact_rad
    )
    return Claim(
        SECTION,
        "The thesis's scenarios with the stance foot on the ground (SAP, point contacts at "
        "the sole's vertices, friction 1) instead of welded, under each controller.",
        numbers,
        ["fig/fig_ground_tilt_cop.png"],
        "new",
        f"{same} of {same + len(changed)} runs end alike (balanced both ways, or neither: "
        "fell or would tip); "
        f"{', '.join(changed) or 'none'} end otherwise: a welded foot supplies any "
        "moment, so where it 'falls' only by a rule (a link on the ground, D(u) ≤ 0) or "
        "survives with the ZMP on the edge, a real foot tips first. Where the ZMP stays "
        "inside the sole, the welded-foot conclusions hold: the plant's CoP follows the "
        "predicted ZMP and the foot stays flat.",
    )


def _margin_claim(g: OnRealGround) -> Claim:
    margins = g.sine_tilt_by_margin
    tilts = [r.max_foot_tilt_deg for r in margins.values()]
    return Claim(
        SECTION,
        "Holding the ZMP exactly on the sole's edge is the tipping boundary on real ground: "
        "Algorithm 2's foot rocks, less with a sole margin (controller.margin_m).",
        {
            f"two_dof_sine, margin {label}": f"tilt {r.max_foot_tilt_deg:.3f}°, CoP "
            f"error {mm(r.max_cop_error_m):.2f} mm, {outcome(r)}"
            for label, r in margins.items()
        },
        ["fig/fig_ground_tilt_cop.png"],
        "new" if all(a > b for a, b in zip(tilts[:-1], tilts[1:], strict=True)) else "differs",
        "'differs' would mean a margin did not reduce the tilt",
    )


def _tipping_and_basin_claims(g: OnRealGround) -> list[Claim]:
    tipping, agreement = g.tipping, g.basin_agreement
    return [
        Claim(
            SECTION,
            "The method's premise, tested physically: a nominal run whose ZMP leaves the sole "
            "tips the foot.",
            {
                "two_dof_upright from (9°, 9°), nominal": outcome(tipping),
                "ZMP beyond the sole (mm)": mm(tipping.max_zmp_violation_m),
                "largest tilt (deg)": tipping.max_foot_tilt_deg,
            },
            ["replay_ground_tipping.html"],
            "new" if tipping.fall_reason == "foot_tipped" else "differs",
        ),
        Claim(
            SECTION,
            "The 2-DOF upright basin on the ground against the welded one.",
            {
                "cells classed alike (%)": agreement.agreement_percent,
                "cells": agreement.cells,
                "welded counts": g.basin.welded.counts,
                "ground counts": g.basin.ground.counts,
                "cells that differ": [
                    f"({c.q1_deg:g}, {c.q2_deg:g}): {c.welded} -> {c.ground}"
                    for c in agreement.differing_cells
                ],
            },
            ["fig/fig_ground_basin.png", "fig/fig_4_17_basin.png"],
            "new",
        ),
    ]


def claims(g: OnRealGround, needed) -> list[Claim]:
    return [_side_by_side_claim(g), _margin_claim(g), *_tipping_and_basin_claims(g)]


def figures(g: OnRealGround, runs: dict, folder) -> None:
    """The foot's tilt and the CoP against the predicted ZMP over time, the
    basin on the ground, and a replay of the nominal run that tips the foot."""
    from drake_ivc.report.replay import write_replay

    folder = Path(folder)
    _tilt_figure(runs, folder / "fig_ground_tilt_cop.png")
    ground = g.basin.ground
    basin_figure(
        ground.q1_deg, ground.q2_deg, ground.classes, folder / "fig_ground_basin.png",
        title="Basin of balance on the ground (fell = tipped, unloaded, past 90°)",
    )  # fmt: skip
    write_replay(runs["tipping"], folder.parent / "replay_ground_tipping.html")


def _tilt_figure(results: dict, path) -> None:
    from drake_ivc.systems.foot_sensor import FootReading

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    runs = {k: r for k, r in results.items() if k.startswith("sine_margin_")}
    for label, r in runs.items():
        foot = FootReading(r.logs["foot"].T)
        axes[0].plot(r.logs["t"], foot.tilt_deg, lw=0.8, label=label.replace("sine_", ""))
    axes[0].set_xlabel("t (s)")
    axes[0].set_ylabel("foot tilt (deg)")
    axes[0].set_title("two_dof_sine on the ground, Algorithm 2", fontsize=9)
    axes[0].legend(fontsize=7)
    r = runs["sine_margin_0mm"]
    foot = FootReading(r.logs["foot"].T)
    axes[1].plot(r.logs["t"], 1000 * r.logs["zmp_applied"][:, 0], lw=1.2, label="predicted ZMP x")
    axes[1].plot(r.logs["t"], 1000 * np.asarray(foot.cop_x), lw=0.8, ls="--", label="plant CoP x")
    axes[1].plot(r.logs["t"], 1000 * r.logs["zmp_applied"][:, 1], lw=1.2, label="predicted ZMP y")
    axes[1].plot(r.logs["t"], 1000 * np.asarray(foot.cop_y), lw=0.8, ls="--", label="plant CoP y")
    axes[1].set_xlabel("t (s)")
    axes[1].set_ylabel("mm")
    axes[1].set_title("CoP from ContactResults against the predicted ZMP (margin 0)", fontsize=9)
    axes[1].legend(fontsize=7)
    save(fig, path)


EXPERIMENT = Experiment(
    name="ground",
    scenarios=SCENARIOS,
    settings=lambda preset, needed: {"grid": preset.comparison_grid},
    compute=compute,
    result=OnRealGround,
    claims=claims,
    figures=figures,
    sweeps=True,
)
