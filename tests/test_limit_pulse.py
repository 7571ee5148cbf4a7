"""The kernel for a real foot (docs/method.md §13.6): the push as a force
inside the transcription, its ZMP rows checked against Drake's own weld
reaction, and the flat-foot kernel's job."""

import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import DiagramBuilder

from drake_ivc.limit import jobs
from drake_ivc.limit.transcription import Pulse, WrenchRows, problem_of, with_pulse
from drake_ivc.robots.builder import add_robot
from drake_ivc.scenario import bind, load_scenario
from drake_ivc.systems.uncertainty import weld_to_world

SCENARIO = "seven_dof_two_pushes"
SDF_DIR = Path(__file__).resolve().parents[1] / "sdf"
# 2.3 N·s along +y over 10 ms at the torso's middle (the thesis's push),
# with some x and z so that every component is exercised.
F_W = np.array([40.0, 230.0, -25.0])


@pytest.fixture(scope="module")
def model():
    scenario = load_scenario(SCENARIO)
    robot = add_robot(DiagramBuilder(), robot=scenario.robot, gravity=scenario.gravity)
    p = scenario.pushes[1]
    pulse = Pulse(body=p.body, p_BoBq_B=tuple(p.p_BoBq_B), f_W=tuple(F_W), periods=10)
    rng = np.random.default_rng(7)
    n = robot.plant.num_velocities()
    offset = bind(scenario, robot.plant).offset
    states = [
        (offset + rng.uniform(-0.3, 0.3, n), rng.uniform(-1.5, 1.5, n), rng.uniform(-20, 20, n))
        for _ in range(3)
    ]
    return scenario, robot, pulse, states


def _weld_cop(robot, pulse, q, v, u):
    """Drake's welded plant itself: the torque that gives q̈ = u with the
    pulse acting (its own M, bias, gravity and Jacobian), the acceleration it
    then computes, and the CoP of the weld's reaction (world, z = 0)."""
    plant = robot.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    frame = plant.GetBodyByName(pulse.body).body_frame()
    world = plant.world_frame()
    p_BQ = np.asarray(pulse.p_BoBq_B)
    J = plant.CalcJacobianTranslationalVelocity(
        context, JacobianWrtVariable.kV, frame, p_BQ, world, world
    )
    M = plant.CalcMassMatrix(context)
    tau = (
        M @ u
        + plant.CalcBiasTerm(context)
        - plant.CalcGravityGeneralizedForces(context)
        - J.T @ F_W
    )
    push = ExternallyAppliedSpatialForce()
    push.body_index = plant.GetBodyByName(pulse.body).index()
    push.p_BoBq_B = p_BQ
    push.F_Bq_W = SpatialForce(tau=np.zeros(3), f=F_W)
    plant.get_applied_spatial_force_input_port().FixValue(context, [push])
    plant.get_applied_generalized_force_input_port().FixValue(context, tau)
    plant.get_actuation_input_port().FixValue(context, np.zeros(plant.num_actuated_dofs()))
    a = plant.get_generalized_acceleration_output_port().Eval(context)
    weld = weld_to_world(plant, robot.stance_foot_body)
    F = plant.get_reaction_forces_output_port().Eval(context)[int(weld.index())]
    X_WJ = weld.frame_on_child().CalcPoseInWorld(context)
    R = X_WJ.rotation().matrix()
    f = R @ F.translational()
    n_O = R @ F.rotational() + np.cross(X_WJ.translation(), f)
    return tau, a, np.array([-n_O[1] / f[2], n_O[0] / f[2]]), f[2]


def test_pulsed_zmp_and_torque_match_the_weld_reaction(model):
    """The certificate's ZMP and torque with the pulse acting (ZmpModel.
    calc_pulse) equal what Drake's welded plant computes for its weld and its
    joints with the force applied to it, and differ from the unpushed ones by
    far more than the tolerance."""
    _, robot, pulse, states = model
    zmp = robot.zmp_model("wrench")  # the exact inertias, as the plant
    for q, v, u in states:
        tau, a, cop, f_z = _weld_cop(robot, pulse, q, v, u)
        np.testing.assert_allclose(a, u, atol=1e-8)  # the torque gives q̈ = u
        x = np.concatenate([q, v])
        zmp_map = zmp.calc(x)
        d_ND, d_tau = zmp.calc_pulse(x, pulse)
        ND = zmp_map.ND_u @ u + zmp_map.ND_0 + d_ND
        np.testing.assert_allclose(ND[2], f_z, rtol=1e-9)
        np.testing.assert_allclose(ND[:2] / ND[2], cop, atol=1e-9)
        M, bias = zmp.calc_dynamics(x)
        np.testing.assert_allclose(M @ u + bias + d_tau, tau, atol=1e-8)
        unpushed = (zmp_map.ND_u @ u + zmp_map.ND_0)[:2] / (zmp_map.ND_u @ u + zmp_map.ND_0)[2]
        assert np.linalg.norm(unpushed - cop) > 0.01


def test_pulsed_rows_match_the_certificate_and_their_gradient(model):
    """The optimizer's AutoDiff rows with the pulse acting: the edge rows are
    the certificate's ZMP (calc_pulse) in the rows' scaling, and their
    Jacobian in q, v and u matches central differences (J_Bq depends on q)."""
    scenario, robot, pulse, states = model
    problem = with_pulse(
        problem_of(scenario, robot, q_mean=bind(scenario, robot.plant).offset), pulse
    )
    zmp = robot.zmp_model(scenario.zmp.method)
    rows = WrenchRows(zmp_model=zmp, sole=robot.sole, problem=problem)
    sole, W, L = robot.sole, problem.weight_N, 0.01
    for q, v, u in states:
        c, Jc = rows.eval(q, v, u, pulsed=True)
        x = np.concatenate([q, v])
        zmp_map = zmp.calc(x)
        ND = zmp_map.ND_u @ u + zmp_map.ND_0 + zmp.calc_pulse(x, pulse)[0]
        expected = (sole.normals @ ND[:2] - (sole.offsets - problem.margin_m) * ND[2]) / (W * L)
        np.testing.assert_allclose(c[: sole.num_edges], expected, atol=1e-9)
        assert np.max(np.abs(c - rows.eval(q, v, u)[0])) > 1.0  # the pulse moves the rows
        z, eps = np.concatenate([q, v, u]), 1e-6
        n = len(q)
        for j in range(0, 3 * n, 3):
            dz = np.zeros(3 * n)
            dz[j] = eps
            plus = rows.eval(*np.split(z + dz, 3), pulsed=True)[0]
            minus = rows.eval(*np.split(z - dz, 3), pulsed=True)[0]
            np.testing.assert_allclose(Jc[:, j], (plus - minus) / (2 * eps), atol=1e-5)


def test_flat_foot_kernel_job_certifies_a_small_push_through_the_pulse():
    """The flat-foot kernel's push job at 0.5 N·s along +y: the optimizer
    alone from the state before the push certifies it, with the replay
    through the Drake plant pushed by the Pusher (fine check and replay
    passed, the ZMP with the push force inside the sole throughout)."""
    scenario = load_scenario(SCENARIO)
    answer = jobs.run_job(
        scenario,
        {"kind": "push", "push": 1, "angle_deg": 90.0, "impulse_Ns": 0.5, "pulsed": True},
    )
    assert answer["pulsed"] and answer["recoverable"] and answer["optimizer_alone"]
    assert answer["attempts"][-1]["replay"] == "passed"
    assert answer["worst_zmp_h_m"] <= 1e-6
    pulse = jobs.push_pulse(scenario, push=1, angle_deg=90.0, impulse_Ns=0.5)
    assert pulse.periods == 10
    np.testing.assert_allclose(pulse.f_W, [0.0, 50.0, 0.0], atol=1e-12)
    assert math.isclose(pulse.f_W[1] * pulse.periods * scenario.controller.period_s, 0.5)


def test_flat_foot_kernel_of_a_lip_matches_the_capture_point_under_a_long_pulse(tmp_path):
    """The LIP (a point mass on a massless leg, a 2 cm square sole) pushed at
    the mass by F over τ = 0.2 s. With the ZMP p held at the edge d, the
    capture point ξ = x + ẋ/ω obeys ξ̇ = ω (ξ − p) + F/(m ω); from rest
    (ξ = 0) it ends the pulse at d − d e^{ωτ} + F (e^{ωτ} − 1)/(m ω²), which
    must not pass d: J = F τ ≤ m ω d · ωτ / (1 − e^{−ωτ}), 1.57 times the
    impulsive m ω d. The flat-foot kernel (the pulse inside the
    transcription) finds that; the welded kernel (the impulse as a velocity
    jump) stays at m ω d."""
    import dataclasses

    from drake_ivc.experiments import robot_registry
    from drake_ivc.limit.kernel import limit_push
    from drake_ivc.scenario import vary

    sdf = tmp_path / "lip.sdf"
    text = (SDF_DIR / "two_dof_pendulum.sdf").read_text()
    sdf.write_text(text.replace("<mass>1.0</mass>", "<mass>0.0</mass>", 1))
    m, d, z, g, tau = 5.0, 0.01, 0.025 + 0.4, 9.80665, 0.2
    variant, _ = robot_registry.having("limit_push")["two_dof"]
    lip = variant.build(
        {
            "name": "lip_long_pulse",
            "robot.model_file": str(sdf),
            "robot.sole_polygon": [[-d, -d], [d, -d], [d, d], [-d, d]],
            "limit.horizon_s": 4.0,
            "limit.margin_m": 0.0001,
        }
    )
    lip = vary(lip, {"pushes": [dataclasses.replace(lip.pushes[0], duration_s=tau)]})
    omega = math.sqrt(g / z)
    impulsive = m * omega * d
    expected = impulsive * omega * tau / (1 - math.exp(-omega * tau))
    table = limit_push(
        lip, directions=1, modes=(), tol=0.005, flat_foot=True, store=tmp_path / "store",
        workers=1, progress=False,
    )  # fmt: skip
    row = table["directions"][0]
    assert row["kernel_flat_foot_Ns"] == pytest.approx(expected, rel=0.05)
    assert row["kernel_Ns"] == pytest.approx(impulsive, rel=0.05)
