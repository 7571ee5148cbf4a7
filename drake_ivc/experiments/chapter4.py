"""The thesis's chapter 4, experiment by experiment: each function runs what
the registry declares and returns its numbers (JSON-able) and, where the
report draws figures, the simulation results. Nothing here draws."""

from __future__ import annotations

import numpy as np

from drake_ivc.experiments import declarations, registry
from drake_ivc.experiments.comparison import compare_controllers
from drake_ivc.experiments.sweeps import (
    basin_map,
    bisect_upright_limit,
    nominal_first_exit,
    push_envelope,
)
from drake_ivc.simulation import corrective_episode_starts, simulate


def upright_limit(*, tolerance_deg: float) -> dict:
    """4.1.2: the largest upright start (a, a) that recovers, by bisection."""
    result = bisect_upright_limit(lo=0.0, hi=30.0, tol=tolerance_deg)
    result["tolerance_deg"] = tolerance_deg
    result["nominal_sine_first_exit"] = nominal_first_exit()
    return result


def two_dof_runs(*, falling_start_deg: float) -> tuple[dict, dict]:
    """4.1.1 and 4.1.2's single runs: the solution options, the weightings,
    a recovering and a falling upright start."""
    numbers, results = {}, {}
    for name, variant in declarations.SINE_OPTIONS.items():
        r = results[f"sine_{name}"] = simulate(variant.build())
        zmp_step = np.linalg.norm(np.diff(r.logs["zmp_applied"], axis=0), axis=1)
        numbers[f"sine_{name}"] = {**r.summary, "max_zmp_step_m": float(zmp_step.max())}
    for label, variant in declarations.SINE_WEIGHTS.items():
        r = results[f"weights_{label}"] = simulate(variant.build())
        deviation = np.abs(r.logs["u"] - r.logs["u_nom"]).max(axis=0)
        numbers[f"weights_{label}"] = {"max_abs_u_minus_u_nom": deviation.tolist(), **r.summary}
    a = falling_start_deg
    upright = {
        "recovering (8°, 8°)": declarations.UPRIGHT.build(),
        f"falling ({a}°, {a}°)": declarations.UPRIGHT.build({"initial_q_deg": [a, a]}),
    }
    for label, scenario in upright.items():
        r = results[f"upright_{label}"] = simulate(scenario)
        numbers[f"upright_{label}"] = r.summary
    return numbers, results


def basin(*, grid: int, range_deg: float, store, workers=None) -> dict:
    """4.1.2, fig. 4.17: the basin map under invariance control."""
    return basin_map(grid=grid, range_deg=range_deg, store=store, workers=workers)


def seven_dof_runs() -> tuple[dict, dict]:
    """4.2: the dance, the two pushes and the strong push, each also under
    nominal control and under the thesis's fall rule alone."""
    results = {name: simulate(variant.build()) for name, variant in declarations.SEVEN_DOF.items()}
    numbers = {name: r.summary for name, r in results.items()}
    numbers["dance_min_margin_m"] = float(-np.max(results["seven_dof_dance"].logs["max_h_nominal"]))
    extra = {}
    for name in ("seven_dof_two_pushes", "seven_dof_strong_push"):
        variant = declarations.SEVEN_DOF[name]
        nominal = simulate(variant.build({"controller.mode": "nominal"}))
        thesis = simulate(variant.build(registry.THESIS_FALL_RULE))
        logs = results[name].logs
        extra[name] = {
            "nominal": nominal.summary,
            "thesis_rule": {**thesis.summary, "foot_unloaded_s": thesis.details["foot_unloaded_s"]},
            "invariance_foot_unloaded_s": results[name].details["foot_unloaded_s"],
            "corrective_episode_starts_s": [
                float(logs["t"][k]) for k in corrective_episode_starts(logs)
            ],
        }
    numbers["extra"] = extra
    return numbers, results


def envelope(*, directions: int, tolerance_Ns: float, store, workers=None) -> dict:
    """Beyond the thesis: the push envelope of the 7-DOF robot."""
    return push_envelope(directions=directions, tol=tolerance_Ns, store=store, workers=workers)


def controllers(*, grid: int, store, workers=None) -> dict:
    """Beyond the thesis: Algorithm 1, Algorithm 2 and the QP compared."""
    return compare_controllers(basin_grid=grid, basin_range_deg=20.0, store=store, workers=workers)
