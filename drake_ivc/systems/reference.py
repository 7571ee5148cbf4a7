"""The nominal task's joint reference q_des(t) = A sin(ω t) + c, with its
derivatives (docs/method.md §2), as Drake's ``Sine`` plus an offset but with
A, ω and c as numeric parameters in the Context: one built diagram serves
runs with other references (sweeps reuse it). From a hold time t_h on
(reference.hold_from_s; 0 = never) it is c, held: (c, 0, 0)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex

# A control step this close before the hold time holds already, s (the
# simulator's event times are sums of periods).
HOLD_SLACK_S = 1e-9


class SineReference(LeafSystem):
    """q_des = A sin(ω t) + c, q̇_des = A ω cos(ω t), q̈_des = −A ω² sin(ω t).

    .. pydrake_system::

        name: SineReference
        output_ports:
        - reference

    ``reference`` is (q_des, q̇_des, q̈_des), 3n, in one output: one Python
    calculation per step (diagram.py splits it with a C++ Demultiplexer).
    The parameters are one vector (A, ω, c, t_h), rad, rad/s, rad, s;
    set_reference() writes it into a context. With t_h > 0 the output is
    (c, 0, 0) from t ≥ t_h − 1 ns on (a control step at the hold time
    holds); before it, and with t_h = 0, the sine, bit for bit.

    Args:
        amplitude: A (n), rad.
        angular_frequency: ω (n), rad/s.
        offset: c (n), rad.
        hold_from_s: t_h, s (0: never).
    """

    def __init__(self, *, amplitude, angular_frequency, offset, hold_from_s=0.0):
        super().__init__()
        n = len(offset)
        self._n = n
        self._parameter = self.DeclareNumericParameter(
            BasicVector(np.concatenate([amplitude, angular_frequency, offset, [hold_from_s]]))
        )
        parameter_ticket = self.numeric_parameter_ticket(NumericParameterIndex(self._parameter))
        self.DeclareVectorOutputPort(
            "reference",
            3 * n,
            self._CalcReference,
            prerequisites_of_calc={self.time_ticket(), parameter_ticket},
        )

    def set_reference(
        self, context, *, amplitude, angular_frequency, offset, hold_from_s=0.0
    ) -> None:
        """Writes (A, ω, c, t_h) into this system's context."""
        context.get_mutable_numeric_parameter(self._parameter).SetFromVector(
            np.concatenate([amplitude, angular_frequency, offset, [hold_from_s]])
        )

    def _CalcReference(self, context, output: BasicVector):
        p = context.get_numeric_parameter(self._parameter).get_value()
        n = self._n
        A, w = p[:n], p[n : 2 * n]
        out = output.get_mutable_value()
        hold = p[3 * n]
        if hold > 0 and context.get_time() >= hold - HOLD_SLACK_S:
            out[:n] = p[2 * n : 3 * n]
            out[n:] = 0.0
            return
        phase = w * context.get_time()
        # In the operation order of Drake's Sine (numpy's sin and cos differ
        # from Eigen's in the last bit).
        sin = np.sin(phase)
        out[:n] = A * sin + p[2 * n : 3 * n]
        out[n : 2 * n] = A * w * np.cos(phase)
        out[2 * n :] = -A * (w * w) * sin
