"""The momentum budget, the outer certificate for any welded model
(docs/method.md §13, "Certified out: any model"): its inequality checked
against Drake's simulated dynamics, its numbers by hand on the LIP test
model, its re-verification, and no state a controller brings to rest
certified out."""

import math
from pathlib import Path

import numpy as np
import pytest

from drake_ivc.experiments import robot_registry
from drake_ivc.limit import jobs
from drake_ivc.limit.kernel import _outer_push, certified_out, outer_bound
from drake_ivc.limit.outer import MomentumBound, momentum_model
from drake_ivc.limit.verify import MomentumVerifier
from drake_ivc.scenario import load_scenario, vary
from drake_ivc.simulation import simulate

SDF = Path(__file__).resolve().parents[1] / "sdf" / "two_dof_pendulum.sdf"
G = 9.80665
M, H_ANKLE, L = 5.0, 0.025, 0.4  # the pendulum's mass, its pivot's height, its length
HALF = 0.01  # the LIP test model's sole: a 2 cm square


@pytest.fixture(scope="module")
def lip_scenario(tmp_path_factory):
    """tests/test_outer.py's LIP model: the 2-DOF pendulum, its foot
    massless, on a 2 cm square sole, pushed at the mass at 0.05 s."""
    folder = tmp_path_factory.mktemp("lip")
    text = SDF.read_text().replace("<mass>1.0</mass>", "<mass>0.0</mass>", 1)
    (folder / "lip.sdf").write_text(text)
    variant, _ = robot_registry.having("limit_push")["two_dof"]
    square = [[-HALF, -HALF], [HALF, -HALF], [HALF, HALF], [-HALF, HALF]]
    return variant.build(
        {
            "name": "lip",
            "robot.model_file": str(folder / "lip.sdf"),
            "robot.sole_polygon": square,
            "limit.horizon_s": 4.0,
        }
    )


def _slack(bound, logs):
    """Per logged step and line: K(t) − K(0) − W ∫₀ᵗ h dt, which the
    argument says is ∫ D (d − n·p) dt ≥ 0 (trapezoid in t)."""
    q, v, t = logs["q"], logs["qdot"], logs["t"]
    K = np.array([bound.momenta(q[k], v[k]) for k in range(len(t))])
    zmp = bound._zmp
    h = np.array(
        [bound._n @ zmp.calc_com(np.concatenate([q[k], v[k]]))[1][:2] - bound._d
         for k in range(len(t))]
    )  # fmt: skip
    W = bound.model.mass_kg * bound.model.g
    integral = np.concatenate(
        [np.zeros((1, h.shape[1])), np.cumsum(0.5 * (h[1:] + h[:-1]) * np.diff(t)[:, None], 0)]
    )
    return K - K[0] - W * integral, W * integral


@pytest.mark.parametrize("name", ["seven_dof_two_pushes", "g1_push_lateral"])
def test_the_inequality_holds_along_a_simulated_run(name):
    """K̇ ≥ W h(c̄) about every sole line, checked on Drake's own dynamics:
    the dance for 0.5 s under invariance control, no push, its ZMP on the
    sole (the run says so). The slack ∫ D (d − n·p) never goes negative,
    and it is not vacuous: W ∫ h moves by several N·m·s (a sign error in
    K or h would show as a negative slack of that size)."""
    scenario = load_scenario(name)
    result = simulate(vary(scenario, {"duration_s": 0.5, "pushes": []}))
    assert result.summary["outcome"] == "balanced" and not result.summary["zmp_left_sole"]
    (bound, _), _ = outer_bound(scenario)
    slack, gravity_part = _slack(bound, result.logs)
    assert np.min(slack) > -1e-3
    assert np.max(np.abs(gravity_part)) > 2.0


def test_the_budget_by_hand_on_the_lip_model(lip_scenario):
    """The LIP model pushed sideways at the mass: about the sole's +y edge
    (n = ŷ, d = 1 cm) K0 = z ι (the mass at z = 0.425 m over the ground,
    nothing moving before the push). Every posture keeps the mass within L
    of the pivot, so the CoM is at most d + L inside the edge; at rest the
    two joints move the mass at most 0.5°/s × L each. Out exactly above
    ι* = (K_tol + W T (d + L)) / (z (1 − 10⁻³)), the certificate's margin."""
    model, why = momentum_model(lip_scenario)
    assert model is not None, why
    bound = MomentumBound(model, lip_scenario)
    verifier = MomentumVerifier(lip_scenario, bound.lines)
    z = H_ANKLE + L
    T = lip_scenario.limit.horizon_s
    W = M * G
    d_max = HALF + L
    far = math.hypot(HALF, H_ANKLE) + L  # the mass from the edge's nearest point, at most
    k_tol = math.radians(lip_scenario.limit.rest_tolerance_deg_s) * 2 * M * L * far
    budget = k_tol + W * T * d_max
    edge = int(np.argmin(np.linalg.norm(bound.lines[:, :2] - [0.0, 1.0], axis=1)))
    assert bound.lines[edge, 2] == pytest.approx(HALF)
    assert bound.d_max[edge] == pytest.approx(d_max, rel=1e-9)
    assert bound.k_tol[edge] == pytest.approx(k_tol, rel=1e-9)
    assert bound.budget[edge] == pytest.approx(budget, rel=1e-9)
    threshold = budget / (z * (1 - 1e-3))
    assert threshold > 40 * M * math.sqrt(G / z) * HALF  # far beyond the LIP bound

    def certificate_at(iota):
        x, fell = jobs.post_push_state(lip_scenario, push=0, angle_deg=90.0, impulse_Ns=iota)
        assert not fell
        return bound.certificate(x[:2], x[2:])

    assert certificate_at(0.99 * threshold) is None
    found = certificate_at(1.01 * threshold)
    assert found is not None and found["kind"] == "momentum"
    assert found["line"] == edge
    assert found["K0"] == pytest.approx(z * 1.01 * threshold, rel=1e-6)
    assert found["bound"] == pytest.approx(budget, rel=1e-9)
    assert verifier.verify(found) == (True, "")
    # Tampered with, rejected: a smaller momentum than the state has, or a
    # state whose momentum is within the budget.
    assert not verifier.verify({**found, "K0": 0.5 * found["K0"]})[0]
    slow = {**found, "v": [0.5 * a for a in found["v"]], "K0": 0.5 * found["K0"]}
    ok, reason = verifier.verify(slow)
    assert not ok and "budget" in reason


def test_the_push_bound_lies_above_the_braking_one(lip_scenario):
    """On the LIP model both arguments apply: the momentum budget's smallest
    out impulse lies above the tight braking bound's (which lies above every
    certified in push: tests/test_outer.py), as a sound but looser bound
    must."""
    thetas = np.radians([0.0, 90.0])
    hi = {0: 0.5, 1: 0.5}
    braking = _outer_push(lip_scenario, 0, thetas, hi, outer_bound(lip_scenario)[0])
    model, _ = momentum_model(lip_scenario)
    bound = MomentumBound(model, lip_scenario)
    momentum = _outer_push(
        lip_scenario, 0, thetas, hi, (bound, MomentumVerifier(lip_scenario, bound.lines))
    )
    for (J_brake, _), (J_momentum, certificate) in zip(braking, momentum, strict=True):
        assert J_brake is not None and J_momentum is not None
        assert J_momentum > J_brake
        assert certificate["kind"] == "momentum"


def test_no_state_of_a_run_that_comes_to_rest_is_out():
    """The 7-DOF's lateral push at 1.5 N·s: capture control brings it to
    rest (by the kernel's criterion), so the post-push state and every state
    along that run, down to rest, are recoverable; none may be certified
    out."""
    variant, push = robot_registry.get("seven_dof").limit_push
    scenario = variant.build()
    (bound, verifier), _ = outer_bound(scenario)
    x, fell = jobs.post_push_state(scenario, push=push, angle_deg=90.0, impulse_Ns=1.5)
    assert not fell
    ok, logs = jobs._controller_run(scenario, x, "capture")
    assert ok
    n = len(x) // 2
    states = [x, *(np.concatenate([q, v]) for q, v in zip(logs["q"][::100], logs["qdot"][::100],
                                                         strict=True))]  # fmt: skip
    for state in states:
        assert certified_out(bound, verifier, state[:n], state[n:]) == (None, "")
    # And the push's own momentum is far inside the budget.
    assert np.max(bound.momenta(x[:n], x[n:]) / bound.budget) < 0.1


def test_the_post_push_state_is_shared_and_the_same(lip_scenario, monkeypatch):
    """A push table's jobs share the run up to the push (per worker): the
    second call simulates nothing, and both equal the state computed here
    by hand, the mass at rest upright plus ι/m along the push."""
    from drake_ivc import simulation

    first, fell = jobs.post_push_state(lip_scenario, push=0, angle_deg=90.0, impulse_Ns=0.3)
    assert not fell

    def no_run(*args, **kwargs):
        raise AssertionError("simulated again")

    monkeypatch.setattr(simulation, "simulate", no_run)
    again, _ = jobs.post_push_state(lip_scenario, push=0, angle_deg=90.0, impulse_Ns=0.3)
    other, _ = jobs.post_push_state(lip_scenario, push=0, angle_deg=0.0, impulse_Ns=0.6)
    assert np.array_equal(first, again)
    # By hand: at rest upright, the mass at L above the pivot; ι = 0.3 N·s
    # along +y gives ẏ = ι/m, i.e. −q̇1 L = ι/m (y = −L sin q1 cos q2);
    # 0.6 N·s along +x gives q̇2 L = ι/m.
    assert np.allclose(first[:2], 0.0, atol=1e-9) and np.allclose(other[:2], 0.0, atol=1e-9)
    assert first[2:] == pytest.approx([-0.3 / (M * L), 0.0], abs=1e-9)
    assert other[2:] == pytest.approx([0.0, 0.6 / (M * L)], abs=1e-9)
