"""The experiments' registry and the robots' registry: unique names, needs
before their users, every robot's scenarios and bases resolvable, and the
command line's robot choices read from the robots' registry."""

import argparse
import dataclasses

import pytest

from drake_ivc.cli import _parser
from drake_ivc.experiments import registry, robot_registry
from drake_ivc.experiments.declarations import PRESETS, Variant
from drake_ivc.experiments.robot_registry import Robot, RobotPreset
from drake_ivc.scenario import load_scenario


def test_experiments_have_unique_names_and_come_after_what_they_need():
    names = [e.name for e in registry.EXPERIMENTS]
    assert len(names) == len(set(names)), names
    for k, experiment in enumerate(registry.EXPERIMENTS):
        earlier = set(names[:k])
        assert set(experiment.needs) <= earlier, (experiment.name, experiment.needs)
        for scenario in experiment.scenarios:
            load_scenario(scenario)


def test_every_robot_resolves_its_scenarios_and_bases():
    names = [r.name for r in robot_registry.ROBOTS]
    assert len(names) == len(set(names)), names
    for robot in robot_registry.ROBOTS:
        assert robot.scenarios, robot.name
        for name in robot.scenarios:
            scenario = Variant(name, dict(robot.changes)).build()
            assert scenario.robot.name == robot.model, (robot.name, name)
        bases = [robot.bench, robot.bench_ground, robot.basin, robot.limit_basin]
        bases += [robot.envelope.variant] if robot.envelope else []
        for variant in (b for b in bases if b is not None):
            assert variant.scenario in robot.scenarios, (robot.name, variant.scenario)
            assert variant.build().robot.name == robot.model
        if robot.limit_push is not None:
            variant, push = robot.limit_push
            assert variant.scenario in robot.scenarios, robot.name
            assert -len(variant.build().pushes) <= push < len(variant.build().pushes)
        if robot.envelope is not None:
            assert robot.envelope.variant.build().pushes, robot.name
            for preset in PRESETS.values():
                assert robot.preset(preset).push_directions >= 1, (robot.name, preset.name)
        if robot.limit_push is not None:
            for preset in PRESETS.values():
                assert robot.preset(preset).limit_tolerance_Ns > 0, (robot.name, preset.name)


def test_a_robot_draws_figures_with_an_experiment_that_does_not_sweep():
    drawing = robot_registry.having("figures")
    assert drawing
    for robot, name in drawing.items():
        experiment = registry.get(name)
        assert experiment.figures is not None and not experiment.sweeps, robot


def _choices(parser: argparse.ArgumentParser, *path: str, option: str):
    for name in path:
        (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        parser = sub.choices[name]
    (action,) = [a for a in parser._actions if option in (a.dest, *a.option_strings)]
    return list(action.choices), action.default


def test_the_cli_robot_choices_are_the_robots_with_that_sweeps_base():
    parser = _parser()
    for path, base in ((("sweep", "basin"), "basin"), (("sweep", "push"), "envelope")):
        choices, default = _choices(parser, *path, option="--robot")
        assert choices == list(robot_registry.having(base)), path
        assert default == choices[0]
    choices, _ = _choices(parser, "figures", option="robot")
    assert choices == list(robot_registry.having("figures"))
    assert {"two_dof", "two_dof_ground"} == set(
        _choices(parser, "sweep", "basin", option="--robot")[0]
    )
    assert {"seven_dof", "g1"} == set(_choices(parser, "sweep", "push", option="--robot")[0])


def test_a_robot_added_to_the_registry_is_a_choice_and_a_base(monkeypatch):
    g1 = robot_registry.get("g1")
    copy = dataclasses.replace(
        g1, name="g1_copy", basin=None, presets={"quick": RobotPreset(push_directions=1)}
    )
    monkeypatch.setattr(robot_registry, "ROBOTS", (*robot_registry.ROBOTS, copy))
    choices, _ = _choices(_parser(), "sweep", "push", option="--robot")
    assert choices[-1] == "g1_copy"
    assert "g1_copy" not in _choices(_parser(), "sweep", "basin", option="--robot")[0]
    assert robot_registry.get("g1_copy").preset(PRESETS["quick"]).push_directions == 1
    with pytest.raises(Exception, match="no settings for preset 'full'"):
        robot_registry.get("g1_copy").preset(PRESETS["full"])
    assert isinstance(copy, Robot)
