"""The wired diagram against the plant's own dynamics."""

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder

from drake_ivc.diagram import build_diagram
from drake_ivc.robots.point_masses import CalcPointMassZmpMap, point_masses
from drake_ivc.scenario import load_scenario
from drake_ivc.systems.switch import MODE_LINE, MODE_NOMINAL, MODE_POINT

from .decisions import algorithm_2


@pytest.fixture
def balance():
    return build_diagram(load_scenario("two_dof_sine"))


def set_state_and_u(balance, q, v, u):
    context = balance.diagram.CreateDefaultContext()
    plant_context = balance.plant.GetMyMutableContextFromRoot(context)
    balance.plant.SetPositions(plant_context, q)
    balance.plant.SetVelocities(plant_context, v)
    switch_context = balance.switch.GetMyMutableContextFromRoot(context)
    switch_context.SetDiscreteState(0, u)  # group 0 is the held u
    return context


def plant_vdot(balance, context):
    derivatives = balance.diagram.AllocateTimeDerivatives()
    balance.diagram.CalcTimeDerivatives(context, derivatives)
    nv = balance.plant.num_velocities()
    # The plant is the diagram's only continuous state: [q̇, v̇].
    return derivatives.CopyToVector()[nv : 2 * nv]


def test_computed_torque_makes_qdd_equal_u(balance, rng):
    for _ in range(5):
        q, v, u = rng.uniform(-1, 1, 2), rng.uniform(-2, 2, 2), rng.uniform(-10, 10, 2)
        context = set_state_and_u(balance, q, v, u)
        np.testing.assert_allclose(plant_vdot(balance, context), u, atol=1e-9)


def test_torque_equals_drakes_inverse_dynamics_controller(balance, rng):
    """τ of our computed-torque path equals Drake's InverseDynamicsController
    with zero gains fed the same desired acceleration."""
    plant = balance.plant
    builder = DiagramBuilder()
    idc = builder.AddSystem(
        InverseDynamicsController(
            plant, kp=[0, 0], ki=[0, 0], kd=[0, 0], has_reference_acceleration=True
        )
    )
    idc_diagram = builder.Build()
    for _ in range(5):
        q, v, u = rng.uniform(-1, 1, 2), rng.uniform(-2, 2, 2), rng.uniform(-10, 10, 2)
        context = set_state_and_u(balance, q, v, u)
        tau = (
            balance.diagram.GetSubsystemByName("computed_torque")
            .get_output_port(0)
            .Eval(
                balance.diagram.GetSubsystemByName("computed_torque").GetMyContextFromRoot(context)
            )
        )
        c = idc_diagram.CreateDefaultContext()
        idc_context = idc.GetMyMutableContextFromRoot(c)
        idc.get_input_port_estimated_state().FixValue(idc_context, np.concatenate([q, v]))
        idc.get_input_port_desired_state().FixValue(idc_context, np.concatenate([q, v]))
        idc.get_input_port_desired_acceleration().FixValue(idc_context, u)
        np.testing.assert_allclose(tau, idc.get_output_port_control().Eval(idc_context), atol=1e-9)


def zmp_from_plant_accelerations(balance, context, vdot):
    """The spec's point-mass formula with accelerations from Drake's spatial
    kinematics (not our affine map)."""
    plant = balance.plant
    plant_context = plant.GetMyContextFromRoot(context)
    g = plant.gravity_field().gravity_vector()
    world = plant.world_frame()
    num = np.zeros(2)
    den = 0.0
    for pm in point_masses(plant):
        frame = plant.get_body(pm.body_index).body_frame()
        p = plant.CalcPointsPositions(plant_context, frame, pm.p_BoBcm_B, world)[:, 0]
        at_mass = (plant_context, JacobianWrtVariable.kV, frame, pm.p_BoBcm_B, world, world)
        J = plant.CalcJacobianTranslationalVelocity(*at_mass)
        bias = plant.CalcBiasTranslationalAcceleration(*at_mass)[:, 0]
        a = J @ vdot + bias
        den += pm.mass * (a[2] - g[2])
        num[0] += pm.mass * ((a[2] - g[2]) * p[0] - (a[0] - g[0]) * p[2])
        num[1] += pm.mass * ((a[2] - g[2]) * p[1] - (a[1] - g[1]) * p[2])
    return num / den


@pytest.mark.parametrize("solution", ["least_norm", "least_deviation", "weighted"])
def test_corrective_u_puts_the_plants_zmp_on_the_edge_or_corner(balance, rng, solution):
    plant = balance.plant
    sole = balance.sole
    found = {MODE_LINE: 0, MODE_POINT: 0}
    for _ in range(200):
        q, v = rng.uniform(-0.3, 0.3, 2), rng.uniform(-1, 1, 2)
        u_nom = rng.uniform(-40, 40, 2)
        ctx = plant.CreateDefaultContext()
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        zmp_map = CalcPointMassZmpMap(plant, ctx, point_masses(plant))
        d = algorithm_2(zmp_map, sole, u_nom, solution=solution, weights=[1.0, 3.0])
        if d.mode == MODE_NOMINAL or d.unloaded:
            continue
        context = set_state_and_u(balance, q, v, d.u)
        vdot = plant_vdot(balance, context)
        p = zmp_from_plant_accelerations(balance, context, vdot)
        if d.mode == MODE_LINE:
            edge = d.active_edges[0]
            assert sole.h(p)[edge] == pytest.approx(0.0, abs=1e-8)
        else:
            np.testing.assert_allclose(p, sole.vertices[d.corner_vertex], atol=1e-8)
        found[d.mode] += 1
    assert found[MODE_LINE] > 5 and found[MODE_POINT] > 5
