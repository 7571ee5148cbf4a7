"""The API examples in scripts/ run, and report what the API itself reports."""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from drake_ivc.batch import runner
from drake_ivc.scenario import THESIS_SOLE_POLYGON, load_scenario, vary
from drake_ivc.simulation import simulate

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def load(name):
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def printed(capsys) -> dict:
    """The example's ``key: value`` lines."""
    lines = capsys.readouterr().out.splitlines()
    return dict(line.split(": ", 1) for line in lines if ": " in line)


@pytest.mark.parametrize("mode", ["invariance", "nominal"])
def test_example_run_matches_simulate(mode, tmp_path, capsys):
    example = load("example_run")
    assert example.main(["--mode", mode, "--duration", "1.0", "--output", str(tmp_path)]) == 0
    shown = printed(capsys)
    direct = simulate(
        vary(load_scenario("two_dof_sine"), {"controller.mode": mode, "duration_s": 1.0})
    )
    for key in example.SHOWN:
        assert shown[key] == str(direct.summary[key]), key
    with np.load(tmp_path / "logs.npz") as logs:
        assert sorted(logs.files) == sorted(direct.logs)
        for name in ("t", "q", "u", "mode", "zmp_applied"):
            np.testing.assert_array_equal(logs[name], direct.logs[name])


def test_example_run_modes_differ(capsys):
    """The --mode option reaches the controller: nominal lets the ZMP leave the sole."""
    example = load("example_run")
    example.main(["--mode", "nominal", "--duration", "1.0"])
    assert printed(capsys)["zmp_left_sole"] == "True"
    example.main(["--mode", "invariance", "--duration", "1.0"])
    assert printed(capsys)["zmp_left_sole"] == "False"


def sweep_table(capsys) -> dict:
    """The example's table: a → (outcome, corrective_steps)."""
    rows = capsys.readouterr().out.splitlines()[1:]
    return {float(a): (outcome, int(steps)) for a, outcome, steps in map(str.split, rows)}


def test_example_sweep_matches_simulate_and_resumes(tmp_path, capsys, monkeypatch):
    example = load("example_sweep")
    values, store = [6.0, 12.0], tmp_path / "runs"
    argv = ["--values", *map(str, values), "--duration", "1.5", "--store", str(store)]
    assert example.main([*argv, "--workers", "1"]) == 0
    table = sweep_table(capsys)
    base = vary(load_scenario("two_dof_upright"), {"duration_s": 1.5})
    for a in values:
        summary = simulate(vary(base, {"initial_q_deg": [a, a]})).summary
        assert table[a] == (summary["outcome"], summary["corrective_steps"])
    assert {o for o, _ in table.values()} == {"balanced", "fell"}  # both sides of the limit
    files = {p.name: p.stat().st_mtime_ns for p in store.iterdir()}
    assert len(files) == len(values)
    for path in store.iterdir():
        assert json.loads(path.read_text())["summary"]["scenario"] == "two_dof_upright"

    def no_runs(task):
        raise AssertionError("a stored run was simulated again")

    monkeypatch.setattr(runner, "run_task_measured", no_runs)
    assert example.main(argv) == 0
    assert sweep_table(capsys) == table
    assert {p.name: p.stat().st_mtime_ns for p in store.iterdir()} == files


@pytest.fixture
def plotted(monkeypatch):
    """Runs example_plot.main, keeping the figure it drew."""
    example = load("example_plot")
    figures = []

    def keep(*args):
        figures.append(draw(*args))
        return figures[-1]

    draw = example.plot
    monkeypatch.setattr(example, "plot", keep)

    def run(argv):
        assert example.main(argv) == 0
        (fig,) = figures
        figures.clear()
        return fig

    return run


def check_figure(fig, png, t, zmp, vertices):
    assert png.read_bytes().startswith(PNG_SIGNATURE)
    path_ax, time_ax = fig.axes
    (path,) = path_ax.get_lines()
    np.testing.assert_array_equal(path.get_xydata(), zmp)
    x, y = time_ax.get_lines()
    np.testing.assert_array_equal(x.get_xydata(), np.column_stack([t, zmp[:, 0]]))
    np.testing.assert_array_equal(y.get_xydata(), np.column_stack([t, zmp[:, 1]]))
    (sole,) = path_ax.patches
    np.testing.assert_allclose(sole.get_xy()[: len(vertices)], vertices)


def test_example_plot_fresh_run(tmp_path, plotted):
    png = tmp_path / "zmp.png"
    fig = plotted(["--duration", "0.5", "--output", str(png)])
    result = simulate(vary(load_scenario("two_dof_sine"), {"duration_s": 0.5}))
    logs = result.logs
    check_figure(fig, png, logs["t"], logs["zmp_applied"], result.balance.sole.vertices)


def test_example_plot_from_example_run_logs(tmp_path, plotted, capsys):
    load("example_run").main(["--duration", "0.5", "--output", str(tmp_path)])
    png = tmp_path / "zmp.png"
    fig = plotted(["--logs", str(tmp_path), "--output", str(png)])
    with np.load(tmp_path / "logs.npz") as logs:
        assert len(logs["t"]) == 500
        check_figure(fig, png, logs["t"], logs["zmp_applied"], np.array(THESIS_SOLE_POLYGON))
