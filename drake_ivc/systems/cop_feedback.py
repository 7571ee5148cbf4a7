"""Contact-wrench feedback: what the foot's force-torque sensor measures
against what the controller's model predicted, fed back into the filter's
ZMP rows (docs/method.md §15).

The controller's ZMP map is the ground's wrench on a held foot under the
joints' accelerations u (§2): w(u) = W_u u + w_0. Whatever the model does
not know acts on the real foot too (a push on the torso, a foot that is not
held, model error), and the measured wrench differs from the prediction:
with computed torque on a welded robot, a force f on a link adds
Δw = (M_bj M_jj⁻¹ J_jᵀ − J_bᵀ) f whatever u is, so the same slope W_u and
a shifted constant describe the truth. ``ContactWrenchFeedback`` estimates
that shift once per control period from the last applied u (measured minus
predicted, one period old) and adds it to the constant terms of the maps
the filter reads.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_ivc.systems.foot_sensor import floating_velocity_index

# The ``measured_wrench`` port: the ground's wrench on the foot, moment about
# the held foot's origin p_WFo of the controller's model, world frame:
# (n_Fo, f), as ZmpModel.calc_wrench's rows.
WRENCH_SIZE = 6


def _cross(a, b) -> np.ndarray:
    """a × b for 3-vectors, written out (np.cross costs ~20 µs a call)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _shift_moment(n_A, f, p_BA) -> np.ndarray:
    """The moment about B of a wrench (n_A, f) about A, p_BA = p_A − p_B."""
    return n_A + _cross(p_BA, f)


class GroundFootWrench(LeafSystem):
    """The contact wrench on a floating stance foot, as a sole's sensor
    would give it: the foot's floating joint's share of the generalized
    contact forces (its velocities are ω_WF and v_WFo, both in W, so those
    six numbers are the moment about the foot's origin Fo and the force, in
    W; FootSensor reads them the same way), its moment moved to the held
    foot's origin of the controller's model.

    .. pydrake_system::

        name: GroundFootWrench
        input_ports:
        - state
        - generalized_contact_forces
        output_ports:
        - wrench

    Args:
        plant: the floating plant on the ground.
        floating_joint: the foot's QuaternionFloatingJoint.
        p_WFo_model: the held foot's origin of the controller's model.
    """

    def __init__(self, *, plant, floating_joint, p_WFo_model):
        super().__init__()
        self._q0 = floating_joint.position_start()
        self._v0 = floating_velocity_index(plant, floating_joint)
        self._p_WFo_model = np.asarray(p_WFo_model, dtype=float)
        self._state_port = self.DeclareVectorInputPort(
            "state", plant.num_positions() + plant.num_velocities()
        )
        self._forces_port = self.DeclareVectorInputPort(
            "generalized_contact_forces",
            plant.num_velocities(floating_joint.child_body().model_instance()),
        )
        self._wrench_port = self.DeclareVectorOutputPort("wrench", WRENCH_SIZE, self._CalcWrench)

    def _CalcWrench(self, context, output: BasicVector):
        p_WF = self._state_port.Eval(context)[self._q0 + 4 : self._q0 + 7]
        w = self._forces_port.Eval(context)[self._v0 : self._v0 + 6]
        n_Fo, f = w[:3], w[3:]
        n = _shift_moment(n_Fo, f, p_WF - self._p_WFo_model)
        output.SetFromVector(np.concatenate([n, f]))


class WeldFootWrench(LeafSystem):
    """The welded foot's measured wrench: the plant's reaction at the weld
    (the force on the foot at the weld's child frame Jc, in Jc), in W with
    its moment about the held foot's origin of the controller's model.

    .. pydrake_system::

        name: WeldFootWrench
        input_ports:
        - reaction_forces
        output_ports:
        - wrench

    Args:
        plant: the finalized, welded MultibodyPlant.
        weld: its joint between the world (parent) and the foot (child).
        p_WFo_model: the held foot's origin of the controller's model.
    """

    def __init__(self, *, plant, weld, p_WFo_model):
        super().__init__()
        self._weld_index = int(weld.index())
        X_WJ = weld.frame_on_child().CalcPoseInWorld(plant.CreateDefaultContext())
        self._R_WJ = X_WJ.rotation().matrix()
        self._p_FoJ_W = X_WJ.translation() - np.asarray(p_WFo_model, dtype=float)
        self._reaction_port = self.DeclareAbstractInputPort(
            "reaction_forces", plant.get_reaction_forces_output_port().Allocate()
        )
        self.DeclareVectorOutputPort("wrench", WRENCH_SIZE, self._CalcWrench)

    def _CalcWrench(self, context, output: BasicVector):
        F_CJc_Jc = self._reaction_port.Eval(context)[self._weld_index]
        f = self._R_WJ @ F_CJc_Jc.translational()
        n = _shift_moment(self._R_WJ @ F_CJc_Jc.rotational(), f, self._p_FoJ_W)
        output.SetFromVector(np.concatenate([n, f]))


class ContactWrenchFeedback(LeafSystem):
    """The filter's maps with the unmodelled wrench added (module docstring).

    .. pydrake_system::

        name: ContactWrenchFeedback
        input_ports:
        - zmp_affine_map
        - contact_wrench_map
        - u_applied
        - measured_wrench
        output_ports:
        - zmp_affine_map
        - contact_wrench_map
        - external_wrench

    At each control instant t_k a periodic update stores
    Δw_k = w_measured − (W_u u_k + w_0), the measured wrench against the
    model's for the u applied over the step that wrench acts on (the
    plant's contact results at t_k are those of the step about to be
    taken; a continuous welded plant's reaction at t_k is under the u held
    since t_{k−1}); the outputs add the stored Δw (so the filter at t_{k+1}
    reads the wrench of [t_k, t_{k+1}]): ``zmp_affine_map`` gets
    (N_x, N_y, D)_0 + S Δw, ``contact_wrench_map`` w_0 + Δw. The outputs do
    not depend on the measured wrench or u (no algebraic loop through the
    plant); ``external_wrench`` is Δw. A non-finite Δw (a non-finite map
    or measurement) is stored as zero.

    Args:
        nv: number of generalised velocities (the size of u).
        wrench_to_zmp: the 3×6 map (n_Fo, f) -> (N_x, N_y, D)
            (ZmpModel.wrench_to_zmp).
        period_s: the control period, s.
    """

    def __init__(self, *, nv, wrench_to_zmp, period_s):
        super().__init__()
        self._nv = nv
        self._S = np.asarray(wrench_to_zmp, dtype=float)
        self._map_port = self.DeclareVectorInputPort("zmp_affine_map", 3 * (nv + 1))
        self._wrench_map_port = self.DeclareVectorInputPort("contact_wrench_map", 6 * nv + 6)
        self._u_port = self.DeclareVectorInputPort("u_applied", nv)
        self._measured_port = self.DeclareVectorInputPort("measured_wrench", WRENCH_SIZE)
        self._delta_state = self.DeclareDiscreteState(WRENCH_SIZE)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._Update)
        state = {self.xd_ticket()}
        self.DeclareVectorOutputPort(
            "zmp_affine_map", 3 * (nv + 1), self._CalcMap,
            prerequisites_of_calc={self.input_port_ticket(self._map_port.get_index()), *state},
        )  # fmt: skip
        self.DeclareVectorOutputPort(
            "contact_wrench_map", 6 * nv + 6, self._CalcWrenchMap,
            prerequisites_of_calc={
                self.input_port_ticket(self._wrench_map_port.get_index()), *state
            },
        )  # fmt: skip
        self.DeclareStateOutputPort("external_wrench", self._delta_state)

    def _delta(self, context) -> np.ndarray:
        return context.get_discrete_state(self._delta_state).get_value()

    def _CalcMap(self, context, output: BasicVector):
        vector = self._map_port.Eval(context).copy()
        vector[3 * self._nv :] += self._S @ self._delta(context)
        output.SetFromVector(vector)

    def _CalcWrenchMap(self, context, output: BasicVector):
        vector = self._wrench_map_port.Eval(context).copy()
        vector[6 * self._nv :] += self._delta(context)
        output.SetFromVector(vector)

    def _Update(self, context, discrete_state):
        nv = self._nv
        vector = self._wrench_map_port.Eval(context)
        W_u, w_0 = vector[: 6 * nv].reshape(6, nv), vector[6 * nv :]
        predicted = W_u @ self._u_port.Eval(context) + w_0
        delta = self._measured_port.Eval(context) - predicted
        if not np.all(np.isfinite(delta)):
            delta = np.zeros(WRENCH_SIZE)
        discrete_state.set_value(self._delta_state, delta)


class MomentumWrenchObserver(LeafSystem):
    """The unmodelled wrench from the robot's momentum, for a foot that
    may tip (on the ground): the foot's sensor saturates there (its centre
    of pressure pinned on the edge it rocks on, whatever the body does), so
    measured minus predicted (ContactWrenchFeedback) learns at most the
    margin per step. What does not saturate is Newton–Euler: the external
    wrench on the robot over [t_k, t_{k+1}] is the rate of its spatial
    momentum (from the floating state, as an IMU and the encoders give it)
    minus the contact wrench and gravity,

        F_ext,O = (h_O(t_{k+1}) − h_O(t_k)) / P − w_O − (p_WCcm × m g, m g),

    and the joints' share of it, J_jᵀ f, shows in their accelerations: the
    joint rows of the floating dynamics, M_jb v̇_F + M_jj a = τ + J_jᵀ f − c_j,
    with a = (v_{k+1} − v_k)/P and v̇_F the foot's (both from the floating
    state) and τ the computed torque M_jj u_k + c_j, give
    M_jj⁻¹ J_jᵀ f = a − u_k + M_jj⁻¹ M_jb v̇_F (the foot's own motion
    taken out: a foot that rocks moves the joints too). For the
    controller's held foot the ground's wrench is then
    w(u) = W_u u + w_0 + Δw with

        Δw = W_u (a − u_k + M_jj⁻¹ M_jb v̇_F) − F_ext,Fo

    (the base rows M_bj q̈ + c_b − J_bᵀ f of §2 with q̈ = u + M⁻¹ J_jᵀ f).
    Δw is computed at t_{k+1} from the state then and what the update at t_k
    stored (v_k, u_k, W_u, h_O, the CoM and the contact wrench over
    [t_k, t_{k+1}]): one period old, like ContactWrenchFeedback's.

    .. pydrake_system::

        name: MomentumWrenchObserver
        input_ports:
        - zmp_affine_map
        - contact_wrench_map
        - u_applied
        - measured_wrench
        - joint_state
        - floating_state
        output_ports:
        - zmp_affine_map
        - contact_wrench_map
        - external_wrench

    The outputs depend on the maps, the two states and the stored values,
    not on u or the measured wrench (no algebraic loop through the plant).

    Args:
        nv: the joints' velocities (the size of u).
        wrench_to_zmp: the 3×6 map (n_Fo, f) -> (N_x, N_y, D).
        p_WFo: the held foot's origin of the controller's model.
        plant: the floating plant (its momentum, in a context of this
            system's own with the model's nominal parameters).
        period_s: the control period, s.
        joint_velocities: the joints' velocity indices in ``plant``, in
            the controller's order; base: the foot's floating joint's six.
    """

    def __init__(self, *, nv, wrench_to_zmp, p_WFo, plant, period_s, joint_velocities, base):
        super().__init__()
        self._nv, self._P = nv, float(period_s)
        self._S = np.asarray(wrench_to_zmp, dtype=float)
        self._p_WFo = np.asarray(p_WFo, dtype=float)
        self._plant = plant
        self._plant_context = plant.CreateDefaultContext()
        self._mass = plant.CalcTotalMass(self._plant_context)
        self._joints = np.asarray(joint_velocities, dtype=int)
        self._base = np.asarray(base, dtype=int)
        self._origin = np.zeros(3)
        self._gravity = np.asarray(plant.gravity_field().gravity_vector(), dtype=float)
        self._map_port = self.DeclareVectorInputPort("zmp_affine_map", 3 * (nv + 1))
        self._wrench_map_port = self.DeclareVectorInputPort("contact_wrench_map", 6 * nv + 6)
        self._u_port = self.DeclareVectorInputPort("u_applied", nv)
        self._measured_port = self.DeclareVectorInputPort("measured_wrench", WRENCH_SIZE)
        self._joint_port = self.DeclareVectorInputPort("joint_state", 2 * nv)
        self._floating_port = self.DeclareVectorInputPort(
            "floating_state", plant.num_positions() + plant.num_velocities()
        )
        # (valid, v_k, u_k, W_u (6 nv), h_O (6), p_WCcm (3), w_Fo (6), v_F (6)).
        self._layout = np.cumsum([0, 1, nv, nv, 6 * nv, 6, 3, 6, 6])
        self._stored = self.DeclareDiscreteState(int(self._layout[-1]))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._Update)
        ticket = self.input_port_ticket
        reads = {
            ticket(self._joint_port.get_index()),
            ticket(self._floating_port.get_index()),
            self.xd_ticket(),
        }
        # (h_O, p_WCcm, v_F, M_jj⁻¹ M_jb row by row) at the floating state:
        # a port, so that the update and the outputs share one evaluation.
        self._kinetics_port = self.DeclareVectorOutputPort(
            "kinetics", 15 + 6 * nv, self._CalcKinetics,
            prerequisites_of_calc={ticket(self._floating_port.get_index())},
        )  # fmt: skip
        self._external_port = self.DeclareVectorOutputPort(
            "external_wrench", WRENCH_SIZE, self._CalcExternal, prerequisites_of_calc=reads
        )
        self.DeclareVectorOutputPort(
            "zmp_affine_map", 3 * (nv + 1), self._CalcMap,
            prerequisites_of_calc={ticket(self._map_port.get_index()), *reads},
        )  # fmt: skip
        self.DeclareVectorOutputPort(
            "contact_wrench_map", 6 * nv + 6, self._CalcWrenchMap,
            prerequisites_of_calc={ticket(self._wrench_map_port.get_index()), *reads},
        )  # fmt: skip

    def _CalcKinetics(self, context, output: BasicVector):
        """h_O as (L_O, p), p_WCcm, the foot's velocity v_F and
        M_jj⁻¹ M_jb of the floating plant at its state."""
        plant, plant_context = self._plant, self._plant_context
        x_floating = self._floating_port.Eval(context)
        plant.SetPositionsAndVelocities(plant_context, x_floating)
        L = plant.CalcSpatialMomentumInWorldAboutPoint(plant_context, self._origin)
        p_WCcm = plant.CalcCenterOfMassPositionInWorld(plant_context)
        M = plant.CalcMassMatrix(plant_context)
        joints, base = self._joints, self._base
        K = np.linalg.solve(M[np.ix_(joints, joints)], M[np.ix_(joints, base)])
        output.SetFromVector(
            np.concatenate(
                [L.rotational(), L.translational(), p_WCcm,
                 x_floating[plant.num_positions() + self._base], K.ravel()]
            )
        )  # fmt: skip

    def _part(self, vector, i):
        return vector[self._layout[i] : self._layout[i + 1]]

    def _CalcExternal(self, context, output: BasicVector):
        stored = context.get_discrete_state(self._stored).get_value()
        if not stored[0]:
            output.SetFromVector(np.zeros(WRENCH_SIZE))
            return
        nv, P = self._nv, self._P
        v_k, u_k = self._part(stored, 1), self._part(stored, 2)
        W_u = self._part(stored, 3).reshape(6, nv)
        h_k, c_k, w_Fo = self._part(stored, 4), self._part(stored, 5), self._part(stored, 6)
        v = self._joint_port.Eval(context)[nv:]
        kinetics = self._kinetics_port.Eval(context)
        h, c, v_F = kinetics[:6], kinetics[6:9], kinetics[9:15]
        a_F = (v_F - self._part(stored, 7)) / P
        foot_share = kinetics[15:].reshape(nv, 6) @ a_F
        m_g = self._mass * self._gravity
        c_mid = 0.5 * (c + c_k)
        f = w_Fo[3:]
        # Wrenches about the world origin O: the contact's, gravity's.
        n_O = w_Fo[:3] + _cross(self._p_WFo, f)
        external_O = (
            (h - h_k) / P - np.concatenate([n_O, f]) - np.concatenate([_cross(c_mid, m_g), m_g])
        )
        f_ext = external_O[3:]
        external_Fo = np.concatenate([external_O[:3] - _cross(self._p_WFo, f_ext), f_ext])
        delta = W_u @ ((v - v_k) / P - u_k + foot_share) - external_Fo
        output.SetFromVector(delta if np.all(np.isfinite(delta)) else np.zeros(WRENCH_SIZE))

    def _CalcMap(self, context, output: BasicVector):
        vector = self._map_port.Eval(context).copy()
        vector[3 * self._nv :] += self._S @ self._external_port.Eval(context)
        output.SetFromVector(vector)

    def _CalcWrenchMap(self, context, output: BasicVector):
        vector = self._wrench_map_port.Eval(context).copy()
        vector[6 * self._nv :] += self._external_port.Eval(context)
        output.SetFromVector(vector)

    def _Update(self, context, discrete_state):
        nv = self._nv
        kinetics = self._kinetics_port.Eval(context)
        stored = np.concatenate(
            [
                [1.0],
                self._joint_port.Eval(context)[nv:],
                self._u_port.Eval(context),
                self._wrench_map_port.Eval(context)[: 6 * nv],
                kinetics[:9],
                self._measured_port.Eval(context),
                kinetics[9:15],
            ]
        )
        if not np.all(np.isfinite(stored)):
            stored[0] = 0.0
        discrete_state.set_value(self._stored, stored)
