"""Gains in physical units: K_P and K_D per joint (a number, a list, a map by
joint name) and the bandwidth shortcut kp = ω², kd = 2ζω, checked against
the nominal controller's own output, u_nom = q̈_des + K_P e + K_D ė."""

import numpy as np
import pytest

from drake_ivc.errors import ScenarioError
from drake_ivc.scenario import load_scenario
from drake_ivc.simulation import simulate


def _gains_from_logs(scenario, logs):
    """K_P and K_D per joint, fitted by least squares to the logged u_nom
    (an independent read of what the controller applied), with the sine
    reference's derivatives by hand."""
    n = logs["q"].shape[1]
    A = np.radians(scenario.reference.amplitude_deg)
    w = 2 * np.pi * np.asarray(scenario.reference.frequency_hz)
    t = logs["t"][:, None]
    q_des = A * np.sin(w * t) + np.radians(scenario.reference.offset_deg)
    np.testing.assert_allclose(q_des, logs["q_des"], atol=1e-12)
    v_des, a_des = A * w * np.cos(w * t), -A * w * w * np.sin(w * t)
    kp, kd = np.zeros(n), np.zeros(n)
    for i in range(n):
        A = np.column_stack([q_des[:, i] - logs["q"][:, i], v_des[:, i] - logs["qdot"][:, i]])
        kp[i], kd[i] = np.linalg.lstsq(A, logs["u_nom"][:, i] - a_des[:, i], rcond=None)[0]
    return kp, kd


@pytest.mark.parametrize(
    ("overrides", "kp", "kd"),
    [
        ([], [5.0, 5.0], [2.5, 2.5]),  # the thesis's
        (["controller.bandwidth_rad_s=20", "controller.damping_ratio=0.7"], [400, 400], [28, 28]),
        (["controller.kp=[9, 16]", "controller.kd=[6, 8]"], [9, 16], [6, 8]),
        (["controller.bandwidth_rad_s=10", "controller.kp={q2: 50}"], [100, 50], [20, 20]),
    ],
)
def test_the_controller_applies_the_gains_asked_for(overrides, kp, kd):
    scenario = load_scenario("two_dof_sine", ["duration_s=0.5", *overrides])
    kp_fit, kd_fit = _gains_from_logs(scenario, simulate(scenario).logs)
    np.testing.assert_allclose(kp_fit, kp, rtol=1e-6)
    np.testing.assert_allclose(kd_fit, kd, rtol=1e-6)


def test_bad_gains_are_refused_naming_the_key():
    with pytest.raises(ScenarioError, match=r"controller.kp must be > 0, got \[1.0, -2.0\]"):
        load_scenario("two_dof_sine", ["controller.kp=[1, -2]"])
    with pytest.raises(ScenarioError, match="controller.kd: the model has no joint 'knee'"):
        from drake_ivc.diagram import build_diagram

        build_diagram(load_scenario("two_dof_sine", ["controller.kd={knee: 3}"]))
    with pytest.raises(ScenarioError, match="controller.bandwidth_rad_s must be >= 0"):
        load_scenario("two_dof_sine", ["controller.bandwidth_rad_s=-1"])
