"""The robot's bodies as point masses, and the thesis's per-body ZMP formula
(docs/method.md §1–2), for any scalar type the plant has (float or AutoDiffXd)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.tree import BodyIndex, JacobianWrtVariable

from drake_ivc.systems.zmp import ZmpAffineMap


@dataclass(frozen=True)
class PointMass:
    """A body's mass lumped at its centre of mass (rotational inertia dropped:
    the thesis's point-mass simplification)."""

    body_index: BodyIndex
    mass: float  # kg
    p_BoBcm_B: np.ndarray  # m
    # For a body welded to the world (the stance foot): its fixed p_WBcm, m.
    p_WBcm_anchored: np.ndarray | None = None


def point_masses(plant) -> list[PointMass]:
    """Every body of the (finalized) plant that has mass, at its default CoM."""
    context = plant.CreateDefaultContext()
    result = []
    for i in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        if body.index() == plant.world_body().index() or not body.default_mass() > 0.0:
            continue
        p_BoBcm_B = np.array(body.default_com())
        anchored = None
        if plant.IsAnchored(body):
            anchored = plant.CalcPointsPositions(
                context, body.body_frame(), p_BoBcm_B, plant.world_frame()
            )[:, 0]
        result.append(PointMass(body.index(), body.default_mass(), p_BoBcm_B, anchored))
    return result


def CalcPointMassZmpTerms(plant, plant_context, masses: list[PointMass]):
    """The point-mass ZMP's stacked map (ND_u (3, nv), ND_0 (3,)), rows
    (N_x, N_y, D), at the plant context's state, in the plant's scalar type.

        r_x = [Σ m_i (z̈_i − g_z) x_i − Σ m_i (ẍ_i − g_x) z_i] / Σ m_i (z̈_i − g_z)

    (and r_y alike), with a_i = J_i u + J̇_i v affine in u = q̈. Gravity is
    the plant's own (a tilted vector models an inclined ground). Assumes
    q̇ = v (revolute/prismatic joints). ``masses`` from point_masses() of the
    float plant (body indices are shared with its scalar conversions).
    """
    world = plant.world_frame()
    g = plant.gravity_field().gravity_vector()
    nv = plant.num_velocities()
    P, J, B = [], [], []  # per mass: p_WBcm, Jacobian wrt v, bias J̇ v
    for pm in masses:
        if pm.p_WBcm_anchored is not None:
            P.append(pm.p_WBcm_anchored)  # welded: no motion, J = 0, bias = 0
            J.append(np.zeros((3, nv)))
            B.append(np.zeros(3))
            continue
        frame = plant.get_body(pm.body_index).body_frame()
        P.append(plant.CalcPointsPositions(plant_context, frame, pm.p_BoBcm_B, world)[:, 0])
        J.append(
            plant.CalcJacobianTranslationalVelocity(
                plant_context, JacobianWrtVariable.kV, frame, pm.p_BoBcm_B, world, world
            )
        )
        B.append(
            plant.CalcBiasTranslationalAcceleration(
                plant_context, JacobianWrtVariable.kV, frame, pm.p_BoBcm_B, world, world
            )[:, 0]
        )
    m = np.array([pm.mass for pm in masses])
    P, J, B = np.array(P), np.array(J), np.array(B)
    # Overflowing velocities make inf·0 here; the result is then non-finite.
    with np.errstate(invalid="ignore", over="ignore"):
        A0 = B - g  # (ẍ, ÿ, z̈) − g at u = 0
        az_u = J[:, 2, :]  # ∂z̈/∂u
        rows_u = [(m * P[:, r]) @ az_u - (m * P[:, 2]) @ J[:, r, :] for r in (0, 1)]
        rows_0 = [(m * P[:, r]) @ A0[:, 2] - (m * P[:, 2]) @ A0[:, r] for r in (0, 1)]
        ND_u = np.vstack([*rows_u, m @ az_u])
        ND_0 = np.array([*rows_0, m @ A0[:, 2]])
    return ND_u, ND_0


def CalcPointMassZmpMap(plant, plant_context, masses: list[PointMass]) -> ZmpAffineMap:
    """CalcPointMassZmpTerms for a float plant, as a ZmpAffineMap."""
    ND_u, ND_0 = CalcPointMassZmpTerms(plant, plant_context, masses)
    return ZmpAffineMap.from_stacked(np.asarray(ND_u, float), np.asarray(ND_0, float))
