"""Properties over random inputs (hypothesis, derandomized for CI)."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from pydrake.multibody.plant import MultibodyPlant

from drake_ivc.robots.loading import parse_robot
from drake_ivc.robots.sole import SolePolygon
from drake_ivc.robots.zmp_model import ZmpModel
from drake_ivc.scenario import THESIS_SOLE_POLYGON
from drake_ivc.systems.corrective import SingularConstraint
from drake_ivc.systems.qp import qp_filter
from drake_ivc.systems.switch import MODE_LINE, MODE_NOMINAL, decide

from .decisions import algorithm_2, switch_config
from .oracles import line_constraint, point_constraint, solve

SETTINGS = settings(max_examples=150, deadline=None, derandomize=True)
SOLE = SolePolygon(vertices=THESIS_SOLE_POLYGON, p_WAnkle_xy=[0.0, 0.0])
MODELS = {
    "two_dof": "package://drake_ivc/two_dof_pendulum.sdf",
    "seven_dof": "package://drake_ivc/seven_dof_humanoid.sdf",
}
_zmp_models = {}


def zmp_model(robot):
    if robot not in _zmp_models:
        plant = MultibodyPlant(0.0)
        parse_robot(plant, model_file=MODELS[robot], stance_foot_body="foot")
        plant.mutable_gravity_field().set_gravity_vector([0, 0, -9.80665])
        plant.Finalize()
        _zmp_models[robot] = (
            ZmpModel(plant=plant, stance_foot_body="foot"),
            plant.num_velocities(),
        )
    return _zmp_models[robot]


def vectors(n, bound):
    return st.lists(st.floats(-bound, bound), min_size=n, max_size=n).map(np.array)


@st.composite
def robot_case(draw):
    robot = draw(st.sampled_from(sorted(MODELS)))
    model, nv = zmp_model(robot)
    q = draw(vectors(nv, 1.0))
    v = draw(vectors(nv, 2.0))
    u_nom = draw(vectors(nv, 40.0))
    weights = draw(st.lists(st.floats(0.2, 15.0), min_size=nv, max_size=nv).map(np.array))
    return model.calc(np.concatenate([q, v])), u_nom, weights


def on_case(case, solution="weighted"):
    """Algorithm 2 on a random robot case, starting from u_cur = u_nom."""
    zmp_map, u_nom, weights = case
    return algorithm_2(zmp_map, SOLE, u_nom, solution=solution, weights=weights)


@SETTINGS
@given(robot_case())
def test_algorithm_2_success_means_the_zmp_is_on_the_sole(case):
    zmp_map = case[0]
    d = on_case(case)
    if not (d.unloaded or d.singular):
        assert d.max_h <= 1e-9
        assert np.max(SOLE.h(zmp_map.zmp(d.u))) <= 1e-9


@SETTINGS
@given(robot_case(), st.sampled_from(["least_norm", "least_deviation", "weighted"]))
def test_decide_equals_the_thesis_constraint_solved_directly(case, solution):
    # decide() updates the edge distances by rank-1/rank-2 formulas; here the
    # same command comes from A u = b (docs/method.md §4) and the oracle solve().
    zmp_map, u_nom, weights = case
    d = on_case(case, solution)
    assume(d.mode != MODE_NOMINAL and not d.singular)
    if d.mode == MODE_LINE:
        edge = d.active_edges[0]
        A, b = line_constraint(zmp_map, SOLE.normals[edge], SOLE.offsets[edge])
    else:
        A, b = point_constraint(zmp_map, SOLE.vertices[d.corner_vertex])
    expected = solve(A, b, u_nom=u_nom, solution=solution, weights=weights)
    scale = 1.0 + np.abs(expected).max()
    np.testing.assert_allclose(d.u, expected, rtol=0, atol=1e-9 * scale)
    if not d.unloaded:
        np.testing.assert_allclose(d.p_WZmp, zmp_map.zmp(d.u), rtol=0, atol=1e-12)
        assert d.max_h == pytest.approx(np.max(SOLE.h(zmp_map.zmp(d.u))), abs=1e-12)


@SETTINGS
@given(robot_case(), st.floats(0.0, 0.02))
def test_qp_success_means_every_edge_with_margin(case, margin):
    zmp_map, u_nom, weights = case
    u, edges, feasible = qp_filter(zmp_map, SOLE, u_nom=u_nom, weights=weights, margin_m=margin)
    if feasible:
        assert zmp_map.denominator(u) >= 1.0 - 1e-9
        assert np.max(SOLE.h(zmp_map.zmp(u))) <= -margin + 1e-9


@SETTINGS
@given(st.sampled_from(sorted(MODELS)), st.data(), st.floats(0.0, 0.02), st.floats(0.0, 8.0))
def test_capture_never_puts_the_zmp_off_the_sole(robot, data, margin, rate):
    """The capture mode's barrier rows are soft: whatever they ask, the ZMP
    rows (with margin) and the load bound hold where the QP is feasible."""
    model, nv = zmp_model(robot)
    x = np.concatenate([data.draw(vectors(nv, 1.0)), data.draw(vectors(nv, 2.0))])
    u_nom = data.draw(vectors(nv, 40.0))
    weights = data.draw(st.lists(st.floats(0.2, 15.0), min_size=nv, max_size=nv).map(np.array))
    zmp_map = model.calc(x)
    mass, p_WCcm, v_WCcm = model.calc_com(x)
    W_u, w_0 = model.calc_wrench(x)
    d = decide(
        zmp_map=zmp_map, sole=SOLE, u_nom=u_nom, u_cur=u_nom,
        config=switch_config("capture", weights=weights, margin_m=margin, capture_rate=rate),
        capture=dict(mass=mass, p_WCcm=p_WCcm, v_WCcm=v_WCcm, W_u=W_u, w_0=w_0,
                     gravity=model.gravity),
    )  # fmt: skip
    if not d.infeasible:
        assert zmp_map.denominator(d.u) >= 1.0 - 1e-9
        assert np.max(SOLE.h(zmp_map.zmp(d.u))) <= -margin + 1e-9
        assert d.max_h <= -margin + 1e-9
    assert (d.mode == MODE_NOMINAL) == np.array_equal(d.u, u_nom)


@st.composite
def convex_polygon(draw):
    k = draw(st.integers(3, 12))
    gaps = np.array(draw(st.lists(st.floats(0.2, 1.0), min_size=k, max_size=k)))
    # Every angular gap under 0.45 of the turn: the origin (the ankle) is inside.
    assume(gaps.max() < 0.45 * gaps.sum())
    angles = np.cumsum(gaps / gaps.sum() * 2 * math.pi)
    points = np.column_stack([np.cos(angles), np.sin(angles)])
    # An affine map keeps the points in strictly convex position.
    A = np.array(
        [
            [draw(st.floats(0.05, 0.2)), draw(st.floats(-0.05, 0.05))],
            [0.0, draw(st.floats(0.03, 0.1))],
        ]
    )
    return points @ A.T


@SETTINGS
@given(convex_polygon(), st.floats(1e-6, 0.05), st.booleans())
def test_half_planes_contain_the_hull_and_exclude_pushed_points(points, push, reverse):
    sole = SolePolygon(vertices=points[::-1] if reverse else points, p_WAnkle_xy=[0.0, 0.0])
    h = sole.h(sole.vertices)  # (k vertices, k edges)
    assert np.all(h <= 1e-12)
    for i in range(sole.num_edges):
        midpoint = sole.vertices[list(sole.edge_vertices(i))].mean(axis=0)
        assert not sole.contains(midpoint + push * sole.normals[i])
        assert sole.h(midpoint + push * sole.normals[i])[i] == pytest.approx(push, rel=1e-9)


@SETTINGS
@given(
    st.integers(1, 2).flatmap(
        lambda rows: st.tuples(
            st.just(rows),
            st.integers(rows + 1, 7).flatmap(
                lambda nv: st.tuples(
                    st.lists(vectors(nv, 3.0), min_size=rows, max_size=rows).map(np.array),
                    vectors(rows, 3.0),
                    vectors(nv, 10.0),
                    st.lists(st.floats(0.2, 15.0), min_size=nv, max_size=nv).map(np.array),
                    st.lists(vectors(nv, 1.0), min_size=3, max_size=3),
                )
            ),
        )
    )
)
def test_solution_options_are_optimal(args):
    rows, (A, b, u_nom, w, directions) = args
    try:
        solutions = {
            "least_norm": (
                solve(A, b, u_nom=u_nom, solution="least_norm"),
                np.zeros_like(u_nom),
                np.ones_like(w),
            ),
            "least_deviation": (
                solve(A, b, u_nom=u_nom, solution="least_deviation"),
                u_nom,
                np.ones_like(w),
            ),
            "weighted": (solve(A, b, u_nom=u_nom, solution="weighted", weights=w), u_nom, w),
        }
    except SingularConstraint:
        return
    # Null-space directions of A: feasible moves.
    _, s, Vt = np.linalg.svd(A)
    null = Vt[rows:]
    for u, u0, scale in solutions.values():
        # Rounding grows with the solution's size (a nearly singular A that
        # passes the singularity test gives |u| ~ 1e8): the residual and the
        # cost are compared relative to it.
        size = np.abs(A).max() * np.abs(u).max()
        assert np.allclose(A @ u, b, atol=1e-8 * (1 + np.abs(b).max()) + 1e-12 * size)
        cost = np.sum(((u - u0) / scale) ** 2)
        for d in directions:
            z = null.T @ (null @ d)
            if np.linalg.norm(z) < 1e-9:
                continue
            assert np.sum(((u + 1e-3 * z - u0) / scale) ** 2) >= cost - 1e-12 * (1 + cost)
