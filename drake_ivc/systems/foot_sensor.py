"""What the plant measures of a stance foot on the ground (robot.contact:
ground): its tilt, slip and lift, and the contact force's centre of
pressure from ContactResults (docs/method.md §11)."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.containers import namedview
from pydrake.common.value import Value
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import BasicVector, LeafSystem

# The output, by name.
FootReading = namedview(
    "FootReading",
    [
        "tilt_deg",  # angle between the foot's z axis and the world's
        # The horizontal slide of the foot's least-moved contact point since
        # t = 0, m: a foot rocking on an edge does not slip.
        "slip_m",
        "lift_m",  # how far its lowest contact point rose above its rest, m
        "normal_force_N",  # Σ f_z of the foot's contacts with the ground
        "cop_x",  # Σ p f_z / Σ f_z, m (nan without contact)
        "cop_y",
        "other_contacts",  # contact pairs not on the foot (a link on the ground)
    ],
)


def floating_velocity_index(plant, floating_joint) -> int:
    """The floating joint's first velocity among its model instance's
    velocities: where its generalized forces start in the plant's
    per-instance generalized contact forces output."""
    instance = floating_joint.child_body().model_instance()
    velocities = np.zeros(plant.num_velocities())
    velocities[floating_joint.velocity_start()] = 1.0
    return int(np.argmax(plant.GetVelocitiesFromArray(instance, velocities)))


class FootSensor(LeafSystem):
    """Inputs: the plant's state, the generalized contact forces on the
    robot's model instance and the contact results. With the foot as the
    floating base (ground.float_foot), the foot's pose is its joint's
    quaternion and position, and the contact wrench on the foot about its
    origin is that joint's share of the generalized contact forces, so
    nothing here loops over contacts in Python. The plant's contact
    quantities are computed for the step about to be taken (its output ports
    are not sampled: robots/builder.py), so a reading at t_k carries the
    forces that act over [t_k, t_{k+1}].

    Args:
        plant: the floating plant on the ground.
        floating_joint: the foot's QuaternionFloatingJoint.
        contact_points_F: the foot's contact points in its frame (3, N).
        X_WF_rest: the foot's rest pose (t = 0).
    """

    def __init__(self, *, plant, floating_joint, contact_points_F, X_WF_rest):
        super().__init__()
        self._q0 = floating_joint.position_start()
        self._v0 = floating_velocity_index(plant, floating_joint)
        self._p_FC = np.asarray(contact_points_F, dtype=float)
        self._foot_contacts = self._p_FC.shape[1]
        self._p_WC_rest = X_WF_rest @ self._p_FC
        self._z_rest = float(self._p_WC_rest[2].min())
        self._state_port = self.DeclareVectorInputPort(
            "state", plant.num_positions() + plant.num_velocities()
        )
        self._forces_port = self.DeclareVectorInputPort(
            "generalized_contact_forces",
            plant.num_velocities(floating_joint.child_body().model_instance()),
        )
        self._contact_port = self.DeclareAbstractInputPort(
            "contact_results", Value(ContactResults())
        )
        self.DeclareVectorOutputPort(
            "reading",
            BasicVector(len(FootReading.get_fields())),
            self._CalcReading,
            {self.all_input_ports_ticket()},
        )

    def _CalcReading(self, context, output):
        x = self._state_port.Eval(context)
        w, qx, qy, qz = x[self._q0 : self._q0 + 4] / np.linalg.norm(x[self._q0 : self._q0 + 4])
        p_WF = x[self._q0 + 4 : self._q0 + 7]
        # R_WF from the unit quaternion.
        R = np.array(
            [
                [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - w * qz), 2 * (qx * qz + w * qy)],
                [2 * (qx * qy + w * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - w * qx)],
                [2 * (qx * qz - w * qy), 2 * (qy * qz + w * qx), 1 - 2 * (qx * qx + qy * qy)],
            ]
        )
        p_WC = R @ self._p_FC + p_WF[:, None]
        reading = FootReading(output.get_mutable_value())
        reading.tilt_deg = math.degrees(math.acos(min(1.0, R[2, 2])))
        moved = p_WC[:2] - self._p_WC_rest[:2]
        reading.slip_m = float(np.sqrt((moved * moved).sum(axis=0)).min())
        reading.lift_m = max(0.0, float(p_WC[2].min()) - self._z_rest)
        # The contact wrench on the foot about its origin (world frame), then
        # about the world origin: its centre of pressure on z = 0.
        wrench = self._forces_port.Eval(context)[self._v0 : self._v0 + 6]
        n, f = wrench[:3], wrench[3:]
        # (n + p × f)_x and _y, written out (np.cross costs ~20 µs).
        n_Ox = n[0] + p_WF[1] * f[2] - p_WF[2] * f[1]
        n_Oy = n[1] + p_WF[2] * f[0] - p_WF[0] * f[2]
        reading.normal_force_N = f[2]
        if f[2] > 0:
            reading.cop_x, reading.cop_y = -n_Oy / f[2], n_Ox / f[2]
        else:
            reading.cop_x = reading.cop_y = np.nan
        pairs = self._contact_port.Eval(context).num_point_pair_contacts()
        reading.other_contacts = max(0, pairs - self._foot_contacts)
