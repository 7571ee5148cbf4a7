"""The limit of balance (``drake-ivc limit``; docs/method.md §13): every cell
of a slice of the state space, and every push, certified in, certified out
or unknown; the controllers scored against what the optimizer found alone.

"Recoverable", defined once: some admissible command history brings the
state to rest within the horizon T (scenario key limit.horizon_s): every
joint within limit.rest_tolerance_deg of the mean posture (the reference's
offsets) and slower than limit.rest_tolerance_deg_s.

- ``in``: a history that passes both certificates (limit/certificate.py),
  found by the optimizer alone, by the optimizer warm-started from a
  controller's run, or a controller's run itself (the finder says which).
- ``out``: a certificate that no admissible history recovers the state
  (limit/outer.py), re-verified by separate code (limit/verify.py): the
  braking bound on the 2-DOF pendulum (tight), the momentum budget on any
  other welded model of revolute joints (sound, loose).
- ``unknown``: everything else (iteration limits, numerical stops), after
  another try from a neighbouring cell's trajectory and from a
  controller's run.
- A controller *recovers* a start (the same criterion) when its run over T
  is balanced, its ZMP never left the sole, no torque was cut and no joint
  passed its limits, and it ends at rest.
"""

from __future__ import annotations

import math
import time

import numpy as np

from drake_ivc import modes
from drake_ivc import modes as modes_registry
from drake_ivc.batch.bisection import bisect_together
from drake_ivc.batch.runner import run_scenarios, run_tasks
from drake_ivc.limit.jobs import job_task
from drake_ivc.scenario import PushConfig, Scenario, bind, scenario_to_data, vary

SLICES = ("q1_q2", "q2_q2dot", "q1_q1dot")
# The slices' axes: (joint, "q" or "v") for the first and the second axis.
SLICE_AXES = {
    "q1_q2": ((0, "q"), (1, "q")),
    "q2_q2dot": ((1, "q"), (1, "v")),
    "q1_q1dot": ((0, "q"), (0, "v")),
}


def controller_modes() -> tuple[str, ...]:
    """The modes the kernel is compared with (modes.ControllerMode's
    compared_with_kernel)."""
    return modes.kernel_comparison_modes()


def recovered(summary: dict, scenario: Scenario) -> bool:
    """A controller's run recovers its start (the module's definition)."""
    lim = scenario.limit
    return (
        summary["outcome"] == "balanced"
        and not summary["zmp_left_sole"]
        and summary["torque_limited_steps"] == 0
        and summary["joint_limit_steps"] == 0
        and (
            # Settled by the run's own stop rule (the same tolerances), or at
            # rest at its end.
            summary["settled_s"] is not None
            or (
                summary["final_tracking_error_deg"] <= lim.rest_tolerance_deg
                and summary["final_max_speed_deg_s"] <= lim.rest_tolerance_deg_s
            )
        )
    )


def at_rest_base(scenario: Scenario) -> Scenario:
    """The scenario held at its mean posture (no dance, no push), over T;
    stopped early once settled (the classification cannot change after)."""
    lim = scenario.limit
    return vary(
        scenario,
        {
            "reference.amplitude_deg": {},
            "pushes": [],
            "start_on_reference": False,
            "duration_s": lim.horizon_s,
            "stop_when_settled_deg": min(lim.rest_tolerance_deg, lim.rest_tolerance_deg_s),
        },
    )


def slice_starts(scenario: Scenario, name: str, *, grid, range_deg, range_deg_s):
    """The slice's two axes (deg or deg/s) and its start states (q, v) in
    rad, rad/s, first axis slowest: offsets from the mean posture at rest."""
    if name not in SLICE_AXES:
        raise ValueError(f"unknown slice {name!r}; slices: {', '.join(SLICES)}")
    from pydrake.systems.framework import DiagramBuilder

    from drake_ivc.robots.builder import add_robot

    robot = add_robot(DiagramBuilder(), robot=scenario.robot, gravity=scenario.gravity)
    joints = bind(scenario, robot.plant)
    n = robot.plant.num_velocities()
    if n < 2:
        raise ValueError("limit basin: the slices need a model with at least two joints")
    axes = []
    for _, kind in SLICE_AXES[name]:
        span = range_deg if kind == "q" else range_deg_s
        axes.append(np.linspace(-span, span, grid))
    starts = []
    for a in axes[0]:
        for b in axes[1]:
            q, v = joints.offset.copy(), np.zeros(n)
            for (joint, kind), value in zip(SLICE_AXES[name], (a, b), strict=True):
                (q if kind == "q" else v)[joint] += math.radians(value)
            starts.append((q, v))
    return axes, starts


def _controller_scenario(base: Scenario, mode: str, q, v) -> Scenario:
    """A slice's controller run, classified by ``recovered`` alone: stopped
    too once that can no longer hold (stop_when_unrecoverable: the ZMP off
    the sole, a joint beyond its limits). limit/jobs.py's runs, whose logs
    are warm starts and histories, run whole."""
    return vary(
        base,
        {
            "stop_when_unrecoverable": True,
            "controller.mode": mode,
            "initial_q_deg": [float(x) for x in np.degrees(q)],
            "initial_qdot_deg_s": [float(x) for x in np.degrees(v)],
        },
    )


def static_zmp_inside(scenario: Scenario, starts) -> list[bool]:
    """At rest (v = 0, u = 0): is the static ZMP, the weights' centre, on
    the sole? (The set Algorithm 2 holds at rest.)"""
    from pydrake.systems.framework import DiagramBuilder

    from drake_ivc.robots.builder import add_robot

    robot = add_robot(DiagramBuilder(), robot=scenario.robot, gravity=scenario.gravity)
    zmp_model = robot.zmp_model(scenario.zmp.method)
    n = robot.plant.num_velocities()
    inside = []
    for q, _ in starts:
        p = zmp_model.calc(np.concatenate([q, np.zeros(n)])).zmp(np.zeros(n))
        inside.append(bool(np.max(robot.sole.h(p)) <= 0.0))
    return inside


def outer_bound(scenario: Scenario):
    """(bound, verifier) for the scenario's model, or (None, why not): the
    outer certificates (limit/outer.py) and their re-verification
    (limit/verify.py). The braking bound where the moving mass is one point
    on a sphere (the 2-DOF pendulum: tight), else the momentum budget (any
    welded model of revolute joints: sound, loose; docs/method.md §13)."""
    from drake_ivc.limit.outer import MomentumBound, OuterBound, momentum_model, sphere_model
    from drake_ivc.limit.verify import MomentumVerifier, Verifier

    model, why = sphere_model(scenario)
    if model is not None:
        bound = OuterBound(model)
        return (bound, Verifier(scenario, bound.lines)), ""
    model, why_not = momentum_model(scenario)
    if model is None:
        return None, f"{why}; the momentum budget: {why_not}"
    bound = MomentumBound(model, scenario)
    return (bound, MomentumVerifier(scenario, bound.lines)), ""


def outer_kind(outer) -> str | None:
    """Which argument certifies out: "braking" (the sphere's), "momentum"
    (the momentum budget) or None."""
    if outer is None:
        return None
    from drake_ivc.limit.outer import MomentumBound

    return "momentum" if isinstance(outer[0], MomentumBound) else "braking"


def certified_out(bound, verifier, q, v) -> tuple[dict | None, str]:
    """(certificate, "") when the start is certified out and the verifier
    confirms it; (None, why) when the verifier rejects one; (None, "")."""
    certificate = bound.certificate(q, v)
    if certificate is None:
        return None, ""
    passed, why = verifier.verify(certificate, bound.records)
    return (certificate, "") if passed else (None, why)


def _rings(grid: int, centre) -> list[int]:
    """Each cell's Chebyshev distance from ``centre`` (row, column)."""
    return [max(abs(i - centre[0]), abs(j - centre[1])) for i in range(grid) for j in range(grid)]


def _neighbours(grid: int, c: int) -> list[int]:
    """The cell's neighbours, the four sharing a side first."""
    i, j = divmod(c, grid)
    near = [(i - 1, j), (i + 1, j), (i, j - 1), (i, j + 1)]
    near += [(i - 1, j - 1), (i - 1, j + 1), (i + 1, j - 1), (i + 1, j + 1)]
    return [a * grid + b for a, b in near if 0 <= a < grid and 0 <= b < grid]


def _slice_verdicts(
    scenario, base, name, *, grid, range_deg, range_deg_s, modes, outer, check_out, store,
    workers, scheduler, progress,
) -> dict:  # fmt: skip
    """One slice's verdicts, finders and the controllers' recovered sets."""
    axes, starts = slice_starts(
        scenario, name, grid=grid, range_deg=range_deg, range_deg_s=range_deg_s
    )
    cells = len(starts)
    run_options = dict(store=store, workers=workers, scheduler=scheduler, progress=progress)
    # Certified out: no admissible history recovers these (limit/outer.py,
    # re-verified by limit/verify.py); neither the optimizer nor any
    # controller is run there unless ``check_out``.
    out = [None] * cells
    rejected = []
    started = time.perf_counter()
    if outer is not None:
        bound, verifier = outer
        for c, (q, v) in enumerate(starts):
            out[c], why = certified_out(bound, verifier, q, v)
            if why:
                rejected.append({"cell": c, "reason": why})
    outer_s = time.perf_counter() - started
    todo = [c for c in range(cells) if out[c] is None or check_out]
    runs = run_scenarios(
        [_controller_scenario(base, m, *starts[c]) for m in modes for c in todo],
        description=f"{name}: controllers", **run_options,
    )  # fmt: skip
    by_mode = {m: [False] * cells for m in modes}
    for k, m in enumerate(modes):
        for c, summary in zip(todo, runs[k * len(todo) : (k + 1) * len(todo)], strict=True):
            by_mode[m][c] = recovered(summary, base)
    data = scenario_to_data(base)

    def task(c, **extra):
        q, v = starts[c]
        job = {"kind": "recover", "q": q.tolist(), "v": v.tolist(), "warm": False, **extra}
        return job_task(data, job=job)

    answers: dict[int, list[dict]] = {c: [] for c in range(cells)}
    found = {}  # cell -> the optimizer's own certified trajectory
    first_guess = {}  # cell -> the neighbour whose trajectory started it
    # The optimizer alone, ring by ring from the rest state outwards, each
    # cell from a certified neighbour's trajectory (the blend where none).
    centre = tuple(int(np.argmin(np.abs(axis))) for axis in axes)
    rings = _rings(grid, centre)
    for ring in range(max(rings) + 1):
        wave = [c for c in todo if rings[c] == ring]
        tasks = []
        for c in wave:
            donor = next((d for d in _neighbours(grid, c) if d in found and rings[d] < ring), None)
            first_guess[c] = donor
            tasks.append(task(c) if donor is None else task(c, guess=found[donor]))
        for c, answer in zip(wave, run_tasks(tasks, description=f"{name}: optimizer ring {ring}",
                                             **run_options), strict=True):  # fmt: skip
            answers[c].append(answer)
            if answer.get("optimizer_alone"):
                found[c] = answer["trajectory"]
    # Once more where it failed: from another certified neighbour's
    # trajectory (or from the blend, if it started from one).
    retry = []
    for c in todo:
        if c in found:
            continue
        donor = next((d for d in _neighbours(grid, c) if d in found and d != first_guess[c]), None)
        if donor is not None:
            retry.append((c, task(c, guess=found[donor])))
        elif first_guess[c] is not None:
            retry.append((c, task(c)))
    for (c, _), answer in zip(retry, run_tasks([t for _, t in retry],
                                               description=f"{name}: optimizer again",
                                               **run_options), strict=True):  # fmt: skip
        answers[c].append(answer)
        if answer.get("optimizer_alone"):
            found[c] = answer["trajectory"]
    in_optimizer = [c in found for c in range(cells)]
    # What the optimizer did not find alone: from each controller's run that
    # recovers it (beyond_optimizer), else from the first warm mode's run.
    warm = modes_registry.warm_start_modes()
    seeded = []
    for c in todo:
        if in_optimizer[c]:
            continue
        from_modes = [m for m in modes if by_mode[m][c]] or list(warm[:1])
        seeded += [(c, m) for m in from_modes]
    seeded_answers = run_tasks(
        [task(c, from_mode=m) for c, m in seeded], description=f"{name}: from the controllers",
        **run_options,
    )  # fmt: skip
    by_seed = {}
    for (c, m), answer in zip(seeded, seeded_answers, strict=True):
        answers[c].append(answer)
        by_seed[(c, m)] = answer
    verdict, finder, reason = [], [], []
    contradictions = []
    for c in range(cells):
        certified = [a for a in answers[c] if a.get("recoverable")]
        if in_optimizer[c]:
            verdict.append("in")
            finder.append("optimizer")
        elif certified:
            verdict.append("in")
            finder.append(certified[0]["finder"])
        elif out[c] is not None:
            verdict.append("out")
            finder.append(None)
        else:
            verdict.append("unknown")
            finder.append(None)
        last = answers[c][-1] if answers[c] else {}
        reason.append(
            None if verdict[-1] != "unknown" else (last.get("status") or last.get("reason") or "")
        )
        if out[c] is not None and (certified or any(by_mode[m][c] for m in modes)):
            contradictions.append(c)
    beyond = {m: [c for c in todo if by_mode[m][c] and not in_optimizer[c]] for m in modes}
    solved = [a for c in range(cells) for a in answers[c]]
    return {
        "axes": axes, "starts": starts, "verdict": verdict, "finder": finder, "reason": reason,
        "out": out, "rejected": rejected, "by_mode": by_mode, "in_optimizer": in_optimizer,
        "beyond": beyond,
        "beyond_certified": {
            m: sum(bool(by_seed.get((c, m), {}).get("recoverable")) for c in beyond[m])
            for m in modes
        },
        "contradictions": contradictions,
        "solve_s": float(sum(a.get("wall_s", 0.0) for a in solved)),
        "solves": len(solved),
        "outer_s": outer_s,
    }  # fmt: skip


def limit_basin(
    scenario: Scenario,
    *,
    grid=21,
    range_deg=20.0,
    range_deg_s=120.0,
    slices=SLICES,
    modes=None,
    independent=True,
    check_out=False,
    store,
    workers=None,
    scheduler=None,
    progress=True,
) -> dict:
    """Every cell of each slice certified in, certified out or unknown
    (docs/method.md §13), who found the history of each in-cell, and each
    controller's recovered set scored against what the optimizer found
    alone. ``independent``: kept for compatibility (the optimizer always
    runs alone on every cell not certified out). ``check_out``: run the
    optimizer and the controllers on the certified-out cells too (a cell
    both in and out, or out and recovered, is listed in
    ``contradictions``)."""
    del independent
    start = time.perf_counter()
    modes = tuple(modes) if modes is not None else controller_modes()
    base = at_rest_base(scenario)
    outer, why_not = outer_bound(scenario)
    result = {
        "scenario": scenario.name,
        "horizon_s": scenario.limit.horizon_s,
        "rest_tolerance_deg": scenario.limit.rest_tolerance_deg,
        "rest_tolerance_deg_s": scenario.limit.rest_tolerance_deg_s,
        "fraction_of_kernel": {},
        "beyond_optimizer": {},
        "beyond_optimizer_certified": {},
        "slices": {},
        "outer": None,
        "outer_kind": outer_kind(outer),
        "outer_missing": why_not or None,
    }
    for name in slices:
        slice_start = time.perf_counter()
        found = _slice_verdicts(
            scenario, base, name, grid=grid, range_deg=range_deg, range_deg_s=range_deg_s,
            modes=modes, outer=outer, check_out=check_out, store=store, workers=workers,
            scheduler=scheduler, progress=progress,
        )  # fmt: skip
        in_opt = found["in_optimizer"]
        count = int(sum(in_opt))
        result["fraction_of_kernel"][name] = {
            m: (
                sum(k and r for k, r in zip(in_opt, found["by_mode"][m], strict=True)) / count
                if count
                else None
            )
            for m in modes
        }
        result["beyond_optimizer"][name] = {m: len(found["beyond"][m]) for m in modes}
        result["beyond_optimizer_certified"][name] = found["beyond_certified"]

        def rows(values):
            return [list(values[i * grid : (i + 1) * grid]) for i in range(grid)]

        kinds = [kind for _, kind in SLICE_AXES[name]]
        verdict = found["verdict"]
        entry = {
            # Row = the first axis, column = the second.
            "axes": [
                {
                    "name": f"{'q' if k == 'q' else 'qdot'}{joint + 1}",
                    "unit": "deg" if k == "q" else "deg/s",
                    "values": ax.tolist(),
                }
                for (joint, k), ax in zip(SLICE_AXES[name], found["axes"], strict=True)
            ],  # fmt: skip
            "verdict": rows(verdict),
            "finder": rows(found["finder"]),
            "in": verdict.count("in"),
            "out": verdict.count("out"),
            "unknown": verdict.count("unknown"),
            "in_optimizer": rows(in_opt),
            "in_optimizer_cells": count,
            "recovered": {m: rows(found["by_mode"][m]) for m in modes},
            "unknown_reason": rows(found["reason"]),
            "outer_certificates": rows(found["out"]),
            "outer_rejected": found["rejected"],
            "contradictions": found["contradictions"],
            "solve_s": found["solve_s"],
            "solves": found["solves"],
            "outer_s": found["outer_s"],
            "wall_s": time.perf_counter() - slice_start,
        }
        if kinds == ["q", "q"]:
            entry["static_zmp_inside"] = rows(static_zmp_inside(scenario, found["starts"]))
        result["slices"][name] = entry
    if outer is not None:
        bound = outer[0]
        result["outer"] = {
            "kind": outer_kind(outer),
            "model": bound.model.to_data(),
            "lines": bound.lines.tolist(),
            "regions": bound.records,
        }
    result["wall_s"] = time.perf_counter() - start
    return result


# The push table ------------------------------------------------------------


def _pushed(scenario: Scenario, push: int, mode: str, theta: float, J: float) -> Scenario:
    """The scenario under ``mode`` with push ``push`` replaced by J along θ
    (its time, body, point and pulse length kept)."""
    p = scenario.pushes[push]
    e = np.array([math.cos(theta), math.sin(theta), 0.0])
    pulse = PushConfig(
        time_s=p.time_s,
        impulse_Ns=[float(x) for x in np.round(J * e, 12)],
        duration_s=p.duration_s,
        body=p.body,
        p_BoBq_B=list(p.p_BoBq_B),
    )
    pushes = [*scenario.pushes[:push], pulse, *scenario.pushes[push + 1 :]]
    return vary(scenario, {"controller.mode": mode, "pushes": pushes})


def _bounds(scenario: Scenario, push: int, thetas) -> tuple[list, list, dict]:
    """The LIP and LIP-plus-flywheel bounds per direction, from the CoM
    state at the push's time (no push), and what the flywheel assumed."""
    from pydrake.systems.framework import DiagramBuilder

    from drake_ivc.limit.bounds import flywheel_bound, hip_flywheels, lip_bound, lip_state
    from drake_ivc.limit.jobs import post_push_state
    from drake_ivc.robots.builder import add_robot

    x, _ = post_push_state(scenario, push=push, angle_deg=0.0, impulse_Ns=0.0)
    robot = add_robot(DiagramBuilder(), robot=scenario.robot, gravity=scenario.gravity)
    plant = robot.plant
    context = plant.CreateDefaultContext()
    n = plant.num_velocities()
    plant.SetPositions(context, x[:n])
    plant.SetVelocities(context, x[n:])
    state = lip_state(plant, context, stance_foot_body=scenario.robot.stance_foot_body)
    wheels = hip_flywheels(
        plant, context, stance_foot_body=scenario.robot.stance_foot_body,
        pushed_body=scenario.pushes[push].body, p_WAnkle=robot.p_WAnkle,
    )  # fmt: skip
    lim = scenario.limit
    theta_max, tau_max = {}, {}
    from drake_ivc.scenario import torque_limits

    limits = torque_limits(scenario, plant, robot.effort_limits)
    for wheel in wheels:
        joint = wheel["joint"]
        name = joint.name()
        k = joint.velocity_start()
        if lim.flywheel_theta_max_deg > 0:
            theta_max[name] = math.radians(lim.flywheel_theta_max_deg)
        else:  # the joint's range from where it is, the smaller side
            qk = x[joint.position_start()]
            theta_max[name] = float(
                min(qk - joint.position_lower_limits()[0], joint.position_upper_limits()[0] - qk)
            )
        model_tau = limits[k] if limits is not None else math.inf
        tau_max[name] = lim.flywheel_tau_max_Nm if lim.flywheel_tau_max_Nm > 0 else model_tau
    lip = [lip_bound(robot.sole, state, t) for t in thetas]
    fly = [
        flywheel_bound(
            robot.sole, state, theta=t, wheels=wheels, theta_max=theta_max, tau_max=tau_max
        )
        for t in thetas
    ]
    assumed = {
        w["joint"].name(): {
            "inertia_kg_m2": w["inertia"],
            "theta_max_deg": math.degrees(theta_max[w["joint"].name()]),
            "tau_max_Nm": tau_max[w["joint"].name()],
        }
        for w in wheels
    }
    return lip, fly, assumed


def _outer_push(scenario: Scenario, push: int, thetas, hi, outer, *, tol=1e-4):
    """Per direction, the smallest impulse whose post-push state is
    certified out (bisected to ``tol`` between the largest not certified
    and it), its certificate; None where none up to 8 times ``hi`` (the
    braking bound) or 2²⁴ times (the momentum budget, which lies far out)."""
    from drake_ivc.limit.jobs import post_push_state

    bound, verifier = outer
    cap = 2.0**24 if outer_kind(outer) == "momentum" else 8.0
    x_pre, _ = post_push_state(scenario, push=push, angle_deg=0.0, impulse_Ns=0.0)
    n = len(x_pre) // 2
    rows = []
    for k, theta in enumerate(thetas):
        # The post-push state is affine in J: x_pre + J Δv(θ, 1 N·s).
        x1, _ = post_push_state(
            scenario, push=push, angle_deg=float(np.degrees(theta)), impulse_Ns=1.0
        )
        dv = x1[n:] - x_pre[n:]

        def out_at(J, dv=dv):
            return certified_out(bound, verifier, x_pre[:n], x_pre[n:] + J * dv)[0]

        at_zero = out_at(0.0)
        if at_zero is not None:
            rows.append((0.0, at_zero))
            continue
        lo, top = 0.0, hi[k]
        certificate = out_at(top)
        while certificate is None and top < cap * hi[k]:
            lo, top = top, 2 * top
            certificate = out_at(top)
        if certificate is None:
            rows.append((None, None))
            continue
        while top - lo > tol:
            mid = 0.5 * (lo + top)
            found = out_at(mid)
            if found is None:
                lo = mid
            else:
                top, certificate = mid, found
        rows.append((top, certificate))
    return rows


def limit_push(
    scenario: Scenario,
    *,
    directions=8,
    angles_deg=None,
    push=-1,
    modes=None,
    tol=0.05,
    hi_multiple=2.0,
    ground=False,
    flat_foot=False,
    store,
    workers=None,
    scheduler=None,
    progress=True,
) -> dict:
    """Per direction: the largest impulse whose post-push state is certified
    in (``kernel_Ns``, with who found it, and ``kernel_optimizer_Ns`` by the
    optimizer alone), the smallest certified out (``outer_Ns``, on a model
    limit/outer.py covers, else None), the bracket left open
    (``unknown_Ns``), each controller's largest by the kernel's criterion
    (``<mode>_to_rest_Ns``: from the post-push state, holding the mean
    posture, at rest within the horizon) and, labelled and never compared
    with the kernel, the largest it survives running the scenario as it is
    (``<mode>_survived_Ns``); the LIP and LIP-plus-flywheel bounds under
    ``reduced_model_bounds``. ``ground``: each controller's to-rest threshold
    on real ground too (``<mode>_to_rest_ground_Ns``, jobs.ground_to_rest:
    the contact's centre of pressure on the sole, the foot flat, at rest).
    ``flat_foot``: the kernel for a real foot too (``kernel_flat_foot_Ns``,
    jobs.pulsed_push: the pulse inside the transcription, the ZMP with the
    push force on the sole through it; the welded kernel holds the foot
    through the pulse), by the optimizer alone.
    ``angles_deg``: the directions (deg), instead of ``directions`` evenly
    spread from 0."""
    if not scenario.pushes:
        raise ValueError(f"limit push: scenario {scenario.name!r} has no push")
    push = push % len(scenario.pushes)
    start = time.perf_counter()
    modes = tuple(modes) if modes is not None else controller_modes()
    modes = tuple(m for m in modes if m != "nominal") or modes
    if angles_deg is not None:
        thetas = np.radians(np.asarray(angles_deg, dtype=float))
    else:
        thetas = np.linspace(0.0, 2 * math.pi, directions, endpoint=False)
    directions = len(thetas)
    lip, fly, assumed = _bounds(scenario, push, thetas)
    # The bracket: hi_multiple times the larger bound (at least 0.5 N·s).
    hi = {
        k: round(max(hi_multiple * (fly[k] if math.isfinite(fly[k]) else lip[k]), 0.5), 3)
        for k in range(directions)
    }
    outer, why_not = outer_bound(scenario)
    outer_rows = (
        _outer_push(scenario, push, thetas, hi, outer) if outer is not None else
        [(None, None)] * directions
    )  # fmt: skip
    # No solve needed at or above the smallest certified out (a run that
    # survives without coming to rest may go beyond it: its own bracket).
    hi_survived = dict(hi)
    for k, (J_out, _) in enumerate(outer_rows):
        if J_out is not None:
            hi[k] = min(hi[k], round(J_out, 6))
    data = scenario_to_data(scenario)
    answers = {}

    def job_passes(extra, what, key="recoverable"):
        def passes(items, label):
            # The welded kernel's jobs need no solve at or above its outer
            # bound (the flat-foot kernel's start is another state).
            ask = [
                (k, J) for k, J in items
                if not (not extra and outer_rows[k][0] is not None and J >= outer_rows[k][0])
            ]  # fmt: skip
            found = run_tasks(
                [
                    job_task(
                        data,
                        job={"kind": "push", "push": push,
                             "angle_deg": float(np.degrees(thetas[k])), "impulse_Ns": float(J),
                             **extra},
                    )  # fmt: skip
                    for k, J in ask
                ],
                store=store, workers=workers, scheduler=scheduler, progress=progress,
                description=f"{what} ({label})",
            )  # fmt: skip
            by = dict(zip(ask, found, strict=True))
            if not extra:
                answers.update(by)
            return [bool(by[item].get(key)) if item in by else False for item in items]

        return passes

    keys = list(range(directions))
    kernel = bisect_together(keys, hi, tol, job_passes({}, "kernel push"))
    alone = bisect_together(
        keys, hi, tol, job_passes({}, "kernel push, optimizer alone", key="optimizer_alone")
    )
    # The kernel for a real foot: the pulse inside the transcription, from
    # the state before it, the optimizer alone (jobs.pulsed_push); the welded
    # outer bound does not cap it (another start, another push model).
    flat = (
        bisect_together(
            keys, hi_survived, tol,
            job_passes({"pulsed": True}, "flat-foot kernel push", key="optimizer_alone"),
        )
        if flat_foot else {}
    )  # fmt: skip
    # Each controller by the kernel's criterion: from the post-push state,
    # holding the mean posture, at rest within the horizon.
    to_rest = {
        mode: bisect_together(keys, hi, tol, job_passes({"mode": mode}, f"{mode} to rest"))
        for mode in modes
    }
    # The same controllers on real ground (robot.contact: ground).
    to_rest_ground = {
        mode: bisect_together(
            keys, hi, tol, job_passes({"mode": mode, "ground": True}, f"{mode} to rest, ground")
        )
        for mode in (modes if ground else ())
    }
    survived = {}
    for mode in modes:

        def passes(items, label, mode=mode):
            runs = run_scenarios(
                [_pushed(scenario, push, mode, thetas[k], J) for k, J in items],
                store=store, workers=workers, scheduler=scheduler, progress=progress,
                description=f"{mode} push ({label})",
            )  # fmt: skip
            return [s["outcome"] == "balanced" for s in runs]

        survived[mode] = bisect_together(keys, hi_survived, tol, passes)
    rows = []
    for k in keys:
        J_in = kernel[k][0]
        J_out, certificate = outer_rows[k]
        answer = answers.get((k, J_in), {}) if J_in is not None else {}
        row = {
            "angle_deg": float(np.degrees(thetas[k])),
            "kernel_Ns": J_in,
            "kernel_finder": answer.get("finder"),
            "kernel_optimizer_Ns": alone[k][0],
            "kernel_capped": kernel[k][1],
            # The pulse modelled, the foot flat through it (None: not
            # computed, or not even 0 N·s found).
            "kernel_flat_foot_Ns": flat[k][0] if flat_foot else None,
            "outer_Ns": J_out,
            "outer_certificate": certificate,
            "unknown_Ns": [J_in, J_out],
            "upper_limit_Ns": hi[k],
            "survived_upper_limit_Ns": hi_survived[k],
            "reduced_model_bounds": {
                "lip_bound_Ns": lip[k],
                # null: unbounded (a flywheel joint with no limit to turn within).
                "flywheel_bound_Ns": fly[k] if math.isfinite(fly[k]) else None,
            },
        }
        for mode in modes:
            row[f"{mode}_to_rest_Ns"] = to_rest[mode][k][0]
            if ground:
                row[f"{mode}_to_rest_ground_Ns"] = to_rest_ground[mode][k][0]
            row[f"{mode}_survived_Ns"] = survived[mode][k][0]
        rows.append(row)
    p = scenario.pushes[push]
    return {
        "scenario": scenario.name,
        "push": {
            "time_s": p.time_s,
            "body": p.body,
            "p_BoBq_B": list(p.p_BoBq_B),
            "duration_s": p.duration_s,
        },  # fmt: skip
        "rest_criterion": (
            f"kernel_Ns, outer_Ns and <mode>_to_rest_Ns: at rest within "
            f"{scenario.limit.rest_tolerance_deg} deg and {scenario.limit.rest_tolerance_deg_s} "
            f"deg/s of the mean posture within {scenario.limit.horizon_s} s of the push (the "
            "controllers from the post-push state, holding the mean posture); "
            "<mode>_survived_Ns: the scenario as it is (its dance goes on), balanced to its "
            "end, not the kernel's criterion and never compared with it"
        ),
        "outer_kind": outer_kind(outer),
        "outer_missing": why_not or None,
        "flywheel": assumed,
        "tolerance_Ns": tol,
        "directions": rows,
        "wall_s": time.perf_counter() - start,
    }
