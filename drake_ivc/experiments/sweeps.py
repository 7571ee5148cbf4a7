"""Searches over scenarios: the upright limit (thesis 4.1.2) by bisection,
the basin map (fig. 4.17) and the push envelope (per-direction thresholds)."""

from __future__ import annotations

import math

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


# Basin map (thesis fig. 4.17) ------------------------------------------------

BASIN_CLASSES = ("nominal_ok", "corrected_ok", "fell")
BASIN_COLOURS = {"nominal_ok": "tab:blue", "corrected_ok": "tab:green", "fell": "tab:red"}
BASIN_SCENARIOS = {"two_dof": "two_dof_upright"}
# Basin runs stop once settled this close (deg, deg/s) with the ZMP 10 mm
# inside: the class is decided by then (tests/test_sweeps.py checks it).
BASIN_SETTLED_DEG = 0.5


def classify(summary: dict) -> str:
    if summary["outcome"] == "fell":
        return "fell"
    return "nominal_ok" if summary["corrective_steps"] == 0 else "corrected_ok"


def basin_tasks(*, robot="two_dof", grid=21, range_deg=20.0, controller="invariance", overrides=()):
    from drake_ivc.experiments.runner import Task

    if robot not in BASIN_SCENARIOS:
        raise ValueError(f"basin maps exist for {sorted(BASIN_SCENARIOS)}, not {robot!r}")
    axis = np.linspace(-range_deg, range_deg, grid)
    tasks = [
        Task(
            BASIN_SCENARIOS[robot],
            (
                *overrides,
                f"stop_when_settled_deg={BASIN_SETTLED_DEG}",
                f"controller.mode={controller}",
                f"initial_q_deg=[{float(q1)!r}, {float(q2)!r}]",
            ),
        )
        for q1 in axis
        for q2 in axis
    ]
    return axis, tasks


def basin_map(
    *,
    robot="two_dof",
    grid=21,
    range_deg=20.0,
    controller="invariance",
    store,
    workers=None,
    scheduler=None,
    progress=True,
    overrides=(),
) -> dict:
    """Classifies a grid of upright starts q(0) = (q1, q2), from rest."""
    import time

    from drake_ivc.experiments.runner import run_tasks

    axis, tasks = basin_tasks(
        robot=robot, grid=grid, range_deg=range_deg, controller=controller, overrides=overrides
    )
    start = time.perf_counter()
    summaries = run_tasks(
        tasks,
        store=store,
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        description=f"basin {grid}x{grid}",
    )
    classes = [classify(s) for s in summaries]
    grid_classes = [classes[i * grid : (i + 1) * grid] for i in range(grid)]
    return {
        "q1_deg": axis.tolist(),
        "q2_deg": axis.tolist(),
        "class": grid_classes,
        "counts": {c: classes.count(c) for c in BASIN_CLASSES},
        "wall_s": time.perf_counter() - start,
    }


def basin_figure(basin: dict, path, *, title="Basin of balance (thesis fig. 4.17)"):
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    from drake_ivc.io import save_figure

    q1, q2 = np.array(basin["q1_deg"]), np.array(basin["q2_deg"])
    index = np.array([[BASIN_CLASSES.index(c) for c in row] for row in basin["class"]])
    step = (q1[1] - q1[0]) if len(q1) > 1 else 1.0
    extent = [q1[0] - step / 2, q1[-1] + step / 2, q2[0] - step / 2, q2[-1] + step / 2]
    fig, ax = plt.subplots(figsize=(5.5, 5))
    cmap = ListedColormap([BASIN_COLOURS[c] for c in BASIN_CLASSES])
    # class[i][j] is q1[i], q2[j]: put q1 on x, q2 on y.
    ax.imshow(index.T, origin="lower", extent=extent, cmap=cmap, vmin=-0.5, vmax=2.5)
    if len(q1) > 1:
        ax.contour(q1, q2, (index == 0).T.astype(float), levels=[0.5], colors="k", linewidths=1.2)
    ax.set_xlabel("q1(0) (deg)")
    ax.set_ylabel("q2(0) (deg)")
    ax.set_title(title, fontsize=10)
    ax.legend(
        handles=[Patch(color=BASIN_COLOURS[c], label=c) for c in BASIN_CLASSES]
        + [Patch(facecolor="none", edgecolor="k", label="nominal-only basin")],
        loc="upper right",
        fontsize=7,
    )
    save_figure(fig, path)
    plt.close(fig)


# Pushes (thesis 4.2) ----------------------------------------------------------


def push_overrides(impulse_Ns, *, time_s=1.0, body="torso", p_BoBq_B=(0.0, 0.0, 0.15)):
    J = [float(v) for v in impulse_Ns]
    p = [float(v) for v in p_BoBq_B]
    return (
        f"pushes=[{{time_s: {time_s}, impulse_Ns: {J}, duration_s: 0.01, body: {body}, "
        f"p_BoBq_B: {p}}}]"
    )


# Push envelope (beyond the thesis) --------------------------------------------

PUSH_SCENARIOS = {"seven_dof": "seven_dof_strong_push"}


def lip_bound(sole, p_WCom, mass_kg: float, g: float, theta: float) -> float:
    """Linear-inverted-pendulum ankle bound J_max = m ω d(θ), ω = √(g/z_CoM),
    d(θ) = distance from the CoM projection to the sole edge along θ (the
    capture point c + v/ω must stay on the sole)."""
    c = np.asarray(p_WCom[:2])
    u = np.array([np.cos(theta), np.sin(theta)])
    slack = sole.offsets - sole.normals @ c  # > 0 inside
    rate = sole.normals @ u
    d = float(np.min(slack[rate > 1e-12] / rate[rate > 1e-12]))
    return mass_kg * math.sqrt(g / p_WCom[2]) * d


def push_envelope(
    *,
    robot="seven_dof",
    directions=16,
    store,
    workers=None,
    scheduler=None,
    progress=True,
    hi=6.0,
    tol=0.05,
    duration_s=4.0,
    overrides=(),
) -> dict:
    """Per ground-plane direction θ, bisected largest impulse survived under
    invariance control and largest with the nominal controller's ZMP inside.

    The bisections of all directions advance together, one round of parallel
    runs at a time; each run is stored, so a rerun resumes.
    """
    import time

    from drake_ivc.experiments.runner import Task, run_tasks

    scenario_name = PUSH_SCENARIOS[robot]
    base = load_scenario(scenario_name)
    push = base.pushes[0]
    thetas = np.linspace(0.0, 2 * math.pi, directions, endpoint=False)
    criteria = {"invariance": "balanced", "nominal": "zmp_inside"}
    brackets = {(c, k): [0.0, hi] for c in criteria for k in range(directions)}
    start = time.perf_counter()

    def task(controller, k, J):
        d = np.array([math.cos(thetas[k]), math.sin(thetas[k]), 0.0])
        return Task(
            scenario_name,
            (
                *overrides,
                f"duration_s={duration_s}",
                f"controller.mode={controller}",
                push_overrides(
                    np.round(J * d, 12),
                    time_s=push.time_s,
                    body=push.body,
                    p_BoBq_B=push.p_BoBq_B,
                ),
            ),
        )

    def survived(controller, summary):
        if criteria[controller] == "balanced":
            return summary["outcome"] == "balanced"
        return summary["outcome"] == "balanced" and not summary["zmp_left_sole"]

    # Round 0: the bracket ends.
    ends = [(c, k, J) for (c, k) in brackets for J in (0.0, hi)]
    summaries = run_tasks(
        [task(c, k, J) for c, k, J in ends],
        store=store,
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        description="push envelope (ends)",
    )
    status = {}
    for (c, k, J), s in zip(ends, summaries, strict=True):
        status[(c, k, J)] = survived(c, s)
    open_brackets = {}
    for key in brackets:
        c, k = key
        if not status[(c, k, 0.0)]:
            brackets[key] = [None, 0.0]
        elif status[(c, k, hi)]:
            brackets[key] = [hi, None]
        else:
            open_brackets[key] = brackets[key]
    rounds = 0
    while any(b[1] - b[0] > tol for b in open_brackets.values()):
        rounds += 1
        todo = [(key, 0.5 * (b[0] + b[1])) for key, b in open_brackets.items() if b[1] - b[0] > tol]
        summaries = run_tasks(
            [task(key[0], key[1], J) for key, J in todo],
            store=store,
            workers=workers,
            scheduler=scheduler,
            progress=progress,
            description=f"push envelope (round {rounds})",
        )
        for (key, J), s in zip(todo, summaries, strict=True):
            if survived(key[0], s):
                open_brackets[key][0] = J
            else:
                open_brackets[key][1] = J
    # The LIP bound at the push instant's posture (the dance's start).
    from drake_ivc.diagram import build_diagram

    balance = build_diagram(base)
    context = balance.plant.CreateDefaultContext()
    balance.plant.SetPositions(context, balance.q0)
    p_com = balance.plant.CalcCenterOfMassPositionInWorld(context)
    mass = balance.plant.CalcTotalMass(context)
    g = -float(balance.plant.gravity_field().gravity_vector()[2])
    return {
        "theta_deg": np.degrees(thetas).tolist(),
        "invariance_Ns": [brackets[("invariance", k)][0] for k in range(directions)],
        "nominal_zmp_inside_Ns": [brackets[("nominal", k)][0] for k in range(directions)],
        "lip_bound_Ns": [lip_bound(balance.sole, p_com, mass, g, t) for t in thetas],
        "tolerance_Ns": tol,
        "upper_limit_Ns": hi,
        # True where the impulse survived even the upper limit: "at least".
        "invariance_capped": [brackets[("invariance", k)][1] is None for k in range(directions)],
        "nominal_capped": [brackets[("nominal", k)][1] is None for k in range(directions)],
        "wall_s": time.perf_counter() - start,
    }


def push_envelope_figure(envelope: dict, path):
    import matplotlib.pyplot as plt

    from drake_ivc.io import save_figure

    theta = np.radians(envelope["theta_deg"] + envelope["theta_deg"][:1])

    def closed(key):
        values = [np.nan if v is None else v for v in envelope[key]]
        return values + values[:1]

    fig = plt.figure(figsize=(5.5, 5.5))
    ax = fig.add_subplot(projection="polar")
    ax.plot(theta, closed("invariance_Ns"), "o-", label="survived, invariance control")
    ax.plot(theta, closed("nominal_zmp_inside_Ns"), "s-", label="ZMP inside, nominal control")
    ax.plot(theta, closed("lip_bound_Ns"), "k--", label="LIP ankle bound m·ω·d(θ)")
    ax.set_title("Push envelope at the torso (N·s); θ = 0 is +x", fontsize=10)
    ax.legend(loc="lower left", fontsize=7, bbox_to_anchor=(-0.1, -0.15))
    save_figure(fig, path)
    plt.close(fig)
