"""An experiment's result is typed: a field renamed or missing, in the result
or in what its compute reads, fails when the result is built (before a
figure is drawn or a claim rendered); the stored data reads back into the
same dataclasses; the experiment's key follows its own module, not the
report's shared modules."""

import dataclasses
import json
from dataclasses import dataclass

import pytest

from drake_ivc import provenance
from drake_ivc.experiments import how_close, registry, reproduce, upright_limit
from drake_ivc.experiments.experiment import (
    Experiment,
    RunSummary,
    checked,
    from_data,
    picked,
    to_data,
)
from drake_ivc.experiments.humanoid import HumanoidRun
from drake_ivc.experiments.sweeps import PushEnvelope

from .conftest import edit_source


@dataclass
class Part:
    value: float
    where: list[str]


@dataclass
class Whole:
    name: str
    parts: dict[str, Part]
    best: Part | None = None


def _fake_experiment(compute, drawn: list) -> Experiment:
    return Experiment(
        name="fake",
        scenarios=(),
        settings=lambda preset, needed: {},
        compute=compute,
        result=Whole,
        claims=lambda result, needed: drawn.append("claims") or [],
        figures=lambda result, runs, folder: drawn.append("figures"),
    )


def test_a_result_built_without_a_field_fails_in_compute_before_any_figure(tmp_path):
    def compute():
        # The way every experiment's compute builds its result: by field name.
        produced = {"name": "x", "part": {}}  # "parts" renamed where it was produced
        return Whole(**produced)

    drawn = []
    with pytest.raises(TypeError, match="part"):
        reproduce.run_experiment(_fake_experiment(compute, drawn), {}, tmp_path, 1)
    assert drawn == [] and not (tmp_path / "data").exists()


def test_a_compute_that_returns_another_type_fails_naming_the_experiment(tmp_path):
    drawn = []
    fake = _fake_experiment(lambda: {"name": "x", "parts": {}}, drawn)
    with pytest.raises(TypeError, match="experiment 'fake': compute returned dict, not Whole"):
        reproduce.run_experiment(fake, {}, tmp_path, 1)
    assert drawn == []


def test_a_field_of_the_wrong_type_fails_before_the_figures(tmp_path):
    drawn = []
    fake = _fake_experiment(lambda: Whole("x", {"a": Part(value="1.5", where=[])}), drawn)
    with pytest.raises(TypeError, match=r"Whole\.parts\['a'\]\.value: expected float"):
        reproduce.run_experiment(fake, {}, tmp_path, 1)
    assert drawn == []


def test_stored_data_reads_back_into_the_nested_dataclasses():
    whole = Whole("x", {"a": Part(1.0, ["left"]), "b": Part(2, [])}, best=Part(3.5, ["top"]))
    data = json.loads(json.dumps(to_data(whole)))
    assert from_data(Whole, data) == whole == checked(Whole, whole)
    assert isinstance(from_data(Whole, data).parts["a"], Part)
    missing = {**data, "parts": {"a": {"value": 1.0}}}
    with pytest.raises(
        TypeError, match=r"Whole\.parts\['a'\]: Part is missing field\(s\) \['where'\]"
    ):
        from_data(Whole, missing)
    with pytest.raises(TypeError, match=r"Whole has no field\(s\) \['extra'\]"):
        from_data(Whole, {**data, "extra": 1})


def test_the_real_compute_fails_on_a_key_renamed_where_it_is_produced(monkeypatch):
    summary = {f.name: None for f in dataclasses.fields(RunSummary)}
    renamed = {
        "largest_recovering_a": 8.0,  # was largest_recovering_a_deg
        "smallest_falling_a_deg": 9.0,
        "recovering": summary,
        "falling": summary,
    }
    monkeypatch.setattr(upright_limit, "bisect_upright_limit", lambda **kw: renamed)
    monkeypatch.setattr(upright_limit, "nominal_first_exit", lambda: {})
    with pytest.raises(KeyError, match="largest_recovering_a_deg"):
        upright_limit.EXPERIMENT.run(tolerance_deg=1.0)
    # A summary key renamed in the simulation's summary fails there too.
    renamed["largest_recovering_a_deg"] = renamed.pop("largest_recovering_a")
    renamed["falling"] = {k: v for k, v in summary.items() if k != "fall_reason"}
    with pytest.raises(KeyError, match="fall_reason"):
        upright_limit.EXPERIMENT.run(tolerance_deg=1.0)


def test_typed_views_of_producers_name_what_they_lack():
    summary = {f.name: 0 for f in dataclasses.fields(HumanoidRun)}
    assert picked(HumanoidRun, summary).corrective_steps == 0
    del summary["torque_limited_steps"]
    with pytest.raises(KeyError, match="torque_limited_steps"):
        picked(HumanoidRun, summary)
    with pytest.raises(KeyError, match="realtime_factor"):
        RunSummary.of({"outcome": "balanced"})
    envelope = {f.name: [] for f in dataclasses.fields(PushEnvelope)}
    envelope["nominal_Ns"] = envelope.pop("nominal_zmp_inside_Ns")
    with pytest.raises(TypeError, match="nominal_Ns"):
        PushEnvelope(**envelope)
    row = {"angle_deg": 0.0, "kernel_Ns": 1.0, "kernel_finder": "optimizer",
           "kernel_optimizer_Ns": 1.0, "kernel_capped": False, "outer_Ns": 1.1,
           "outer_certificate": None, "unknown_Ns": [1.0, 1.1], "upper_limit_Ns": 2.0,
           "survived_upper_limit_Ns": 2.0,
           "reduced_model_bounds": {"lip_bound_Ns": 1.0, "flywheel_bound_Ns": None},
           "capture_to_rest_Ns": 0.5, "capture_to_rest_ground_Ns": 0.25,
           "capture_survived_Ns": 1.0}  # fmt: skip
    typed = how_close.PushRow.of(row)
    assert typed.to_rest_Ns == {"capture": 0.5} and typed.to_rest_ground_Ns == {"capture": 0.25}
    assert typed.gap() == pytest.approx(0.1)
    # A key the table does not know (the old "survived" name) fails there.
    with pytest.raises(KeyError, match="capture_Ns"):
        how_close.PushRow.of({**row, "capture_Ns": 1.0})


def test_every_result_field_is_typed():
    import typing

    for experiment in registry.EXPERIMENTS:
        hints = typing.get_type_hints(experiment.result)
        fields = dataclasses.fields(experiment.result)
        assert fields and all(f.name in hints for f in fields), experiment.name


def test_the_key_follows_the_experiment_module_and_not_the_shared_report(package_copy, monkeypatch):
    experiment = registry.get("two_dof_runs")  # draws with report/figures.py
    settings = {"falling_start_deg": 9.2}

    def key():
        return reproduce.experiment_key(experiment, settings)

    before = key()
    monkeypatch.setattr(provenance, "PACKAGE_DIR", package_copy)
    assert key() == before
    edit_source(
        package_copy / "report" / "figures.py", "def draw_sole(", "# an edit\ndef draw_sole("
    )
    edit_source(package_copy / "report" / "page.py", "def page(", "# an edit\ndef page(")
    assert key() == before
    edit_source(
        package_copy / "experiments" / "two_dof_runs.py", "def compute(", "# edit\ndef compute("
    )
    edited_experiment = key()
    assert edited_experiment != before
    edit_source(
        package_copy / "systems" / "fall_monitor.py",
        "SETTLED_ZMP_MARGIN_M = 0.01",
        "SETTLED_ZMP_MARGIN_M = 0.02",
    )
    assert key() not in (before, edited_experiment)
