"""Controller modes as a registry (drake_ivc.modes): a mode registered by
import path from outside the package, in one place, reaches the CLI's
choices, the diagram and a sweep's spawned workers."""

import json

import numpy as np
import pytest

from drake_ivc import modes
from drake_ivc.cli import _parser, main
from drake_ivc.errors import ScenarioError
from drake_ivc.scenario import load_scenario, vary
from drake_ivc.simulation import simulate
from drake_ivc.systems.switch import MODE_NOMINAL


@pytest.fixture
def dummy(monkeypatch):
    """The dummy mode registered for one test (the registry restored after)."""
    monkeypatch.setattr(modes, "_REGISTRY", dict(modes._ensure()))
    return modes.register("tests.dummy_mode")


def _basin_controller_choices():
    top = next(a for a in _parser()._actions if a.dest == "command")
    sweep = next(a for a in top.choices["sweep"]._actions if a.dest == "sweep")
    basin = sweep.choices["basin"]
    return next(a for a in basin._actions if a.dest == "controller").choices


def test_the_builtin_modes_and_what_other_layers_read():
    assert modes.names()[:5] == ("nominal", "basic", "invariance", "qp", "capture")
    assert modes.kernel_comparison_modes() == ("nominal", "invariance", "capture")
    assert modes.warm_start_modes() == ("capture", "invariance")
    assert modes.external_modules() == ()


def test_an_unknown_mode_is_refused_with_the_list():
    with pytest.raises(ScenarioError, match="controller.mode must be one of .*'capture'"):
        load_scenario("two_dof_sine", ["controller.mode=dummy"])


def test_a_registered_mode_runs_its_own_command_under_its_filter(dummy):
    assert "dummy" in _basin_controller_choices()
    assert modes.external_modules() == ("tests.dummy_mode",)
    scenario = load_scenario("two_dof_sine", ["controller.mode=dummy", "duration_s=1"])
    logs = simulate(scenario).logs
    # Where the filter passes the command through, u is half of u_nom.
    passed = logs["mode"] == MODE_NOMINAL
    assert passed.sum() > 100
    np.testing.assert_allclose(logs["u"][passed], 0.5 * logs["u_nom"][passed], atol=1e-12)
    # A negative control: Algorithm 2 itself passes u_nom through whole.
    plain = simulate(vary(scenario, {"controller.mode": "invariance"})).logs
    same = plain["mode"] == MODE_NOMINAL
    np.testing.assert_array_equal(plain["u"][same], plain["u_nom"][same])


def test_a_mode_reads_its_own_options(dummy):
    scenario = load_scenario(
        "two_dof_sine", ["controller.mode=dummy", "controller.options={scale: 0.25}",
                         "duration_s=0.5"]
    )  # fmt: skip
    logs = simulate(scenario).logs
    passed = logs["mode"] == MODE_NOMINAL
    np.testing.assert_allclose(logs["u"][passed], 0.25 * logs["u_nom"][passed], atol=1e-12)
    with pytest.raises(ScenarioError, match=r"unknown \['gain'\] for mode 'dummy'; options: scale"):
        vary(scenario, {"controller.options": {"gain": 1.0}})
    with pytest.raises(ScenarioError, match="mode 'invariance' takes no options"):
        vary(scenario, {"controller.mode": "invariance"})


def test_a_sweep_on_spawned_workers_sees_the_registered_mode(dummy, tmp_path, capsys):
    argv = ["sweep", "basin", "--controller", "dummy", "--grid", "2", "--range-deg", "5",
            "--workers", "2", "--output", str(tmp_path), "--json"]  # fmt: skip
    assert main(argv) == 0
    counts = json.loads(capsys.readouterr().out)["counts"]
    assert sum(counts.values()) == 4
    stored = [json.loads(p.read_text()) for p in (tmp_path / "runs").glob("*.json")]
    assert {r["scenario"]["controller"]["mode"] for r in stored} == {"dummy"}
    # The workers' runs equal this process's (the same mode, registered there
    # from the task's import path).
    for record in stored:
        from drake_ivc.scenario import scenario_from_data

        here = simulate(scenario_from_data(record["scenario"])).summary
        for key in ("outcome", "corrective_steps", "final_tracking_error_deg"):
            assert record["summary"][key] == here[key], key
