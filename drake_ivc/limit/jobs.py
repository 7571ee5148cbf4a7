"""One limit-of-balance job: is this start state (or this post-push state)
recoverable? Run by the batch layer (a pool or Dask worker; stored by key,
so reruns resume): a batch.runner.Task with a ``job`` and JOB_RUNNER.

A job is plain data:

- ``{"kind": "recover", "q": [...], "v": [...]}`` (rad, rad/s): a start state;
- ``{"kind": "push", "angle_deg": θ, "impulse_Ns": J, "push": i}``: the state
  at the scenario's push i under its own controller until then, plus the
  velocity change of an impulse J along θ at that push's body point; here a
  warm mode's run that recovers it counts first (as the controllers' basins
  do in limit_basin, where the optimizer runs on every cell alone); with
  ``"mode": m``, only whether controller m's run recovers it.

The answer: ``recoverable`` (found and certified), with how (``found``,
``reason`` of the last failed check, solver status, times).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time

import numpy as np

from drake_ivc import modes
from drake_ivc.batch.cache import WorkerCache
from drake_ivc.batch.runner import Task
from drake_ivc.limit.certificate import check_fine, replay
from drake_ivc.limit.transcription import (
    ClearanceRows,
    WrenchRows,
    problem_of,
    solve_recovery,
    warm_start,
)
from drake_ivc.scenario import Scenario, bind, vary

# After a failed certificate: again from the trajectory found with the
# margin times these, in turn.
MARGIN_STEPS = (3.0, 10.0)


# How the batch layer runs a job of this module (batch.runner.Task.job_runner).
JOB_RUNNER = "drake_ivc.limit.jobs:run_job"


def job_task(scenario_data: dict, job: dict) -> Task:
    """The batch task of one job on a scenario (scenario_to_data's form)."""
    return Task(scenario=scenario_data, job=job, job_runner=JOB_RUNNER)


# A worker's robot, ZMP model, recovery problem and AutoDiff rows, by
# scenario and margin (a few kept).
_MODELS = WorkerCache()


def models(scenario: Scenario, *, margin_m: float):
    """(robot, zmp_model, problem, rows, clearance, above) for the scenario
    with the optimizer's margin ``margin_m``, built once per worker."""
    from drake_ivc.scenario import scenario_to_data

    # The whole scenario (its offsets give q_mean, its limits the rows);
    # a sweep's jobs share one, their start states are in the jobs.
    key = json.dumps([scenario_to_data(scenario), margin_m], sort_keys=True)
    return _MODELS.get(key, lambda: _build_models(scenario, margin_m))


def _build_models(scenario: Scenario, margin_m: float):
    from pydrake.systems.framework import DiagramBuilder

    from drake_ivc.robots.builder import add_robot

    robot = add_robot(DiagramBuilder(), robot=scenario.robot, gravity=scenario.gravity)
    joints = bind(scenario, robot.plant)
    problem = problem_of(scenario, robot, q_mean=joints.offset)
    if margin_m != problem.margin_m:
        problem = dataclasses.replace(problem, margin_m=margin_m)
    zmp_model = robot.zmp_model(scenario.zmp.method)
    rows = WrenchRows(zmp_model=zmp_model, sole=robot.sole, problem=problem)
    clearance = (
        robot.ground_clearance() if scenario.robot.fall_rule == "link_below_ground" else None
    )
    above = None if clearance is None else ClearanceRows(plant=robot.plant, clearance=clearance)
    return robot, zmp_model, problem, rows, clearance, above


def post_push_state(scenario: Scenario, *, push: int, angle_deg: float, impulse_Ns: float):
    """(x, fell): the state at push ``push``'s time under the scenario's own
    controller (earlier pushes as they are), plus the velocity change
    Δv = M⁻¹ Jᵀ ι of an impulse ι = J (cos θ, sin θ, 0) at its body point."""
    from drake_ivc.simulation import simulate

    p = scenario.pushes[push]
    period = scenario.controller.period_s
    # Two periods more: the logs end one control step before the end.
    before = vary(scenario, {"pushes": scenario.pushes[:push], "duration_s": p.time_s + 2 * period})
    result = simulate(before)
    logs = result.logs
    k = int(np.argmin(np.abs(logs["t"] - p.time_s)))
    fell = result.summary["outcome"] == "fell" or abs(logs["t"][k] - p.time_s) > 1e-9
    q, v = logs["q"][k].copy(), logs["qdot"][k].copy()
    plant = result.balance.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    from pydrake.multibody.tree import JacobianWrtVariable

    frame = plant.GetBodyByName(p.body).body_frame()
    world = plant.world_frame()
    J = plant.CalcJacobianTranslationalVelocity(
        context, JacobianWrtVariable.kV, frame, np.asarray(p.p_BoBq_B, float), world, world
    )
    theta = math.radians(angle_deg)
    iota = impulse_Ns * np.array([math.cos(theta), math.sin(theta), 0.0])
    dv = np.linalg.solve(plant.CalcMassMatrix(context), J.T @ iota)
    return np.concatenate([q, v + dv]), fell


def _controller_run(scenario: Scenario, x0, mode: str):
    """A controller's run from x0 holding the mean posture over the horizon
    (stopped once settled): whether it recovers x0 (limit/kernel.recovered),
    and its logs (a warm start)."""
    from drake_ivc.limit.kernel import at_rest_base, recovered
    from drake_ivc.simulation import simulate

    n = len(x0) // 2
    start = vary(
        at_rest_base(scenario),
        {
            "controller.mode": mode,
            "initial_q_deg": [float(a) for a in np.degrees(x0[:n])],
            "initial_qdot_deg_s": [float(a) for a in np.degrees(x0[n:])],
        },
    )
    result = simulate(start)
    return recovered(result.summary, start), result.logs


def recover(scenario: Scenario, x0, *, controllers: bool = False, warm: bool = True) -> dict:
    """Whether x0 is recoverable: a found trajectory that passes both
    certificates (attempts below), or, with ``controllers``, first a warm
    mode's run from x0 that recovers it (the run is an admissible history,
    checked at every control step by the Drake plant). ``warm=False``: the
    optimizer alone, from the blend (no controller's run as a start)."""
    start = time.perf_counter()
    x0 = np.asarray(x0, float)
    attempts = []
    answer = {"recoverable": False, "found": False, "reason": "", "status": ""}
    if not np.all(np.isfinite(x0)):
        answer["reason"] = "start state not finite"
        return answer
    margin = scenario.limit.margin_m
    # The controllers whose runs warm-start a second attempt, in order.
    warm_modes = modes.warm_start_modes()
    warm_mode = warm_modes[0] if warm_modes else None
    logs = None
    if controllers:
        for mode in warm_modes:
            ok, run_logs = _controller_run(scenario, x0, mode)
            logs = run_logs if mode == warm_mode else logs
            if ok:
                answer.update(recoverable=True, certified_by=f"controller: {mode}")
                answer["wall_s"] = time.perf_counter() - start
                return answer
    # From a blend to rest; then from the warm mode's run; after a failed
    # certificate (the ZMP between knots, the feedback's correction), from
    # the trajectory found with 3, then 10 times the margin.
    plan = [(None, margin), (warm_mode, margin)] if warm else [(None, margin)]
    found = None
    while plan:
        mode, margin_m = plan.pop(0)
        robot, zmp_model, problem, rows, clearance, above = models(scenario, margin_m=margin_m)
        if mode == "found":
            guess = found
        else:
            if mode is not None and logs is None:
                logs = _controller_run(scenario, x0, mode)[1]
            guess = warm_start(problem, x0, logs if mode is not None else None)
        # The blend gets a third of the iterations: where it does not converge
        # fast, the warm mode's run is the better start (measured on the 7-DOF).
        iterations = problem.solver_iterations // 3 if mode is None and warm else None
        solved = solve_recovery(
            problem, rows, x0, guess=guess, clearance=above, iterations=iterations
        )
        attempt = {"warm": mode or "blend", "margin_m": margin_m, "status": solved.status,
                   "solve_s": solved.wall_s}  # fmt: skip
        attempts.append(attempt)
        answer["status"] = solved.status
        if not solved.found:
            answer["reason"] = "no feasible trajectory found"
            continue
        answer["found"] = True
        kwargs = dict(problem=problem, zmp_model=zmp_model)
        fine = check_fine(
            solved.trajectory, sole=robot.sole, clearance=clearance, plant=robot.plant, **kwargs
        )
        attempt["fine"] = fine.reason or "passed"
        played = None
        if fine.passed:
            played = replay(
                solved.trajectory, scenario=scenario, clearance=clearance is not None, **kwargs
            )
            attempt["replay"] = played.reason or "passed"
        if played is None or not played.passed:
            answer["reason"] = (
                f"fine check: {fine.reason}" if played is None else f"replay: {played.reason}"
            )
            if margin_m < MARGIN_STEPS[-1] * margin:
                # Again from the trajectory found, further inside the sole.
                step = next(f for f in MARGIN_STEPS if f * margin > margin_m)
                found, plan = solved.trajectory, [("found", step * margin)]
            continue
        answer.update(
            recoverable=True,
            certified_by="trajectory optimization",
            reason="",
            worst_zmp_h_m=max(fine.worst_zmp_h_m, played.worst_zmp_h_m),
            min_load_N=min(fine.min_load_N, played.min_load_N),
            u_max=float(np.max(np.abs(solved.trajectory.u))),
        )
        break
    answer["attempts"] = attempts
    answer["wall_s"] = time.perf_counter() - start
    return answer


def run_job(scenario: Scenario, job: dict) -> dict:
    """The job's answer (the stored summary)."""
    kind = job.get("kind")
    if kind == "recover":
        x0 = np.concatenate([job["q"], job["v"]])
        return recover(scenario, x0, warm=job.get("warm", True))
    if kind == "push":
        x0, fell = post_push_state(
            scenario, push=job["push"], angle_deg=job["angle_deg"], impulse_Ns=job["impulse_Ns"]
        )
        if fell:
            return {"recoverable": False, "found": False, "reason": "fell before the push"}
        if "mode" in job:  # one controller, by the kernel's criterion
            ok, _ = _controller_run(scenario, x0, job["mode"])
            return {"recoverable": bool(ok), "certified_by": f"controller: {job['mode']}"}
        return recover(scenario, x0, controllers=True)
    raise ValueError(f"unknown limit job kind {kind!r}")
