"""Faults during a run and bad input end cleanly, never in a deep traceback
or a process abort."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_ivc.cli import main
from drake_ivc.diagram import build_diagram
from drake_ivc.scenario import load_scenario
from drake_ivc.simulation import simulate
from drake_ivc.systems.switch import MODE_LINE, MODE_NOMINAL, Diagnostics
from drake_ivc.systems.zmp import ZmpAffineMap

from .decisions import algorithm_2


def test_zmp_estimator_never_hands_a_nan_state_to_the_plant():
    # Drake aborts the process if SetPositions sees NaN; reaching the asserts
    # at all is the test.
    balance = build_diagram(load_scenario("two_dof_sine"))
    estimator = balance.diagram.GetSubsystemByName("zmp_estimator")
    context = estimator.CreateDefaultContext()
    estimator.GetInputPort("estimated_state").FixValue(context, [np.nan, 0.0, 0.0, 0.0])
    vector = estimator.GetOutputPort("zmp_affine_map").Eval(context)
    assert not ZmpAffineMap.from_vector(vector, 2).is_finite()


def test_switch_holds_u_and_flags_nonfinite_input():
    balance = build_diagram(load_scenario("two_dof_sine"))
    switch = balance.switch
    context = switch.CreateDefaultContext()
    context.SetDiscreteState(0, [0.25, -0.5])
    switch.GetInputPort("u_nom").FixValue(context, [np.nan, 0.0])
    zmp_map = ZmpAffineMap(N_u=np.zeros((2, 2)), N_0=np.zeros(2), D_u=np.zeros(2), D_0=60.0)
    switch.GetInputPort("zmp_affine_map").FixValue(context, zmp_map.to_vector())
    simulator = Simulator(switch, context)
    simulator.AdvanceTo(0.0005)  # runs the periodic update at t = 0
    state = simulator.get_context().get_discrete_state()
    np.testing.assert_array_equal(state.get_vector(0).get_value(), [0.25, -0.5])
    diagnostics = state.get_vector(switch.diagnostics_state_index).get_value()
    assert Diagnostics(diagnostics).nonfinite == 1.0


def test_overflowing_state_ends_as_numerical_failure_not_abort():
    result = simulate(load_scenario("two_dof_sine", ["initial_qdot_deg_s=[1e300, 0]"]))
    assert result.summary["outcome"] == "fell"
    assert result.summary["fall_reason"] == "numerical_failure"
    assert "NaN" in result.details["message"]


def test_singular_line_constraint_falls_back_and_is_flagged(sole):
    # N_u, D_u = 0: no u moves the ZMP; the line row A is zero.
    zmp_map = ZmpAffineMap(
        N_u=np.zeros((2, 2)), N_0=np.array([0.3 * 60.0, 0.0]), D_u=np.zeros(2), D_0=60.0
    )
    d = algorithm_2(zmp_map, sole, [1.0, 2.0], u_cur=np.zeros(2))
    assert d.singular and d.mode == MODE_NOMINAL
    np.testing.assert_array_equal(d.u, [1.0, 2.0])  # no wild u


def test_foot_unloaded_is_reported_never_divided_by(sole):
    # The toe-edge line can only be met with D(u) < 0: u1 = 61.8 gives
    # N_x / D = 0.197 but D = 60 − 100 u1 < 0 (the ground would pull).
    zmp_map = ZmpAffineMap(
        N_u=np.array([[-19.8, 0.0], [0.0, 0.0]]),
        N_0=np.array([0.3 * 60, 0.0]),
        D_u=np.array([-100.0, 0.0]),
        D_0=60.0,
    )
    d = algorithm_2(zmp_map, sole, np.zeros(2), solution="least_norm")
    assert d.mode == MODE_LINE and d.unloaded and not np.isfinite(d.max_h)


def test_collapse_ends_as_foot_unloaded_or_beyond_90deg():
    s = simulate(load_scenario("two_dof_upright", ["initial_q_deg=[12, 12]"])).summary
    assert s["outcome"] == "fell"
    assert s["fall_reason"] in ("foot_unloaded", "joint_beyond_90deg")


@pytest.mark.parametrize(
    "text, message",
    [
        ("initial_q_deg: banana\n", "initial_q_deg: expected a list"),
        ("controller: {kp: fast}\n", "controller.kp: expected a number"),
        ("controler: {kp: 1}\n", "unknown scenario key 'controler'"),
        ("duration_s: [1\n", "not valid YAML"),
        ("pushes: [{time_s: 1, impulse_Ns: [1, 0, .nan]}]\n", "not finite"),
    ],
)
def test_bad_scenario_files_name_the_key(tmp_path, capsys, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


def test_unloading_precedes_the_thesis_fall_on_the_two_dof_robot():
    """With stop_on_foot_unloaded=false the run goes on to the thesis's rule
    (a joint beyond 90°): same class, later time."""
    for start in ("[10, 10]", "[5, -8]"):
        q = f"initial_q_deg={start}"
        ours = simulate(load_scenario("two_dof_upright", [q])).summary
        thesis = simulate(
            load_scenario("two_dof_upright", [q, "robot.stop_on_foot_unloaded=false"])
        )
        assert ours["fall_reason"] == "foot_unloaded"
        assert thesis.summary["fall_reason"] == "joint_beyond_90deg"
        assert thesis.details["foot_unloaded_s"] == pytest.approx(ours["fall_time_s"])
        assert thesis.summary["fall_time_s"] > ours["fall_time_s"]
