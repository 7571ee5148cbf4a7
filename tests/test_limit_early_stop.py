"""stop_when_unrecoverable: a limit slice's controller run ends at the first
control step after which limit/kernel.recovered cannot hold, and nothing
the slice decides changes (the classification, the first ZMP exit, the
runs that recover, the whole runs the optimizer's warm starts need)."""

import math
from pathlib import Path

import numpy as np
import pytest

from drake_ivc.limit import jobs, kernel
from drake_ivc.scenario import load_scenario, vary
from drake_ivc.simulation import simulate

SDF = Path(__file__).resolve().parents[1] / "sdf" / "two_dof_pendulum.sdf"


@pytest.fixture(scope="module")
def scenario():
    # The 2-DOF's limit scenario over a 3 s horizon (shorter runs; the
    # comparison is between the runs with and without the stop).
    return vary(load_scenario("two_dof_upright"), {"limit.horizon_s": 3.0})


def test_the_early_stop_changes_no_classification(scenario):
    """Every start of a 3x3 (q2, q2dot) slice, every compared mode: the same
    recovered and the same first ZMP exit as the whole run; a stopped run
    ends one step after its exit as would_tip. (The stop only ends runs: a
    run it did not stop is the whole run; compared for nominal control's
    runs all the same, and for every stopped one.)"""
    base = kernel.at_rest_base(scenario)
    _, starts = kernel.slice_starts(scenario, "q2_q2dot", grid=3, range_deg=20.0,
                                    range_deg_s=120.0)  # fmt: skip
    stopped = compared = 0
    for q, v in starts:
        for mode in kernel.controller_modes():
            run = kernel._controller_scenario(base, mode, q, v)
            assert run.stop_when_unrecoverable
            early = simulate(run)
            a = early.summary
            if early.details["unrecoverable_s"] is None and mode != "nominal":
                assert not a["zmp_left_sole"] or a["outcome"] == "fell"
                continue
            b = simulate(vary(run, {"stop_when_unrecoverable": False})).summary
            compared += 1
            assert kernel.recovered(a, base) == kernel.recovered(b, base), (q, v, mode)
            assert a["first_zmp_exit_s"] == b["first_zmp_exit_s"], (q, v, mode)
            if early.details["unrecoverable_s"] is None:
                for key in ("outcome", "simulated_s", "settled_s", "final_tracking_error_deg",
                            "final_max_speed_deg_s", "max_zmp_violation_m"):  # fmt: skip
                    assert a[key] == b[key], (q, v, mode, key)
                continue
            stopped += 1
            assert early.details["unrecoverable_reason"] == "zmp_left_sole"
            assert a["outcome"] == "would_tip" and a["zmp_left_sole"]
            assert not kernel.recovered(a, base)
            # Ended at the control step after the exit's (the exit is logged).
            assert a["simulated_s"] == pytest.approx(a["first_zmp_exit_s"] + 0.001, abs=1e-9)
            assert a["simulated_s"] < b["simulated_s"]
    # The slice has runs that leave the sole (nominal control's, here).
    assert stopped >= 2 and compared >= 9


def test_a_joint_limit_stops_the_run_once_its_step_is_logged(tmp_path, scenario):
    """A velocity limit the start already exceeds: counted as a joint-limit
    step with or without the stop; with it, the run ends at t1, the step
    t0 in its logs."""
    text = SDF.read_text()
    limited = text.replace(
        "<xyz>0 1 0</xyz>", "<xyz>0 1 0</xyz>\n        <limit><velocity>0.5</velocity></limit>"
    )
    assert limited != text
    (tmp_path / "limited.sdf").write_text(limited)
    start = {
        "robot.model_file": str(tmp_path / "limited.sdf"),
        "initial_q_deg": [0.0, 0.0],
        "initial_qdot_deg_s": [0.0, math.degrees(0.6)],
        "controller.mode": "invariance",
        "stop_when_unrecoverable": True,
    }
    base = vary(kernel.at_rest_base(scenario), start)
    early = simulate(base)
    full = simulate(vary(base, {"stop_when_unrecoverable": False}))
    assert early.details["unrecoverable_reason"] == "joint_limit"
    assert early.summary["simulated_s"] == pytest.approx(0.001)
    assert early.summary["joint_limit_steps"] == 1 <= full.summary["joint_limit_steps"]
    assert not kernel.recovered(early.summary, base)
    assert not kernel.recovered(full.summary, base)


def test_a_jobs_controller_run_is_whole(scenario):
    """The optimizer's warm start from a controller's run needs all of it:
    limit/jobs.py runs it without the stop, to the horizon, though it left
    the sole early."""
    base = kernel.at_rest_base(scenario)
    assert not base.stop_when_unrecoverable
    q, v = np.radians([0.0, 0.0]), np.radians([0.0, 120.0])
    early = simulate(kernel._controller_scenario(base, "nominal", q, v))
    assert early.details["unrecoverable_reason"] == "zmp_left_sole"
    ok, logs = jobs._controller_run(base, np.concatenate([q, v]), "nominal")
    assert not ok
    assert len(logs["t"]) == round(scenario.limit.horizon_s / scenario.controller.period_s)
