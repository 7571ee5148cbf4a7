"""The thesis's future work (issue 23, item 4, in part): how K_P, K_D and W
change a run. Over a grid of kp and kd (one number for every joint, 1/s²
and 1/s) and, where given, of W's diagonal, each run's outcome, its RMS
tracking error over the whole run, its corrective-step share and its
largest ZMP violation. Not yet mapped here: the push thresholds to rest and
the 2-DOF upright limit (the issue's other two maps).

Each cell is one batch job (``run_gains_job``, by import path): the run's
summary plus its RMS tracking error from the logs, stored and resumed like
every sweep's runs."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from drake_ivc.batch.runner import Task, run_tasks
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
class GainsMap:
    scenario: str
    kp: list[float]
    kd: list[float]
    weights: list[list[float]]
    cells: list[GainsCell]  # weights slowest, then kp, then kd
    wall_s: float


def _positive_numbers(values, what: str) -> list[float]:
    out = [float(v) for v in values]
    if not out or not all(math.isfinite(v) and v > 0 for v in out):
        raise DrakeIvcError(f"gains: {what} must be a non-empty list of numbers > 0, got {values}")
    return out


def gains_map(
    base: Scenario,
    *,
    kp,
    kd,
    weights=None,
    store,
    workers=None,
    scheduler=None,
    progress=True,
) -> dict:
    """Every (W, kp, kd) of the grid on ``base`` (its own contact and
    duration), through the batch layer; ``weights``: W diagonals (lists;
    [] the identity; None: the scenario's own W only). Returns GainsMap's
    fields."""
    kp, kd = _positive_numbers(kp, "kp"), _positive_numbers(kd, "kd")
    if weights is None:
        own = base.controller.weights
        if isinstance(own, dict):
            raise DrakeIvcError("gains: give --weights for a scenario whose W is a map by joint")
        weights = [list(own)]
    weights = [[float(w) for w in ws] for ws in weights] or [[]]
    grid = [(ws, p, d) for ws in weights for p in kp for d in kd]
    scenarios = [
        vary(base, {"controller.kp": p, "controller.kd": d, "controller.weights": list(ws),
                    "controller.bandwidth_rad_s": 0.0})
        for ws, p, d in grid
    ]  # fmt: skip
    start = time.perf_counter()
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
    from drake_ivc.experiments.experiment import to_data

    return to_data(GainsMap(base.name, kp, kd, weights, cells, wall_s=time.perf_counter() - start))


def gains_figure(data: dict, path) -> None:
    """Per W: the RMS tracking error and the corrective share over (kp, kd)."""
    from drake_ivc.experiments.experiment import from_data
    from drake_ivc.report.figures import plt, save

    g = from_data(GainsMap, data)
    rows = len(g.weights)
    fig, axes = plt.subplots(rows, 2, figsize=(10, 3.6 * rows), squeeze=False)
    for r, ws in enumerate(g.weights):
        cells = [c for c in g.cells if c.weights == ws]
        for col, (name, value) in enumerate(
            (("RMS tracking error (deg)", lambda c: c.rms_tracking_error_deg),
             ("corrective-step share", lambda c: c.corrective_share))
        ):  # fmt: skip
            grid = np.array(
                [[np.nan if value(c) is None else value(c) for c in cells[i * len(g.kd):
                  (i + 1) * len(g.kd)]] for i in range(len(g.kp))]
            )  # fmt: skip
            ax = axes[r, col]
            image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
            fig.colorbar(image, ax=ax)
            for i in range(len(g.kp)):
                for j in range(len(g.kd)):
                    c = cells[i * len(g.kd) + j]
                    if c.outcome != "balanced":
                        ax.text(j, i, "×", ha="center", va="center", color="red")
            ax.set_xticks(range(len(g.kd)), [f"{v:g}" for v in g.kd])
            ax.set_yticks(range(len(g.kp)), [f"{v:g}" for v in g.kp])
            ax.set_xlabel("kd (1/s)")
            ax.set_ylabel("kp (1/s²)")
            ax.set_title(f"W = diag({ws or 'I'}): {name}", fontsize=8)
    fig.suptitle(f"{g.scenario}: over kp and kd (×: not balanced)", fontsize=9)
    fig.tight_layout()
    save(fig, path)
