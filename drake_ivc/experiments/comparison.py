"""Algorithm 1, Algorithm 2 and the QP filter side by side, in numbers."""

from __future__ import annotations

import numpy as np

from drake_ivc.experiments import registry
from drake_ivc.experiments.sweeps import basin_map
from drake_ivc.simulation import simulate
from drake_ivc.systems.switch import MODE_NOMINAL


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


def compare_run(variant: registry.Variant) -> dict:
    rows = {}
    for controller in registry.COMPARISON_MODES:
        result = simulate(variant.build({"controller.mode": controller}))
        s = result.summary
        rows[controller] = {
            "outcome": s["outcome"],
            "fall_reason": s["fall_reason"],
            "max_zmp_violation_m": s["max_zmp_violation_m"],
            "max_torque_jump_Nm": s["max_torque_jump_Nm"],
            **switching_stats(result.logs, result.scenario.controller.period_s),
        }
    return rows


def compare_controllers(*, basin_grid: int, basin_range_deg: float, store, workers=None):
    """The comparison table for registry.COMPARISON_CASES and the 2-DOF
    basin's cell counts per controller."""
    table = {label: compare_run(variant) for label, variant in registry.COMPARISON_CASES}
    basins = {}
    for controller in registry.COMPARISON_MODES:
        b = basin_map(
            grid=basin_grid,
            range_deg=basin_range_deg,
            controller=controller,
            store=store,
            workers=workers,
            progress=False,
        )
        basins[controller] = b["counts"]
    return {"runs": table, "basin_counts": basins, "basin_grid": basin_grid}
