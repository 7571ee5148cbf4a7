"""The point-mass ZMP map against hand-derived values and finite differences."""

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant

from drake_ivc.robots.loading import parse_robot
from drake_ivc.robots.point_masses import CalcPointMassZmpMap, point_masses

G = 9.80665
M0, M1, L, H = 1.0, 5.0, 0.4, 0.025  # table A.2
X0 = 0.069696  # foot mass x (sdf/two_dof_pendulum.sdf)


@pytest.fixture
def pendulum():
    plant = MultibodyPlant(0.0)
    parse_robot(
        plant, model_file="package://drake_ivc/two_dof_pendulum.sdf", stance_foot_body="foot"
    )
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -G])
    plant.Finalize()
    return plant, plant.CreateDefaultContext()


def zmp_of(plant, context, q, v, u):
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    return CalcPointMassZmpMap(plant, context, point_masses(plant)).zmp(u)


def test_static_pose_by_hand(pendulum):
    plant, context = pendulum
    q = np.radians([10.0, -20.0])
    # Pendulum point p = Rx(q1) Ry(q2) (0, 0, L); at rest the ZMP is the
    # mass-weighted mean of the x-y positions.
    x1 = L * np.sin(q[1])
    y1 = -L * np.sin(q[0]) * np.cos(q[1])
    expected = np.array([M0 * X0 + M1 * x1, M1 * y1]) / (M0 + M1)
    np.testing.assert_allclose(zmp_of(plant, context, q, [0, 0], [0, 0]), expected, atol=1e-14)


def test_at_rest_equals_drakes_com_projection(pendulum, rng):
    plant, context = pendulum
    for _ in range(5):
        q = rng.uniform(-1.2, 1.2, 2)
        zmp = zmp_of(plant, context, q, [0, 0], [0, 0])
        com = plant.CalcCenterOfMassPositionInWorld(context)
        np.testing.assert_allclose(zmp, com[:2], atol=1e-14)


def test_known_acceleration_by_hand(pendulum):
    plant, context = pendulum
    u = np.array([0.7, -1.3])
    # At q = 0, v = 0: ẍ1 = L q̈2, ÿ1 = −L q̈1, z̈1 = 0; the mass is at z = H + L.
    z1 = H + L
    expected_x = (M0 * G * X0 - M1 * (L * u[1]) * z1) / ((M0 + M1) * G)
    expected_y = -M1 * (-L * u[0]) * z1 / ((M0 + M1) * G)
    np.testing.assert_allclose(
        zmp_of(plant, context, [0, 0], [0, 0], u), [expected_x, expected_y], atol=1e-14
    )


def test_general_state_against_finite_differences(pendulum, rng):
    """Accelerations from central differences of forward kinematics along
    q(t) = q + v t + u t²/2 (no Jacobians, no bias terms), put into the
    spec's formula."""
    plant, context = pendulum
    body = plant.GetBodyByName("pendulum")
    dt = 1e-4
    for _ in range(10):
        q, v, u = rng.uniform(-1, 1, 2), rng.uniform(-2, 2, 2), rng.uniform(-5, 5, 2)

        def p(t, q=q, v=v, u=u):
            plant.SetPositions(context, q + v * t + 0.5 * u * t**2)
            return plant.CalcPointsPositions(
                context, body.body_frame(), body.default_com(), plant.world_frame()
            )[:, 0]

        p0 = p(0.0)
        a = (p(dt) - 2 * p0 + p(-dt)) / dt**2
        g = np.array([0, 0, -G])
        feet = np.array([X0, 0.0, H / 2])
        den = M0 * (0 - g[2]) + M1 * (a[2] - g[2])
        rx = (
            M0 * (-g[2]) * feet[0] + M1 * (a[2] - g[2]) * p0[0] - M1 * (a[0] - g[0]) * p0[2]
        ) / den
        ry = (M1 * (a[2] - g[2]) * p0[1] - M1 * (a[1] - g[1]) * p0[2]) / den
        np.testing.assert_allclose(zmp_of(plant, context, q, v, u), [rx, ry], atol=2e-7)


def test_tilted_gravity_moves_the_static_zmp(pendulum):
    """On an inclined ground (gravity tilted in x) the static ZMP shifts by
    −z_CoM g_x / g_z, the formula's g_x term."""
    plant, context = pendulum
    gx = 0.5
    plant.mutable_gravity_field().set_gravity_vector([gx, 0.0, -G])
    zmp = zmp_of(plant, context, [0, 0], [0, 0], [0, 0])
    com = plant.CalcCenterOfMassPositionInWorld(context)
    assert zmp[0] == pytest.approx(com[0] + com[2] * gx / G, abs=1e-14)
