"""The thesis's future work (issue 23, item 4): how K_P, K_D and W change a
run. Over a grid of kp and kd (one number for every joint, 1/s² and 1/s)
and, where given, of W's diagonal, each run's outcome, its RMS tracking
error over the whole run, its corrective-step share and its largest ZMP
violation; and, where asked, per cell:

- the push thresholds to rest (``to_rest``), as the limit of balance
  defines them (docs/method.md §13): the post-push state after the
  scenario's own run to the push, then the reference held at the mean
  posture, "to rest" by limit.kernel.recovered; the limit's own push jobs
  (limit.jobs, ``{"kind": "push", "mode": m}``) and its one bisection
  (batch.bisection.bisect_together), every cell's bracket advancing
  together;
- the 2-DOF upright limit (``upright``, thesis 4.1.2: the largest a with
  q(0) = (a, a) balanced, two_dof_upright with the cell's kp and kd, W = I),
  by the same bisection over the batch layer.

Each run or job is one batch task, stored and resumed like every sweep's."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from drake_ivc.batch.bisection import bisect_together
from drake_ivc.batch.runner import Task, run_scenarios, run_tasks
from drake_ivc.errors import DrakeIvcError
from drake_ivc.scenario import Scenario, scenario_to_data, vary

JOB_RUNNER = "drake_ivc.experiments.gains:run_gains_job"


def run_gains_job(scenario: Scenario, job: dict) -> dict:
    """One cell: the run's summary and ``rms_tracking_error_deg``, the RMS
    of q − q_des over every joint and control step."""
    from drake_ivc.simulation import simulate

    result = simulate(scenario)
    error = np.degrees(result.logs["q"] - result.logs["q_des"])
    finite = error[np.all(np.isfinite(error), axis=1)]
    rms = float(np.sqrt(np.mean(finite**2))) if finite.size else None
    return {**result.summary, "rms_tracking_error_deg": rms}


@dataclass
class GainsCell:
    kp: float
    kd: float
    weights: list[float]  # W's diagonal ([]: identity)
    bandwidth_rad_s: float  # √kp
    damping_ratio: float  # kd / (2 √kp)
    outcome: str
    fall_reason: str | None
    rms_tracking_error_deg: float | None
    final_tracking_error_deg: float
    corrective_share: float  # corrective steps per control step
    max_zmp_violation_m: float | None


@dataclass
class ToRestCell:
    """One (W, kp, kd) cell's push thresholds to rest: per direction the
    largest impulse (N·s) whose post-push state the mode brings to rest
    (None: not even 0; ``capped``: the bracket's top passed)."""

    kp: float
    kd: float
    weights: list[float]
    by_mode: dict[str, list[float | None]]  # mode -> per angle
    capped: dict[str, list[bool]]


@dataclass
class ToRestMap:
    scenario: str  # the pushed scenario
    push: int
    angles_deg: list[float]
    modes: list[str]
    upper_Ns: float  # the bracket's top
    tolerance_Ns: float
    rest_criterion: str
    cells: list[ToRestCell]  # as GainsMap.cells
    wall_s: float


@dataclass
class UprightCell:
    kp: float
    kd: float
    largest_recovering_a_deg: float | None  # None: not even a = 0
    capped: bool  # the bracket's top balanced


@dataclass
class UprightMap:
    scenario: str  # two_dof_upright
    upper_deg: float
    tolerance_deg: float
    cells: list[UprightCell]  # kp slowest, then kd
    wall_s: float


@dataclass
class GainsMap:
    scenario: str
    kp: list[float]
    kd: list[float]
    weights: list[list[float]]
    cells: list[GainsCell]  # weights slowest, then kp, then kd
    wall_s: float
    to_rest: ToRestMap | None = None
    upright: UprightMap | None = None


def _positive_numbers(values, what: str) -> list[float]:
    out = [float(v) for v in values]
    if not out or not all(math.isfinite(v) and v > 0 for v in out):
        raise DrakeIvcError(f"gains: {what} must be a non-empty list of numbers > 0, got {values}")
    return out


def _with_gains(base: Scenario, ws, p, d) -> Scenario:
    return vary(base, {"controller.kp": p, "controller.kd": d, "controller.weights": list(ws),
                       "controller.bandwidth_rad_s": 0.0})  # fmt: skip


@dataclass(frozen=True)
class ToRestSpec:
    """What ``gains_map`` asks of the push thresholds to rest: the scenario
    pushed (its push ``push``, its time, body and pulse), the directions
    (deg; None: that push's own), the modes (None: the scenario's own), the
    bracket [0, upper_Ns] (None: twice the push's own impulse, at least
    0.5 N·s) and the bisection's tolerance."""

    scenario: Scenario
    push: int = -1
    angles_deg: tuple[float, ...] | None = None
    modes: tuple[str, ...] | None = None
    upper_Ns: float | None = None
    tolerance_Ns: float = 0.25


def _to_rest_plan(spec: ToRestSpec) -> tuple[int, list[float], float, list[str]]:
    """(push, directions in deg, the bracket's top, modes), checked before
    any run (one DrakeIvcError naming the first bad setting)."""
    pushed = spec.scenario
    if not pushed.pushes:
        raise DrakeIvcError(f"gains: scenario {pushed.name!r} has no push to measure to rest")
    push = spec.push % len(pushed.pushes)
    impulse = np.asarray(pushed.pushes[push].impulse_Ns, dtype=float)
    if spec.angles_deg is not None:
        angles = [float(a) for a in spec.angles_deg]
        if not angles or not all(math.isfinite(a) for a in angles):
            raise DrakeIvcError(f"gains: the to-rest directions must be numbers, got "
                                f"{list(spec.angles_deg)}")  # fmt: skip
    else:
        angles = [float(np.degrees(np.arctan2(impulse[1], impulse[0])))]
    upper = spec.upper_Ns or round(max(2.0 * float(np.linalg.norm(impulse[:2])), 0.5), 3)
    if not (math.isfinite(upper) and upper > 0 and spec.tolerance_Ns > 0):
        raise DrakeIvcError("gains: the to-rest bracket and tolerance must be > 0 N·s")
    return push, angles, upper, list(spec.modes or (pushed.controller.mode,))


def _to_rest_map(spec: ToRestSpec, grid, *, run) -> ToRestMap:
    """Per cell of ``grid`` ((W, kp, kd) triples) and direction: each mode's
    largest impulse to rest, by the limit's push jobs and bisection."""
    from drake_ivc.limit.jobs import job_task

    pushed = spec.scenario
    push, angles, upper, modes = _to_rest_plan(spec)
    data = {cell: scenario_to_data(_with_gains(pushed, *cell)) for cell in grid}
    keys = [(cell, k) for cell in grid for k in range(len(angles))]
    start = time.perf_counter()
    found = {}
    for mode in modes:

        def passes(items, label, mode=mode):
            tasks = [
                job_task(data[cell], {"kind": "push", "push": push, "angle_deg": angles[k],
                                      "impulse_Ns": float(J), "mode": mode})
                for (cell, k), J in items
            ]  # fmt: skip
            answers = run(tasks, f"{mode} to rest ({label})")
            return [bool(a.get("recoverable")) for a in answers]

        found[mode] = bisect_together(keys, upper, spec.tolerance_Ns, passes)
    lim = pushed.limit
    cells = [
        ToRestCell(
            kp=p,
            kd=d,
            weights=list(ws),
            by_mode={m: [found[m][((ws, p, d), k)][0] for k in range(len(angles))] for m in modes},
            capped={m: [found[m][((ws, p, d), k)][1] for k in range(len(angles))] for m in modes},
        )  # fmt: skip
        for ws, p, d in grid
    ]
    return ToRestMap(
        scenario=pushed.name, push=push, angles_deg=angles, modes=modes, upper_Ns=upper,
        tolerance_Ns=spec.tolerance_Ns,
        rest_criterion=(
            f"from the post-push state (the scenario's own run to push {push}), the reference "
            f"held at the mean posture: balanced, the ZMP on the sole, no torque cut, at rest "
            f"within {lim.rest_tolerance_deg} deg and {lim.rest_tolerance_deg_s} deg/s within "
            f"{lim.horizon_s} s (limit.kernel.recovered)"
        ),
        cells=cells, wall_s=time.perf_counter() - start,
    )  # fmt: skip


# The 2-DOF upright limit's bracket, deg (sweeps.bisect_upright_limit's).
UPRIGHT_UPPER_DEG = 30.0


def _upright_map(kp, kd, *, tolerance_deg: float, run_runs) -> UprightMap:
    """Per (kp, kd): the largest a with q(0) = (a, a) balanced on
    two_dof_upright (W = I), bisected in [0, UPRIGHT_UPPER_DEG]."""
    from drake_ivc.experiments.declarations import UPRIGHT

    base = UPRIGHT.build()
    keys = [(p, d) for p in kp for d in kd]
    start = time.perf_counter()

    def passes(items, label):
        scenarios = [
            vary(_with_gains(base, base.controller.weights, p, d), {"initial_q_deg": [a, a]})
            for (p, d), a in items
        ]
        return [s["outcome"] == "balanced" for s in run_runs(scenarios, f"upright ({label})")]

    found = bisect_together(keys, UPRIGHT_UPPER_DEG, tolerance_deg, passes)
    return UprightMap(
        scenario=base.name, upper_deg=UPRIGHT_UPPER_DEG, tolerance_deg=tolerance_deg,
        cells=[UprightCell(p, d, *found[(p, d)]) for p, d in keys],
        wall_s=time.perf_counter() - start,
    )  # fmt: skip


def gains_map(
    base: Scenario,
    *,
    kp,
    kd,
    weights=None,
    to_rest: ToRestSpec | None = None,
    upright_tolerance_deg: float | None = None,
    store,
    workers=None,
    scheduler=None,
    progress=True,
) -> dict:
    """Every (W, kp, kd) of the grid on ``base`` (its own contact and
    duration), through the batch layer; ``weights``: W diagonals (lists;
    [] the identity; None: the scenario's own W only). ``to_rest``: the
    push thresholds to rest per cell too (ToRestSpec); ``upright_tolerance_deg``:
    the 2-DOF upright limit per (kp, kd) too, bisected to it. Returns
    GainsMap's fields."""
    kp, kd = _positive_numbers(kp, "kp"), _positive_numbers(kd, "kd")
    if to_rest is not None:
        _to_rest_plan(to_rest)
    if upright_tolerance_deg is not None and not upright_tolerance_deg > 0:
        raise DrakeIvcError(
            f"gains: the upright tolerance must be > 0 deg, got {upright_tolerance_deg}"
        )
    if weights is None:
        own = base.controller.weights
        if isinstance(own, dict):
            raise DrakeIvcError("gains: give --weights for a scenario whose W is a map by joint")
        weights = [list(own)]
    weights = [[float(w) for w in ws] for ws in weights] or [[]]
    grid = [(tuple(ws), p, d) for ws in weights for p in kp for d in kd]
    scenarios = [_with_gains(base, ws, p, d) for ws, p, d in grid]
    start = time.perf_counter()
    options = dict(store=store, workers=workers, scheduler=scheduler, progress=progress)
    summaries = run_tasks(
        [Task(scenario=scenario_to_data(s), job={"kind": "gains"}, job_runner=JOB_RUNNER)
         for s in scenarios],
        store=store, workers=workers, scheduler=scheduler, progress=progress,
        description=f"gains {base.name}",
    )  # fmt: skip
    period = base.controller.period_s
    cells = [
        GainsCell(
            kp=p,
            kd=d,
            weights=list(ws),
            bandwidth_rad_s=math.sqrt(p),
            damping_ratio=d / (2 * math.sqrt(p)),
            outcome=s["outcome"],
            fall_reason=s["fall_reason"],
            rms_tracking_error_deg=s["rms_tracking_error_deg"],
            final_tracking_error_deg=s["final_tracking_error_deg"],
            corrective_share=s["corrective_steps"] / max(1.0, s["simulated_s"] / period),
            max_zmp_violation_m=s["max_zmp_violation_m"],
        )
        for (ws, p, d), s in zip(grid, summaries, strict=True)
    ]
    rest = None
    if to_rest is not None:
        rest = _to_rest_map(
            to_rest, grid,
            run=lambda tasks, what: run_tasks(tasks, description=what, **options),
        )  # fmt: skip
    upright = None
    if upright_tolerance_deg is not None:
        upright = _upright_map(
            kp, kd, tolerance_deg=upright_tolerance_deg,
            run_runs=lambda runs, what: run_scenarios(runs, description=what, **options),
        )  # fmt: skip
    from drake_ivc.experiments.experiment import to_data

    return to_data(
        GainsMap(base.name, kp, kd, weights, cells, wall_s=time.perf_counter() - start,
                 to_rest=rest, upright=upright)
    )  # fmt: skip


def _heat(fig, ax, g, values, marks, title: str) -> None:
    """One kp × kd panel: ``values`` and ``marks`` (drawn ×) by kp row-major."""
    grid = np.array([[np.nan if v is None else v for v in values[i * len(g.kd) : (i + 1) *
                      len(g.kd)]] for i in range(len(g.kp))], dtype=float)  # fmt: skip
    image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
    fig.colorbar(image, ax=ax)
    for i in range(len(g.kp)):
        for j in range(len(g.kd)):
            value = grid[i, j]
            if np.isfinite(value):
                ax.text(j, i - 0.25, f"{value:.3g}", ha="center", va="center", color="w",
                        fontsize=7)  # fmt: skip
            if marks[i * len(g.kd) + j]:
                ax.text(j, i, "×", ha="center", va="center", color="red")
    ax.set_xticks(range(len(g.kd)), [f"{v:g}" for v in g.kd])
    ax.set_yticks(range(len(g.kp)), [f"{v:g}" for v in g.kp])
    ax.set_xlabel("kd (1/s)")
    ax.set_ylabel("kp (1/s²)")
    ax.set_title(title, fontsize=8)


def gains_figure(data: dict, path) -> None:
    """Per W: the RMS tracking error, the corrective share and (when
    measured) the first mode's push threshold to rest in the first
    direction over (kp, kd); the 2-DOF upright limit in a last row."""
    from drake_ivc.experiments.experiment import from_data
    from drake_ivc.report.figures import plt, save

    g = from_data(GainsMap, data)
    columns = 3 if g.to_rest is not None else 2
    rows = len(g.weights) + (g.upright is not None)
    fig, axes = plt.subplots(rows, columns, figsize=(5 * columns, 3.6 * rows), squeeze=False)
    for r, ws in enumerate(g.weights):
        cells = [c for c in g.cells if c.weights == ws]
        fell = [c.outcome != "balanced" for c in cells]
        w = "W = I" if not ws else f"W = diag({', '.join(f'{v:g}' for v in ws)})"
        _heat(fig, axes[r, 0], g, [c.rms_tracking_error_deg for c in cells], fell,
              f"RMS tracking error (deg)\n{g.scenario}, {w}")  # fmt: skip
        _heat(fig, axes[r, 1], g, [c.corrective_share for c in cells], fell,
              f"corrective-step share\n{g.scenario}, {w}")  # fmt: skip
        if g.to_rest is not None:
            t = g.to_rest
            mode, rest = t.modes[0], [c for c in t.cells if c.weights == ws]
            _heat(fig, axes[r, 2], g, [c.by_mode[mode][0] for c in rest],
                  [c.by_mode[mode][0] is None for c in rest],
                  f"{mode} to rest, push at {t.angles_deg[0]:g}° (N·s, ± {t.tolerance_Ns:g})"
                  f"\n{t.scenario}, {w}")  # fmt: skip
    if g.upright is not None:
        u = g.upright
        _heat(fig, axes[-1, 0], g, [c.largest_recovering_a_deg for c in u.cells],
              [c.capped for c in u.cells],
              f"upright limit a (deg, ± {u.tolerance_deg:g}; ×: ≥ {u.upper_deg:g})"
              f"\n{u.scenario}, W = I")  # fmt: skip
        for ax in axes[-1, 1:]:
            ax.axis("off")
    fig.suptitle("over kp and kd, the same for every joint (×: not balanced, or none to rest)",
                 fontsize=9)  # fmt: skip
    fig.tight_layout()
    save(fig, path)
