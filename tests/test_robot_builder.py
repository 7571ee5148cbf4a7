"""The robot builder's products: copies of the parsed tree made with Drake's
model API (no second parse) have the same dynamics as the simulated plant,
and the per-body ZMP formula works for AutoDiffXd as for float."""

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.multibody.plant import MultibodyPlant

from drake_ivc.robots.loading import parse_robot
from drake_ivc.robots.point_masses import CalcPointMassZmpMap, CalcPointMassZmpTerms, point_masses
from drake_ivc.robots.tree_copy import copy_tree

MODELS = ["package://drake_ivc/two_dof_pendulum.sdf", "package://drake_ivc/seven_dof_humanoid.sdf"]


def welded(model):
    plant = MultibodyPlant(0.0)
    parse_robot(plant, model_file=model, stance_foot_body="foot")
    plant.mutable_gravity_field().set_gravity_vector([0.3, -0.2, -9.80665])
    plant.Finalize()
    return plant


@pytest.mark.parametrize("model", MODELS)
def test_welded_copy_has_the_same_dynamics_bit_for_bit(model, rng):
    plant = welded(model)
    copy = copy_tree(plant, stance_foot_body="foot", weld_foot=True)
    assert copy.num_velocities() == plant.num_velocities()
    a, b = plant.CreateDefaultContext(), copy.CreateDefaultContext()
    for _ in range(20):
        x = rng.uniform(-2.0, 2.0, plant.num_multibody_states())
        plant.SetPositionsAndVelocities(a, x)
        copy.SetPositionsAndVelocities(b, x)
        np.testing.assert_array_equal(plant.CalcMassMatrix(a), copy.CalcMassMatrix(b))
        np.testing.assert_array_equal(plant.CalcBiasTerm(a), copy.CalcBiasTerm(b))
        np.testing.assert_array_equal(
            plant.CalcGravityGeneralizedForces(a), copy.CalcGravityGeneralizedForces(b)
        )


@pytest.mark.parametrize("model", MODELS)
def test_floating_copy_frees_the_foot_and_keeps_the_joints(model):
    plant = welded(model)
    copy = copy_tree(plant, stance_foot_body="foot", weld_foot=False)
    assert copy.num_velocities() == plant.num_velocities() + 6
    assert not copy.IsAnchored(copy.GetBodyByName("foot"))
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        if joint.num_velocities():
            twin = copy.GetJointByName(joint.name())
            np.testing.assert_array_equal(
                twin.position_lower_limits(), joint.position_lower_limits()
            )
    assert copy.CalcTotalMass(copy.CreateDefaultContext()) == pytest.approx(
        plant.CalcTotalMass(plant.CreateDefaultContext()), rel=1e-15
    )


def test_point_mass_zmp_map_in_autodiff_matches_float_and_finite_differences(rng):
    plant = welded(MODELS[1])
    masses = point_masses(plant)
    ad_plant = plant.ToAutoDiffXd()
    context, ad_context = plant.CreateDefaultContext(), ad_plant.CreateDefaultContext()
    x = rng.uniform(-1.0, 1.0, plant.num_multibody_states())
    plant.SetPositionsAndVelocities(context, x)
    ad_plant.SetPositionsAndVelocities(ad_context, InitializeAutoDiff(x))
    ND_u, ND_0 = CalcPointMassZmpTerms(ad_plant, ad_context, masses)
    assert isinstance(ND_0[0], AutoDiffXd)
    float_map = CalcPointMassZmpMap(plant, context, masses)
    np.testing.assert_allclose(ExtractValue(ND_u), float_map.ND_u, rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(ExtractValue(ND_0).ravel(), float_map.ND_0, rtol=1e-14, atol=1e-12)
    # ∂ND_0/∂x by central differences.
    gradient = ExtractGradient(ND_0)
    step = 1e-6
    for k in rng.choice(len(x), 4, replace=False):
        dx = np.zeros_like(x)
        dx[k] = step
        ends = []
        for sign in (1, -1):
            plant.SetPositionsAndVelocities(context, x + sign * dx)
            ends.append(CalcPointMassZmpMap(plant, context, masses).ND_0)
        np.testing.assert_allclose(
            gradient[:, k], (ends[0] - ends[1]) / (2 * step), rtol=1e-6, atol=1e-5
        )
