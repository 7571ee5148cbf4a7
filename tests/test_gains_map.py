"""sweep gains (issue 23, item 4): each cell is the run of that scenario
with those gains (its RMS tracking error from the logs), a rerun recomputes
nothing, bad grids are refused with exit 2; the upright limit per cell is
the thesis's bisection with those gains and below the static bound; the
push threshold to rest per cell is the limit's job's bracket."""

import json

import numpy as np
import pytest

from drake_ivc.batch import runner
from drake_ivc.cli import main
from drake_ivc.experiments.gains import gains_map
from drake_ivc.scenario import load_scenario, vary
from drake_ivc.simulation import simulate

BASE = ["duration_s=0.3"]


def test_cells_are_single_runs_and_a_rerun_recomputes_nothing(tmp_path, monkeypatch):
    base = load_scenario("two_dof_sine", BASE)
    grid = dict(kp=[5.0, 100.0], kd=[20.0], weights=[[1.0, 10.0]], workers=1, progress=False)
    data = gains_map(base, store=tmp_path, **grid)
    assert [(c["kp"], c["kd"]) for c in data["cells"]] == [(5.0, 20.0), (100.0, 20.0)]
    for cell in data["cells"]:
        run = simulate(
            vary(base, {"controller.kp": cell["kp"], "controller.kd": cell["kd"],
                        "controller.weights": [1.0, 10.0]})
        )  # fmt: skip
        rms = float(np.sqrt(np.mean(np.degrees(run.logs["q"] - run.logs["q_des"]) ** 2)))
        assert cell["rms_tracking_error_deg"] == pytest.approx(rms, rel=1e-12)
        assert cell["outcome"] == run.summary["outcome"]
        assert cell["final_tracking_error_deg"] == run.summary["final_tracking_error_deg"]
        assert cell["bandwidth_rad_s"] == pytest.approx(np.sqrt(cell["kp"]))
    # Stiffer gains track better (the thesis's soft 5 / 2.5 against 100 / 20).
    assert data["cells"][1]["rms_tracking_error_deg"] < data["cells"][0]["rms_tracking_error_deg"]

    def refuse(*args, **kwargs):
        raise AssertionError("a stored run was recomputed")

    monkeypatch.setattr(runner, "run_task_measured", refuse)
    again = gains_map(base, store=tmp_path, **grid)
    assert again["cells"] == data["cells"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--kp", "5,-1"], "kp must be"),
        (["--kd", "x"], "--kd: not numbers"),
        (["--to-rest"], "scenario 'two_dof_sine' has no push"),
        (["--to-rest", "seven_dof_two_pushes", "--to-rest-tolerance-Ns", "0"], "tolerance must"),
        (["--upright-limit", "--upright-tolerance-deg", "-1"], "upright tolerance must be > 0"),
    ],
)
def test_bad_grids_exit_2(args, message, tmp_path, capsys):
    assert main(["sweep", "gains", "two_dof_sine", "--output", str(tmp_path), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_the_cli_writes_json_and_a_figure(tmp_path, capsys):
    args = ["sweep", "gains", "two_dof_sine", "--set", "duration_s=0.2", "--kp", "5",
            "--kd", "2.5", "--workers", "1", "--output", str(tmp_path), "--json"]  # fmt: skip
    assert main(args) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["weights"] == [[1.0, 1.0]]  # the scenario's own W
    assert (tmp_path / "gains.png").stat().st_size > 0


def _static_upright_bound_deg() -> float:
    """The smallest a whose start (a, a) at rest has the pendulum's CoM over
    the sole's boundary (bisected on the nominal plant's CoM): from rest
    there no ZMP on the sole holds the single rigid body, whose gravity
    moment about the ankle then exceeds any the sole can react, so no
    controller recovers it (the limit's outer certificate, limit/outer.py)."""
    from drake_ivc.diagram import build_diagram

    balance = build_diagram(load_scenario("two_dof_upright"))
    plant, sole = balance.plant, balance.sole
    context = plant.CreateDefaultContext()

    def outside(a):
        plant.SetPositions(context, np.radians([a, a]))
        return np.max(sole.h(plant.CalcCenterOfMassPositionInWorld(context)[:2])) > 0

    lo, hi = 0.0, 30.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if outside(mid) else (mid, hi)
    return hi


def test_the_upright_limit_per_cell_is_the_thesis_bisection_and_below_the_static_bound(tmp_path):
    """Each (kp, kd) cell's upright limit is what the sequential thesis
    bisection (sweeps.bisect_upright_limit, simulating directly) finds with
    those gains, and below the static bound, which no gains can pass."""
    from drake_ivc.experiments.declarations import UPRIGHT
    from drake_ivc.experiments.sweeps import bisect_upright_limit

    tol = 4.0
    base = load_scenario("two_dof_sine", BASE)
    data = gains_map(base, kp=[5.0, 100.0], kd=[20.0], upright_tolerance_deg=tol,
                     store=tmp_path, workers=1, progress=False)  # fmt: skip
    bound = _static_upright_bound_deg()
    cells = data["upright"]["cells"]
    assert [(c["kp"], c["kd"]) for c in cells] == [(5.0, 20.0), (100.0, 20.0)]
    for cell in cells:
        gains = {"controller.kp": cell["kp"], "controller.kd": cell["kd"]}
        alone = bisect_upright_limit(lo=0.0, hi=30.0, tol=tol, base=UPRIGHT.build(gains))
        assert cell["largest_recovering_a_deg"] == alone["largest_recovering_a_deg"]
        assert not cell["capped"]
        assert 0 < cell["largest_recovering_a_deg"] < bound


def test_the_push_threshold_to_rest_per_cell_is_the_limits_job_bracket(tmp_path):
    """A cell's threshold is the limit's own to-rest job's: the job with the
    cell's gains recovers the post-push state at it and not one tolerance
    above (the bracket the bisection left)."""
    from drake_ivc.experiments.gains import ToRestSpec
    from drake_ivc.limit.jobs import run_job

    pushed = load_scenario("seven_dof_two_pushes")
    spec = ToRestSpec(scenario=pushed, upper_Ns=2.0, tolerance_Ns=1.0)
    base = load_scenario("seven_dof_dance", ["duration_s=0.1"])
    data = gains_map(base, kp=[100.0], kd=[20.0], to_rest=spec, store=tmp_path, workers=1,
                     progress=False)  # fmt: skip
    rest = data["to_rest"]
    assert rest["angles_deg"] == [90.0] and rest["modes"] == ["invariance"]
    (cell,) = rest["cells"]
    J = cell["by_mode"]["invariance"][0]
    assert J is not None and not cell["capped"]["invariance"][0]
    stiff = vary(pushed, {"controller.kp": 100.0, "controller.kd": 20.0})

    def job(scenario, impulse):
        ask = {"kind": "push", "push": 1, "angle_deg": 90.0, "impulse_Ns": impulse,
               "mode": "invariance"}  # fmt: skip
        return run_job(scenario, ask)["recoverable"]

    assert job(stiff, J) and not job(stiff, J + spec.tolerance_Ns)
