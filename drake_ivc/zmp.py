"""The Zero Moment Point of a point-mass robot, as an affine ratio in u.

With computed torque, q̈ = u, so every point mass's acceleration is affine in
u: a_i = J_i(q) u + J̇_i(q, q̇) q̇. The point-mass ZMP formula (thesis-spec §1)

    r_x = [Σ m_i (z̈_i − g_z) x_i − Σ m_i (ẍ_i − g_x) z_i] / Σ m_i (z̈_i − g_z)
    r_y = [Σ m_i (z̈_i − g_z) y_i − Σ m_i (ÿ_i − g_y) z_i] / Σ m_i (z̈_i − g_z)

is then N(u)/D(u) with N(u) = N_u u + N_0 and D(u) = D_u·u + D_0. The same
map serves the estimator (evaluate it at u) and the corrective controllers
(which need N_u, N_0, D_u, D_0 to write "ZMP on a line/point" as A u = b).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.tree import BodyIndex, JacobianWrtVariable
from pydrake.systems.framework import BasicVector, LeafSystem


class ZmpAffineMap:
    """p_WZmp(u) = (N_u u + N_0) / (D_u·u + D_0); D is the total vertical
    inertial-plus-gravity force divided by −1 (the foot's normal force).

    Stored stacked, rows (N_x, N_y, D): ``ND_u`` (3, nv) and ``ND_0`` (3,),
    one product per evaluation; N_u, N_0, D_u are read-only views of them
    and D_0 a float.
    """

    __slots__ = ("ND_u", "ND_0")

    def __init__(self, *, N_u, N_0, D_u, D_0):
        ND_u = np.vstack([np.asarray(N_u, dtype=float), np.asarray(D_u, dtype=float)])
        ND_0 = np.append(np.asarray(N_0, dtype=float), float(D_0))
        if ND_u.shape[0] != 3 or ND_0.shape != (3,):
            raise ValueError("ZmpAffineMap: N_u must be (2, nv), D_u (nv,), N_0 (2,)")
        self._set(ND_u, ND_0)

    def _set(self, ND_u, ND_0):
        ND_u.flags.writeable = False
        ND_0.flags.writeable = False
        object.__setattr__(self, "ND_u", ND_u)
        object.__setattr__(self, "ND_0", ND_0)

    def __setattr__(self, name, value):
        raise AttributeError("ZmpAffineMap is immutable")

    @staticmethod
    def from_stacked(ND_u, ND_0) -> ZmpAffineMap:
        """From freshly computed stacked arrays (taken over, not copied)."""
        zmp_map = object.__new__(ZmpAffineMap)
        zmp_map._set(ND_u, ND_0)
        return zmp_map

    def to_vector(self) -> np.ndarray:
        """(ND_u row by row, ND_0): the 3 (nv + 1) numbers a vector port
        carries (ZmpEstimator's ``zmp_affine_map``)."""
        return np.concatenate([self.ND_u.ravel(), self.ND_0])

    @staticmethod
    def from_vector(vector, nv: int) -> ZmpAffineMap:
        """The inverse of to_vector (views of ``vector``, read-only)."""
        vector = np.asarray(vector, dtype=float)
        if vector.shape != (3 * (nv + 1),):
            raise ValueError(f"ZmpAffineMap: expected {3 * (nv + 1)} numbers, got {vector.shape}")
        return ZmpAffineMap.from_stacked(vector[: 3 * nv].reshape(3, nv), vector[3 * nv :])

    @property
    def N_u(self) -> np.ndarray:  # (2, nv), N·m / (rad/s²) per unit of u
        return self.ND_u[:2]

    @property
    def N_0(self) -> np.ndarray:  # (2,), N·m
        return self.ND_0[:2]

    @property
    def D_u(self) -> np.ndarray:  # (nv,), N / (rad/s²)
        return self.ND_u[2]

    @property
    def D_0(self) -> float:  # N
        return float(self.ND_0[2])

    def __reduce__(self):  # copy, deepcopy and pickle (__setattr__ refuses)
        return ZmpAffineMap.from_stacked, (self.ND_u.copy(), self.ND_0.copy())

    def __repr__(self) -> str:
        return (
            f"ZmpAffineMap(N_u={self.N_u!r}, N_0={self.N_0!r}, D_u={self.D_u!r}, D_0={self.D_0!r})"
        )

    def numerator(self, u) -> np.ndarray:
        return self.N_u @ u + self.N_0

    def denominator(self, u) -> float:
        return float(self.D_u @ u + self.D_0)

    def zmp(self, u) -> np.ndarray:
        """The ZMP (x, y) in the ground frame implied by the command u."""
        return self.numerator(u) / self.denominator(u)

    def is_finite(self) -> bool:
        # The u-coefficients come from the mass matrix, finite whenever the
        # state is; ZmpModel.calc returns NaN (D_0 = NaN) for a bad state or an
        # overflowing bias term, so the constant terms decide (and are cheap).
        ND_0 = self.ND_0
        return math.isfinite(ND_0[0] + ND_0[1] + ND_0[2])

    @staticmethod
    def nan(nv: int) -> ZmpAffineMap:
        """A map of NaNs: what a non-finite state gives."""
        row = np.full(nv, np.nan)
        return ZmpAffineMap(N_u=np.vstack([row, row]), N_0=row[:2].copy(), D_u=row, D_0=np.nan)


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


def CalcZmpAffineMap(plant, plant_context, masses: list[PointMass]) -> ZmpAffineMap:
    """The point-mass ZMP's affine map at the plant context's state (q, v).

    Gravity is the plant's own gravity vector (a tilted vector models an
    inclined ground). Assumes q̇ = v (revolute/prismatic joints), so q̈ = u.
    Non-finite velocities give a non-finite map (callers check it).
    """
    world = plant.world_frame()
    g = plant.gravity_field().gravity_vector()
    nv = plant.num_velocities()
    k = len(masses)
    m = np.empty(k)
    P = np.empty((k, 3))  # p_WBcm per mass
    J = np.zeros((k, 3, nv))  # translational Jacobians wrt v
    B = np.zeros((k, 3))  # bias accelerations J̇ v
    for i, pm in enumerate(masses):
        m[i] = pm.mass
        if pm.p_WBcm_anchored is not None:
            P[i] = pm.p_WBcm_anchored  # welded: no motion, J = 0, bias = 0
            continue
        frame = plant.get_body(pm.body_index).body_frame()
        P[i] = plant.CalcPointsPositions(plant_context, frame, pm.p_BoBcm_B, world)[:, 0]
        J[i] = plant.CalcJacobianTranslationalVelocity(
            plant_context, JacobianWrtVariable.kV, frame, pm.p_BoBcm_B, world, world
        )
        B[i] = plant.CalcBiasTranslationalAcceleration(
            plant_context, JacobianWrtVariable.kV, frame, pm.p_BoBcm_B, world, world
        )[:, 0]
    # Overflowing velocities make inf·0 here; the result is then non-finite
    # and the switch treats it as a numerical failure.
    with np.errstate(invalid="ignore", over="ignore"):
        A0 = B - g  # (ẍ, ÿ, z̈) − g at u = 0
        az_u = J[:, 2, :]  # ∂z̈/∂u
        N_u = np.empty((2, nv))
        N_0 = np.empty(2)
        for r in (0, 1):
            N_u[r] = (m * P[:, r]) @ az_u - (m * P[:, 2]) @ J[:, r, :]
            N_0[r] = (m * P[:, r]) @ A0[:, 2] - (m * P[:, 2]) @ A0[:, r]
        D_u = m @ az_u
        D_0 = float(m @ A0[:, 2])
    return ZmpAffineMap(N_u=N_u, N_0=N_0, D_u=D_u, D_0=D_0)


ZMP_METHODS = ("point_mass", "wrench")


class ZmpModel:
    """The ZMP's affine map from the ground reaction wrench, by inverse
    dynamics of a copy of the robot whose stance foot is free (a floating
    base) but held at its weld pose with zero acceleration: the floating
    joint's six generalised forces are the wrench the ground must apply.

    ``method="wrench"`` uses the model's inertias: the exact ZMP (centre of
    pressure). ``method="point_mass"`` gives every body of the copy a point
    mass at its CoM: the thesis's formula, CalcZmpAffineMap() above, in a few
    C++ calls instead of three per body.

    Args:
        plant: the finalized (welded) plant, for gravity and joint names.
        model_file: the same model file, parsed again for the copy.
        stance_foot_body: the body welded to the world.
        method: one of ZMP_METHODS.
    """

    def __init__(self, *, plant, model_file, stance_foot_body, method="point_mass"):
        from pydrake.multibody.plant import MultibodyPlant
        from pydrake.multibody.tree import RotationalInertia, SpatialInertia

        from drake_ivc.errors import ModelError
        from drake_ivc.models import add_robot

        if method not in ZMP_METHODS:
            raise ValueError(f"zmp method must be one of {ZMP_METHODS}, got {method!r}")
        copy = MultibodyPlant(0.0)
        add_robot(copy, model_file=model_file, stance_foot_body=stance_foot_body)
        copy.mutable_gravity_field().set_gravity_vector(plant.gravity_field().gravity_vector())
        foot = copy.GetBodyByName(stance_foot_body)
        weld = [
            copy.get_joint(j)
            for j in copy.GetJointIndices()
            if copy.get_joint(j).num_velocities() == 0
            and {copy.get_joint(j).parent_body().index(), copy.get_joint(j).child_body().index()}
            == {copy.world_body().index(), foot.index()}
        ]
        if len(weld) != 1:
            raise ModelError(
                f"{model_file}: the stance foot {stance_foot_body!r} must be welded directly "
                "to the world"
            )
        copy.RemoveJoint(weld[0])
        copy.Finalize()
        context = copy.CreateDefaultContext()
        if method == "point_mass":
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
        # The foot held where the weld puts it.
        X_WF = plant.GetBodyByName(stance_foot_body).EvalPoseInWorld(plant.CreateDefaultContext())
        copy.SetFreeBodyPose(context, foot, X_WF)
        self._copy = copy
        self._context = context
        self._nv = plant.num_velocities()
        # Original joint dofs -> the copy's dofs (matched by joint name).
        q_index, v_index = np.empty(plant.num_positions(), int), np.empty(self._nv, int)
        for j in plant.GetJointIndices():
            joint = plant.get_joint(j)
            if joint.num_velocities() == 0:
                continue
            twin = copy.GetJointByName(joint.name())
            for k in range(joint.num_positions()):
                q_index[joint.position_start() + k] = twin.position_start() + k
            for k in range(joint.num_velocities()):
                v_index[joint.velocity_start() + k] = twin.velocity_start() + k
        start = foot.floating_velocities_start_in_v()
        # QuaternionFloatingJoint velocities: ω_WF (in W), then v_WFo (in W).
        self._base = slice(start, start + 6)
        # The joints' columns: a slice (a view, no copy) when contiguous.
        contiguous = np.array_equal(v_index, np.arange(v_index[0], v_index[0] + self._nv))
        self._joint_columns = slice(v_index[0], v_index[0] + self._nv) if contiguous else v_index
        # Moment about the world origin n_O = n_Fo + p_WFo × f; the CoP on z = 0
        # is x = −n_Oy / f_z, y = n_Ox / f_z: rows (N_x, N_y, D) of a 3×6 map.
        p = X_WF.translation()
        skew = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
        to_origin = np.hstack([np.eye(3), skew])  # n_O = to_origin @ (n_Fo, f)
        self._wrench_to_zmp = np.vstack([-to_origin[1], to_origin[0], np.eye(6)[5]])
        # x = (q, v) of the welded robot -> (q, v) of the copy.
        self._qv_full = np.concatenate(
            [copy.GetPositions(context), np.zeros(copy.num_velocities())]
        )
        self._qv_index = np.concatenate([q_index, copy.num_positions() + v_index])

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
        self._qv_full[self._qv_index] = x
        copy, context = self._copy, self._context
        copy.SetPositionsAndVelocities(context, self._qv_full)
        M = copy.CalcMassMatrix(context)
        tau_0 = copy.CalcBiasTerm(context) - copy.CalcGravityGeneralizedForces(context)
        if not math.isfinite(tau_0.sum()):
            flat.fill(np.nan)  # velocities so large they overflow
            return flat
        # (N_x, N_y, D) = S (n_Fo, f), S precomputed in __init__; the base rows
        # of M are ∂(n_Fo, f)/∂u.
        S = self._wrench_to_zmp
        np.matmul(S, M[self._base, self._joint_columns], out=flat[: 3 * nv].reshape(3, nv))
        np.matmul(S, tau_0[self._base], out=flat[3 * nv :])
        return flat


class ZmpEstimator(LeafSystem):
    """The ZMP that a command u would cause at the current state.

    .. pydrake_system::

        name: ZmpEstimator
        input_ports:
        - estimated_state
        - u
        output_ports:
        - zmp_affine_map
        - zmp

    ``zmp_affine_map`` depends on the state only (it is what the invariance
    switch needs), laid out as ZmpAffineMap.to_vector() (a vector port: no
    Python object crosses into Drake each step); ``zmp`` is (x, y, max_h):
    the ZMP of ``u`` and its largest signed distance from the sole's edges
    (negative = inside).

    Args:
        zmp_model: a ZmpModel of the robot.
        sole: the SolePolygon.
        nv: number of generalised velocities.
    """

    def __init__(self, *, zmp_model, sole, nv):
        super().__init__()
        self._zmp_model = zmp_model
        self._sole = sole
        self._nv = nv
        self._state_port = self.DeclareVectorInputPort("estimated_state", 2 * nv)
        self._u_port = self.DeclareVectorInputPort("u", nv)
        state_ticket = {self.input_port_ticket(self._state_port.get_index())}
        both_tickets = state_ticket | {self.input_port_ticket(self._u_port.get_index())}
        self._map_port = self.DeclareVectorOutputPort(
            "zmp_affine_map", 3 * (nv + 1), self._CalcMap, prerequisites_of_calc=state_ticket
        )
        self._zmp_port = self.DeclareVectorOutputPort(
            "zmp", 3, self._CalcZmp, prerequisites_of_calc=both_tickets
        )

    def _CalcMap(self, context, output: BasicVector):
        output.SetFromVector(self._zmp_model.calc_vector(self._state_port.Eval(context)))

    def _CalcZmp(self, context, output: BasicVector):
        zmp_map = ZmpAffineMap.from_vector(self._map_port.Eval(context), self._nv)
        p = zmp_map.zmp(self._u_port.Eval(context))
        output.SetFromVector([p[0], p[1], float(np.max(self._sole.h(p)))])
