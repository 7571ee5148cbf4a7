"""The ZMP estimator: the Zero Moment Point as an affine ratio in u.

With computed torque, q̈ = u, so the ground reaction wrench, and with it the
ZMP, is N(u)/D(u) with N(u) = N_u u + N_0 and D(u) = D_u·u + D_0
(docs/method.md §2). The same map serves the switch (which evaluates it at
u_nom and u_cur) and the corrective controllers (which need N_u, N_0, D_u,
D_0 to write "ZMP on a line/point" as A u = b).
"""

from __future__ import annotations

import math

import numpy as np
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


# The ``com_state`` port: m, p_WCcm, v_WCcm, L_WCcm (the centroidal angular
# momentum) and p_WFo (the wrench map's moment point, the held foot's origin).
COM_STATE_SIZE = 13


class ZmpEstimator(LeafSystem):
    """The ZMP's affine map at the current state (what the switch needs).

    .. pydrake_system::

        name: ZmpEstimator
        input_ports:
        - estimated_state
        output_ports:
        - zmp_affine_map
        - torque_map (optional)
        - contact_wrench_map (optional)
        - com_state (optional)

    ``zmp_affine_map`` is laid out as ZmpAffineMap.to_vector() (a vector
    port: no Python object crosses into Drake each step). With
    ``torque_map``, a second port carries M(q) (row by row) and n(q, q̇);
    with ``wrench_map``, ``contact_wrench_map`` carries the ground's wrench
    on the held foot (W_u row by row, then w_0); with ``com_state``, that
    port carries (m, p_WCcm, v_WCcm, L_WCcm, p_WFo), all NaN for a non-finite state.

    Args:
        zmp_model: the controller's ZmpModel of the robot.
        nv: number of generalised velocities.
    """

    def __init__(self, *, zmp_model, nv, torque_map=False, wrench_map=False, com_state=False):
        super().__init__()
        self._zmp_model = zmp_model
        self._state_port = self.DeclareVectorInputPort("estimated_state", 2 * nv)
        state = {self.input_port_ticket(self._state_port.get_index())}
        self._map_port = self.DeclareVectorOutputPort(
            "zmp_affine_map", 3 * (nv + 1), self._CalcMap, prerequisites_of_calc=state
        )
        if torque_map:
            # M(q) and n(q, q̇) of the welded robot, for the QP's torque rows.
            self.DeclareVectorOutputPort(
                "torque_map", nv * nv + nv, self._CalcTorqueMap, prerequisites_of_calc=state
            )
        if wrench_map:
            # The ground's wrench on the held foot, affine in u, for the QP's
            # contact-wrench rows on the ground.
            self.DeclareVectorOutputPort(
                "contact_wrench_map", 6 * nv + 6, self._CalcWrenchMap, prerequisites_of_calc=state
            )
        if com_state:
            # The capture mode's mass, CoM position and velocity (world).
            self.DeclareVectorOutputPort(
                "com_state", COM_STATE_SIZE, self._CalcComState, prerequisites_of_calc=state
            )

    def _CalcComState(self, context, output: BasicVector):
        x = self._state_port.Eval(context)
        if not math.isfinite(x.sum()):
            output.SetFromVector(np.full(COM_STATE_SIZE, np.nan))  # (Drake aborts on it)
            return
        model = self._zmp_model
        mass, p_WCcm, v_WCcm = model.calc_com(x)
        L_WCcm = model.calc_angular_momentum(x)
        output.SetFromVector(np.concatenate([[mass], p_WCcm, v_WCcm, L_WCcm, model.p_WFo]))

    def _CalcMap(self, context, output: BasicVector):
        output.SetFromVector(self._zmp_model.calc_vector(self._state_port.Eval(context)))

    def _CalcWrenchMap(self, context, output: BasicVector):
        W_u, w_0 = self._zmp_model.calc_wrench(self._state_port.Eval(context))
        output.SetFromVector(np.concatenate([W_u.ravel(), w_0]))

    def _CalcTorqueMap(self, context, output: BasicVector):
        M, n = self._zmp_model.calc_dynamics(self._state_port.Eval(context))
        output.SetFromVector(np.concatenate([M.ravel(), n]))
