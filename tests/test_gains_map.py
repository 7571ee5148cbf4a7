"""sweep gains (issue 23, item 4, in part): each cell is the run of that
scenario with those gains (its RMS tracking error from the logs), a rerun
recomputes nothing, and bad grids are refused with exit 2."""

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
    [(["--kp", "5,-1"], "kp must be"), (["--kd", "x"], "--kd: not numbers")],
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
