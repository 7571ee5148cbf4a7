"""Beyond the thesis: the stance foot on real ground (robot.contact:
ground). Each function returns its numbers (JSON-able) and, where the report
draws figures, the simulation results. Nothing here draws."""

from __future__ import annotations

import numpy as np

from drake_ivc.batch.runner import pick, run_scenarios
from drake_ivc.experiments import registry
from drake_ivc.experiments.sweeps import basin_map
from drake_ivc.simulation import simulate

# The summary keys the report shows per run.
KEYS = (
    "outcome",
    "fall_reason",
    "fall_time_s",
    "zmp_left_sole",
    "max_zmp_violation_m",
    "max_foot_tilt_deg",
    "max_cop_error_m",
    "foot_slip_m",
)


def _side_by_side(store, workers) -> dict:
    """Every thesis scenario under each controller, welded and on the ground."""
    cases = [
        (name, mode, contact)
        for name in registry.GROUND_SCENARIOS
        for mode in registry.GROUND_MODES
        for contact in ("welded", "ground")
    ]
    summaries = run_scenarios(
        [
            registry.Variant(name, {"controller.mode": mode, "robot.contact": contact}).build()
            for name, mode, contact in cases
        ],
        store=store / "side_by_side",
        workers=workers,
        description="welded and on the ground",
    )
    table: dict = {}
    for (name, mode, contact), s in zip(cases, summaries, strict=True):
        table.setdefault(name, {}).setdefault(mode, {})[contact] = pick(s, KEYS)
    return table


def _basin_agreement(welded: dict, ground: dict) -> dict:
    """Cells classed alike, in %, and the cells that differ."""
    a, b = np.array(welded["class"]), np.array(ground["class"])
    differ = np.argwhere(a != b)
    return {
        "agreement_percent": float(100.0 * np.mean(a == b)),
        "cells": int(a.size),
        "differing_cells": [
            {"q1_deg": welded["q1_deg"][i], "q2_deg": welded["q2_deg"][j], "welded": a[i, j],
             "ground": b[i, j]}
            for i, j in differ
        ],
    }  # fmt: skip


def on_real_ground(*, grid: int, store, workers=None) -> tuple:
    """The thesis scenarios welded and on the ground, the 2-DOF upright basin
    both ways, Algorithm 2's tilt against the sole margin, and the runs the
    report draws (the sine's tilt and CoP; a nominal run that tips)."""
    numbers = {"side_by_side": _side_by_side(store, workers)}
    basins = {
        robot: basin_map(
            robot=robot, grid=grid, range_deg=20.0, store=store / robot, workers=workers
        )
        for robot in ("two_dof", "two_dof_ground")
    }
    numbers["basin"] = {"welded": basins["two_dof"], "ground": basins["two_dof_ground"]}
    numbers["basin_agreement"] = _basin_agreement(basins["two_dof"], basins["two_dof_ground"])
    results = {}
    margins = {}
    for margin in registry.GROUND_MARGINS_M:
        r = simulate(registry.GROUND_SINE.build({"controller.margin_m": margin}))
        margins[f"{1000 * margin:g} mm"] = pick(r.summary, KEYS)
        results[f"sine_margin_{1000 * margin:g}mm"] = r
    numbers["sine_tilt_by_margin"] = margins
    results["tipping"] = simulate(registry.GROUND_TIPPING.build())
    numbers["tipping"] = pick(results["tipping"].summary, KEYS)
    # The contact's share and the integrator's, on 2 s of the dance.
    dance = {
        label: simulate(registry.Variant("seven_dof_dance", changes).build())
        for label, changes in registry.GROUND_DANCE_PLANTS.items()
    }
    q = {label: r.logs["q"] for label, r in dance.items()}
    numbers["dance_shares"] = {
        "integrator_rad": float(np.abs(q["continuous"] - q["discrete"]).max()),
        "contact_rad": float(np.abs(q["discrete"] - q["ground"]).max()),
        "ground_max_cop_error_m": dance["ground"].summary["max_cop_error_m"],
        "ground_max_foot_tilt_deg": dance["ground"].summary["max_foot_tilt_deg"],
        "realtime_factor": {label: r.summary["realtime_factor"] for label, r in dance.items()},
    }
    return numbers, results
