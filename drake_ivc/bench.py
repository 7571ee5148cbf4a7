"""``drake-ivc bench``: speed and memory as ratios, on one machine state.

The floor is the same model, step, duration and reference tracked by Drake's
C++ InverseDynamicsController through a 1 kHz zero-order hold, with no ZMP
logic; "ours" is the full invariance-controlled diagram.
"""

from __future__ import annotations

import math
import os
import resource
import statistics
import tempfile
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.controllers import InverseDynamics, InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    LogVectorOutput,
    Multiplexer,
    Sine,
    ZeroOrderHold,
)

from drake_ivc.diagram import connect_actuation
from drake_ivc.experiments.declarations import BENCH_DANCE, Variant
from drake_ivc.experiments.robot_registry import BENCH, BENCH_GROUND
from drake_ivc.robots.builder import add_robot
from drake_ivc.scenario import bind
from drake_ivc.simulation import simulate


def floor_wall_s(scenario, duration_s=None, *, controller="idc_zoh") -> float:
    """Wall time of a C++-only diagram for the scenario, simulated for
    ``duration_s`` (default: the scenario's).

    ``controller``: ``"idc_zoh"`` is the floor (InverseDynamicsController
    tracking the reference through a zero-order hold at the control period);
    ``"computed_torque"`` is the physics of our own loop alone, the plant
    driven by InverseDynamics (τ = M u + n at every stage) for a constant u
    = 0, with no reference, ZMP logic or logging.
    """
    builder = DiagramBuilder()
    plant = add_robot(builder, robot=scenario.robot, gravity=scenario.gravity).plant
    nv = plant.num_velocities()
    p = bind(scenario, plant)
    c = scenario.controller
    if controller == "computed_torque":
        u = builder.AddSystem(ConstantVectorSource(np.zeros(nv)))
        torque = builder.AddSystem(InverseDynamics(plant))
        builder.Connect(plant.get_state_output_port(), torque.get_input_port_estimated_state())
        builder.Connect(u.get_output_port(), torque.get_input_port_desired_acceleration())
        connect_actuation(builder, plant, torque.get_output_port_generalized_force())
    elif controller == "idc_zoh":
        idc = builder.AddSystem(InverseDynamicsController(plant, p.kp, np.zeros(nv), p.kd, True))
        sine = builder.AddSystem(Sine(p.amplitude, 2 * math.pi * p.frequency_hz, np.zeros(nv)))
        offset = builder.AddSystem(ConstantVectorSource(p.offset))
        q_des = builder.AddSystem(Adder(2, nv))
        mux = builder.AddSystem(Multiplexer([nv, nv]))
        builder.Connect(sine.get_output_port(0), q_des.get_input_port(0))
        builder.Connect(offset.get_output_port(), q_des.get_input_port(1))
        builder.Connect(q_des.get_output_port(), mux.get_input_port(0))
        builder.Connect(sine.get_output_port(1), mux.get_input_port(1))
        builder.Connect(mux.get_output_port(), idc.get_input_port_desired_state())
        builder.Connect(sine.get_output_port(2), idc.get_input_port_desired_acceleration())
        builder.Connect(plant.get_state_output_port(), idc.get_input_port_estimated_state())
        hold = builder.AddSystem(ZeroOrderHold(c.period_s, nv))
        builder.Connect(idc.get_output_port_control(), hold.get_input_port())
        # The controller's output is already actuation (in actuator order).
        builder.Connect(hold.get_output_port(), plant.get_actuation_input_port())
        for port in (plant.get_state_output_port(), hold.get_output_port()):
            LogVectorOutput(port, builder, publish_period=c.period_s)
    else:
        raise ValueError(f"unknown floor controller {controller!r}")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    plant_context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    plant.SetPositions(plant_context, p.q0)
    # The physics loop holds q̈ = 0: from rest, so that it stays at q0 (a
    # start velocity would carry a 29-joint model far from it in 5 s).
    plant.SetVelocities(plant_context, p.v0 if controller == "idc_zoh" else 0 * p.v0)
    start = time.perf_counter()
    simulator.AdvanceTo(scenario.duration_s if duration_s is None else duration_s)
    return time.perf_counter() - start


def _rss_bytes() -> int:
    """Resident memory now (Linux), else the peak so far."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def _ours(variant):
    result = simulate(variant.build())
    log_bytes = sum(v.nbytes for v in result.logs.values())
    return result, log_bytes


def step_breakdown_us(variant, *, physics_us: float) -> dict:
    """Per control step, µs, in one extra run: the ZMP map, decide() and the
    fall monitor, timed by wrapping them; physics (plant and τ = M u + n at
    every integrator stage) from the C++ computed-torque loop; the rest
    (reference, nominal controller, event dispatch, logging) is what is
    left of that run's total."""
    from drake_ivc.systems import fall_monitor, switch, zmp

    spent = {"zmp_map": 0.0, "decide": 0.0, "monitor": 0.0}

    def timed(key, function):
        def wrapper(*args, **kwargs):
            start = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                spent[key] += time.perf_counter() - start

        return wrapper

    targets = [
        (zmp.ZmpEstimator, "_CalcMap", "zmp_map"),
        (zmp.ZmpEstimator, "_CalcTorqueMap", "zmp_map"),
        (switch, "decide", "decide"),
        (fall_monitor.FallMonitor, "__call__", "monitor"),
    ]
    saved = [(owner, name, getattr(owner, name)) for owner, name, _ in targets]
    try:
        for owner, name, key in targets:
            setattr(owner, name, timed(key, getattr(owner, name)))
        result = simulate(variant.build())
    finally:
        for owner, name, original in saved:
            setattr(owner, name, original)
    steps = max(len(result.logs["t"]), 1)
    parts = {key: 1e6 * value / steps for key, value in spent.items()}
    parts["physics"] = physics_us
    total = 1e6 * result.summary["wall_s"] / steps
    parts["rest"] = total - sum(parts.values())
    parts["total"] = total
    return parts


def ground_benchmark(*, repeats: int = 3, log=print) -> dict:
    """Per robot of robot_registry.BENCH_GROUND, the step cost of its run with
    the stance foot on the ground over the same run welded (one bench)."""
    out = {}
    for robot, variant in BENCH_GROUND.items():
        walls = {}
        for contact in ("welded", "ground"):
            runs = [
                simulate(variant.build({"robot.contact": contact})).summary for _ in range(repeats)
            ]
            walls[contact] = statistics.median(r["wall_s"] / r["simulated_s"] for r in runs)
        out[f"{robot}_ground_realtime_factor"] = 1.0 / walls["ground"]
        out[f"{robot}_ground_ratio_to_welded"] = walls["ground"] / walls["welded"]
        log(
            f"{robot} on the ground: {walls['ground']:.3f} s per simulated s, welded "
            f"{walls['welded']:.3f}"
        )
    return out


# ``smoke``: the 2-DOF's ratios over this long a run, once, and the tapes.
SMOKE_DURATION_S = 1.0


def run_benchmark(
    *, repeats: int = 3, basin: bool = True, limit: bool = True, smoke: bool = False, log=print
) -> dict:
    """Every ratio of the bench; ``smoke``: a seconds-long subset (the 2-DOF
    robot once over SMOKE_DURATION_S, and the tapes check), to see that the
    bench runs, not to measure."""
    from drake_ivc.experiments.declarations import TAPES
    from drake_ivc.experiments.tapes import TAPE_DIR, load_tape, tape_differences

    out: dict = {}
    robots = {"two_dof": BENCH["two_dof"]} if smoke else BENCH
    if smoke:
        repeats, basin, limit = 1, False, False
        robots = {k: Variant(v.scenario, {**v.changes, "duration_s": SMOKE_DURATION_S})
                  for k, v in robots.items()}  # fmt: skip
    # Both sides use the scenario's integrator (fixed-step RK3 at the 1 ms
    # control period): the same step, the same duration.
    for robot, variant in robots.items():
        scenario = variant.build()
        ours, floors, physics, steps, log_bytes, simulated = [], [], [], 0, 0, 0.0
        for _ in range(repeats):
            result, log_bytes = _ours(variant)
            ours.append(result.summary["wall_s"])
            simulated = result.summary["simulated_s"]
            steps = len(result.logs["t"])
            # The same simulated time (ours may stop at a fall).
            floors.append(floor_wall_s(scenario, simulated))
            physics.append(floor_wall_s(scenario, simulated, controller="computed_torque"))
        ours_s, floor_s = statistics.median(ours), statistics.median(floors)
        out[f"{robot}_realtime_factor"] = simulated / ours_s
        out[f"{robot}_floor_realtime_factor"] = simulated / floor_s
        out[f"{robot}_ratio_to_cpp_floor"] = ours_s / floor_s
        out[f"{robot}_control_step_us"] = 1e6 * ours_s / max(steps, 1)
        out[f"{robot}_floor_control_step_us"] = 1e6 * floor_s / max(steps, 1)
        # Our loop's plant + computed torque alone: the part no Python change
        # can remove (ours − this = our Python, logging and event dispatch).
        out[f"{robot}_physics_control_step_us"] = 1e6 * statistics.median(physics) / max(steps, 1)
        out[f"{robot}_log_bytes_per_simulated_s"] = log_bytes / max(simulated, 1e-9)
        out[f"{robot}_step_breakdown_us"] = step_breakdown_us(
            variant, physics_us=out[f"{robot}_physics_control_step_us"]
        )
        log(f"{robot}: ours {ours_s:.3f} s, floor {floor_s:.3f} s for {simulated:.2f} s simulated")
    if not smoke:
        # The 7-DOF without corrections (the dance): what the corrective steps cost.
        dance = [_ours(BENCH_DANCE)[0].summary for _ in range(repeats)]
        out["seven_dof_dance_realtime_factor"] = statistics.median(
            d["simulated_s"] / d["wall_s"] for d in dance
        )
        out.update(ground_benchmark(repeats=repeats, log=log))
        out["ratio_to_cpp_floor"] = out["seven_dof_ratio_to_cpp_floor"]
        out["control_step_us"] = out["seven_dof_control_step_us"]
    # The fast path must not change results: compare with the committed tapes.
    data = TAPE_DIR
    problems = []
    for tape_name, variant in TAPES.items():
        tape = load_tape(data / f"{tape_name}.npz")
        logs = simulate(variant.build()).logs
        problems += [f"{tape_name}: {p}" for p in tape_differences(logs, tape)]
    out["matches_reference_tapes"] = not problems
    out["tape_differences"] = problems
    if not smoke:
        # Memory that a longer run's logs hold, per simulated second.
        rss_before = _rss_bytes()
        long_run = simulate(BENCH["two_dof"].build({"duration_s": 40.0}))
        out["memory_per_simulated_s_kb"] = (_rss_bytes() - rss_before) / 40.0 / 1024
        del long_run
    if basin:
        out.update(sweep_benchmark(log=log))
    if limit:
        out.update(limit_benchmark(log=log))
    if not smoke:
        out.update(recover_benchmark(log=log))
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def _timed_basin(grid: int, *, reuse: bool, max_tasks_per_child) -> dict:
    """A basin sweep from scratch on every core: wall time, the CPU of the
    parent (task preparation included) and of its workers, the runs' own
    AdvanceTo CPU, and each worker's RSS after every run."""
    from drake_ivc.batch.runner import Task, run_tasks
    from drake_ivc.experiments.sweeps import basin_scenarios

    stats: dict = {}
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    parent = time.process_time()
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder:
        _, scenarios = basin_scenarios(grid=grid, range_deg=20.0)
        tasks = [Task.of(s) for s in scenarios]
        run_tasks(
            tasks,
            store=folder,
            progress=False,
            stats=stats,
            reuse=reuse,
            max_tasks_per_child=max_tasks_per_child,
        )
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    workers_cpu = (after.ru_utime - children.ru_utime) + (after.ru_stime - children.ru_stime)
    return {
        "wall_s": time.perf_counter() - start,
        "cpu_s": workers_cpu + time.process_time() - parent,
        "advance_cpu_s": sum(r["advance_cpu_s"] for r in stats["runs"]),
        "runs": stats["runs"],
    }


def rss_growth_mb_per_run(runs, skip: int = 20) -> list[float]:
    """Per worker (pid), its RSS growth per run from its run ``skip`` to its
    last (runner stats' per-run measurements)."""
    rates = []
    for pid in sorted({r["pid"] for r in runs}):
        rss = [r["rss_mb"] for r in runs if r["pid"] == pid][skip:]
        if len(rss) > 20:
            rates.append((rss[-1] - rss[0]) / (len(rss) - 1))
    return rates


def sweep_benchmark(*, log=print, old_way: bool = True) -> dict:
    """Sweeps at scale, in one run: the 41×41 basin with diagram reuse
    (recycling off, so that any leak shows), and the old way (a diagram
    built per run) for its wall time and memory."""
    out = {}
    new = _timed_basin(41, reuse=True, max_tasks_per_child=None)
    out["basin_41x41_wall_s"] = new["wall_s"]
    out["basin_workers"] = os.cpu_count()
    out["basin_worker_max_rss_mb"] = max(r["rss_mb"] for r in new["runs"])
    out["sweep_rss_growth_mb_per_1000_runs"] = 1000 * max(rss_growth_mb_per_run(new["runs"]))
    out["sweep_overhead_ratio"] = new["cpu_s"] / new["advance_cpu_s"]
    log(f"basin 41x41 with reuse: {new['wall_s']:.1f} s")
    if old_way:
        old = _timed_basin(41, reuse=False, max_tasks_per_child=None)
        out["basin_41x41_rebuild_wall_s"] = old["wall_s"]
        out["basin_rebuild_worker_max_rss_mb"] = max(r["rss_mb"] for r in old["runs"])
        out["sweep_rebuild_overhead_ratio"] = old["cpu_s"] / old["advance_cpu_s"]
        out["basin_speedup_from_reuse"] = old["wall_s"] / new["wall_s"]
        log(f"basin 41x41 rebuilding per run: {old['wall_s']:.1f} s")
    return out


def limit_benchmark(*, grid: int = 21, log=print) -> dict:
    """The 2-DOF's (q2, q̇2) slice of the limit of balance at its default
    grid, from scratch on every core: wall time, what it left unknown, the
    optimizer's share of it (its solve jobs' own wall time, summed over
    workers) and the load average before and after (the machine may be
    shared: compare timings taken at like loads)."""
    from drake_ivc.experiments import robot_registry
    from drake_ivc.limit.kernel import limit_basin

    scenario = robot_registry.get("two_dof").limit_basin.build()
    load_before = os.getloadavg()[0]
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder:
        basin = limit_basin(scenario, grid=grid, slices=("q2_q2dot",), store=folder, progress=False)
    wall = time.perf_counter() - start
    load_after = os.getloadavg()[0]
    entry = basin["slices"]["q2_q2dot"]
    log(
        f"limit slice {grid}x{grid}: {wall:.1f} s, {entry['unknown']} unknown, "
        f"{entry['solves']} solves ({entry['solve_s']:.0f} s), load {load_before:.2f} -> "
        f"{load_after:.2f}"
    )
    return {
        f"limit_slice_{grid}x{grid}_wall_s": wall,
        f"limit_slice_{grid}x{grid}_unknown_share": entry["unknown"] / grid**2,
        f"limit_slice_{grid}x{grid}_solve_job_s": entry["solve_s"],
        f"limit_slice_{grid}x{grid}_solves": entry["solves"],
        "limit_load_average_before": load_before,
        "limit_load_average_after": load_after,
        "limit_workers": os.cpu_count(),
    }


# The recover mode's bench run: the 7-DOF's first push (2.6 N·s forward at
# 1 s), welded, to 2 s, before the lateral one (docs/method.md §15).
RECOVER_BENCH = Variant("seven_dof_two_pushes", {"controller.mode": "recover", "duration_s": 2.0})
# And on G1 (29 joints, the URDF's torque limits): its lateral push at 1 s,
# welded, to 1.6 s (the dance keeps the plan engaged on most ticks).
G1_RECOVER_BENCH = Variant("g1_push_lateral", {"controller.mode": "recover", "duration_s": 1.6})


def recover_benchmark(*, log=print) -> dict:
    """The recover mode's solve times per tick (ms, measured in the loop,
    build and solve) and the real-time factor of its push run."""
    result = simulate(RECOVER_BENCH.build())
    details, summary = result.details, result.summary
    log(
        f"recover: solves p50 {details['mpc_solve_ms_p50']:.1f} ms, p99 "
        f"{details['mpc_solve_ms_p99']:.1f} ms over {details['mpc_solves']} ticks"
    )
    out = {
        "recover_solve_ms_p50": details["mpc_solve_ms_p50"],
        "recover_solve_ms_p99": details["mpc_solve_ms_p99"],
        "recover_solves": details["mpc_solves"],
        "recover_push_realtime_factor": summary["simulated_s"] / summary["wall_s"],
    }
    g1 = simulate(G1_RECOVER_BENCH.build())
    log(
        f"G1 recover: solves p50 {g1.details['mpc_solve_ms_p50']:.1f} ms, p99 "
        f"{g1.details['mpc_solve_ms_p99']:.1f} ms over {g1.details['mpc_solves']} ticks"
    )
    out.update(
        g1_recover_solve_ms_p50=g1.details["mpc_solve_ms_p50"],
        g1_recover_solve_ms_p99=g1.details["mpc_solve_ms_p99"],
        g1_recover_solves=g1.details["mpc_solves"],
        g1_recover_push_realtime_factor=g1.summary["simulated_s"] / g1.summary["wall_s"],
    )
    return out
