"""The pusher delivers exactly the commanded impulse."""

import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import SpatialInertia, UnitInertia
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Integrator

from drake_ivc.errors import ScenarioError
from drake_ivc.scenario import PushConfig, RobotConfig, Scenario, check, check_push_bodies
from drake_ivc.systems.pusher import Pusher

MASS = 2.0  # kg


def free_body_diagram(pushes):
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    plant.AddRigidBody("torso", SpatialInertia(MASS, np.zeros(3), UnitInertia.SolidSphere(0.1)))
    plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
    plant.Finalize()
    pusher = builder.AddSystem(Pusher(plant=plant, pushes=pushes))
    builder.Connect(
        pusher.GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port()
    )
    integral = builder.AddSystem(Integrator(3))
    builder.Connect(pusher.GetOutputPort("force_W"), integral.get_input_port())
    return builder.Build(), plant, integral


# Pulse edges on no simple grid, so a step could straddle them.
PUSHES = [
    PushConfig(
        time_s=0.0123,
        impulse_Ns=[1.7, -0.4, 0.25],
        duration_s=0.0077,
        body="torso",
        p_BoBq_B=[0.0, 0.0, 0.05],
    ),
    PushConfig(time_s=0.05, impulse_Ns=[0.0, 2.3, 0.0], duration_s=0.01, body="torso"),
]


@pytest.mark.parametrize(
    "scheme, max_step", [("runge_kutta3", 0.1), ("runge_kutta2", 0.013), ("explicit_euler", 0.021)]
)
def test_impulse_and_momentum_change_are_exact_whatever_the_step(scheme, max_step):
    diagram, plant, integral = free_body_diagram(PUSHES)
    simulator = Simulator(diagram)
    ApplySimulatorConfig(
        SimulatorConfig(integration_scheme=scheme, max_step_size=max_step, use_error_control=False),
        simulator,
    )
    simulator.AdvanceTo(0.2)
    context = simulator.get_context()
    expected = np.sum([p.impulse_Ns for p in PUSHES], axis=0)
    np.testing.assert_allclose(
        integral.get_output_port().Eval(integral.GetMyContextFromRoot(context)),
        expected,
        atol=1e-12,
    )
    body = plant.GetBodyByName("torso")
    v_W = body.EvalSpatialVelocityInWorld(plant.GetMyContextFromRoot(context)).translational()
    # Linear momentum change = impulse (the body starts at rest).
    np.testing.assert_allclose(MASS * v_W, expected, atol=1e-12)


def test_no_force_outside_the_pulse():
    diagram, plant, integral = free_body_diagram(PUSHES[:1])
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.0122)
    f = integral.get_output_port().Eval(integral.GetMyContextFromRoot(simulator.get_context()))
    assert np.all(f == 0.0)


@pytest.mark.parametrize(
    "push, message",
    [
        (PushConfig(impulse_Ns=[float("nan"), 0, 0], body="torso"), "finite"),
        (PushConfig(duration_s=-0.01, body="torso"), "duration_s must be > 0"),
        (PushConfig(body="elbow"), "no body named 'elbow'"),
        (PushConfig(impulse_Ns=[1, 0], body="torso"), "3-vectors"),
    ],
)
def test_bad_pushes_are_named(push, message):
    # The scenario's two stages: the schema at load, the push body once built.
    _, plant, _ = free_body_diagram([])
    with pytest.raises(ScenarioError, match=message):
        robot = RobotConfig(model_file="free_body.sdf", stance_foot_body="foot")
        check(Scenario(robot=robot, pushes=[push]))
        check_push_bodies([push], plant)
