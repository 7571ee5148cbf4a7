"""The nominal task's joint reference q_des(t) = A sin(ω t) + c, with its
derivatives (docs/method.md §2), as Drake's ``Sine`` plus an offset but with
A, ω and c as numeric parameters in the Context: one built diagram serves
runs with other references (sweeps reuse it)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex


class SineReference(LeafSystem):
    """q_des = A sin(ω t) + c, q̇_des = A ω cos(ω t), q̈_des = −A ω² sin(ω t).

    .. pydrake_system::

        name: SineReference
        output_ports:
        - q_des
        - desired_state
        - desired_acceleration

    ``desired_state`` is (q_des, q̇_des). The parameters are one vector
    (A, ω, c), rad, rad/s, rad; set_reference() writes it into a context.

    Args:
        amplitude: A (n), rad.
        angular_frequency: ω (n), rad/s.
        offset: c (n), rad.
    """

    def __init__(self, *, amplitude, angular_frequency, offset):
        super().__init__()
        n = len(offset)
        self._n = n
        self._parameter = self.DeclareNumericParameter(
            BasicVector(np.concatenate([amplitude, angular_frequency, offset]))
        )
        time = {
            self.time_ticket(),
            self.numeric_parameter_ticket(NumericParameterIndex(self._parameter)),
        }
        self.DeclareVectorOutputPort("q_des", n, self._CalcQDes, prerequisites_of_calc=time)
        self.DeclareVectorOutputPort(
            "desired_state", 2 * n, self._CalcDesiredState, prerequisites_of_calc=time
        )
        self.DeclareVectorOutputPort(
            "desired_acceleration", n, self._CalcDesiredAcceleration, prerequisites_of_calc=time
        )

    def set_reference(self, context, *, amplitude, angular_frequency, offset) -> None:
        """Writes (A, ω, c) into this system's context."""
        context.get_mutable_numeric_parameter(self._parameter).SetFromVector(
            np.concatenate([amplitude, angular_frequency, offset])
        )

    def _parameters(self, context):
        p = context.get_numeric_parameter(self._parameter).get_value()
        n = self._n
        return p[:n], p[n : 2 * n], p[2 * n :]

    def _CalcQDes(self, context, output: BasicVector):
        A, w, c = self._parameters(context)
        output.SetFromVector(A * np.sin(w * context.get_time()) + c)

    def _CalcDesiredState(self, context, output: BasicVector):
        A, w, c = self._parameters(context)
        phase = w * context.get_time()
        output.SetFromVector(np.concatenate([A * np.sin(phase) + c, A * w * np.cos(phase)]))

    def _CalcDesiredAcceleration(self, context, output: BasicVector):
        A, w, _ = self._parameters(context)
        output.SetFromVector(-A * w * w * np.sin(w * context.get_time()))
