"""The contact-wrench feedback (controller.options.wrench_feedback,
systems/cop_feedback.py, docs/method.md §15)."""

import numpy as np
import pytest

from drake_ivc.diagram import build_diagram
from drake_ivc.errors import ScenarioError
from drake_ivc.scenario import PushConfig, load_scenario, vary
from drake_ivc.simulation import simulate
from drake_ivc.systems.foot_sensor import FootReading

ON = {"controller.options": {"wrench_feedback": 1}}


def _names(diagram) -> set:
    return {system.get_name() for system in diagram.GetSystems()}


def test_off_is_the_model_alone_bit_for_bit():
    scenario = load_scenario(
        "two_dof_sine", ["controller.mode=qp", "robot.contact=ground", "duration_s=0.3"]
    )
    plain = simulate(scenario)
    off = simulate(vary(scenario, {"controller.options": {"wrench_feedback": 0}}))
    assert "wrench_feedback" not in _names(off.balance.diagram)
    assert "external_wrench" not in off.logs
    for key in ("u", "tau", "foot", "zmp_applied", "q", "qdot"):
        np.testing.assert_array_equal(off.logs[key], plain.logs[key], err_msg=key)
    on = build_diagram(vary(scenario, ON))
    assert {"wrench_feedback", "foot_wrench"} <= _names(on.diagram)


def test_only_the_qp_filters_take_it():
    scenario = load_scenario("two_dof_sine", ["controller.mode=invariance"])
    with pytest.raises(ScenarioError, match="mode 'invariance' takes no options"):
        vary(scenario, ON)
    for mode in ("qp", "capture", "recover"):
        vary(scenario, {"controller.mode": mode, **ON})  # accepted


def test_welded_unpushed_the_weld_reaction_is_the_models_prediction():
    # With computed torque on the plant's own model and the wrench ZMP, the
    # weld's reaction is the model's wrench for the applied u: nothing
    # unmodelled, so the feedback adds nothing (and the run is the model's).
    scenario = load_scenario(
        "two_dof_sine", ["controller.mode=qp", "zmp.method=wrench", "duration_s=0.5"]
    )
    result = simulate(vary(scenario, ON))
    external = result.logs["external_wrench"]
    weight = 9.81 * result.balance.plant.CalcTotalMass(result.balance.plant.CreateDefaultContext())
    assert np.max(np.abs(external)) < 1e-6 * weight
    plain = simulate(scenario).logs
    np.testing.assert_allclose(result.logs["u"], plain["u"], atol=1e-6)


def test_welded_push_the_true_cop_stays_on_the_sole():
    # The first push of seven_dof_two_pushes (2.6 N·s along x in 10 ms at the
    # torso): through the stiff computed torque the weld holds a true CoP
    # off the sole; with the feedback the filter holds the measured one on it
    # from the step after the pulse's first (the first is unmeasured).
    scenario = load_scenario(
        "seven_dof_two_pushes",
        ["controller.mode=qp", "uncertainty.estimated_state=true", "duration_s=1.03"],
    )
    sole = None
    worst = {}
    for label, changes in (("off", {}), ("on", ON)):
        result = simulate(vary(scenario, changes))
        logs, sole = result.logs, result.balance.sole
        pulse = (logs["t"] >= 1.002 - 1e-9) & (logs["t"] < 1.010 - 1e-9)
        worst[label] = float(np.max(sole.h(logs["zmp_true"][pulse])))
        if label == "on":
            # The filter's own ZMP (the model's plus the measured
            # difference) on the sole at every step of the pulse.
            assert np.max(logs["max_h_applied"][pulse]) <= 1e-9
    assert worst["off"] > 0.02, worst  # a true CoP 2 cm and more off the sole
    assert worst["on"] < 0.005, worst


def test_ground_lateral_pulse_the_momentum_observer_keeps_the_foot_flat():
    # The thesis's 2.3 N·s lateral push (10 ms at the torso) on the ground,
    # qp mode, margin 0. The model alone: the contact CoP pinned on the +y
    # edge from the pulse's second step, the foot rolling (0.28° at the end
    # of the pulse, 0.78° 10 ms later). Measured minus predicted (1) cannot
    # see past the pinned CoP (the sensor saturates: the same run). The
    # momentum observer (2) sees the push itself: the CoP stays inside.
    scenario = load_scenario(
        "seven_dof_two_pushes", ["controller.mode=qp", "robot.contact=ground", "duration_s=0.52"]
    )
    scenario = vary(
        scenario,
        {"pushes": [PushConfig(time_s=0.5, impulse_Ns=[0.0, 2.3, 0.0], duration_s=0.01,
                               body="torso", p_BoBq_B=[0.0, 0.0, 0.15])]},
    )  # fmt: skip
    runs = {}
    for kind in (0, 1, 2):
        result = simulate(vary(scenario, {"controller.options": {"wrench_feedback": kind}}))
        foot = FootReading(result.logs["foot"].T)
        t = result.logs["t"]
        pulse = (t >= 0.502 - 1e-9) & (t < 0.511 - 1e-9)
        cop = np.column_stack([foot.cop_x, foot.cop_y])[pulse]
        runs[kind] = (
            float(np.max(result.balance.sole.h(cop))),
            float(np.max(np.asarray(foot.tilt_deg))),
        )
    (h_0, tilt_0), (h_1, tilt_1), (h_2, tilt_2) = runs[0], runs[1], runs[2]
    assert h_0 > -1e-4 and tilt_0 > 0.5, runs[0]  # on the edge, rolling
    assert h_1 > -1e-4 and tilt_1 > 0.5, runs[1]  # saturated: no better
    assert h_2 < -5e-4 and tilt_2 < 0.1, runs[2]  # inside, flat
