"""The typed path from YAML to a checked Scenario, and its plain-data form."""

import dataclasses
import pickle
import typing

import numpy as np
import pytest

from drake_ivc.errors import ScenarioError
from drake_ivc.scenario import (
    PushConfig,
    Scenario,
    bind,
    dump_scenario,
    load_scenario,
    scenario_from_data,
    scenario_to_data,
    vary,
)


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"controller.kp": "abc"}, "controller.kp: expected a number"),
        ({"duration_s": None}, "duration_s: expected a number"),
        ({"controller": 5}, "controller: expected a ControllerConfig"),
        ({"pushes": [{"time_s": 1.0}]}, "pushes[0]: expected a PushConfig"),
        ({"initial_q_deg": 8.0}, "initial_q_deg: expected a list"),
        ({"gravity": [0.0, 0.0, "x"]}, "gravity[2]: expected a number"),
        ({"controller.nope": 1.0}, "unknown scenario key 'controller.nope'"),
        ({"controller.mode": "magic"}, "controller.mode must be one of"),
        ({"controller.kd": -1.0}, "controller.kd must be > 0"),
        ({"pushes": [PushConfig(duration_s=0.0)]}, "pushes[0]: duration_s must be > 0"),
    ],
)
def test_vary_names_the_bad_key(changes, message):
    with pytest.raises(ScenarioError) as error:
        vary(load_scenario("two_dof_sine"), changes)
    assert message in str(error.value)


def _ranged_fields(kind, prefix="", wrap=lambda changes: changes):
    """(dotted key, field, changes for vary) of every field of the schema
    whose metadata declares a range, into nested dataclasses and lists of
    them (a list gets one item holding the value)."""
    for f in dataclasses.fields(kind):
        key = f"{prefix}{f.name}"
        if "check" in f.metadata:
            yield key, f, lambda value, wrap=wrap, name=f.name: wrap({name: value})
        (item,) = typing.get_args(f.type) if typing.get_origin(f.type) is list else (None,)
        if dataclasses.is_dataclass(f.type):
            yield from _ranged_fields(f.type, f"{key}.", _nest(wrap, f.name))
        elif dataclasses.is_dataclass(item):
            yield from _ranged_fields(item, f"{key}[0].", _one_item(wrap, f.name, item))


def _nest(wrap, name):
    return lambda changes: wrap({f"{name}.{k}": v for k, v in changes.items()})


def _one_item(wrap, name, item):
    return lambda changes: wrap({name: [item(**changes)]})


RANGED = list(_ranged_fields(Scenario))


def test_the_schema_declares_ranges():
    keys = {key for key, _, _ in RANGED}
    assert {"controller.kp", "controller.mode", "limit.solver_iterations", "duration_s"} <= keys


@pytest.mark.parametrize("key, field, changes", RANGED, ids=[key for key, _, _ in RANGED])
def test_every_declared_range_rejects_a_value_outside_it(key, field, changes):
    """Read from the schema: a field given a range is covered here."""
    rule = field.metadata["check"]
    outside = {"> 0": [0, -1], ">= 0": [-1], "one of": ["no_such_option"]}
    assert rule in outside, f"{key}: a new kind of range {rule!r} needs values outside it here"
    base = load_scenario("two_dof_sine")
    for value in outside[rule]:
        if rule != "one of":
            # A number field's own type; a gain (a number or per joint): float.
            value = field.type(value) if isinstance(field.type, type) else float(value)
        with pytest.raises(ScenarioError) as error:
            vary(base, changes(value))
        if rule == "one of":
            options = field.metadata["options"]
            options = options() if callable(options) else options  # registered modes
            expected = f"{key} must be one of {options}, got {value!r}"
        else:
            expected = f"{key} must be {rule}, got {value}"
        assert str(error.value) == expected


def test_vary_converts_numpy_values_and_leaves_the_original():
    base = load_scenario("two_dof_upright")
    changed = vary(base, {"initial_q_deg": np.array([1, 2]), "controller.kp": np.float64(3)})
    assert changed.initial_q_deg == [1.0, 2.0] and type(changed.initial_q_deg[0]) is float
    assert changed.controller.kp == 3.0 and type(changed.controller.kp) is float
    assert base.initial_q_deg == [8.0, 8.0] and base.controller.kp == 5.0


def test_forced_publishing_is_refused():
    # Forced publishes would add log samples between the control steps.
    with pytest.raises(ScenarioError, match="publish_every_time_step must be false"):
        load_scenario("two_dof_sine", ["simulator_config.publish_every_time_step=true"])


@pytest.mark.parametrize("name", ["two_dof_sine", "seven_dof_two_pushes"])
def test_plain_data_round_trips_exactly(name):
    scenario = vary(load_scenario(name), {"duration_s": 0.1 + 0.2, "controller.kd": 1 / 3})
    data = scenario_to_data(scenario)
    again = scenario_from_data(pickle.loads(pickle.dumps(data)))
    assert dump_scenario(again) == dump_scenario(scenario)
    assert again.duration_s == 0.1 + 0.2 and again.controller.kd == 1 / 3
    assert again.simulator_config.max_step_size == scenario.simulator_config.max_step_size


def test_joint_name_maps_equal_the_positional_lists(tmp_path):
    """On the 7-DOF robot, maps by joint name give the same joint vectors as
    the lists; unnamed joints take 0 (offsets, starts), 1 (weights, Hz)."""
    from drake_ivc.diagram import build_diagram
    from drake_ivc.simulation import simulate

    listed = load_scenario("seven_dof_dance")
    path = tmp_path / "named.yaml"
    path.write_text(
        f"""name: named
robot: {{name: seven_dof, model_file: package://drake_ivc/seven_dof_humanoid.sdf,
        stance_foot_body: foot, sole_polygon: {listed.robot.sole_polygon}}}
reference:
  amplitude_deg: {{q1: 2.5, q2: 10, q3: -10, q5: -10, q6: 20, q7: -20}}
  frequency_hz: {{}}
  offset_deg: {{q1: 5, q2: 20, q3: -20, q5: 20, q6: -90, q7: -90}}
controller: {{weights: {{q1: 5, q4: 5, q5: 15, q6: 10, q7: 10}}}}
start_on_reference: true
initial_q_deg: {{}}
duration_s: 0.2
"""
    )
    named = load_scenario(str(path))
    plant = build_diagram(listed).plant
    joints_listed, joints_named = bind(listed, plant), bind(named, plant)
    for field in ("weights", "amplitude", "frequency_hz", "offset", "q0", "v0"):
        np.testing.assert_array_equal(getattr(joints_named, field), getattr(joints_listed, field))
    # And the runs agree.
    a, b = simulate(vary(listed, {"duration_s": 0.2})), simulate(named)
    np.testing.assert_array_equal(a.logs["q"], b.logs["q"])
    # The map survives the dump and the plain-data form.
    assert "offset_deg: !dict" in dump_scenario(named)
    assert scenario_from_data(scenario_to_data(named)).reference.offset_deg["q6"] == -90.0


def test_a_map_names_an_unknown_joint_in_one_line(capsys):
    from drake_ivc.cli import main

    args = ["run", "two_dof_upright", "--set", "initial_q_deg={q1: 3, knee: 30}"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "initial_q_deg: the model has no joint 'knee'" in err[0], err
    assert main(["run", "two_dof_upright", "--set", "initial_q_deg={q1: 3}", "--json"]) == 0


def test_a_user_scenario_inherits_nothing_of_the_thesis_models(tmp_path):
    """The robot's keys are required; no reference holds the start posture
    and no start starts on the reference."""
    from drake_ivc.diagram import build_diagram

    with pytest.raises(ScenarioError, match="robot.model_file is required"):
        load_scenario(str(_yaml(tmp_path, "robot: {stance_foot_body: foot}\n")))
    with pytest.raises(ScenarioError, match="robot.stance_foot_body is required"):
        load_scenario(str(_yaml(tmp_path, "robot: {model_file: a.urdf}\n")))
    sole = load_scenario("seven_dof_dance").robot.sole_polygon
    robot = (
        f"robot: {{model_file: package://drake_ivc/seven_dof_humanoid.sdf, "
        f"stance_foot_body: foot, sole_polygon: {sole}}}\n"
    )
    held = load_scenario(str(_yaml(tmp_path, robot + "initial_q_deg: {q2: 10, q6: -90}\n")))
    assert held.robot.fall_rule == "link_below_ground"
    joints = bind(held, build_diagram(held).plant)
    np.testing.assert_allclose(np.degrees(joints.offset), [0, 10, 0, 0, 0, -90, 0], atol=1e-12)
    np.testing.assert_array_equal(joints.q0, joints.offset)
    np.testing.assert_array_equal(joints.v0, np.zeros(7))
    dance = "reference: {amplitude_deg: {q6: 20}, offset_deg: {q6: -90}}\n"
    started = load_scenario(str(_yaml(tmp_path, robot + dance)))
    joints = bind(started, build_diagram(started).plant)
    np.testing.assert_allclose(np.degrees(joints.q0), [0, 0, 0, 0, 0, -90, 0], atol=1e-12)
    # q̇(0) = q̇_des(0) = A ω on the dancing joint.
    np.testing.assert_allclose(joints.v0[5], np.radians(20) * 2 * np.pi, rtol=1e-12)


def _yaml(folder, text):
    path = folder / "user.yaml"
    path.write_text("name: user\n" + text)
    return path
