"""The nominal controller's PD law on the auxiliary input (docs/method.md §2):

    u_nom = q̈_des + K_D (q̇_des − q̇) + K_P (q_des − q)

The torque that realises a u (nominal or corrective) is the computed-torque
law τ = M(q) u + n(q, q̇), done by Drake's InverseDynamics system downstream
of the invariance switch.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class NominalController(LeafSystem):
    """PD tracking on q̈ = u.

    .. pydrake_system::

        name: NominalController
        input_ports:
        - estimated_state
        - desired_state
        - desired_acceleration
        output_ports:
        - u_nom

    The gains are a numeric parameter (K_P and K_D diagonals), so one built
    diagram serves runs with other gains (set_gains()).

    Args:
        kp: diagonal of K_P (1/s²), length n.
        kd: diagonal of K_D (1/s), length n.
    """

    def __init__(self, *, kp, kd):
        super().__init__()
        n = len(kp)
        self._n = n
        # Gains on the (q, q̇) errors.
        self._gains = self.DeclareNumericParameter(BasicVector(np.concatenate([kp, kd])))
        self._state_port = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._desired_state_port = self.DeclareVectorInputPort("desired_state", 2 * n)
        self._desired_acceleration_port = self.DeclareVectorInputPort("desired_acceleration", n)
        self._u_nom_port = self.DeclareVectorOutputPort("u_nom", n, self._CalcUNom)

    def set_gains(self, context, *, kp, kd) -> None:
        """Writes K_P and K_D's diagonals into this system's context."""
        context.get_mutable_numeric_parameter(self._gains).SetFromVector(np.concatenate([kp, kd]))

    def _CalcUNom(self, context, output: BasicVector):
        x = self._state_port.Eval(context)
        x_des = self._desired_state_port.Eval(context)
        qdd_des = self._desired_acceleration_port.Eval(context)
        n = self._n
        # (K_P (q_des − q), K_D (q̇_des − q̇))
        k_e = context.get_numeric_parameter(self._gains).get_value() * (x_des - x)
        output.SetFromVector(qdd_des + k_e[n:] + k_e[:n])
