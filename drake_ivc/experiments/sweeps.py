"""Searches over scenarios: the upright limit (thesis 4.1.2) by bisection,
the basin map (fig. 4.17) and the push envelope (per-direction thresholds).
They return plain data (the CLI's JSON); ``BasinMap`` and ``PushEnvelope``
are their typed form, which the report's experiments hold."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from drake_ivc.batch.bisection import Bisection, bisect_together
from drake_ivc.batch.runner import run_scenarios
from drake_ivc.experiments import declarations, robot_registry
from drake_ivc.scenario import PushConfig, Scenario, bind, vary
from drake_ivc.simulation import ZMP_EXIT_TOLERANCE_M, simulate


def upright_outcome(a_deg: float, base: Scenario) -> dict:
    return simulate(vary(base, {"initial_q_deg": [a_deg, a_deg]})).summary


def bisect_upright_limit(*, lo=0.0, hi=30.0, tol=0.01, base: Scenario | None = None) -> dict:
    """Largest a with q(0) = (a, a) balanced, assuming one transition in
    [lo, hi] (lo balances, hi falls; both are checked). ``base``: the upright
    scenario (default: declarations.UPRIGHT)."""
    base = base if base is not None else declarations.UPRIGHT.build()
    low, high = upright_outcome(lo, base), upright_outcome(hi, base)
    if low["outcome"] != "balanced" or high["outcome"] != "fell":
        raise ValueError(f"bracket [{lo}, {hi}] does not hold the transition")
    bracket = Bisection(lo, hi, tol)
    while not bracket.done:
        mid = bracket.mid
        s = upright_outcome(mid, base)
        bracket.update(mid, s["outcome"] == "balanced")
        if s["outcome"] == "balanced":
            low = s
        else:
            high = s
    return {
        "largest_recovering_a_deg": bracket.lo,
        "smallest_falling_a_deg": bracket.hi,
        "recovering": low,
        "falling": high,
    }


def nominal_first_exit() -> dict:
    """Where and when the nominal sine task's ZMP first leaves the sole."""
    result = simulate(declarations.SINE_OPTIONS["nominal"].build())
    logs, sole = result.logs, result.balance.sole
    k = int(np.flatnonzero(logs["max_h_applied"] > ZMP_EXIT_TOLERANCE_M)[0])
    edge = int(np.argmax(sole.h(logs["zmp_applied"][k])))
    return {
        "t_s": float(logs["t"][k]),
        "p_WZmp_m": logs["zmp_applied"][k].tolist(),
        "edge": edge,
        "edge_vertices_m": sole.vertices[list(sole.edge_vertices(edge))].tolist(),
    }


# Basin map (thesis fig. 4.17) ------------------------------------------------

BASIN_CLASSES = ("nominal_ok", "corrected_ok", "fell")


@dataclass
class BasinMap:
    """basin_map's result, typed: ``classes[i][j]`` (its "class") is the
    class of the start (q1_deg[i], q2_deg[j]); ``counts`` per class."""

    q1_deg: list[float]
    q2_deg: list[float]
    classes: list[list[str]]
    counts: dict[str, int]
    wall_s: float

    @classmethod
    def of(cls, basin: dict) -> BasinMap:
        return cls(
            q1_deg=basin["q1_deg"],
            q2_deg=basin["q2_deg"],
            classes=basin["class"],
            counts=basin["counts"],
            wall_s=basin["wall_s"],
        )


def classify(summary: dict) -> str:
    if summary["outcome"] != "balanced":  # fell, or would have tipped
        return "fell"
    return "nominal_ok" if summary["corrective_steps"] == 0 else "corrected_ok"


def basin_scenarios(*, robot=None, grid=21, range_deg=20.0, controller="invariance"):
    """The grid's axis (deg) and its scenarios, q1 slowest; ``robot``: a
    robot with a basin base (robot_registry; default: the first)."""
    bases = robot_registry.having("basin")
    robot = robot if robot is not None else next(iter(bases))
    if robot not in bases:
        raise ValueError(f"basin maps exist for {sorted(bases)}, not {robot!r}")
    base = bases[robot].build(
        {"stop_when_settled_deg": declarations.BASIN_SETTLED_DEG, "controller.mode": controller}
    )
    axis = np.linspace(-range_deg, range_deg, grid)
    scenarios = [
        vary(base, {"initial_q_deg": [float(q1), float(q2)]}) for q1 in axis for q2 in axis
    ]
    return axis, scenarios


def basin_map(
    *,
    robot=None,
    grid=21,
    range_deg=20.0,
    controller="invariance",
    store,
    workers=None,
    scheduler=None,
    progress=True,
) -> dict:
    """Classifies a grid of upright starts q(0) = (q1, q2), from rest."""
    axis, scenarios = basin_scenarios(
        robot=robot, grid=grid, range_deg=range_deg, controller=controller
    )
    start = time.perf_counter()
    summaries = run_scenarios(
        scenarios,
        store=store,
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        description=f"basin {grid}x{grid}",
    )
    classes = [classify(s) for s in summaries]
    return {
        "q1_deg": axis.tolist(),
        "q2_deg": axis.tolist(),
        "class": [classes[i * grid : (i + 1) * grid] for i in range(grid)],
        "counts": {c: classes.count(c) for c in BASIN_CLASSES},
        "wall_s": time.perf_counter() - start,
    }


# Push envelope (beyond the thesis) --------------------------------------------


@dataclass
class PushEnvelope:
    """push_envelope's result, typed (the same names): per direction θ (deg)
    the largest impulse (N·s) survived under invariance control and with
    the nominal controller's ZMP inside (None: not even 0), each capped at
    the bracket's upper limit (``*_capped``: survived even that)."""

    theta_deg: list[float]
    invariance_Ns: list[float | None]
    nominal_zmp_inside_Ns: list[float | None]
    lip_bound_Ns: list[float]
    tolerance_Ns: float
    upper_limit_Ns: list[float] | float
    invariance_capped: list[bool]
    nominal_capped: list[bool]
    wall_s: float


# Per controller mode, what "survived" means for the envelope.
PUSH_CRITERIA = {"invariance": "balanced", "nominal": "zmp_inside"}


def _survived(controller: str, summary: dict) -> bool:
    if PUSH_CRITERIA[controller] == "balanced":
        return summary["outcome"] == "balanced"
    return summary["outcome"] == "balanced" and not summary["zmp_left_sole"]


def _lip_bounds(base, thetas) -> list[float]:
    """The LIP bound per direction at the push instant's posture (the start;
    limit.bounds.lip_bound: the moving mass, the welded foot's weight)."""
    from pydrake.systems.framework import DiagramBuilder

    from drake_ivc.limit.bounds import lip_bound, lip_state
    from drake_ivc.robots.builder import add_robot

    robot = add_robot(DiagramBuilder(), robot=base.robot, gravity=base.gravity)
    plant = robot.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, bind(base, plant).q0)
    state = lip_state(plant, context, stance_foot_body=base.robot.stance_foot_body)
    return [lip_bound(robot.sole, state, t) for t in thetas]


def _pushed(base, controller: str, theta: float, J: float):
    """``base`` under ``controller`` with one 10 ms push of J N·s along θ,
    where and when base's first push is."""
    push = base.pushes[0]
    d = np.array([math.cos(theta), math.sin(theta), 0.0])
    pulse = PushConfig(
        time_s=push.time_s,
        impulse_Ns=[float(v) for v in np.round(J * d, 12)],
        duration_s=0.01,
        body=push.body,
        p_BoBq_B=list(push.p_BoBq_B),
    )
    return vary(base, {"controller.mode": controller, "pushes": [pulse]})


def push_envelope(
    *,
    robot=None,
    directions=16,
    store,
    workers=None,
    scheduler=None,
    progress=True,
    hi=None,
    tol=0.05,
    duration_s=None,
) -> dict:
    """Per ground-plane direction θ, bisected largest impulse survived under
    invariance control and largest with the nominal controller's ZMP inside.
    ``robot``: a robot with an envelope base (robot_registry; default: the
    first); ``hi`` and ``duration_s`` default to its EnvelopeBase.

    The bisections of all directions advance together, one round of parallel
    runs at a time; each run is stored, so a rerun resumes.
    """
    envelope = _envelope_base(robot)
    base = envelope.variant.build({"duration_s": duration_s or envelope.duration_s})
    thetas = np.linspace(0.0, 2 * math.pi, directions, endpoint=False)
    bounds = _lip_bounds(base, thetas)
    if hi is None and envelope.hi_lip_multiple is not None:
        hi = {
            (c, k): round(envelope.hi_lip_multiple * bounds[k], 3)
            for c in PUSH_CRITERIA
            for k in range(directions)
        }
    elif hi is None:
        hi = envelope.hi_Ns
    start = time.perf_counter()

    def run(keys_and_impulses, label):
        summaries = run_scenarios(
            [_pushed(base, c, thetas[k], J) for (c, k), J in keys_and_impulses],
            store=store,
            workers=workers,
            scheduler=scheduler,
            progress=progress,
            description=f"push envelope ({label})",
        )
        return [
            _survived(c, s) for ((c, _), _), s in zip(keys_and_impulses, summaries, strict=True)
        ]

    keys = [(c, k) for c in PUSH_CRITERIA for k in range(directions)]
    result = bisect_together(keys, hi, tol, run)
    return {
        "theta_deg": np.degrees(thetas).tolist(),
        **_envelope_columns(result, hi, directions),
        "lip_bound_Ns": bounds,
        "tolerance_Ns": tol,
        **_envelope_columns(result, hi, directions, capped=True),
        "wall_s": time.perf_counter() - start,
    }


def _envelope_base(robot):
    """The robot's EnvelopeBase (robot_registry; None: the first robot with one)."""
    bases = robot_registry.having("envelope")
    robot = robot if robot is not None else next(iter(bases))
    if robot not in bases:
        raise ValueError(f"push envelopes exist for {sorted(bases)}, not {robot!r}")
    return bases[robot]


def _envelope_columns(result: dict, hi, directions: int, *, capped: bool = False) -> dict:
    """push_envelope's per-direction columns from bisect_together's result:
    the impulses survived, or the upper limit and where it was survived
    ("at least")."""
    if not capped:
        return {
            "invariance_Ns": [result[("invariance", k)][0] for k in range(directions)],
            "nominal_zmp_inside_Ns": [result[("nominal", k)][0] for k in range(directions)],
        }
    return {
        "upper_limit_Ns": [hi[("invariance", k)] for k in range(directions)]
        if isinstance(hi, dict)
        else hi,
        "invariance_capped": [result[("invariance", k)][1] for k in range(directions)],
        "nominal_capped": [result[("nominal", k)][1] for k in range(directions)],
    }
