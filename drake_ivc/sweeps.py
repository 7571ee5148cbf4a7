"""Searches over scenarios: the upright limit (thesis 4.1.2) by bisection."""

from __future__ import annotations

import numpy as np

from drake_ivc.scenario import load_scenario
from drake_ivc.simulation import simulate


def upright_outcome(a_deg: float, overrides=()) -> dict:
    scenario = load_scenario("two_dof_upright", [*overrides, f"initial_q_deg=[{a_deg}, {a_deg}]"])
    return simulate(scenario).summary


def bisect_upright_limit(*, lo=0.0, hi=30.0, tol=0.01, overrides=()) -> dict:
    """Largest a with q(0) = (a, a) balanced, assuming one transition in
    [lo, hi] (lo balances, hi falls; both are checked)."""
    low, high = upright_outcome(lo, overrides), upright_outcome(hi, overrides)
    if low["outcome"] != "balanced" or high["outcome"] != "fell":
        raise ValueError(f"bracket [{lo}, {hi}] does not hold the transition")
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        s = upright_outcome(mid, overrides)
        if s["outcome"] == "balanced":
            lo, low = mid, s
        else:
            hi, high = mid, s
    return {
        "largest_recovering_a_deg": lo,
        "smallest_falling_a_deg": hi,
        "recovering": low,
        "falling": high,
    }


def nominal_first_exit() -> dict:
    """Where and when the nominal sine task's ZMP first leaves the sole."""
    result = simulate(load_scenario("two_dof_sine", ["controller.mode=nominal"]))
    logs = result.logs
    k = int(np.flatnonzero(logs["max_h_applied"] > 1e-6)[0])
    h = result.balance.sole.h(logs["zmp_applied"][k])
    return {
        "t_s": float(logs["t"][k]),
        "p_WZmp_m": logs["zmp_applied"][k].tolist(),
        "edge": int(np.argmax(h)),
        "edge_vertices_m": result.balance.sole.vertices[
            list(result.balance.sole.edge_vertices(int(np.argmax(h))))
        ].tolist(),
    }
