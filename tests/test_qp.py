"""The QP filter's exact solver against brute force and Drake's solvers."""

import itertools

import numpy as np
import pytest
from pydrake.solvers import MathematicalProgram, Solve

from drake_ivc.systems.qp import least_distance, qp_filter, zmp_constraints
from drake_ivc.systems.switch import MODE_LINE
from drake_ivc.systems.zmp import ZmpAffineMap

from .decisions import algorithm_2


def brute_force(G, g):
    """Every active set of up to n constraints; keep the KKT point."""
    n = G.shape[1]
    best = None
    for k in range(0, n + 1):
        for S in itertools.combinations(range(len(g)), k):
            S = list(S)
            if S:
                N = G[S]
                if np.linalg.matrix_rank(N) < k:
                    continue
                lam = np.linalg.solve(N @ N.T, -g[S])  # y = −Nᵀλ, N y = g_S
                y = -N.T @ lam
                if np.any(lam < -1e-9):
                    continue
            else:
                y = np.zeros(n)
            if np.all(G @ y <= g + 1e-9) and (best is None or y @ y < best @ best - 1e-12):
                best = y
    return best


@pytest.mark.parametrize("n, m", [(2, 5), (3, 8), (7, 16)])
def test_least_distance_matches_brute_force(rng, n, m):
    for _ in range(30):
        G = rng.normal(size=(m, n))
        g = rng.normal(size=m) + 0.3  # mostly feasible problems
        r = least_distance(G, g)
        expected = brute_force(G, g) if n <= 3 else None
        if expected is None and n <= 3:
            assert not r.feasible
            continue
        if not r.feasible:
            continue
        assert np.all(G @ r.y <= g + 1e-9)
        assert np.all(r.multipliers >= -1e-12)
        # KKT: y + Gᵀ_active λ = 0.
        np.testing.assert_allclose(r.y + G[r.active].T @ r.multipliers, 0.0, atol=1e-9)
        if expected is not None:
            np.testing.assert_allclose(r.y, expected, atol=1e-8)


def random_map(rng, nv):
    """A ZMP map like the robots': D ≈ m g plus a u-dependent part."""
    return ZmpAffineMap(
        N_u=rng.normal(size=(2, nv)),
        N_0=rng.normal(size=2) * 3.0,
        D_u=rng.normal(size=nv) * 0.5,
        D_0=60.0,
    )


def test_qp_agrees_with_drakes_mathematical_program(rng, sole):
    for _ in range(20):
        zmp_map = random_map(rng, 3)
        u_nom = rng.normal(size=3) * 10
        w = rng.uniform(0.5, 5.0, 3)
        u, _, feasible = qp_filter(zmp_map, sole, u_nom=u_nom, weights=w, margin_m=0.002)
        A, b = zmp_constraints(zmp_map, sole, margin_m=0.002, min_normal_force_N=1.0)
        prog = MathematicalProgram()
        x = prog.NewContinuousVariables(3)
        prog.AddQuadraticCost(2 * np.diag(1 / w**2), -2 * u_nom / w**2, x)
        prog.AddLinearConstraint(A, np.full(len(b), -np.inf), b, x)
        result = Solve(prog)
        assert result.is_success() == feasible
        if feasible:
            np.testing.assert_allclose(u, result.GetSolution(x), atol=1e-5)
            assert np.max(sole.h(zmp_map.zmp(u))) <= -0.002 + 1e-9


def test_qp_equals_algorithm_2_when_one_edge_is_active(rng, sole):
    agreed = 0
    for _ in range(200):
        zmp_map = random_map(rng, 2)
        u_nom = rng.normal(size=2) * 10
        d = algorithm_2(zmp_map, sole, u_nom, weights=[1.0, 2.0])
        u, edges, feasible = qp_filter(zmp_map, sole, u_nom=u_nom, weights=[1.0, 2.0])
        if d.mode == MODE_LINE and feasible and len(edges) == 1 and edges[0] == d.active_edges[0]:
            np.testing.assert_allclose(u, d.u, atol=1e-9)
            agreed += 1
    assert agreed > 10


def test_margin_is_respected_in_closed_loop():
    from drake_ivc.scenario import load_scenario
    from drake_ivc.simulation import simulate

    margin = 0.005
    result = simulate(
        load_scenario("two_dof_sine", ["controller.mode=qp", f"controller.margin_m={margin}"])
    )
    logs = result.logs
    assert not logs["qp_infeasible"].any()
    assert logs["max_h_applied"].max() <= -margin + 1e-9
    # Negative control: the nominal ZMP does come closer than the margin.
    assert logs["max_h_nominal"].max() > -margin + 1e-3
    assert result.summary["outcome"] == "balanced"


def test_qp_smooths_the_corner_where_algorithm_2_jumps():
    from drake_ivc.scenario import load_scenario
    from drake_ivc.simulation import simulate

    start = "initial_q_deg=[5.0, -8.0]"
    alg2 = simulate(load_scenario("two_dof_upright", [start])).summary
    qp = simulate(load_scenario("two_dof_upright", [start, "controller.mode=qp"])).summary
    assert qp["max_zmp_violation_m"] <= 1e-9
    assert qp["max_torque_jump_Nm"] < 0.2 * alg2["max_torque_jump_Nm"]


def test_qp_with_torque_rows_agrees_with_mathematical_program_and_keeps_the_limits(rng, sole):
    """|M u + n| ≤ τ_max added to the ZMP rows: the same optimum as Drake's
    MathematicalProgram, and never a torque beyond a limit when feasible."""
    from drake_ivc.systems.qp import torque_constraints

    checked = 0
    for _ in range(40):
        zmp_map = random_map(rng, 3)
        u_nom = rng.normal(size=3) * 10
        w = rng.uniform(0.5, 5.0, 3)
        L = rng.normal(size=(3, 3))
        M = L @ L.T + 0.5 * np.eye(3)
        n = rng.normal(size=3) * 2
        tau_max = np.array([rng.uniform(1.0, 8.0), np.inf, rng.uniform(1.0, 8.0)])
        torque = (M, n, tau_max)
        u, _, feasible = qp_filter(zmp_map, sole, u_nom=u_nom, weights=w, torque=torque)
        A, b = zmp_constraints(zmp_map, sole, margin_m=0.0, min_normal_force_N=1.0)
        A_t, b_t = torque_constraints(*torque)
        prog = MathematicalProgram()
        x = prog.NewContinuousVariables(3)
        prog.AddQuadraticCost(2 * np.diag(1 / w**2), -2 * u_nom / w**2, x)
        prog.AddLinearConstraint(np.vstack([A, A_t]), np.full(len(b) + len(b_t), -np.inf),
                                 np.concatenate([b, b_t]), x)  # fmt: skip
        result = Solve(prog)
        assert result.is_success() == feasible
        if feasible:
            checked += 1
            np.testing.assert_allclose(u, result.GetSolution(x), atol=1e-5)
            assert np.all(
                np.abs(M @ u + n) <= np.where(np.isfinite(tau_max), tau_max, np.inf) + 1e-9
            )
            assert np.max(sole.h(zmp_map.zmp(u))) <= 1e-9
    assert checked >= 10


def test_qp_mode_keeps_the_torque_within_the_limits_in_closed_loop():
    """Invariance control cannot see a q1 limit and gets cut; the QP with the
    torque rows commands within it (negative control: the same limit)."""
    from drake_ivc.scenario import load_scenario
    from drake_ivc.simulation import simulate

    base = ["initial_q_deg=[8, 8]", "duration_s=1.0"]
    free = simulate(load_scenario("two_dof_upright", base))
    limit = 0.6 * float(np.abs(free.logs["tau"][:, 0]).max())
    sets = [*base, f"robot.torque_limits_Nm={{q1: {limit}}}"]
    invariance = simulate(load_scenario("two_dof_upright", sets))
    qp = simulate(load_scenario("two_dof_upright", [*sets, "controller.mode=qp"]))
    assert invariance.summary["torque_limited_steps"] > 0
    # At every control step's state the QP's command is within the limit
    # (torque_limited_steps recomputes M u + n there), except where the QP
    # had to give the torque rows up (flagged infeasible).
    infeasible = int(np.count_nonzero(qp.logs["qp_infeasible"]))
    assert qp.summary["torque_limited_steps"] <= infeasible
    assert qp.summary["torque_limited_steps"] < invariance.summary["torque_limited_steps"] / 10
