"""Beyond the thesis: Algorithm 1, Algorithm 2 and the QP filter side by
side, in numbers: per case each controller's outcome, ZMP violation, torque
jump and switching, and the 2-DOF basin's cell counts per controller."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_ivc.experiments.declarations import SEVEN_DOF, Variant
from drake_ivc.experiments.experiment import Experiment
from drake_ivc.experiments.sweeps import basin_map
from drake_ivc.report.claims import Claim
from drake_ivc.report.figures import plt, save
from drake_ivc.simulation import simulate
from drake_ivc.systems.switch import MODE_NOMINAL

MODES = ("basic", "invariance", "qp")
# (label, run)
CASES = (
    ("two_dof_sine", Variant("two_dof_sine")),
    ("upright (8, 8)", Variant("two_dof_upright", {"initial_q_deg": [8.0, 8.0]})),
    ("upright (-7, -3)", Variant("two_dof_upright", {"initial_q_deg": [-7.0, -3.0]})),
    ("upright (5, -8), corner", Variant("two_dof_upright", {"initial_q_deg": [5.0, -8.0]})),
    ("seven_dof_two_pushes", SEVEN_DOF["seven_dof_two_pushes"]),
)


@dataclass
class ControllerRun:
    outcome: str
    fall_reason: str | None
    max_zmp_violation_m: float | None
    max_torque_jump_Nm: float
    switches_per_s: float  # edge or mode switches
    corrective_time_s: float


@dataclass
class Controllers:
    runs: dict[str, dict[str, ControllerRun]]  # case label -> mode -> run
    basin_counts: dict[str, dict[str, int]]  # mode -> class -> cells
    basin_grid: int


def switching_stats(logs, period_s: float) -> dict:
    """Edge/mode switches per second and time spent correcting."""
    t = logs["t"]
    duration = float(t[-1] - t[0]) + period_s if len(t) > 1 else period_s
    mode, edges = logs["mode"], logs["active_edges"]
    changed = (mode[1:] != mode[:-1]) | np.any(edges[1:] != edges[:-1], axis=1)
    return {
        "switches_per_s": float(np.count_nonzero(changed) / duration),
        "corrective_time_s": float(np.count_nonzero(mode != MODE_NOMINAL) * period_s),
    }


def compare_run(variant: Variant) -> dict[str, ControllerRun]:
    rows = {}
    for controller in MODES:
        result = simulate(variant.build({"controller.mode": controller}))
        s = result.summary
        rows[controller] = ControllerRun(
            outcome=s["outcome"],
            fall_reason=s["fall_reason"],
            max_zmp_violation_m=s["max_zmp_violation_m"],
            max_torque_jump_Nm=s["max_torque_jump_Nm"],
            **switching_stats(result.logs, result.scenario.controller.period_s),
        )
    return rows


def compute(*, grid: int, store, workers=None) -> Controllers:
    """The comparison table for CASES and the 2-DOF basin's cell counts per
    controller."""
    table = {label: compare_run(variant) for label, variant in CASES}
    basins = {}
    for controller in MODES:
        b = basin_map(
            grid=grid, range_deg=20.0, controller=controller, store=store, workers=workers,
            progress=False,
        )  # fmt: skip
        basins[controller] = b["counts"]
    return Controllers(runs=table, basin_counts=basins, basin_grid=grid)


def claims(c: Controllers, needed) -> list[Claim]:
    numbers = {}
    for label, rows in c.runs.items():
        for controller, r in rows.items():
            numbers[f"{label} / {controller}"] = (
                f"{r.outcome}, violation {r.max_zmp_violation_m:.2g} m, "
                f"jump {r.max_torque_jump_Nm:.3g} N·m, {r.switches_per_s:.3g} switches/s, "
                f"corrective {r.corrective_time_s:.3g} s"
            )
    for controller, counts in c.basin_counts.items():
        numbers[f"2-DOF basin {c.basin_grid}x{c.basin_grid} / {controller}"] = counts
    return [
        Claim(
            "beyond",
            "Algorithm 1, Algorithm 2 and the QP filter over all edges: where the QP helps "
            "(corners: no chattering, smooth torques) and where it cannot (the ZMP inside is "
            "not sufficient to stay upright).",
            numbers,
            ["fig/fig_controllers.png"],
            "new",
        )
    ]


def figures(c: Controllers, runs, folder) -> None:
    labels = list(c.runs)
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    x = np.arange(len(labels))
    for k, controller in enumerate(MODES):
        rows = [c.runs[label][controller] for label in labels]
        axes[0].bar(
            x + 0.27 * (k - 1),
            [max(r.max_torque_jump_Nm, 1e-4) for r in rows],
            0.27,
            label=controller,
        )
        axes[1].bar(
            x + 0.27 * (k - 1),
            [max(r.switches_per_s, 1e-2) for r in rows],
            0.27,
            label=controller,
        )
    for ax, title in zip(axes, ("max torque jump (N·m)", "mode/edge switches per s"), strict=True):
        ax.set_yscale("log")
        ax.set_xticks(x, labels, rotation=20, fontsize=7)
        ax.set_title(title, fontsize=9)
    axes[0].legend(fontsize=7)
    save(fig, Path(folder) / "fig_controllers.png")


EXPERIMENT = Experiment(
    name="controllers",
    scenarios=("two_dof_sine", "two_dof_upright", "seven_dof_two_pushes"),
    settings=lambda preset, needed: {"grid": preset.comparison_grid},
    compute=compute,
    result=Controllers,
    claims=claims,
    figures=figures,
    sweeps=True,
)
