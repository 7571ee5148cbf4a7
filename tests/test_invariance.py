"""Closed-loop behaviour of the invariance controller on the 2-DOF robot."""

import numpy as np
import pytest

from drake_ivc.scenario import load_scenario
from drake_ivc.simulation import simulate
from drake_ivc.systems.switch import MODE_LINE, MODE_NOMINAL, decide
from drake_ivc.systems.zmp import ZmpAffineMap

from .decisions import switch_config


@pytest.fixture(scope="module")
def sine_runs():
    return {
        mode: simulate(load_scenario("two_dof_sine", [f"controller.mode={mode}"]))
        for mode in ("nominal", "invariance")
    }


def test_invariance_keeps_the_zmp_on_the_sole_and_nominal_does_not(sine_runs):
    inv = sine_runs["invariance"].summary
    nom = sine_runs["nominal"].summary
    assert inv["max_zmp_violation_m"] <= 1e-9
    assert not inv["zmp_left_sole"]
    assert inv["corrective_steps"] > 0  # the controller had something to do
    # Negative control: the same task without switching leaves the sole
    # within the first second (thesis 4.1.1).
    assert nom["zmp_left_sole"] and nom["max_zmp_violation_m"] > 1e-3
    assert nom["first_zmp_exit_s"] < 1.0


def test_nominal_steps_of_the_invariance_run_match_the_nominal_run(sine_runs):
    """Until the first correction the two runs are the same simulation."""
    a, b = sine_runs["invariance"].logs, sine_runs["nominal"].logs
    first = int(np.flatnonzero(a["mode"] != MODE_NOMINAL)[0])
    assert first > 100
    np.testing.assert_array_equal(a["q"][:first], b["q"][:first])


def test_logged_applied_zmp_is_the_zmp_of_the_logged_u(sine_runs):
    """The switch's logged ZMP recomputed from the logged state and u."""
    result = sine_runs["invariance"]
    logs = result.logs
    plant = result.balance.plant
    context = plant.CreateDefaultContext()
    from drake_ivc.robots.point_masses import CalcPointMassZmpMap, point_masses

    masses = point_masses(plant)
    for k in np.flatnonzero(logs["mode"] != MODE_NOMINAL)[::10]:
        plant.SetPositions(context, logs["q"][k])
        plant.SetVelocities(context, logs["qdot"][k])
        zmp = CalcPointMassZmpMap(plant, context, masses).zmp(logs["u"][k])
        np.testing.assert_allclose(zmp, logs["zmp_applied"][k], atol=1e-12)


def edge_switch_rate(logs):
    corrective = logs["mode"] != MODE_NOMINAL
    changed = np.any(logs["active_edges"][1:] != logs["active_edges"][:-1], axis=1)
    switches = np.count_nonzero(changed & corrective[1:] & corrective[:-1])
    return switches / (np.count_nonzero(corrective) * 1e-3)


def test_algorithm_1_chatters_near_a_corner_far_more_than_algorithm_2():
    start = "initial_q_deg=[5.0, -8.0]"  # leans back-right: ZMP driven into a heel corner
    basic = simulate(load_scenario("two_dof_upright", [start, "controller.mode=basic"]))
    improved = simulate(load_scenario("two_dof_upright", [start, "controller.mode=invariance"]))
    assert improved.summary["point_steps"] > 0  # a corner was reached
    assert edge_switch_rate(basic.logs) > 2.0 * edge_switch_rate(improved.logs)
    # Algorithm 1 has no corner controller: its ZMP leaves at the corner.
    assert basic.summary["zmp_left_sole"] and not improved.summary["zmp_left_sole"]


def test_upright_limits_small_start_recovers_large_falls_with_zmp_inside():
    small = simulate(load_scenario("two_dof_upright", ["initial_q_deg=[8, 8]"])).summary
    large = simulate(load_scenario("two_dof_upright", ["initial_q_deg=[10, 10]"])).summary
    assert small["outcome"] == "balanced" and small["corrective_steps"] > 0
    assert small["final_tracking_error_deg"] < 0.5
    assert large["outcome"] == "fell"
    assert not large["zmp_left_sole"]  # thesis 4.1.2: inside is not sufficient


def test_decide_switches_back_to_nominal_once_u_nom_is_safe(sole):
    # A map whose ZMP is the CoM projection at the ankle plus 0.01 m per unit u1.
    zmp_map = ZmpAffineMap(
        N_u=np.array([[0.0, 0.0], [0.6, 0.0]]), N_0=np.zeros(2), D_u=np.zeros(2), D_0=60.0
    )
    kwargs = dict(zmp_map=zmp_map, sole=sole, config=switch_config(weights=[1.0, 1.0]))
    outside = decide(u_nom=np.array([6.0, 0.0]), u_cur=np.array([6.0, 0.0]), **kwargs)
    assert outside.mode == MODE_LINE
    # The line solution holds y on the upper edge nearest y = 0.06.
    assert outside.max_h == pytest.approx(0.0, abs=1e-12)
    inside = decide(u_nom=np.array([1.0, 0.0]), u_cur=outside.u, **kwargs)
    assert inside.mode == MODE_NOMINAL and np.array_equal(inside.u, [1.0, 0.0])
