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
        - reference

    ``reference`` is (q_des, q̇_des, q̈_des), 3n, in one output: one Python
    calculation per step (diagram.py splits it with a C++ Demultiplexer).
    The parameters are one vector (A, ω, c), rad, rad/s, rad;
    set_reference() writes it into a context.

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
        parameter_ticket = self.numeric_parameter_ticket(NumericParameterIndex(self._parameter))
        self.DeclareVectorOutputPort(
            "reference",
            3 * n,
            self._CalcReference,
            prerequisites_of_calc={self.time_ticket(), parameter_ticket},
        )

    def set_reference(self, context, *, amplitude, angular_frequency, offset) -> None:
        """Writes (A, ω, c) into this system's context."""
        context.get_mutable_numeric_parameter(self._parameter).SetFromVector(
            np.concatenate([amplitude, angular_frequency, offset])
        )

    def _CalcReference(self, context, output: BasicVector):
        p = context.get_numeric_parameter(self._parameter).get_value()
        n = self._n
        A, w = p[:n], p[n : 2 * n]
        phase = w * context.get_time()
        # In the operation order of Drake's Sine (numpy's sin and cos differ
        # from Eigen's in the last bit).
        sin = np.sin(phase)
        out = output.get_mutable_value()
        out[:n] = A * sin + p[2 * n :]
        out[n : 2 * n] = A * w * np.cos(phase)
        out[2 * n :] = -A * (w * w) * sin
