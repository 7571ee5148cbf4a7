"""One limit-of-balance job: is this start state (or this post-push state)
certified recoverable? Run by the batch layer (a pool or Dask worker; stored
by key, so reruns resume): a batch.runner.Task with a ``job`` and JOB_RUNNER.

A job is plain data:

- ``{"kind": "recover", "q": [...], "v": [...]}`` (rad, rad/s): a start
  state; with ``"warm": false`` the optimizer alone (from the blend, or
  from ``"guess"``, a neighbouring start's trajectory the optimizer found
  alone), with ``"from_mode": m`` from controller m's run (then m's run
  itself as the history);
- ``{"kind": "push", "angle_deg": θ, "impulse_Ns": J, "push": i}``: the state
  at the scenario's push i under its own controller until then, plus the
  velocity change of an impulse J along θ at that push's body point; the
  optimizer first, then warm-started from the first warm mode's run, then
  the warm modes' runs themselves; with ``"mode": m``, only whether
  controller m's run recovers it.

The answer: ``recoverable`` (certified), ``verdict`` ("in" or "unknown":
"out" is limit/outer.py's), ``finder`` (recover's docstring),
``optimizer_alone``, with how (``found``, ``reason`` of the last failed
check, solver status, attempts, times) and, from a recover job, the
certified ``trajectory``.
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
    Pulse,
    RecoveryProblem,
    Trajectory,
    WrenchRows,
    problem_of,
    solve_recovery,
    warm_start,
    with_pulse,
)
from drake_ivc.scenario import Scenario, bind, vary

# The optimizer's ZMP margin, times the scenario's limit.margin_m: it starts
# at 1; infeasible there (SNOPT info 13), once at 0.1; after a failed
# certificate, again from the trajectory found one rung up.
MARGIN_LADDER = (0.1, 1.0, 3.0, 10.0)
# A controller's run (knots every control period): the fine check's points
# per period (0.5 ms at 1 kHz, finer than the optimizer's 2 ms).
RUN_FINE = 2


# How the batch layer runs a job of this module (batch.runner.Task.job_runner).
JOB_RUNNER = "drake_ivc.limit.jobs:run_job"


def job_task(scenario_data: dict, job: dict) -> Task:
    """The batch task of one job on a scenario (scenario_to_data's form)."""
    return Task(scenario=scenario_data, job=job, job_runner=JOB_RUNNER)


# A worker's robot, ZMP model, recovery problem and AutoDiff rows, by
# scenario and margin (a few kept).
_MODELS = WorkerCache()


def models(scenario: Scenario, *, margin_m: float, pulse: Pulse | None = None):
    """(robot, zmp_model, problem, rows, clearance, above) for the scenario
    with the optimizer's margin ``margin_m`` (and ``pulse`` over knot
    intervals of its own: transcription.with_pulse), built once per worker."""
    from drake_ivc.scenario import scenario_to_data

    # The whole scenario (its offsets give q_mean, its limits the rows);
    # a sweep's jobs share one, their start states are in the jobs.
    pulse_key = None if pulse is None else dataclasses.asdict(pulse)
    key = json.dumps([scenario_to_data(scenario), margin_m, pulse_key], sort_keys=True)
    return _MODELS.get(key, lambda: _build_models(scenario, margin_m, pulse))


def _build_models(scenario: Scenario, margin_m: float, pulse: Pulse | None = None):
    from pydrake.systems.framework import DiagramBuilder

    from drake_ivc.robots.builder import add_robot

    robot = add_robot(DiagramBuilder(), robot=scenario.robot, gravity=scenario.gravity)
    joints = bind(scenario, robot.plant)
    problem = problem_of(scenario, robot, q_mean=joints.offset)
    if margin_m != problem.margin_m:
        problem = dataclasses.replace(problem, margin_m=margin_m)
    if pulse is not None:
        problem = dataclasses.replace(with_pulse(problem, pulse), clearance_mid=True)
    zmp_model = robot.zmp_model(scenario.zmp.method)
    rows = WrenchRows(zmp_model=zmp_model, sole=robot.sole, problem=problem)
    clearance = (
        robot.ground_clearance() if scenario.robot.fall_rule == "link_below_ground" else None
    )
    above = None if clearance is None else ClearanceRows(plant=robot.plant, clearance=clearance)
    return robot, zmp_model, problem, rows, clearance, above


# A worker's pre-push states, by scenario and push (the run up to the push
# does not depend on the impulse: every job of a push table shares it).
_PRE_PUSH = WorkerCache(size=8)


def _pre_push(scenario: Scenario, push: int):
    """(q, v, fell, M, J) at push ``push``'s time under the scenario's own
    controller (earlier pushes as they are): the state, whether the run fell
    or missed the time, the mass matrix and the push point's translational
    Jacobian there. Built once per worker and scenario."""
    from drake_ivc.scenario import scenario_to_data

    key = json.dumps([scenario_to_data(scenario), push], sort_keys=True)
    return _PRE_PUSH.get(key, lambda: _run_to_push(scenario, push))


def _run_to_push(scenario: Scenario, push: int):
    from pydrake.multibody.tree import JacobianWrtVariable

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
    frame = plant.GetBodyByName(p.body).body_frame()
    world = plant.world_frame()
    J = plant.CalcJacobianTranslationalVelocity(
        context, JacobianWrtVariable.kV, frame, np.asarray(p.p_BoBq_B, float), world, world
    )
    return q, v, fell, plant.CalcMassMatrix(context), J


def post_push_state(scenario: Scenario, *, push: int, angle_deg: float, impulse_Ns: float):
    """(x, fell): the state at push ``push``'s time under the scenario's own
    controller (earlier pushes as they are), plus the velocity change
    Δv = M⁻¹ Jᵀ ι of an impulse ι = J (cos θ, sin θ, 0) at its body point.
    The run up to the push is made once per worker (_pre_push)."""
    q, v, fell, M, J = _pre_push(scenario, push)
    theta = math.radians(angle_deg)
    iota = impulse_Ns * np.array([math.cos(theta), math.sin(theta), 0.0])
    dv = np.linalg.solve(M, J.T @ iota)
    return np.concatenate([q, v + dv]), fell


# A worker's last controller runs (a push table's kernel job and a mode's
# to-rest job at the same impulse run the same one; deterministic).
_RUNS = WorkerCache(size=4)


def _controller_run(scenario: Scenario, x0, mode: str):
    """A controller's run from x0 holding the mean posture over the horizon
    (stopped once settled): whether it recovers x0 (limit/kernel.recovered),
    and its logs (a warm start, or the history certify_run checks; read,
    never written: the worker keeps the last few)."""
    from drake_ivc.limit.kernel import at_rest_base, recovered
    from drake_ivc.scenario import scenario_to_data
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

    def run():
        result = simulate(start)
        return recovered(result.summary, start), result.logs

    return _RUNS.get(json.dumps(scenario_to_data(start), sort_keys=True), run)


def trajectory_data(trajectory: Trajectory) -> dict:
    """A trajectory as plain data (stored in an answer, sent in a job)."""
    return {k: getattr(trajectory, k).tolist() for k in ("t", "q", "v", "u")}


def trajectory_of(data: dict) -> Trajectory:
    return Trajectory(**{k: np.asarray(data[k], float) for k in ("t", "q", "v", "u")})


def shifted_guess(problem: RecoveryProblem, x0, data: dict) -> Trajectory | None:
    """A neighbouring start's trajectory moved to start at x0: the start's
    offset (and its velocity's drift) blended out over half a second. None
    when the knots differ."""
    found = trajectory_of(data)
    t = problem.knot_times
    if found.t.shape != t.shape or np.max(np.abs(found.t - t)) > 1e-12:
        return None
    n = problem.q_mean.shape[0]
    x0 = np.asarray(x0, float)
    dq, dv = x0[:n] - found.q[0], x0[n:] - found.v[0]
    span = 0.5
    s = np.clip(t / span, 0.0, 1.0)
    w = 1.0 - s * s * (3.0 - 2.0 * s)
    dw = np.where(t < span, -6.0 * s * (1.0 - s) / span, 0.0)
    offset = dq + np.outer(t, dv)
    q = found.q + w[:, None] * offset
    v = found.v + dw[:, None] * offset + w[:, None] * dv
    q[0], v[0] = x0[:n], x0[n:]
    u = np.diff(v, axis=0) / np.diff(t)[:, None]
    return Trajectory(t=t, q=q, v=v, u=u)


def run_history(problem: RecoveryProblem, x0, logs) -> Trajectory:
    """A controller's run as a history of u held per control period (its
    logged commands), rolled out from x0, continued to the horizon (if the
    run stopped once settled) under the replay's stiff PD to the mean posture
    (held per period too)."""
    from drake_ivc.limit.certificate import REPLAY_KD, REPLAY_KP

    period = problem.period_s
    steps = int(round(problem.horizon_s / period))
    n = problem.q_mean.shape[0]
    logged = np.asarray(logs["u"], float)[:steps]
    q, v = np.asarray(x0[:n], float).copy(), np.asarray(x0[n:], float).copy()
    Q, V, U = [q.copy()], [v.copy()], []
    for k in range(steps):
        if k < len(logged) and np.all(np.isfinite(logged[k])):
            u = logged[k]
        else:
            u = REPLAY_KP * (problem.q_mean - q) - REPLAY_KD * v
        q = q + period * v + 0.5 * period * period * u
        v = v + period * u
        Q.append(q.copy())
        V.append(v.copy())
        U.append(np.array(u, float))
    t = np.arange(steps + 1) * period
    return Trajectory(t=t, q=np.array(Q), v=np.array(V), u=np.array(U))


def _certify(scenario, trajectory, *, robot, zmp_model, problem, clearance, fine=None):
    """(passed, fine check, replay or None) of today's certificate."""
    kwargs = dict(problem=problem, zmp_model=zmp_model)
    extra = {} if fine is None else {"fine": fine}
    checked = check_fine(
        trajectory, sole=robot.sole, clearance=clearance, plant=robot.plant, **kwargs, **extra
    )
    if not checked.passed:
        return False, checked, None
    played = replay(trajectory, scenario=scenario, clearance=clearance is not None, **kwargs)
    return played.passed, checked, played


def recover(
    scenario: Scenario, x0, *, controllers: bool = False, warm: bool = True, guess=None,
    from_mode: str | None = None, pulse: Pulse | None = None,
) -> dict:  # fmt: skip
    """Whether x0 is certified recoverable (docs/method.md §13), and who
    found the history (``finder``):

    - ``"optimizer"``: the optimizer alone, from the blend to rest (or from
      ``guess``, a neighbouring start's trajectory_data that the optimizer
      found alone);
    - ``"optimizer+<mode>"``: the optimizer warm-started from the mode's run
      (``warm``: the first warm-start mode's, after the blend got a third of
      the iterations; ``from_mode``: that mode's, instead of the blend);
    - ``"<mode>"``: the mode's run itself, as a history through the same
      certificate (``from_mode``, or ``controllers``: every warm-start mode's
      that recovers x0, after the optimizer's attempts).

    Each attempt walks MARGIN_LADDER: infeasible with the margin, once with
    a tenth of it; after a failed certificate, again from the trajectory
    found with 3, then 10 times the margin. ``verdict``: "in"
    when certified, else "unknown" (never "out": that is
    limit/outer.py's); ``optimizer_alone``: certified with finder
    "optimizer"; ``trajectory``: the certified history when the optimizer
    found it. ``pulse``: a push acting over the first intervals from x0
    (transcription.Pulse), the optimizer alone (no controller run has it)."""
    start = time.perf_counter()
    x0 = np.asarray(x0, float)
    answer = {
        "recoverable": False, "verdict": "unknown", "finder": None, "optimizer_alone": False,
        "found": False, "reason": "", "status": "",
    }  # fmt: skip
    if not np.all(np.isfinite(x0)):
        answer["reason"] = "start state not finite"
        return answer
    if pulse is not None and (controllers or warm or from_mode is not None):
        raise ValueError("recover: with a pulse, the optimizer alone (warm=False)")
    attempts = []
    warm_modes = modes.warm_start_modes()
    runs: dict = {}

    def run_of(mode):
        if mode not in runs:
            runs[mode] = _controller_run(scenario, x0, mode)
        return runs[mode]

    margin = scenario.limit.margin_m
    # (finder, how to start, iterations): the optimizer's attempts in turn.
    plan = []
    if from_mode is not None:
        plan.append((f"optimizer+{from_mode}", ("mode", from_mode), None))
    else:
        warm_mode = warm_modes[0] if warm and warm_modes else None
        start_how = ("guess", guess) if guess is not None else ("blend", None)
        # The blend gets a third of the iterations when a warm mode follows:
        # where it does not converge fast, the mode's run is the better start
        # (measured on the 7-DOF).
        plan.append(("optimizer", start_how, None if warm_mode is None else 1 / 3))
        if warm_mode is not None:
            plan.append((f"optimizer+{warm_mode}", ("mode", warm_mode), None))
    for finder, (how, what), share in plan:
        robot, zmp_model, problem, rows, clearance, above = models(
            scenario, margin_m=margin, pulse=pulse
        )
        if how == "mode":
            guess_trajectory = warm_start(problem, x0, run_of(what)[1])
        elif how == "guess":
            guess_trajectory = shifted_guess(problem, x0, what) or warm_start(problem, x0)
        else:
            guess_trajectory = warm_start(problem, x0)
        iterations = None if share is None else max(1, int(problem.solver_iterations * share))
        rung = 1  # MARGIN_LADDER's: the scenario's margin first
        stepped_down = False
        while True:
            margin_m = MARGIN_LADDER[rung] * margin
            robot, zmp_model, problem, rows, clearance, above = models(
                scenario, margin_m=margin_m, pulse=pulse
            )
            solved = solve_recovery(
                problem, rows, x0, guess=guess_trajectory, clearance=above, iterations=iterations
            )
            attempt = {"finder": finder, "start": how, "margin_m": margin_m,
                       "status": solved.status, "solve_s": solved.wall_s}  # fmt: skip
            attempts.append(attempt)
            answer["status"] = solved.status
            if not solved.found:
                answer["reason"] = "no feasible trajectory found"
                if rung == 1 and not stepped_down and "(info 13)" in solved.status:
                    # Infeasible with the margin: once more with a tenth of it
                    # (the certificate checks the sole itself).
                    rung, stepped_down = 0, True
                    continue
                break
            answer["found"] = True
            passed, checked, played = _certify(
                scenario, solved.trajectory, robot=robot, zmp_model=zmp_model, problem=problem,
                clearance=clearance,
            )  # fmt: skip
            attempt["fine"] = checked.reason or "passed"
            if played is not None:
                attempt["replay"] = played.reason or "passed"
            if passed:
                answer.update(
                    recoverable=True, verdict="in", finder=finder,
                    optimizer_alone=finder == "optimizer", reason="",
                    worst_zmp_h_m=max(checked.worst_zmp_h_m, played.worst_zmp_h_m),
                    min_load_N=min(checked.min_load_N, played.min_load_N),
                    u_max=float(np.max(np.abs(solved.trajectory.u))),
                    trajectory=trajectory_data(solved.trajectory),
                )  # fmt: skip
                break
            answer["reason"] = (
                f"fine check: {checked.reason}" if played is None else f"replay: {played.reason}"
            )
            if rung + 1 >= len(MARGIN_LADDER):
                break
            # Again from the trajectory found, further inside the sole.
            rung += 1
            guess_trajectory = solved.trajectory
        if answer["recoverable"]:
            break
    # A controller's run itself as the history.
    candidates = [from_mode] if from_mode is not None else (warm_modes if controllers else ())
    if not answer["recoverable"]:
        for mode in candidates:
            ok, logs = run_of(mode)
            if not ok:
                continue
            robot, zmp_model, problem, rows, clearance, above = models(scenario, margin_m=margin)
            history = run_history(problem, x0, logs)
            passed, checked, played = _certify(
                scenario, history, robot=robot, zmp_model=zmp_model, problem=problem,
                clearance=clearance, fine=RUN_FINE,
            )  # fmt: skip
            attempts.append(
                {
                    "finder": mode,
                    "start": "run",
                    "fine": checked.reason or "passed",
                    "replay": None if played is None else played.reason or "passed",
                }
            )
            if passed:
                answer.update(recoverable=True, verdict="in", finder=mode, reason="")
                break
            answer["reason"] = f"{mode}'s run: " + (
                f"fine check: {checked.reason}" if played is None else f"replay: {played.reason}"
            )
    answer["attempts"] = attempts
    answer["wall_s"] = time.perf_counter() - start
    return answer


# On the ground, "flat": the foot tilted less than this throughout, deg.
GROUND_TILT_DEG = 0.5


def ground_to_rest(scenario: Scenario, job: dict) -> dict:
    """Controller ``job["mode"]`` on real ground (robot.contact: ground), the
    push ``job["push"]`` replaced by J along θ (the scenario's pulse): the
    scenario's own run up to the push (its reference, the dance, and its
    earlier pushes), the mean posture held from the push's time on
    (reference.hold_from_s), over the push's time plus the horizon, as the
    welded to-rest run (post_push_state, _controller_run) holds it from the
    post-push state. Does it bring the robot to rest with the foot in
    contact, its contact centre of pressure on the sole within the contact
    geometry's tolerance (robots/ground.cop_tolerance: r sin(0.5°) for
    spheres of radius r, plus friction at the contact's depth) and the foot
    flat (tilt < GROUND_TILT_DEG), throughout? The controller before the
    push is ``mode`` itself (welded: the scenario's own); a run that fails
    before the push (``failed_before_push``) fails at every impulse."""
    from drake_ivc.limit.ground_criterion import ground_judgement
    from drake_ivc.limit.kernel import _pushed, at_rest_base
    from drake_ivc.simulation import simulate

    lim = scenario.limit
    pushed = _pushed(scenario, job["push"], job["mode"], math.radians(job["angle_deg"]),
                     job["impulse_Ns"])  # fmt: skip
    t_push = pushed.pushes[job["push"]].time_s
    held = at_rest_base(scenario)
    run = vary(
        pushed,
        {
            "robot.contact": "ground",
            # (0 is "never": a push at t = 0 holds from the first step.)
            "reference.hold_from_s": max(t_push, 1e-12),
            "duration_s": t_push + lim.horizon_s,
            "stop_when_settled_deg": held.stop_when_settled_deg,
        },
    )
    result = simulate(run)
    summary = result.summary
    judged = ground_judgement(result, t_push=t_push, tilt_deg=GROUND_TILT_DEG)
    at_rest = summary["settled_s"] is not None or (
        summary["final_tracking_error_deg"] <= lim.rest_tolerance_deg
        and summary["final_max_speed_deg_s"] <= lim.rest_tolerance_deg_s
    )
    ok = summary["outcome"] == "balanced" and judged["cop_inside"] and judged["flat"] and (
        at_rest and summary["torque_limited_steps"] == 0 and summary["joint_limit_steps"] == 0
    )  # fmt: skip
    return {
        "recoverable": bool(ok), "mode": job["mode"], "ground": True,
        "outcome": summary["outcome"], "at_rest": at_rest, **judged,
    }  # fmt: skip


def push_pulse(scenario: Scenario, *, push: int, angle_deg: float, impulse_Ns: float) -> Pulse:
    """The scenario's push ``push`` as a transcription.Pulse: the force J / duration
    along θ at its body point, over its duration in control periods."""
    p = scenario.pushes[push]
    theta = math.radians(angle_deg)
    f_W = impulse_Ns / p.duration_s * np.array([math.cos(theta), math.sin(theta), 0.0])
    periods = round(p.duration_s / scenario.controller.period_s)
    return Pulse(
        body=p.body, p_BoBq_B=tuple(float(a) for a in p.p_BoBq_B),
        f_W=tuple(float(a) for a in f_W), periods=int(periods),
    )  # fmt: skip


def pulsed_push(scenario: Scenario, job: dict) -> dict:
    """The kernel for a real foot (docs/method.md §13): from the state at
    the push's time (before it), the optimizer alone with the pulse inside
    the transcription, so the ZMP, the push force included, stays on the
    sole through the pulse as well as after it."""
    q, v, fell, _, _ = _pre_push(scenario, job["push"])
    if fell:
        return {
            "recoverable": False, "verdict": "unknown", "finder": None,
            "optimizer_alone": False, "found": False, "reason": "fell before the push",
        }  # fmt: skip
    pulse = push_pulse(
        scenario, push=job["push"], angle_deg=job["angle_deg"], impulse_Ns=job["impulse_Ns"]
    )
    answer = recover(scenario, np.concatenate([q, v]), warm=False, pulse=pulse)
    answer.pop("trajectory", None)
    answer["pulsed"] = True
    return answer


def run_job(scenario: Scenario, job: dict) -> dict:
    """The job's answer (the stored summary)."""
    kind = job.get("kind")
    if kind == "recover":
        x0 = np.concatenate([job["q"], job["v"]])
        return recover(
            scenario, x0, warm=job.get("warm", True), guess=job.get("guess"),
            from_mode=job.get("from_mode"),
        )  # fmt: skip
    if kind == "push" and job.get("ground"):
        return ground_to_rest(scenario, job)
    if kind == "push" and job.get("pulsed"):
        return pulsed_push(scenario, job)
    if kind == "push":
        x0, fell = post_push_state(
            scenario, push=job["push"], angle_deg=job["angle_deg"], impulse_Ns=job["impulse_Ns"]
        )
        if fell:
            return {
                "recoverable": False, "verdict": "unknown", "finder": None,
                "optimizer_alone": False, "found": False, "reason": "fell before the push",
            }  # fmt: skip
        if "mode" in job:  # one controller, by the kernel's criterion
            ok, _ = _controller_run(scenario, x0, job["mode"])
            return {"recoverable": bool(ok), "mode": job["mode"]}
        answer = recover(scenario, x0, controllers=True)
        answer.pop("trajectory", None)
        return answer
    raise ValueError(f"unknown limit job kind {kind!r}")
