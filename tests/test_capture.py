"""The capture mode (docs/method.md §12): its barrier rows against the welded
plant's CoM, its QP against Drake's MathematicalProgram, and closed loop."""

import math

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.solvers import ClarabelSolver, MathematicalProgram

from drake_ivc.diagram import build_diagram
from drake_ivc.errors import ScenarioError
from drake_ivc.scenario import load_scenario, vary
from drake_ivc.simulation import simulate
from drake_ivc.systems.qp import (
    SLACK_WEIGHT,
    capture_constraints,
    capture_point_map,
    qp_filter,
    zmp_constraints,
)
from drake_ivc.systems.switch import MODE_NOMINAL, decide

from .decisions import switch_config

G = 9.80665


@pytest.fixture(scope="module")
def seven_dof():
    """The 7-DOF robot of seven_dof_dance: its welded plant, controller
    model (ZmpModel), sole and the dance's offset posture."""
    scenario = load_scenario("seven_dof_dance", ["controller.mode=capture"])
    balance = build_diagram(scenario)
    plant = balance.plant
    offset = np.radians(scenario.reference.offset_deg)
    return plant, balance.robot.zmp_model(scenario.zmp.method), balance.sole, offset


def com_arguments(model, x):
    mass, p_WCcm, v_WCcm = model.calc_com(x)
    W_u, w_0 = model.calc_wrench(x)
    return dict(
        mass=mass, p_WCcm=p_WCcm, v_WCcm=v_WCcm, L_WCcm=model.calc_angular_momentum(x),
        p_WFo=model.p_WFo, W_u=W_u, w_0=w_0, gravity=model.gravity,
    )  # fmt: skip


def pendulum_arguments(com):
    """capture_point_map's arguments (without the angular momentum's)."""
    return {k: v for k, v in com.items() if k not in ("L_WCcm", "p_WFo")}


def random_state(rng, offset, q_spread=0.3, v_spread=1.0):
    nv = len(offset)
    return np.concatenate([offset + rng.uniform(-q_spread, q_spread, nv),
                           rng.uniform(-v_spread, v_spread, nv)])  # fmt: skip


def plant_capture_point(plant, context, q, v):
    """ξ = c_xy + ċ_xy / √(g / c_z) from the welded plant's own CoM."""
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    c = plant.CalcCenterOfMassPositionInWorld(context)
    c_dot = plant.CalcCenterOfMassTranslationalVelocityInWorld(context)
    return c[:2] + c_dot[:2] / math.sqrt(G / c[2]), c, c_dot


def test_com_state_is_the_welded_plants(seven_dof, rng):
    plant, model, _, offset = seven_dof
    context = plant.CreateDefaultContext()
    nq = plant.num_positions()
    for _ in range(5):
        x = random_state(rng, offset)
        mass, p_WCcm, v_WCcm = model.calc_com(x)
        _, c, c_dot = plant_capture_point(plant, context, x[:nq], x[nq:])
        assert mass == pytest.approx(plant.CalcTotalMass(context), rel=1e-12)
        np.testing.assert_allclose(p_WCcm, c, atol=1e-12)
        np.testing.assert_allclose(v_WCcm, c_dot, atol=1e-12)


def test_angular_momentum_is_the_welded_plants(seven_dof, rng):
    plant, model, _, offset = seven_dof
    context = plant.CreateDefaultContext()
    nq = plant.num_positions()
    for _ in range(5):
        x = random_state(rng, offset)
        plant.SetPositions(context, x[:nq])
        plant.SetVelocities(context, x[nq:])
        c = plant.CalcCenterOfMassPositionInWorld(context)
        L = plant.CalcSpatialMomentumInWorldAboutPoint(context, c).rotational()
        np.testing.assert_allclose(model.calc_angular_momentum(x), L, atol=1e-12)


def plant_momentum_capture_point(plant, context, q, v, kappa):
    """ξ_κ = ξ − κ σ(L) / (m c_z ω), σ(L) = (−L_y, L_x), from the plant."""
    xi, c, _ = plant_capture_point(plant, context, q, v)
    L = plant.CalcSpatialMomentumInWorldAboutPoint(context, c).rotational()
    m = plant.CalcTotalMass(context)
    return xi - kappa * np.array([-L[1], L[0]]) / (m * c[2] * math.sqrt(G / c[2]))


def test_barrier_rows_against_the_plants_com_by_finite_differences(seven_dof, rng):
    """At random states and commands u: ξ from the plant's CoM; ξ̇(u) by a
    central difference of ξ along q(t) = q + v t + ½ u t² (q̈ = u); c̈(u)
    from the plant's CoM Jacobian and bias acceleration; the rows
    A u − b = n·ξ̇(u) − γ (d − margin − n·ξ)."""
    plant, model, sole, offset = seven_dof
    context = plant.CreateDefaultContext()
    world = plant.world_frame()
    nq = plant.num_positions()
    margin, dt = 0.002, 1e-4
    for _ in range(6):
        x = random_state(rng, offset)
        q, v = x[:nq], x[nq:]
        u = rng.normal(size=nq) * 5.0
        xi, c, _ = plant_capture_point(plant, context, q, v)
        # c̈ = J_c u + J̇_c v (q̈ = u on the welded plant).
        J_c = plant.CalcJacobianCenterOfMassTranslationalVelocity(
            context, JacobianWrtVariable.kV, world, world
        )
        c_ddot = J_c @ u + plant.CalcBiasCenterOfMassTranslationalAcceleration(
            context, JacobianWrtVariable.kV, world, world
        )
        ahead = plant_capture_point(plant, context, q + v * dt + 0.5 * u * dt**2, v + u * dt)[0]
        behind = plant_capture_point(plant, context, q - v * dt + 0.5 * u * dt**2, v - u * dt)[0]
        xi_dot = (ahead - behind) / (2 * dt)

        com = com_arguments(model, x)
        omega, xi_model, J, xi_dot_0 = capture_point_map(**pendulum_arguments(com))
        assert omega == pytest.approx(math.sqrt(G / c[2]), rel=1e-12)
        np.testing.assert_allclose(xi_model, xi, atol=1e-12)
        f = com["W_u"][3:] @ u + com["w_0"][3:]
        np.testing.assert_allclose(f / com["mass"] + com["gravity"], c_ddot, atol=1e-9)
        np.testing.assert_allclose(J @ u + xi_dot_0, xi_dot, atol=1e-7)
        for rate in (0.0, 3.0):
            gamma = rate if rate > 0 else omega
            expected = sole.normals @ xi_dot - gamma * (sole.offsets - margin - sole.normals @ xi)
            A, b = capture_constraints(
                sole=sole, margin_m=margin, rate=rate, momentum_share=0.0, **com
            )
            np.testing.assert_allclose(A @ u - b, expected, atol=1e-7)


def test_momentum_barrier_rows_against_the_plant_by_finite_differences(seven_dof, rng):
    """The rows on ξ_κ (momentum_share κ): ξ_κ from the plant's CoM and
    centroidal angular momentum, its rate by a central difference along
    q(t) = q + v t + ½ u t² (q̈ = u)."""
    plant, model, sole, offset = seven_dof
    context = plant.CreateDefaultContext()
    nq = plant.num_positions()
    margin, dt = 0.002, 1e-4
    for _ in range(6):
        x = random_state(rng, offset)
        q, v = x[:nq], x[nq:]
        u = rng.normal(size=nq) * 5.0
        com = com_arguments(model, x)
        for kappa in (0.3, 1.0):
            xi = plant_momentum_capture_point(plant, context, q, v, kappa)
            ahead = plant_momentum_capture_point(
                plant, context, q + v * dt + 0.5 * u * dt**2, v + u * dt, kappa
            )
            behind = plant_momentum_capture_point(
                plant, context, q - v * dt + 0.5 * u * dt**2, v - u * dt, kappa
            )
            xi_dot = (ahead - behind) / (2 * dt)
            for rate in (0.0, 3.0):
                gamma = rate if rate > 0 else math.sqrt(G / com["p_WCcm"][2])
                A, b = capture_constraints(
                    sole=sole, margin_m=margin, rate=rate, momentum_share=kappa, **com
                )
                n, d = sole.normals, sole.offsets
                expected = n @ xi_dot - gamma * (d - margin - n @ xi)
                np.testing.assert_allclose(A @ u - b, expected, atol=1e-7)


def soft_qp_by_drake(zmp_map, sole, soft, u_nom, w, margin):
    """The capture filter's QP in Drake's MathematicalProgram (Clarabel):
    min ‖W⁻¹(u − u_nom)‖² + ρ‖s‖², ZMP rows hard, A_s u ≤ b_s + s, s ≥ 0."""
    A, b = zmp_constraints(zmp_map, sole, margin_m=margin, min_normal_force_N=1.0)
    A_s, b_s = soft
    nv, k = len(u_nom), len(b_s)
    prog = MathematicalProgram()
    u = prog.NewContinuousVariables(nv, "u")
    s = prog.NewContinuousVariables(k, "s")
    H = np.diag(np.concatenate([1 / w**2, np.full(k, SLACK_WEIGHT)]))
    prog.AddQuadraticCost(H, np.concatenate([-u_nom / w**2, np.zeros(k)]), np.concatenate([u, s]))
    prog.AddLinearConstraint(A, np.full(len(b), -np.inf), b, u)
    prog.AddLinearConstraint(np.hstack([A_s, -np.eye(k)]), np.full(k, -np.inf), b_s,
                             np.concatenate([u, s]))  # fmt: skip
    prog.AddBoundingBoxConstraint(0.0, np.inf, s)
    result = ClarabelSolver().Solve(prog)
    assert result.is_success()
    return result.GetSolution(u), result.GetSolution(s)


def test_capture_filter_agrees_with_mathematical_program_where_the_barrier_binds(seven_dof, rng):
    plant, model, sole, offset = seven_dof
    margin = 0.002
    binding = violated = 0
    for _ in range(40):
        x = random_state(rng, offset, v_spread=2.0)
        zmp_map = model.calc(x)
        u_nom = rng.normal(size=len(offset)) * 5.0
        w = rng.uniform(0.5, 5.0, len(offset))
        com = com_arguments(model, x)
        soft = capture_constraints(sole=sole, margin_m=margin, **com)
        u, _, feasible = qp_filter(
            zmp_map, sole, u_nom=u_nom, weights=w, margin_m=margin, soft=soft
        )
        u_qp, _, _ = qp_filter(zmp_map, sole, u_nom=u_nom, weights=w, margin_m=margin)
        if not feasible:
            continue
        # The ZMP rows hold exactly.
        assert np.max(sole.h(zmp_map.zmp(u))) <= -margin + 1e-9
        if np.linalg.norm(u - u_qp) < 1e-3:
            continue  # the barrier did not change the answer
        binding += 1
        expected, s = soft_qp_by_drake(zmp_map, sole, soft, u_nom, w, margin)
        scale = 1.0 + np.abs(expected).max()
        np.testing.assert_allclose(u, expected, rtol=0, atol=1e-5 * scale)
        slack = np.maximum(soft[0] @ u - soft[1], 0.0)
        np.testing.assert_allclose(slack, s, atol=1e-5)  # (an interior point: s ≈ 2e-6 off)
        violated += bool(slack.max() > 1e-4)  # ξ beyond reach: the slack at work
    assert binding >= 8
    assert violated >= 1


def test_capture_mode_reports_a_step_corrective_exactly_when_u_differs(seven_dof, rng):
    plant, model, sole, offset = seven_dof
    kinds = set()
    for i in range(40):
        # Slow states too: at 2 rad/s the upper body's momentum alone puts ξ_κ
        # beyond an edge.
        x = random_state(rng, offset, v_spread=(0.2, 2.0)[i % 2])
        u_nom = rng.normal(size=len(offset)) * 3.0
        d = decide(
            zmp_map=model.calc(x), sole=sole, u_nom=u_nom, u_cur=u_nom,
            config=switch_config("capture", weights=np.ones(len(offset))),
            capture=com_arguments(model, x),
        )  # fmt: skip
        nominal = d.mode == MODE_NOMINAL
        assert nominal == np.array_equal(d.u, u_nom)
        kinds.add((nominal, d.active_edges[0] >= 0))
    # Some steps nominal, some corrected by a ZMP edge, some by the barrier alone.
    assert kinds >= {(True, False), (False, True), (False, False)}


def test_dance_under_capture_is_nominal_on_99_percent_of_the_steps():
    result = simulate(load_scenario("seven_dof_dance", ["controller.mode=capture"]))
    s = result.summary
    assert s["outcome"] == "balanced"
    steps = len(result.logs["t"])
    assert steps >= 4999
    assert s["corrective_steps"] <= 0.01 * steps
    assert s["max_zmp_violation_m"] <= 1e-9


def test_two_pushes_under_capture_survives_the_lateral_push():
    """seven_dof_two_pushes as the scenario has it (2.6 N·s along x at 1 s,
    2.3 N·s along y at 3 s, the dance going on): the barrier on ξ_κ
    balances; the plain ξ (κ = 0) fell at 4.6 s."""
    result = simulate(load_scenario("seven_dof_two_pushes", ["controller.mode=capture"]))
    assert result.summary["outcome"] == "balanced"
    assert result.summary["max_zmp_violation_m"] <= 1e-9


def test_capture_mode_wires_the_com_state_only_in_capture_mode():
    capture = build_diagram(load_scenario("two_dof_upright", ["controller.mode=capture"]))
    qp = build_diagram(load_scenario("two_dof_upright", ["controller.mode=qp"]))
    assert capture.switch.HasInputPort("com_state")
    assert capture.switch.HasInputPort("contact_wrench_map")
    assert not qp.switch.HasInputPort("com_state")
    assert not qp.switch.HasInputPort("contact_wrench_map")


def test_upright_basin_under_capture_keeps_every_invariance_cell():
    """11×11 starts over ±20° at rest (the basin map's scenarios): every start
    invariance control balances, the capture mode balances too."""
    from drake_ivc.experiments.sweeps import basin_scenarios

    lost = []
    _, invariance = basin_scenarios(grid=11, range_deg=20.0, controller="invariance")
    _, capture = basin_scenarios(grid=11, range_deg=20.0, controller="capture")
    balanced = 0
    for a, b in zip(invariance, capture, strict=True):
        if simulate(a).summary["outcome"] != "balanced":
            continue
        balanced += 1
        if simulate(b).summary["outcome"] != "balanced":
            lost.append(a.initial_q_deg)
    assert balanced > 30  # the basin is not empty
    assert not lost, lost


def test_vary_sets_the_capture_rate():
    s = vary(load_scenario("two_dof_upright"), {"controller.capture_rate": 2.0})
    assert s.controller.capture_rate == 2.0
    with pytest.raises(ScenarioError):
        vary(s, {"controller.capture_rate": -1.0})


def test_capture_balances_a_velocity_start_the_zmp_only_modes_lose():
    """The 2-DOF upright task from q = 0, q̇1 = 30°/s: the ZMP-only modes
    hold the ZMP on the sole and fall; the barrier brakes before the edge."""
    sets = ["initial_q_deg=[0, 0]", "initial_qdot_deg_s=[30, 0]", "duration_s=3"]
    outcome = {
        mode: simulate(load_scenario("two_dof_upright", [*sets, f"controller.mode={mode}"]))
        for mode in ("invariance", "qp", "capture")
    }
    assert outcome["invariance"].summary["outcome"] == "fell"
    assert outcome["qp"].summary["outcome"] == "fell"
    capture = outcome["capture"]
    assert capture.summary["outcome"] == "balanced"
    assert capture.summary["max_zmp_violation_m"] <= 1e-9
    # The barrier acted before the ZMP reached an edge: corrective steps
    # with no active edge.
    logs = capture.logs
    assert np.any((logs["mode"] != MODE_NOMINAL) & (logs["active_edges"][:, 0] < 0))
