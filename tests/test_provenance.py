"""Caches keyed by what determines a result: an edit to the controller
changes every key that depends on it, an edit to the report changes none."""

import os
import shutil
import subprocess
import sys

from drake_ivc import provenance
from drake_ivc.experiments import reproduce
from drake_ivc.experiments.declarations import PRESETS
from drake_ivc.experiments.registry import EXPERIMENTS

from .conftest import edit_source


def test_simulation_closure_has_the_systems_and_not_the_report():
    closure = provenance.import_closure(provenance.SIMULATION_MODULE)
    assert {"drake_ivc.systems.switch", "drake_ivc.robots.zmp_model", "drake_ivc.scenario"} <= set(
        closure
    )
    assert not any(name.startswith("drake_ivc.report") for name in closure)
    assert "drake_ivc.cli" not in closure


def test_a_controller_constant_changes_the_keys_a_report_edit_does_not(package_copy, monkeypatch):
    experiments = "drake_ivc.experiments.upright_limit"
    before = {
        m: provenance.source_digest(m, root=package_copy)
        for m in ("drake_ivc.simulation", experiments)
    }
    assert before["drake_ivc.simulation"] == provenance.source_digest("drake_ivc.simulation")
    edit_source(package_copy / "report" / "page.py", "def page(", "# an edit\ndef page(")
    edit_source(
        package_copy / "report" / "figures.py", "def draw_sole(", "# an edit\ndef draw_sole("
    )
    after_report = {m: provenance.source_digest(m, root=package_copy) for m in before}
    assert after_report == before
    edit_source(
        package_copy / "systems" / "fall_monitor.py",
        "SETTLED_ZMP_MARGIN_M = 0.01",
        "SETTLED_ZMP_MARGIN_M = 0.02",
    )
    after_controller = {m: provenance.source_digest(m, root=package_copy) for m in before}
    assert all(after_controller[m] != before[m] for m in before)
    # Every report experiment's key follows (reproduce reads them).
    settings = {"tolerance_deg": 0.01}
    keys = {}
    for root in (None, package_copy):
        monkeypatch.setattr(provenance, "PACKAGE_DIR", root or provenance.PACKAGE_DIR)
        keys[root] = reproduce.experiment_key(EXPERIMENTS[0], settings)
    assert keys[None] != keys[package_copy]


def test_the_run_key_follows_the_simulation_source(monkeypatch):
    key = provenance.run_key("name: x\n", "package://drake_ivc/two_dof_pendulum.sdf")
    assert key == provenance.run_key("name: x\n", "package://drake_ivc/two_dof_pendulum.sdf")
    assert key != provenance.run_key("name: y\n", "package://drake_ivc/two_dof_pendulum.sdf")
    monkeypatch.setattr(provenance, "_cached_source_digest", lambda module: "edited")
    assert key != provenance.run_key("name: x\n", "package://drake_ivc/two_dof_pendulum.sdf")


def test_cached_experiments_recompute_only_when_their_key_changes(tmp_path):
    calls = []

    def compute():
        calls.append(1)
        return {"value": len(calls)}

    def log(message):
        pass

    first = reproduce.cached(tmp_path, "x", "key-1", compute, log=log)
    again = reproduce.cached(tmp_path, "x", "key-1", compute, log=log)
    changed = reproduce.cached(tmp_path, "x", "key-2", compute, log=log)
    assert (first["value"], again["value"], changed["value"]) == (1, 1, 2)
    assert len(calls) == 2


def test_the_model_digest_covers_referenced_meshes_and_packages(tmp_path):
    (tmp_path / "package.xml").write_text(
        "<package format='2'><name>my_robot</name><version>0.0.0</version>"
        "<description>x</description><maintainer email='a@b.c'>a</maintainer>"
        "<license>BSD</license></package>"
    )
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "foot.obj").write_text("v 0 0 0\n")
    (tmp_path / "meshes" / "shin.obj").write_text("v 0 0 1\n")
    model = tmp_path / "robot.sdf"
    model.write_text(
        "<sdf version='1.9'><model name='r'><link name='foot'><visual name='v'><geometry>"
        "<mesh><uri>meshes/foot.obj</uri></mesh></geometry></visual>"
        "<collision name='c'><geometry><mesh><uri>package://my_robot/meshes/shin.obj</uri>"
        "</mesh></geometry></collision></link></model></sdf>"
    )
    digest = provenance.model_digest(str(model))
    (tmp_path / "meshes" / "foot.obj").write_text("v 0 0 0.5\n")
    relative_edit = provenance.model_digest(str(model))
    (tmp_path / "meshes" / "shin.obj").write_text("v 0 0 2\n")
    package_edit = provenance.model_digest(str(model))
    assert len({digest, relative_edit, package_edit}) == 3
    assert provenance.model_digest(str(model)) == package_edit
    assert provenance.model_digest(str(tmp_path / "missing.sdf")) != package_edit


def test_experiment_keys_follow_settings_and_scenarios(monkeypatch):
    basin = next(e for e in EXPERIMENTS if e.name == "basin")
    settings = basin.settings(PRESETS["default"], {})
    key = reproduce.experiment_key(basin, settings)
    assert reproduce.experiment_key(basin, dict(settings)) == key
    assert reproduce.experiment_key(basin, {**settings, "grid": 5}) != key
    # An edited scenario file (its resolved content) changes the key.
    from drake_ivc import scenario as scenario_module

    real = scenario_module.load_scenario

    def edited(name, overrides=()):
        s = real(name, overrides)
        s.controller.kd = 2.6
        return s

    monkeypatch.setattr(scenario_module, "load_scenario", edited)
    assert reproduce.experiment_key(basin, settings) != key


# In a process running a copy of the package: the "robots" experiment's key,
# then (with "edit") its robot registry edited on disk and the key again.
_KEY_SCRIPT = """
import pathlib, sys
from drake_ivc.experiments import registry, reproduce
from drake_ivc.experiments.declarations import PRESETS
experiment = registry.get("robots")
settings = experiment.settings(PRESETS["quick"], {})
print(reproduce.experiment_key(experiment, settings))
if sys.argv[1:] == ["edit"]:
    path = pathlib.Path(reproduce.__file__).parent / "robot_registry.py"
    path.write_text(path.read_text() + "\\n# an edit by someone else, mid-run\\n")
    print(reproduce.experiment_key(experiment, settings))
"""


def test_an_edit_mid_run_keeps_that_process_keys_and_a_new_process_sees_it(tmp_path):
    """A report rerun in the same process (tests/test_report.py) recomputed a
    stored experiment when a source file of its closure was edited on disk
    between the two runs (other work in the same checkout): the key followed
    the disk, not the code the process runs. The key is the code's: the same
    within the process, the edit's in a new one."""
    from drake_ivc.robots.loading import SDF_DIR

    shutil.copytree(provenance.PACKAGE_DIR, tmp_path / "drake_ivc",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    shutil.copytree(SDF_DIR, tmp_path / "sdf")

    def keys(*args):
        done = subprocess.run(
            [sys.executable, "-c", _KEY_SCRIPT, *args],
            cwd=tmp_path,
            env={**os.environ, "PYTHONPATH": str(tmp_path)},
            capture_output=True,
            text=True,
            check=True,
        )
        return done.stdout.split()

    before, after_edit = keys("edit")
    assert after_edit == before  # this process still runs the code it imported
    (fresh,) = keys()
    assert fresh != before  # a new process runs the edit
