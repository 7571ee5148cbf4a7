"""The recover mode (drake_ivc/modes/recover.py, docs/method.md §15): a
receding-horizon plan above the QP filter. It leaves a dance that nothing
threatens alone, applies each plan at its own time, falls back to the
filter when a solve fails, and brings back to rest a 2-DOF start that
Algorithm 2 does not."""

import math

import numpy as np
import pytest

from drake_ivc import modes
from drake_ivc.limit.jobs import _controller_run
from drake_ivc.modes.recover import (
    STATUS,
    Plan,
    RecoverOptions,
    integrator_maps,
    knot_spacing,
    select_knot,
    sine_extrapolation,
)
from drake_ivc.scenario import load_scenario, vary
from drake_ivc.simulation import ZMP_EXIT_TOLERANCE_M, simulate

P = RecoverOptions().period_s
# A 2-DOF start inside what the physics allows that Algorithm 2 does not
# bring to rest (it falls, foot_unloaded): the lower joint turning at 30°/s.
START = np.radians([0.0, 0.0, 30.0, 0.0])


def _status(logs, name):
    return logs["recover_status"][:, STATUS[name]]


def _two_dof(**changes):
    base = {"controller.mode": "recover", "initial_q_deg": [0.0, 0.0],
            "initial_qdot_deg_s": [30.0, 0.0], "duration_s": 1.5}  # fmt: skip
    return vary(load_scenario("two_dof_upright"), {**base, **changes})


@pytest.fixture(scope="module")
def two_dof_run():
    return simulate(_two_dof())


def test_the_mode_is_registered_with_its_options():
    mode = modes.get("recover")
    assert mode.filter == "qp" and mode.options is RecoverOptions
    assert "recover" in modes.names()


def test_the_dance_is_left_alone_and_its_zmp_stays_inside():
    scenario = load_scenario("seven_dof_dance", ["controller.mode=recover", "duration_s=2.5"])
    result = simulate(scenario)
    logs = result.logs
    changed = np.any(logs["u"] != logs["u_nom"], axis=1)
    assert changed.mean() <= 0.01, changed.mean()
    assert np.all(logs["max_h_applied"] <= ZMP_EXIT_TOLERANCE_M)
    assert result.summary["outcome"] == "balanced"
    # Negative control: told to plan whenever the ZMP comes within 10 cm of
    # an edge (always, here), the mode does change u.
    eager = simulate(
        vary(scenario, {"duration_s": 0.3, "controller.options": {"engage_margin_m": 0.1,
                                                                  "release_margin_m": 0.1}})
    ).logs  # fmt: skip
    assert np.any(eager["u"] != eager["u_nom"], axis=1).mean() > 0.5


def test_select_knot_at_the_period_boundaries():
    nv, N = 2, 3
    U = np.arange(N * nv, dtype=float).reshape(N, nv)
    X = np.zeros((N + 1, 2 * nv))
    active = Plan(True, 0.10, 0.08, False, U, X)
    pending = Plan(True, 0.12, 0.10, False, U + 100, X)
    # Before the pending plan's start: the active one, its first knot.
    assert select_knot(0.10, active, pending, 0.02) == (active, 0)
    assert select_knot(0.119, active, pending, 0.02) == (active, 0)
    # At the tick itself (read before the update promotes it): the pending one.
    assert select_knot(0.12, active, pending, 0.02) == (pending, 0)
    # A plan covers one period only: none beyond, and none before the first.
    assert select_knot(0.14, pending, Plan(False, math.nan, math.nan, False, U, X), 0.02) == (
        None, -1,
    )  # fmt: skip
    assert select_knot(0.09, active, pending, 0.02) == (None, -1)


def test_the_double_integrator_and_the_reference_extrapolation_are_exact():
    # Lq, Lv against a fine integration of held accelerations.
    N, step = 4, 0.02
    Lq, Lv = integrator_maps(N, step)
    u = np.array([1.0, -2.0, 0.5, 3.0])
    q, v = 0.0, 0.0
    for j in range(N):
        q, v = q + step * v + 0.5 * step * step * u[j], v + step * u[j]
        assert Lq[j + 1] @ u == pytest.approx(q) and Lv[j + 1] @ u == pytest.approx(v)
    # A sine reference A sin(ωt) + c extrapolated from its values at t.
    A, w, c, t = np.array([0.3, 0.0]), np.array([2 * np.pi, 0.0]), np.array([0.1, -0.2]), 0.37
    tau = np.array([0.0, 0.05, 0.4])
    q_t, v_t, a_t = sine_extrapolation(
        A * np.sin(w * t) + c, A * w * np.cos(w * t), -A * w * w * np.sin(w * t), w, tau
    )
    T = t + tau[:, None]
    np.testing.assert_allclose(q_t, A * np.sin(w * T) + c, atol=1e-12)
    np.testing.assert_allclose(v_t, A * w * np.cos(w * T), atol=1e-12)
    np.testing.assert_allclose(a_t, -A * w * w * np.sin(w * T), atol=1e-12)


def test_growing_knots_cover_the_horizon_and_their_integrator_is_exact():
    h = knot_spacing(0.02, 1.0, 20)
    assert len(h) == 20 and h[0] == pytest.approx(0.02) and h.sum() == pytest.approx(1.0)
    assert np.all(np.diff(h) > 0)
    # As many knots as periods (or more): all one period long.
    np.testing.assert_allclose(knot_spacing(0.02, 1.0, 50), np.full(50, 0.02))
    Lq, Lv = integrator_maps(len(h), 0.02, h)
    u = np.sin(np.arange(len(h)))
    q, v = 0.3, -0.2
    t = np.concatenate([[0.0], np.cumsum(h)])
    for j in range(len(h)):
        q, v = q + h[j] * v + 0.5 * h[j] ** 2 * u[j], v + h[j] * u[j]
        assert 0.3 - 0.2 * t[j + 1] + Lq[j + 1] @ u == pytest.approx(q)
        assert -0.2 + Lv[j + 1] @ u == pytest.approx(v)


def test_the_rows_and_their_state_derivatives_match_the_zmp_model():
    from drake_ivc.diagram import build_diagram
    from drake_ivc.systems.zmp import ZmpAffineMap

    scenario = load_scenario("seven_dof_dance", ["controller.mode=recover"])
    planner = build_diagram(scenario).diagram.GetSubsystemByName("recovery_planner")
    model, zmp_model = planner._row_model, planner._zmp_model
    x = np.radians([5, 20, -20, 0, 20, -90, -90, 50, -100, 80, 30, 20, 200, -100])
    u = np.linspace(-3.0, 3.0, 7)
    zmp_map = ZmpAffineMap.from_vector(zmp_model.calc_vector(x), 7)
    y = model.value(x, u)
    np.testing.assert_allclose(y[:3], zmp_map.ND_u @ u + zmp_map.ND_0, atol=1e-9)
    M, n = zmp_model.calc_dynamics(x)
    np.testing.assert_allclose(y[3:], M @ u + n, atol=1e-9)
    g, G_x, G_u, keep = model.rows(x, u)
    assert keep.all()
    # The state derivative against central differences (forward ones inside).
    e = 1e-5
    numeric = np.column_stack([
        (model.rows(x + e * d, u)[0] - model.rows(x - e * d, u)[0]) / (2 * e) for d in np.eye(14)
    ])  # fmt: skip
    np.testing.assert_allclose(G_x, numeric, atol=1e-5 * np.abs(G_x).max())
    # Affine in u: the u derivative is exact.
    np.testing.assert_allclose(model.rows(x, u + 1.0)[0], g + G_u.sum(axis=1), atol=1e-9)
    # Negative control: the state's effect is not small at these speeds.
    assert np.abs(G_x).max() > 0.1


def test_each_plan_applies_one_period_after_its_tick(two_dof_run):
    logs = two_dof_run.logs
    t = logs["t"]
    planned = _status(logs, "planned") == 1
    assert planned.sum() >= 10 * round(P / 0.001)
    tick = _status(logs, "plan_tick_s")[planned]
    knot = _status(logs, "knot_start_s")[planned]
    # The step at t applies the plan solved at the tick one period before
    # the period holding t, from its own first knot: no off-by-one period.
    period_start = P * np.floor(t[planned] / P + 1e-9)
    np.testing.assert_allclose(knot, period_start, atol=1e-9)
    np.testing.assert_allclose(tick, period_start - P, atol=1e-9)
    # Planned steps come in whole periods, from a period's first step.
    first = np.flatnonzero(np.diff(planned.astype(int), prepend=0) == 1)
    np.testing.assert_allclose(t[first] / P, np.round(t[first] / P), atol=1e-6)


def test_a_failed_solve_falls_back_to_the_filter_and_is_counted(two_dof_run):
    scenario = _two_dof(**{"controller.options": {"max_iterations": 1}})
    result = simulate(scenario)
    logs = result.logs
    fallback = _status(logs, "fallback") == 1
    assert _status(logs, "planned").sum() == 0
    # Every step a plan would have covered ran on the filter alone.
    assert fallback.sum() >= 10 * round(P / 0.001)
    assert result.details["mpc_fallback_steps"] == fallback.sum()
    assert np.all(logs["max_h_applied"] <= ZMP_EXIT_TOLERANCE_M)
    # With every solve failed the mode is the QP filter on u_nom, exactly.
    qp = simulate(vary(scenario, {"controller.mode": "qp", "controller.options": {}})).logs
    np.testing.assert_array_equal(logs["u"], qp["u"])
    # Negative control: the solves that succeed are counted as none.
    assert two_dof_run.details["mpc_fallback_steps"] == 0
    assert two_dof_run.details["mpc_planned_steps"] > 0


def test_the_two_dof_comes_to_rest_where_algorithm_2_does_not():
    scenario = load_scenario("two_dof_upright")
    invariance, _ = _controller_run(scenario, START, "invariance")
    recover, logs = _controller_run(scenario, START, "recover")
    assert not invariance
    assert recover
    assert np.all(logs["max_h_applied"] <= ZMP_EXIT_TOLERANCE_M)


def test_a_reused_diagram_never_keeps_the_planners_gains_or_reference():
    from drake_ivc.diagram import structure_key

    base = load_scenario("seven_dof_dance")
    recover = vary(base, {"controller.mode": "recover"})
    for change in ({"controller.kp": 50.0}, {"reference.frequency_hz": [0.25] * 7}):
        # Under recover the planner predicts with them: another diagram.
        assert structure_key(vary(recover, change)) != structure_key(recover), change
        # Other modes set them per run: the same diagram.
        assert structure_key(vary(base, change)) == structure_key(base), change


def test_on_the_ground_the_wrench_feedback_keeps_the_foot_flat_through_a_lateral_push():
    # 1.5 N·s along +y in 10 ms at the torso, the 7-DOF dancing on the ground
    # (docs/method.md §15.1): with the model alone the pulse pins the contact
    # CoP on the +y edge and the foot tilts beyond 1° before the plan can
    # act; with the momentum observer the filter complies during the pulse
    # and the foot stays flat, and the plan brings the robot through.
    from drake_ivc.scenario import PushConfig
    from drake_ivc.systems.foot_sensor import FootReading

    scenario = vary(
        load_scenario("seven_dof_two_pushes"),
        {
            "controller.mode": "recover", "robot.contact": "ground",
            "controller.margin_m": 0.005, "duration_s": 1.4,
            "pushes": [PushConfig(time_s=1.0, impulse_Ns=[0.0, 1.5, 0.0], duration_s=0.01,
                                  body="torso", p_BoBq_B=[0.0, 0.0, 0.15])],
        },
    )  # fmt: skip
    tilt = {}
    for kind in (0, 2):
        options = {"wrench_feedback": kind, "margin_m": 0.008, "period_s": 0.01}
        result = simulate(vary(scenario, {"controller.options": options}))
        assert result.summary["outcome"] == "balanced", (kind, result.summary)
        tilt[kind] = float(np.max(FootReading(result.logs["foot"].T).tilt_deg))
    assert tilt[0] > 1.0, tilt
    assert tilt[2] < 0.1, tilt
