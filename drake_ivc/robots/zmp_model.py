"""The controller's model of the ZMP: the affine map p_WZmp(u) at a state,
from the ground reaction wrench of a copy of the robot (docs/method.md §2)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.tree import BodyIndex, RotationalInertia, SpatialInertia

from drake_ivc.robots.tree_copy import copy_tree
from drake_ivc.systems.zmp import ZmpAffineMap

ZMP_METHODS = ("point_mass", "wrench")


def _cross3(a, b) -> np.ndarray:
    """np.cross of two 3-vectors, in its operation order (each product
    rounded, then the difference: the same bits), without its per-call
    overhead (it runs every control step in the capture mode)."""
    a0, a1, a2 = (float(c) for c in a)
    b0, b1, b2 = (float(c) for c in b)
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _lump_masses(copy, context) -> None:
    """Every body a point mass at its CoM (the thesis's model)."""
    for i in range(copy.num_bodies()):
        body = copy.get_body(BodyIndex(i))
        if body.index() == copy.world_body().index():
            continue
        M_BBo_B = body.CalcSpatialInertiaInBodyFrame(context)
        point = (
            SpatialInertia.MakeFromCentralInertia(
                M_BBo_B.get_mass(), M_BBo_B.get_com(), RotationalInertia(0.0, 0.0, 0.0)
            )
            if M_BBo_B.get_mass() > 0.0
            else SpatialInertia.Zero()
        )
        body.SetSpatialInertiaInBodyFrame(context, point)


def _dof_index(plant, copy):
    """The welded robot's (q, v) entries -> the copy's (matched by joint name)."""
    q_index, v_index = np.empty(plant.num_positions(), int), np.empty(plant.num_velocities(), int)
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        if joint.num_velocities() == 0:
            continue
        twin = copy.GetJointByName(joint.name())
        for k in range(joint.num_positions()):
            q_index[joint.position_start() + k] = twin.position_start() + k
        for k in range(joint.num_velocities()):
            v_index[joint.velocity_start() + k] = twin.velocity_start() + k
    return q_index, v_index


def pulse_generalized_force(plant, context, pulse):
    """J_Bqᵀ F_W: the pulse's generalised force on the plant at its context
    (float or AutoDiff, as the plant), J_Bq the point's translational
    Jacobian in v."""
    from pydrake.multibody.tree import JacobianWrtVariable

    frame = plant.GetBodyByName(pulse.body).body_frame()
    world = plant.world_frame()
    J = plant.CalcJacobianTranslationalVelocity(
        context, JacobianWrtVariable.kV, frame, np.asarray(pulse.p_BoBq_B, float), world, world
    )
    return J.T @ np.asarray(pulse.f_W, float)


@dataclass(frozen=True)
class FloatingCopy:
    """A ZmpModel's floating copy for a caller's own inverse dynamics (the
    recover mode's rows, the limit's transcription), with a context of its
    own so that the model's cache is untouched.

    ``plant``: the copy (its stance foot a floating base, held at the weld
    pose; point masses or inertias as the ZMP method says); ``context``: a
    fresh context of it with the model's parameters and the foot's pose;
    ``qv_full``: the copy's (q, v) at that pose (a template to write the
    welded robot's x into, a copy); ``qv_index``: where the welded robot's
    x = (q, v) goes in it; ``joint_columns``: the joints' velocity columns
    (a slice when contiguous); ``base``: the floating joint's six velocity
    columns (ω_WF, v_WFo in W: the ground's wrench rows (n_Fo, f));
    ``wrench_to_zmp``: the 3×6 map (n_Fo, f) -> (N_x, N_y, D); ``nv``: the
    welded robot's velocities; ``mass``: the total mass, kg; ``gravity``:
    g_W, m/s²."""

    plant: object
    context: object
    qv_full: np.ndarray
    qv_index: np.ndarray
    joint_columns: object
    base: slice
    wrench_to_zmp: np.ndarray
    nv: int
    mass: float
    gravity: np.ndarray


class ZmpModel:
    """The ZMP's affine map by inverse dynamics of a copy of the robot whose
    stance foot is free (a floating base) but held at its weld pose with zero
    acceleration: the floating joint's six generalised forces are the wrench
    the ground must apply.

    ``method="wrench"`` uses the model's inertias: the exact ZMP (centre of
    pressure). ``method="point_mass"`` gives every body of the copy a point
    mass at its CoM: the thesis's formula, in a few C++ calls instead of
    three per body.

    Args:
        plant: the finalized (welded) plant the copy is made from.
        stance_foot_body: the body welded to the world.
        method: one of ZMP_METHODS.
    """

    def __init__(self, *, plant, stance_foot_body, method="point_mass"):
        copy = copy_tree(plant, stance_foot_body=stance_foot_body, weld_foot=False)
        foot = copy.GetBodyByName(stance_foot_body)
        context = copy.CreateDefaultContext()
        if method == "point_mass":
            _lump_masses(copy, context)
        # The foot held where the weld puts it.
        X_WF = plant.GetBodyByName(stance_foot_body).EvalPoseInWorld(plant.CreateDefaultContext())
        copy.SetFreeBodyPose(context, foot, X_WF)
        self._copy = copy
        self._context = context
        self._nv = plant.num_velocities()
        q_index, v_index = _dof_index(plant, copy)
        start = copy.GetJointByName(f"{stance_foot_body}_floating").velocity_start()
        # QuaternionFloatingJoint velocities: ω_WF (in W), then v_WFo (in W).
        self._base = slice(start, start + 6)
        # The joints' columns: a slice (a view, no copy) when contiguous.
        contiguous = np.array_equal(v_index, np.arange(v_index[0], v_index[0] + self._nv))
        self._joint_columns = slice(v_index[0], v_index[0] + self._nv) if contiguous else v_index
        # Moment about the world origin n_O = n_Fo + p_WFo × f; the CoP on z = 0
        # is x = −n_Oy / f_z, y = n_Ox / f_z: rows (N_x, N_y, D) of a 3×6 map.
        p = X_WF.translation()
        self._p_WFo = p.copy()
        skew = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
        to_origin = np.hstack([np.eye(3), skew])  # n_O = to_origin @ (n_Fo, f)
        self._wrench_to_zmp = np.vstack([-to_origin[1], to_origin[0], np.eye(6)[5]])
        # x = (q, v) of the welded robot -> (q, v) of the copy.
        self._qv_full = np.concatenate(
            [copy.GetPositions(context), np.zeros(copy.num_velocities())]
        )
        self._qv_index = np.concatenate([q_index, copy.num_positions() + v_index])
        self._last_x, self._last_dynamics = None, None
        self._context_x = None  # the welded robot's state the context holds
        self._mass = copy.CalcTotalMass(context)
        self._gravity = np.array(copy.gravity_field().gravity_vector(), dtype=float)

    def _set_state(self, x) -> None:
        """The copy's context at the welded robot's state x (set only when x
        differs from the state it holds)."""
        if self._context_x is not None and np.array_equal(x, self._context_x):
            return
        self._qv_full[self._qv_index] = x
        self._copy.SetPositionsAndVelocities(self._context, self._qv_full)
        self._context_x = np.array(x, dtype=float)

    def _floating_dynamics(self, x):
        """(M, C v − τ_g) of the floating copy at the welded robot's state x,
        its foot held. The estimator's ports (ZMP map, torque map, contact
        wrench map) all ask at the same x in a control step: the last answer
        is kept and reused for an equal x (a cache of a pure function, so the
        results are the same with or without it)."""
        if self._last_x is not None and np.array_equal(x, self._last_x):
            return self._last_dynamics
        self._set_state(x)
        copy, context = self._copy, self._context
        M = copy.CalcMassMatrix(context)
        tau_0 = copy.CalcBiasTerm(context) - copy.CalcGravityGeneralizedForces(context)
        self._last_x, self._last_dynamics = np.array(x, dtype=float), (M, tau_0)
        return M, tau_0

    def calc_dynamics(self, x):
        """(M, n) of the welded robot at x: the copy's joint block of the mass
        matrix and joint rows of C v − τ_g, its foot held (zero base motion)."""
        M, tau_0 = self._floating_dynamics(x)
        columns = self._joint_columns
        return M[columns][:, columns].copy(), tau_0[columns].copy()

    def calc_wrench(self, x) -> tuple[np.ndarray, np.ndarray]:
        """(W_u, w_0): the ground's wrench on the held foot, w = W_u u + w_0,
        rows (n_Fo, f) in the world frame, moment about the foot's origin:
        the floating copy's base rows of M and of C v − τ_g (the foot held,
        the base's equation of motion gives what the ground must supply)."""
        M, tau_0 = self._floating_dynamics(x)
        return M[self._base, self._joint_columns].copy(), tau_0[self._base].copy()

    def calc_com(self, x) -> tuple[float, np.ndarray, np.ndarray]:
        """(m, p_WCcm, v_WCcm): the total mass and the centre of mass's
        position and velocity in the world at the welded robot's state x (the
        copy with its foot held at the weld: the welded plant's numbers; the
        point-mass copy keeps every body's mass and CoM)."""
        self._set_state(x)
        copy, context = self._copy, self._context
        p_WCcm = copy.CalcCenterOfMassPositionInWorld(context)
        v_WCcm = copy.CalcCenterOfMassTranslationalVelocityInWorld(context)
        return self._mass, np.array(p_WCcm, dtype=float), np.array(v_WCcm, dtype=float)

    def calc_angular_momentum(self, x) -> np.ndarray:
        """L_WCcm: the centroidal angular momentum (about the CoM, world) at
        the welded robot's state x. The floating copy's base rows of M times
        v are its spatial momentum about the foot's origin Fo (the base at
        rest): L_Fo = W_u[:3] v and m ċ = W_u[3:] v, so
        L_WCcm = L_Fo − (c − p_Fo) × m ċ."""
        W_u, _ = self.calc_wrench(x)
        v = np.asarray(x, dtype=float)[-self._nv :]
        L_Fo, P = W_u[:3] @ v, W_u[3:] @ v
        _, p_WCcm, _ = self.calc_com(x)
        return L_Fo - _cross3(p_WCcm - self._p_WFo, P)

    def calc_pulse(self, x, pulse) -> tuple[np.ndarray, np.ndarray]:
        """(ΔND, Δτ): what a force F_W at a body point (limit.transcription.
        Pulse) changes in (N_x, N_y, D) and in the joint torques at the
        welded robot's state x. The ground and the joints then supply the
        inverse dynamics less J_Bqᵀ F_W, J_Bq the point's Jacobian in the
        copy: ΔND = −S (J_Bqᵀ F_W)_base, Δτ = −(J_Bqᵀ F_W)_joints."""
        self._set_state(x)
        tau_F = pulse_generalized_force(self._copy, self._context, pulse)
        return -self._wrench_to_zmp @ tau_F[self._base], -tau_F[self._joint_columns]

    def floating_copy(self) -> FloatingCopy:
        """The floating copy and its layout, in a context of the caller's own
        (FloatingCopy)."""
        context = self._copy.CreateDefaultContext()
        context.SetTimeStateAndParametersFrom(self._context)
        return FloatingCopy(
            plant=self._copy,
            context=context,
            qv_full=self._qv_full.copy(),
            qv_index=self._qv_index,
            joint_columns=self._joint_columns,
            base=self._base,
            wrench_to_zmp=self._wrench_to_zmp,
            nv=self._nv,
            mass=float(self._mass),
            gravity=self._gravity,
        )

    @property
    def wrench_to_zmp(self) -> np.ndarray:
        """The 3×6 map from the ground's wrench on the held foot (n_Fo, f),
        world frame, moment about the foot's origin, to (N_x, N_y, D)."""
        return self._wrench_to_zmp

    @property
    def gravity(self) -> np.ndarray:
        """The gravity vector g_W (m/s²) the model's dynamics use."""
        return self._gravity

    @property
    def p_WFo(self) -> np.ndarray:
        """The held foot's origin in the world (the wrench's moment point)."""
        return self._p_WFo

    def calc(self, x) -> ZmpAffineMap:
        """The affine map at the welded robot's state x = (q, v); all NaN if x
        is not finite (Drake aborts the process on a non-finite state)."""
        return ZmpAffineMap.from_vector(self.calc_vector(x), self._nv)

    def calc_vector(self, x) -> np.ndarray:
        """calc(x) as ZmpAffineMap.to_vector() lays it out (what the
        estimator's port carries: no Python object per step)."""
        nv = self._nv
        flat = np.empty(3 * (nv + 1))
        if not math.isfinite(x.sum()):
            flat.fill(np.nan)
            return flat
        # Runs every control step: one SetPositionsAndVelocities, three
        # C++ dynamics calls, two small products.
        M, tau_0 = self._floating_dynamics(x)
        if not math.isfinite(tau_0.sum()):
            flat.fill(np.nan)  # velocities so large they overflow
            return flat
        # (N_x, N_y, D) = S (n_Fo, f), S precomputed in __init__; the base rows
        # of M are ∂(n_Fo, f)/∂u.
        S = self._wrench_to_zmp
        np.matmul(S, M[self._base, self._joint_columns], out=flat[: 3 * nv].reshape(3, nv))
        np.matmul(S, tau_0[self._base], out=flat[3 * nv :])
        return flat
