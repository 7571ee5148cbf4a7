"""Sweeps at scale: one built diagram serves every run of its structure,
bit-identically to a fresh build, and a worker's memory stays flat."""

import numpy as np
import pytest

from drake_ivc.batch.runner import Task, run_task_measured, run_tasks
from drake_ivc.bench import rss_growth_mb_per_run
from drake_ivc.diagram import build_diagram, structure_key
from drake_ivc.experiments.declarations import SEVEN_DOF, UPRIGHT, Variant
from drake_ivc.scenario import PushConfig, vary
from drake_ivc.simulation import simulate

NOT_COMPARED = ("wall_s", "realtime_factor")


def _push(J, time_s=0.2):
    return PushConfig(
        time_s=time_s, impulse_Ns=J, duration_s=0.01, body="torso", p_BoBq_B=[0.0, 0.0, 0.15]
    )


def mixed_batch():
    """Different starts, gains, weights, references, impulses and durations."""
    sine = Variant("two_dof_sine")
    two_pushes = SEVEN_DOF["seven_dof_two_pushes"]
    pushed = {"pushes": [_push([2.0, 0.0, 0.0]), _push([0.0, 0.0, 0.0])]}
    return [
        UPRIGHT.build({"initial_q_deg": [8.0, 8.0], "duration_s": 1.0}),
        UPRIGHT.build({"initial_q_deg": [-5.0, 9.0], "duration_s": 0.8}),
        UPRIGHT.build({"initial_q_deg": [12.0, 12.0], "controller.kp": 9.0, "duration_s": 1.5}),
        UPRIGHT.build({"initial_qdot_deg_s": [30.0, -20.0], "initial_q_deg": [2.0, 0.0]}),
        sine.build({"controller.weights": [1.0, 10.0], "duration_s": 1.2}),
        sine.build({"reference.amplitude_deg": [2.0, 1.0], "reference.frequency_hz": [1.5, 0.5]}),
        sine.build({"controller.kd": 4.0, "controller.tolerance_m": 1e-6, "duration_s": 0.7}),
        two_pushes.build({"duration_s": 1.0, **pushed}),
        two_pushes.build(
            {
                "duration_s": 0.9,
                "pushes": [_push([0.0, 3.5, 0.0]), _push([1.0, 1.0, 0.0], time_s=0.5)],
                "controller.weights": [1.0] * 7,
            }
        ),
        # The 7-DOF structure of the first pushed run, other per-run values.
        two_pushes.build(
            {
                "duration_s": 0.8,
                "pushes": [_push([-1.5, 2.5, 0.0]), _push([0.0, 0.0, 0.0])],
                "controller.kp": 7.0,
                "start_on_reference": False,
                "initial_q_deg": [5.0, 25.0, -25.0, 3.0, 20.0, -90.0, -90.0],
            }
        ),
        two_pushes.build(
            {
                "duration_s": 0.6,
                "pushes": [
                    PushConfig(
                        time_s=0.2, impulse_Ns=[4.0, 0.0, 0.0], body="torso", p_BoBq_B=[0, 0.1, 0.3]
                    ),
                    _push([0.0, 0.0, 0.0]),
                ],
                "robot.stop_on_foot_unloaded": False,
            }
        ),
        # The QP's bounds and a settled stop, per run.
        UPRIGHT.build({"controller.mode": "qp", "controller.margin_m": 0.01, "duration_s": 1.0}),
        UPRIGHT.build(
            {
                "controller.mode": "qp",
                "controller.min_normal_force_N": 30.0,
                "stop_when_settled_deg": 0.5,
                "initial_q_deg": [4.0, 4.0],
            }
        ),
    ]


def test_a_reused_diagram_gives_bit_identical_runs(rng):
    batch = mixed_batch()
    # Four structures: the 2-DOF runs, its QP runs, and the 7-DOF runs by
    # their push times; every structure but one has several runs.
    keys = [structure_key(s) for s in batch]
    assert len(set(keys)) == 4 and sorted(keys.count(k) for k in set(keys)) == [1, 2, 3, 7]
    built = {}
    for k in rng.permutation(len(batch)):
        scenario = batch[k]
        balance = built.setdefault(structure_key(scenario), build_diagram(scenario))
        reused, fresh = simulate(scenario, balance=balance), simulate(scenario)
        for key in fresh.summary:
            if key not in NOT_COMPARED:
                assert reused.summary[key] == fresh.summary[key], (k, key)
        assert set(reused.logs) == set(fresh.logs)
        for name, signal in fresh.logs.items():
            np.testing.assert_array_equal(reused.logs[name], signal, err_msg=f"{k} {name}")
    # Negative control: the batch does differ from run to run.
    assert len({simulate(s).summary["corrective_steps"] for s in batch[:4]}) > 1


def test_a_diagram_refuses_another_structure():
    balance = build_diagram(UPRIGHT.build())
    other = UPRIGHT.build({"controller.mode": "qp"})
    with pytest.raises(ValueError, match="structure"):
        simulate(other, balance=balance)


def test_pool_workers_memory_stays_flat(tmp_path):
    base = UPRIGHT.build({"duration_s": 0.02})
    starts = np.linspace(-10.0, 10.0, 240)
    tasks = [Task.of(vary(base, {"initial_q_deg": [float(a), float(-a)]})) for a in starts]
    stats = {}
    run_tasks(
        tasks, store=tmp_path, workers=2, progress=False, max_tasks_per_child=None, stats=stats
    )
    rates = rss_growth_mb_per_run(stats["runs"])
    assert rates and max(rates) < 0.1, rates  # a rebuild per run leaks ~1.5 MB


def test_rebuilding_per_run_does_grow_memory():
    # The negative control of the test above, in this process: it shows the
    # leak that reuse avoids (Drake 1.51's Python systems are not freed).
    base = UPRIGHT.build({"duration_s": 0.02})
    runs = [run_task_measured(Task.of(base), reuse=False) for _ in range(45)]
    growth = rss_growth_mb_per_run(runs)[0]
    if growth < 0.5:
        pytest.skip(f"building a diagram no longer leaks ({growth:.3f} MB per build)")
    reused = [run_task_measured(Task.of(base)) for _ in range(45)]
    assert rss_growth_mb_per_run(reused)[0] < 0.1 * growth


def test_recycled_workers_finish_a_queue_longer_than_their_limit(tmp_path):
    # CPython gh-115634: an executor with max_tasks_per_child and a queue
    # longer than its workers' limits hangs once a worker exits at its
    # limit. Recycled in whole pools, the queue finishes, each run once.
    base = UPRIGHT.build({"duration_s": 0.01})
    tasks = [Task.of(vary(base, {"initial_q_deg": [float(a), 0.0]})) for a in range(7)]
    stats = {}
    done = run_tasks(
        tasks, store=tmp_path, workers=2, progress=False, max_tasks_per_child=2, stats=stats
    )
    assert len(done) == 7 and len(stats["runs"]) == 7
    # Recycled: a new pool after every 2 x 2 runs, so no process ran more
    # than one pool's share, and more than one pool ran.
    pids = [r["pid"] for r in stats["runs"]]
    assert max(pids.count(p) for p in set(pids)) <= 4 and len(set(pids)) >= 2
