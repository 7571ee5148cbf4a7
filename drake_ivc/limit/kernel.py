"""The viability kernel on slices of the state space, and the largest
recoverable push per direction (``drake-ivc limit``; docs/method.md §13).

"Recoverable", defined once: some admissible command history brings the
state to rest within the horizon T (scenario key limit.horizon_s): every
joint within limit.rest_tolerance_deg of the mean posture (the reference's
offsets) and slower than limit.rest_tolerance_deg_s.

- A controller *recovers* a start when its run over T is balanced, its ZMP
  never left the sole, no torque was cut and no joint passed its limits, and
  it ends at rest by the same tolerances.
- The kernel is an *inner* approximation: a cell is in it when a controller
  recovers it (the run is such a history, checked at every control step by
  the Drake plant), or when the trajectory optimization finds a history
  that passes both certificates (limit/certificate.py). "Not found" is not
  "impossible": only an outer bound (limit/bounds.py) says that.
"""

from __future__ import annotations

import math
import time

import numpy as np

from drake_ivc import modes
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
    return vary(
        base,
        {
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


def limit_basin(
    scenario: Scenario,
    *,
    grid=21,
    range_deg=20.0,
    range_deg_s=120.0,
    slices=SLICES,
    modes=None,
    independent=True,
    store,
    workers=None,
    scheduler=None,
    progress=True,
) -> dict:
    """The kernel and the controllers' recovered sets on each slice.
    ``independent``: run the optimizer on every cell (else only where no
    controller recovers)."""
    start = time.perf_counter()
    modes = tuple(modes) if modes is not None else controller_modes()
    base = at_rest_base(scenario)
    result = {
        "scenario": scenario.name,
        "kernel": "inner approximation",
        "horizon_s": scenario.limit.horizon_s,
        "rest_tolerance_deg": scenario.limit.rest_tolerance_deg,
        "rest_tolerance_deg_s": scenario.limit.rest_tolerance_deg_s,
        "kernel_cells": {},
        "fraction_of_kernel": {},
        "slices": {},
    }
    for name in slices:
        axes, starts = slice_starts(
            scenario, name, grid=grid, range_deg=range_deg, range_deg_s=range_deg_s
        )
        runs = run_scenarios(
            [_controller_scenario(base, m, q, v) for m in modes for q, v in starts],
            store=store, workers=workers, scheduler=scheduler, progress=progress,
            description=f"{name}: controllers",
        )  # fmt: skip
        cells = len(starts)
        by_mode = {
            m: [recovered(s, base) for s in runs[i * cells : (i + 1) * cells]]
            for i, m in enumerate(modes)
        }
        by_controller = [any(by_mode[m][c] for m in modes) for c in range(cells)]
        # The optimizer alone (from a blend to rest, no controller's run as
        # its start) on every cell, not only where no controller recovers: how
        # much of the kernel it finds alone says how independent it is.
        todo = range(cells) if independent else [c for c in range(cells) if not by_controller[c]]
        data = scenario_to_data(base)
        answers = run_tasks(
            [
                job_task(
                    data,
                    job={"kind": "recover", "q": starts[c][0].tolist(),
                         "v": starts[c][1].tolist(), "warm": False},  # fmt: skip
                )
                for c in todo
            ],
            store=store, workers=workers, scheduler=scheduler, progress=progress,
            description=f"{name}: kernel",
        )  # fmt: skip
        by_trajopt = [False] * cells
        for c, answer in zip(todo, answers, strict=True):
            by_trajopt[c] = bool(answer["recoverable"])
        source = [
            "both" if t and k else "trajopt" if t else "controller" if k else ""
            for t, k in zip(by_trajopt, by_controller, strict=True)
        ]
        kernel = [bool(s) for s in source]
        count = int(sum(kernel))
        result["kernel_cells"][name] = count
        result["fraction_of_kernel"][name] = {
            m: (
                sum(k and r for k, r in zip(kernel, by_mode[m], strict=True)) / count
                if count
                else None
            )
            for m in modes
        }

        def rows(values):
            return [list(values[i * grid : (i + 1) * grid]) for i in range(grid)]

        kinds = [kind for _, kind in SLICE_AXES[name]]
        entry = {
            # Row = the first axis, column = the second.
            "axes": [
                {
                    "name": f"{'q' if k == 'q' else 'qdot'}{joint + 1}",
                    "unit": "deg" if k == "q" else "deg/s",
                    "values": ax.tolist(),
                }
                for (joint, k), ax in zip(SLICE_AXES[name], axes, strict=True)
            ],  # fmt: skip
            "kernel": rows(kernel),
            "source": rows(source),
            "recovered": {m: rows(by_mode[m]) for m in modes},
            "trajopt": rows(by_trajopt),
            "trajopt_cells": int(sum(by_trajopt)),
            "solve_s": float(sum(a.get("wall_s", 0.0) for a in answers)),
            "solves": len(todo),
        }
        if kinds == ["q", "q"]:
            entry["static_zmp_inside"] = rows(static_zmp_inside(scenario, starts))
        result["slices"][name] = entry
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


def limit_push(
    scenario: Scenario,
    *,
    directions=8,
    angles_deg=None,
    push=-1,
    modes=None,
    tol=0.05,
    hi_multiple=2.0,
    store,
    workers=None,
    scheduler=None,
    progress=True,
) -> dict:
    """Per direction, the largest impulse whose post-push state is
    recoverable (the kernel), the bounds, and the largest each controller
    survives running the scenario as it is (balanced to its end).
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
    data = scenario_to_data(scenario)

    def job_passes(extra, what):
        def passes(items, label):
            answers = run_tasks(
                [
                    job_task(
                        data,
                        job={"kind": "push", "push": push,
                             "angle_deg": float(np.degrees(thetas[k])), "impulse_Ns": float(J),
                             **extra},
                    )  # fmt: skip
                    for k, J in items
                ],
                store=store, workers=workers, scheduler=scheduler, progress=progress,
                description=f"{what} ({label})",
            )  # fmt: skip
            return [a["recoverable"] for a in answers]

        return passes

    keys = list(range(directions))
    kernel = bisect_together(keys, hi, tol, job_passes({}, "kernel push"))
    # Each controller by the kernel's criterion: from the post-push state,
    # holding the mean posture, at rest within the horizon.
    to_rest = {
        mode: bisect_together(keys, hi, tol, job_passes({"mode": mode}, f"{mode} to rest"))
        for mode in modes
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

        survived[mode] = bisect_together(keys, hi, tol, passes)
    rows = []
    for k in keys:
        row = {
            "angle_deg": float(np.degrees(thetas[k])),
            "lip_bound_Ns": lip[k],
            # null: unbounded (a flywheel joint with no limit to turn within).
            "flywheel_bound_Ns": fly[k] if math.isfinite(fly[k]) else None,
            "kernel_Ns": kernel[k][0],
            "kernel_capped": kernel[k][1],
            "upper_limit_Ns": hi[k],
        }
        for mode in modes:
            row[f"{mode}_Ns"] = survived[mode][k][0]
            row[f"{mode}_to_rest_Ns"] = to_rest[mode][k][0]
        rows.append(row)
    p = scenario.pushes[push]
    return {
        "scenario": scenario.name,
        "kernel": "inner approximation",
        "push": {
            "time_s": p.time_s,
            "body": p.body,
            "p_BoBq_B": list(p.p_BoBq_B),
            "duration_s": p.duration_s,
        },  # fmt: skip
        "rest_criterion": (
            f"kernel: at rest within {scenario.limit.rest_tolerance_deg} deg and "
            f"{scenario.limit.rest_tolerance_deg_s} deg/s of the mean posture within "
            f"{scenario.limit.horizon_s} s of the push; <mode>_Ns: the scenario as it is "
            "(its dance goes on), balanced to its end; <mode>_to_rest_Ns: the kernel's "
            "criterion (from the post-push state, holding the mean posture)"
        ),
        "flywheel": assumed,
        "tolerance_Ns": tol,
        "directions": rows,
        "wall_s": time.perf_counter() - start,
    }
