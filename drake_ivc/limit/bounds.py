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
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.tree import BodyIndex, RevoluteJoint

from drake_ivc.robots.stance import rigid_foot


def distance_to_edge(sole, p_xy, e_xy) -> float:
    """Distance from p along e to the sole's boundary (negative if p is
    outside on that side)."""
    slack = sole.offsets - sole.normals @ np.asarray(p_xy, float)
    rate = sole.normals @ np.asarray(e_xy, float)
    ahead = rate > 1e-12
    return float(np.min(slack[ahead] / rate[ahead]))


@dataclass(frozen=True)
class LipState:
    """The LIP of a robot whose stance foot is welded: the moving bodies'
    mass m₁, CoM height z₁ and capture point ξ₁ = c₁ + ċ₁/ω (ω = √(g/z₁)),
    and the foot's mass m₀ at x₀, which does not move but weighs on the ZMP.
    The ZMP's reach for the moving mass is the sole scaled about x₀ by
    m/m₁ (m = m₀ + m₁); in total terms ξ₁ may go as far as the mass-weighted
    point ξ = (m₀ x₀ + m₁ ξ₁)/m reaching the sole's edge."""

    mass_kg: float  # m
    moving_mass_kg: float  # m₁
    omega: float  # √(g/z₁)
    xi_xy: np.ndarray  # ξ, the mass-weighted capture point
    g: float


def lip_state(plant, context, *, stance_foot_body: str) -> LipState:
    """The LipState of the welded plant at its context."""
    foot = {body.index() for body, _ in rigid_foot(plant, plant.GetBodyByName(stance_foot_body))}
    g = float(np.linalg.norm(plant.gravity_field().gravity_vector()))
    m0 = m1 = 0.0
    x0, c1, p1 = np.zeros(2), np.zeros(3), np.zeros(3)
    for i in range(1, plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        M = body.CalcSpatialInertiaInBodyFrame(context)
        m = M.get_mass()
        if m <= 0.0:
            continue
        X_WB = body.EvalPoseInWorld(context)
        p_WBcm = X_WB @ M.get_com()
        if body.index() in foot:
            m0 += m
            x0 += m * p_WBcm[:2]
        else:
            V = body.EvalSpatialVelocityInWorld(context)
            v_WBcm = V.translational() + np.cross(V.rotational(), p_WBcm - X_WB.translation())
            m1 += m
            c1 += m * p_WBcm
            p1 += m * v_WBcm
    c1, v1 = c1 / m1, p1 / m1
    x0 = x0 / m0 if m0 > 0 else np.zeros(2)
    omega = math.sqrt(g / c1[2])
    xi1 = c1[:2] + v1[:2] / omega
    return LipState(
        mass_kg=m0 + m1, moving_mass_kg=m1, omega=omega, xi_xy=(m0 * x0 + m1 * xi1) / (m0 + m1),
        g=g,
    )  # fmt: skip


def lip_bound(sole, state: LipState, theta: float) -> float:
    """m ω d(θ): the LIP's largest impulse along θ (an impulse ι moves ξ₁ by
    ι/(m₁ ω), so ξ by ι/(m ω); d is ξ's distance to the edge)."""
    e = np.array([math.cos(theta), math.sin(theta)])
    return state.mass_kg * state.omega * max(distance_to_edge(sole, state.xi_xy, e), 0.0)


def flywheel_growth(*, inertia, theta_max, tau_max, mass_kg, g, omega) -> float:
    """Δ, m: how far the flywheel grows the capturable region."""
    if inertia <= 0.0 or theta_max <= 0.0:
        return 0.0
    if not math.isfinite(tau_max):
        return inertia * theta_max * omega**2 / (mass_kg * g)
    T1 = math.sqrt(inertia * theta_max / tau_max)
    return tau_max / (mass_kg * g) * (1.0 - math.exp(-omega * T1)) ** 2


# A joint that turns more of the moving mass than this is a pivot of the
# whole robot (an ankle, a knee under it), not a flywheel.
UPPER_BODY_SHARE = 0.9


def hip_flywheels(plant, context, *, stance_foot_body: str, pushed_body: str, p_WAnkle):
    """The flywheel candidates for a push: each revolute joint with a
    horizontal axis on the path from the stance foot to the pushed body,
    except those at the ankle (within 1 cm of it: the LIP's own) and those
    that turn more than UPPER_BODY_SHARE of the moving mass (the whole robot
    pivots there: the LIP, not a flywheel). Per joint: its axis in the world
    and the inertia of everything outboard of it about that axis (kg m²)."""
    # The joints between the foot and the pushed body, whichever way each
    # points (a published model re-rooted at its foot has reversed joints).
    foot = plant.GetBodyByName(stance_foot_body).index()
    target = plant.GetBodyByName(pushed_body).index()
    joints = [plant.get_joint(j) for j in plant.GetJointIndices()]
    via = {foot: []}
    todo = [foot]
    while todo and target not in via:
        b = todo.pop(0)
        for joint in joints:
            ends = (joint.parent_body().index(), joint.child_body().index())
            if b in ends:
                other = ends[1] if ends[0] == b else ends[0]
                if other not in via and other != plant.world_body().index():
                    via[other] = [*via[b], joint]
                    todo.append(other)
    path = via.get(target, [])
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
    foot_bodies = {b.index() for b, _ in rigid_foot(plant, plant.get_body(foot))}
    moving = sum(
        plant.get_body(BodyIndex(i)).CalcSpatialInertiaInBodyFrame(context).get_mass()
        for i in range(1, plant.num_bodies())
        if BodyIndex(i) not in foot_bodies
    )
    for (joint, axis_W, p_WJ), ankle in zip(horizontal, at_ankle, strict=True):
        outboard = plant.GetBodiesKinematicallyAffectedBy([joint.index()])
        share = (
            sum(
                plant.get_body(b).CalcSpatialInertiaInBodyFrame(context).get_mass()
                for b in outboard
            )
            / moving
        )
        if ankle or share > UPPER_BODY_SHARE:
            continue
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


def flywheel_bound(sole, state: LipState, *, theta, wheels, theta_max, tau_max) -> float:
    """The LIP-plus-flywheel bound along θ: the LIP's, plus m₁ ω Δ with Δ
    summed over the hip joints, each scaled by how squarely its axis turns
    the upper body against the push, |axis · (e_z × e)| (a sum, not the
    largest: two joints together may turn about any horizontal axis).
    ``theta_max``, ``tau_max``: per joint name (rad, N m; inf: no limit)."""
    e = np.array([math.cos(theta), math.sin(theta), 0.0])
    a = np.cross([0.0, 0.0, 1.0], e)
    growth = 0.0
    for wheel in wheels:
        name = wheel["joint"].name()
        share = abs(float(wheel["axis_W"] @ a))
        d = flywheel_growth(
            inertia=wheel["inertia"], theta_max=theta_max[name], tau_max=tau_max[name],
            mass_kg=state.moving_mass_kg, g=state.g, omega=state.omega,
        )  # fmt: skip
        growth += share * d
    lip = lip_bound(sole, state, theta)
    return lip + state.moving_mass_kg * state.omega * growth
