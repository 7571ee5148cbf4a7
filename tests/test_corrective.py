"""The three solution options against an independent KKT solve."""

import numpy as np
import pytest

from drake_ivc.systems.corrective import SingularConstraint

from .oracles import solve


def kkt(A, b, u0, s):
    """argmin ½‖S⁻¹(u − u0)‖² s.t. A u = b, from the KKT system."""
    n, m = A.shape[1], A.shape[0]
    H = np.diag(1.0 / s**2)
    K = np.block([[H, A.T], [A, np.zeros((m, m))]])
    return np.linalg.solve(K, np.concatenate([H @ u0, b]))[:n]


@pytest.mark.parametrize("rows", [1, 2])
@pytest.mark.parametrize("nv", [2, 7])
def test_options_satisfy_constraint_and_match_kkt(rng, rows, nv):
    for _ in range(20):
        A = rng.normal(size=(rows, nv))
        b = rng.normal(size=rows)
        u_nom = rng.normal(size=nv)
        w = rng.uniform(0.2, 15.0, nv)
        cases = {
            "least_norm": (np.zeros(nv), np.ones(nv)),
            "least_deviation": (u_nom, np.ones(nv)),
            "weighted": (u_nom, w),
        }
        for solution, (u0, s) in cases.items():
            u = solve(A, b, u_nom=u_nom, solution=solution, weights=w)
            np.testing.assert_allclose(A @ u, b, atol=1e-10)
            np.testing.assert_allclose(u, kkt(A, b, u0, s), atol=1e-9)


def test_weighted_matches_the_thesis_pseudo_inverse_formula(rng):
    A = rng.normal(size=(1, 2))
    b = rng.normal(size=1)
    u_nom = rng.normal(size=2)
    W = np.diag([1.0, 4.0])
    pinv = np.linalg.pinv(A @ W)
    expected = W @ pinv @ b + (np.eye(2) - W @ pinv @ A) @ u_nom
    np.testing.assert_allclose(
        solve(A, b, u_nom=u_nom, solution="weighted", weights=[1.0, 4.0]), expected, atol=1e-12
    )


def test_weight_scaling(rng):
    A = rng.normal(size=(1, 2))
    b = rng.normal(size=1)
    u_nom = rng.normal(size=2)
    dev = solve(A, b, u_nom=u_nom, solution="least_deviation")
    # W = c I is option 2 for any c.
    for c in (0.1, 1.0, 37.0):
        np.testing.assert_allclose(
            solve(A, b, u_nom=u_nom, solution="weighted", weights=[c, c]), dev, atol=1e-12
        )
    # One row: u − u_nom = W² Aᵀ λ, so δ2/δ1 = (w2² A2)/(w1² A1): raising w22
    # against w11 moves the correction to joint 2.
    for w2 in (2.0, 10.0):
        u = solve(A, b, u_nom=u_nom, solution="weighted", weights=[1.0, w2])
        delta = u - u_nom
        assert delta[1] / delta[0] == pytest.approx(w2**2 * A[0, 1] / A[0, 0], rel=1e-9)
    small = solve(A, b, u_nom=u_nom, solution="weighted", weights=[1.0, 2.0]) - u_nom
    large = solve(A, b, u_nom=u_nom, solution="weighted", weights=[1.0, 10.0]) - u_nom
    assert abs(large[1]) / abs(large[0]) > abs(small[1]) / abs(small[0])


def test_singular_constraint_is_detected():
    with pytest.raises(SingularConstraint):
        solve(np.zeros((1, 2)), np.ones(1), u_nom=np.zeros(2), solution="least_norm")
    with pytest.raises(SingularConstraint):
        A = np.array([[1.0, 2.0], [2.0, 4.0]])
        solve(A, np.ones(2), u_nom=np.zeros(2), solution="weighted", weights=[1.0, 1.0])
