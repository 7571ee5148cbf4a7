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

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.tree import BodyIndex, JacobianWrtVariable
from pydrake.systems.framework import BasicVector, LeafSystem


@dataclass(frozen=True)
class ZmpAffineMap:
    """p_WZmp(u) = (N_u u + N_0) / (D_u·u + D_0); D is the total vertical
    inertial-plus-gravity force divided by −1 (the foot's normal force)."""

    N_u: np.ndarray  # (2, nv), N·m / (rad/s²) per unit of u
    N_0: np.ndarray  # (2,), N·m
    D_u: np.ndarray  # (nv,), N / (rad/s²)
    D_0: float  # N

    def numerator(self, u) -> np.ndarray:
        return self.N_u @ u + self.N_0

    def denominator(self, u) -> float:
        return float(self.D_u @ u + self.D_0)

    def zmp(self, u) -> np.ndarray:
        """The ZMP (x, y) in the ground frame implied by the command u."""
        return self.numerator(u) / self.denominator(u)

    def to_vector(self) -> np.ndarray:
        return np.concatenate([self.N_u.ravel(), self.N_0, self.D_u, [self.D_0]])

    @staticmethod
    def from_vector(vector, nv: int) -> ZmpAffineMap:
        v = np.asarray(vector)
        return ZmpAffineMap(
            N_u=v[: 2 * nv].reshape(2, nv),
            N_0=v[2 * nv : 2 * nv + 2],
            D_u=v[2 * nv + 2 : 3 * nv + 2],
            D_0=float(v[3 * nv + 2]),
        )

    @staticmethod
    def size(nv: int) -> int:
        return 3 * nv + 3


@dataclass(frozen=True)
class PointMass:
    """A body's mass lumped at its centre of mass (rotational inertia dropped:
    the thesis's point-mass simplification)."""

    body_index: BodyIndex
    mass: float  # kg
    p_BoBcm_B: np.ndarray  # m


def point_masses(plant) -> list[PointMass]:
    """Every body of the plant that has mass, at its default CoM."""
    result = []
    for i in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        if body.index() == plant.world_body().index():
            continue
        mass = body.default_mass()
        if mass > 0.0:
            result.append(PointMass(body.index(), mass, np.array(body.default_com())))
    return result


def CalcZmpAffineMap(plant, plant_context, masses: list[PointMass]) -> ZmpAffineMap:
    """The point-mass ZMP's affine map at the plant context's state (q, v).

    Gravity is the plant's own gravity vector (a tilted vector models an
    inclined ground). Assumes q̇ = v (revolute/prismatic joints), so q̈ = u.
    """
    world = plant.world_frame()
    g = plant.gravity_field().gravity_vector()
    nv = plant.num_velocities()
    N_u = np.zeros((2, nv))
    N_0 = np.zeros(2)
    D_u = np.zeros(nv)
    D_0 = 0.0
    for pm in masses:
        frame = plant.get_body(pm.body_index).body_frame()
        p = plant.CalcPointsPositions(plant_context, frame, pm.p_BoBcm_B, world)[:, 0]
        J = plant.CalcJacobianTranslationalVelocity(
            plant_context, JacobianWrtVariable.kV, frame, pm.p_BoBcm_B, world, world
        )
        bias = plant.CalcBiasTranslationalAcceleration(
            plant_context, JacobianWrtVariable.kV, frame, pm.p_BoBcm_B, world, world
        )[:, 0]
        if not (np.all(np.isfinite(bias)) and np.all(np.isfinite(J))):
            # Velocities so large that the bias accelerations overflow.
            nan = np.full(nv, np.nan)
            return ZmpAffineMap(N_u=np.full((2, nv), np.nan), N_0=nan[:2], D_u=nan, D_0=np.nan)
        m = pm.mass
        # z̈ − g_z = J_z u + (bias_z − g_z), and likewise for x, y.
        az_u, az_0 = J[2], bias[2] - g[2]
        D_u += m * az_u
        D_0 += m * az_0
        for row, k in ((0, 0), (1, 1)):
            N_u[row] += m * (p[k] * az_u - p[2] * J[k])
            N_0[row] += m * (p[k] * az_0 - p[2] * (bias[k] - g[k]))
    return ZmpAffineMap(N_u=N_u, N_0=N_0, D_u=D_u, D_0=D_0)


class ZmpEstimator(LeafSystem):
    """The ZMP that a command u would cause at the current state.

    .. pydrake_system::

        name: ZmpEstimator
        input_ports:
        - estimated_state
        - u
        output_ports:
        - p_WZmp
        - max_h
        - zmp_affine_map

    ``zmp_affine_map`` depends on the state only (it is what the invariance
    switch needs); ``p_WZmp`` evaluates it at ``u``; ``max_h`` is the largest
    signed distance of that ZMP from the sole's edges (negative = inside).

    Args:
        plant: the finalized MultibodyPlant (not owned; must outlive this).
        sole: the SolePolygon.
    """

    def __init__(self, *, plant, sole):
        super().__init__()
        self._plant = plant
        self._sole = sole
        self._masses = point_masses(plant)
        self._nv = plant.num_velocities()
        nx = plant.num_multibody_states()
        # Scratch context: fully rewritten from the input at every calc, so it
        # carries no memory between calls (output ports are cached anyway).
        self._plant_context = plant.CreateDefaultContext()
        self._state_port = self.DeclareVectorInputPort("estimated_state", nx)
        self._u_port = self.DeclareVectorInputPort("u", self._nv)
        state_ticket = {self.input_port_ticket(self._state_port.get_index())}
        both_tickets = state_ticket | {self.input_port_ticket(self._u_port.get_index())}
        self._map_port = self.DeclareVectorOutputPort(
            "zmp_affine_map",
            ZmpAffineMap.size(self._nv),
            self._CalcMap,
            prerequisites_of_calc=state_ticket,
        )
        self._zmp_port = self.DeclareVectorOutputPort(
            "p_WZmp", 2, self._CalcZmp, prerequisites_of_calc=both_tickets
        )
        self._max_h_port = self.DeclareVectorOutputPort(
            "max_h", 1, self._CalcMaxH, prerequisites_of_calc=both_tickets
        )

    def _CalcMap(self, context, output: BasicVector):
        x = self._state_port.Eval(context)
        if not np.all(np.isfinite(x)):
            # Drake aborts the process on a non-finite state; report NaN and
            # let the switch flag it (the run ends as a numerical failure).
            output.SetFromVector(np.full(ZmpAffineMap.size(self._nv), np.nan))
            return
        self._plant.SetPositionsAndVelocities(self._plant_context, x)
        zmp_map = CalcZmpAffineMap(self._plant, self._plant_context, self._masses)
        output.SetFromVector(zmp_map.to_vector())

    def _zmp(self, context) -> np.ndarray:
        zmp_map = ZmpAffineMap.from_vector(self._map_port.Eval(context), self._nv)
        return zmp_map.zmp(self._u_port.Eval(context))

    def _CalcZmp(self, context, output: BasicVector):
        output.SetFromVector(self._zmp(context))

    def _CalcMaxH(self, context, output: BasicVector):
        output.SetAtIndex(0, float(np.max(self._sole.h(self._zmp(context)))))
