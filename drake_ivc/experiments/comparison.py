"""Algorithm 1, Algorithm 2 and the QP filter side by side, in numbers."""

from __future__ import annotations

import numpy as np

from drake_ivc.scenario import load_scenario
from drake_ivc.simulation import simulate

CONTROLLERS = ("basic", "invariance", "qp")


def switching_stats(logs) -> dict:
    """Edge/mode switches per second and time spent correcting."""
    t = logs["t"]
    duration = float(t[-1] - t[0]) + 1e-3 if len(t) > 1 else 1e-3
    mode, edges = logs["mode"], logs["active_edges"]
    changed = (mode[1:] != mode[:-1]) | np.any(edges[1:] != edges[:-1], axis=1)
    return {
        "switches_per_s": float(np.count_nonzero(changed) / duration),
        "corrective_time_s": float(np.count_nonzero(mode != 0) * 1e-3),
    }


def compare_run(scenario: str, overrides=()) -> dict:
    rows = {}
    for controller in CONTROLLERS:
        result = simulate(load_scenario(scenario, [*overrides, f"controller.mode={controller}"]))
        s = result.summary
        rows[controller] = {
            "outcome": s["outcome"],
            "fall_reason": s["fall_reason"],
            "max_zmp_violation_m": s["max_zmp_violation_m"],
            "max_torque_jump_Nm": s["max_torque_jump_Nm"],
            **switching_stats(result.logs),
        }
    return rows


def compare_controllers(*, cases, basin_grid: int, basin_range_deg: float, store, workers=None):
    """The comparison table for ``cases`` [(label, scenario, overrides)] and
    the 2-DOF basin's corrected_ok/balanced cell counts per controller."""
    from drake_ivc.experiments.sweeps import basin_map

    table = {label: compare_run(scenario, overrides) for label, scenario, overrides in cases}
    basins = {}
    for controller in CONTROLLERS:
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
