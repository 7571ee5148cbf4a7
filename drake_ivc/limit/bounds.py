"""Bounds on the largest recoverable push from reduced models
(docs/method.md §13): the linear inverted pendulum (LIP) with its ankle, and
the LIP plus a flywheel (the upper body turning about a hip).

For a LIP of height z, ω = √(g/z), the capture point ξ = c + ċ/ω moves as
ξ̇ = ω (ξ − p) with the ZMP p on the sole; from rest it can be stopped iff ξ
is on the sole. An impulse ι along the unit vector e moves ξ by ι/(m ω) e, so
the largest is m ω d(e), d the distance from ξ to the sole's edge along e.

A flywheel of inertia J about the hip, turned at most θ_max with |τ| ≤
τ_max, adds a moment τ/(m g) to the ZMP's reach while it spins up: bang-bang
over T₁ = √(J θ_max / τ_max) (accelerate, then brake) grows the capturable
region by Δ = (τ_max / (m g)) (1 − e^{−ω T₁})². With unlimited torque
(τ_max → ∞) Δ → J θ_max ω² / (m g) = J θ_max / (m z): an impulsive turn.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.multibody.tree import RevoluteJoint


def distance_to_edge(sole, p_xy, e_xy) -> float:
    """Distance from p along e to the sole's boundary (negative if p is
    outside on that side)."""
    slack = sole.offsets - sole.normals @ np.asarray(p_xy, float)
    rate = sole.normals @ np.asarray(e_xy, float)
    ahead = rate > 1e-12
    return float(np.min(slack[ahead] / rate[ahead]))


def lip_bound(sole, *, p_WCcm, v_WCcm, mass_kg, g, theta) -> float:
    """m ω d(θ): the LIP's largest impulse along θ from the CoM state (its
    capture point's distance to the edge)."""
    omega = math.sqrt(g / p_WCcm[2])
    xi = np.asarray(p_WCcm[:2]) + np.asarray(v_WCcm[:2]) / omega
    e = np.array([math.cos(theta), math.sin(theta)])
    return mass_kg * omega * max(distance_to_edge(sole, xi, e), 0.0)


def flywheel_growth(*, inertia, theta_max, tau_max, mass_kg, g, omega) -> float:
    """Δ, m: how far the flywheel grows the capturable region."""
    if inertia <= 0.0 or theta_max <= 0.0:
        return 0.0
    if not math.isfinite(tau_max):
        return inertia * theta_max * omega**2 / (mass_kg * g)
    T1 = math.sqrt(inertia * theta_max / tau_max)
    return tau_max / (mass_kg * g) * (1.0 - math.exp(-omega * T1)) ** 2


def hip_flywheels(plant, context, *, stance_foot_body: str, pushed_body: str, p_WAnkle):
    """The flywheel candidates for a push: each revolute joint with a
    horizontal axis on the path from the stance foot to the pushed body,
    except those at the ankle (within 1 cm of it: the LIP's own). Per joint:
    its axis in the world and the inertia of everything outboard of it about
    that axis (kg m²)."""
    foot = plant.GetBodyByName(stance_foot_body).index()
    body = plant.GetBodyByName(pushed_body)
    path = []
    while body.index() != foot and body.index() != plant.world_body().index():
        joint = next(
            plant.get_joint(j)
            for j in plant.GetJointIndices()
            if plant.get_joint(j).child_body().index() == body.index()
        )
        path.append(joint)
        body = joint.parent_body()
    path.reverse()
    horizontal = []
    for joint in path:
        if not isinstance(joint, RevoluteJoint):
            continue
        X_WJ = joint.frame_on_child().CalcPoseInWorld(context)
        axis_W = X_WJ.rotation() @ joint.revolute_axis()
        if abs(axis_W[2]) < 0.5:
            horizontal.append((joint, axis_W, X_WJ.translation()))
    wheels = []
    at_ankle = [np.linalg.norm(p - np.asarray(p_WAnkle)) < 0.01 for _, _, p in horizontal]
    for (joint, axis_W, p_WJ), ankle in zip(horizontal, at_ankle, strict=True):
        if ankle:
            continue
        outboard = plant.GetBodiesKinematicallyAffectedBy([joint.index()])
        inertia = 0.0
        for b in outboard:
            M = plant.get_body(b).CalcSpatialInertiaInBodyFrame(context)
            X_WB = plant.get_body(b).EvalPoseInWorld(context)
            m = M.get_mass()
            p_WBcm = X_WB @ M.get_com()
            r = p_WBcm - p_WJ
            r_perp = r - axis_W * (r @ axis_W)
            R_WB = X_WB.rotation().matrix()
            I_Bcm_B = M.Shift(M.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
            I_Bcm_W = R_WB @ I_Bcm_B @ R_WB.T
            inertia += float(axis_W @ I_Bcm_W @ axis_W) + m * float(r_perp @ r_perp)
        wheels.append({"joint": joint, "axis_W": axis_W, "inertia": inertia})
    return wheels


def flywheel_bound(
    sole, *, p_WCcm, v_WCcm, mass_kg, g, theta, wheels, theta_max, tau_max
) -> float:  # fmt: skip
    """The LIP-plus-flywheel bound along θ: m ω (d(θ) + Δ), the largest Δ
    summed over the hip joints, each scaled by how squarely its axis turns
    the upper body against the push, |axis · (e_z × e)| (a sum, not the
    largest: two joints together may turn about any horizontal axis).
    ``theta_max``, ``tau_max``: per joint name (rad, N m; inf: no limit)."""
    omega = math.sqrt(g / p_WCcm[2])
    e = np.array([math.cos(theta), math.sin(theta), 0.0])
    a = np.cross([0.0, 0.0, 1.0], e)
    growth = 0.0
    for wheel in wheels:
        name = wheel["joint"].name()
        share = abs(float(wheel["axis_W"] @ a))
        d = flywheel_growth(
            inertia=wheel["inertia"], theta_max=theta_max[name], tau_max=tau_max[name],
            mass_kg=mass_kg, g=g, omega=omega,
        )  # fmt: skip
        growth += share * d
    xi = np.asarray(p_WCcm[:2]) + np.asarray(v_WCcm[:2]) / omega
    d_edge = max(distance_to_edge(sole, xi, e[:2]) + growth, 0.0)
    return mass_kg * omega * d_edge


def com_state(plant, context):
    """(m, p_WCcm, v_WCcm) of the plant at its context."""
    m = plant.CalcTotalMass(context)
    p = plant.CalcCenterOfMassPositionInWorld(context)
    v = plant.CalcCenterOfMassTranslationalVelocityInWorld(context)
    return m, p, v
