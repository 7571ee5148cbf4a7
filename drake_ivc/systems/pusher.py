"""Pushes: short constant-force pulses on a body, as spatial forces
(docs/method.md §7).

A push delivers the impulse J (N·s, world frame) as F = J / duration over
[time_s, time_s + duration_s). Whether a push acts is discrete state changed
only by events at the pulse edges (the force itself is a parameter), so the
Simulator lands exactly on every edge and no integrator step straddles one:
the delivered impulse is exact whatever the step size.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex

# Each edge is a periodic event whose first firing is the edge; this period
# pushes the second firing beyond any simulation (s).
_NEVER_AGAIN_S = 1e9


class Pusher(LeafSystem):
    """Applies the scenario's pushes to the plant.

    .. pydrake_system::

        name: Pusher
        output_ports:
        - spatial_forces
        - force_W

    ``spatial_forces`` goes to the plant's ``applied_spatial_force`` port;
    ``force_W`` (3) is the total force now acting, for logging and drawing.

    Args:
        plant: the finalized MultibodyPlant.
        pushes: a list of scenario.PushConfig, checked by scenario.check
            and scenario.bind.
    """

    def __init__(self, *, plant, pushes):
        super().__init__()
        # The pulse edges are events, fixed here; the forces and the points
        # they act at are a numeric parameter (set_pushes()), so one built
        # diagram serves runs with other impulses.
        self._edges = [(push.time_s, push.duration_s) for push in pushes]
        self._body_indices = [plant.GetBodyByName(push.body).index() for push in pushes]
        self._forces = self.DeclareNumericParameter(BasicVector(self._force_vector(pushes)))
        # Which pushes act now (1/0 each); changed only at the pulse edges.
        self._active_state = self.DeclareDiscreteState(max(len(pushes), 1))
        for start, duration in self._edges:
            for edge in (start, start + duration):
                self.DeclarePeriodicDiscreteUpdateEvent(_NEVER_AGAIN_S, edge, self._UpdateActive)
        prerequisites = {
            self.xd_ticket(),
            self.numeric_parameter_ticket(NumericParameterIndex(self._forces)),
        }
        self._forces_port = self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce_[float]()]),
            self._CalcForces,
            prerequisites_of_calc=prerequisites,
        )
        self._force_W_port = self.DeclareVectorOutputPort(
            "force_W", 3, self._CalcForceW, prerequisites_of_calc=prerequisites
        )

    @staticmethod
    def _force_vector(pushes) -> np.ndarray:
        """Per push (F_W = J / duration, p_BoBq_B); checked by scenario.check."""
        rows = [
            np.concatenate([np.asarray(p.impulse_Ns, float) / p.duration_s, p.p_BoBq_B])
            for p in pushes
        ]
        return np.concatenate(rows) if rows else np.zeros(0)

    def set_pushes(self, context, pushes) -> None:
        """Writes the pushes' forces and points into this system's context;
        their times, durations and bodies must be the ones it was built with."""
        if [(p.time_s, p.duration_s) for p in pushes] != self._edges:
            raise ValueError("set_pushes: the pulse times differ from the built diagram's")
        context.get_mutable_numeric_parameter(self._forces).SetFromVector(
            self._force_vector(pushes)
        )

    def _UpdateActive(self, context, discrete_state):
        t = context.get_time()
        active = np.zeros(max(len(self._edges), 1))
        for k, (start, duration) in enumerate(self._edges):
            # The event at the end edge fires at start + duration exactly.
            active[k] = 1.0 if start <= t < start + duration else 0.0
        discrete_state.get_mutable_vector(self._active_state).SetFromVector(active)

    def _active(self, context):
        """(body index, F_W, p_BoBq_B) of each push acting now."""
        active = context.get_discrete_state(self._active_state).get_value()
        forces = context.get_numeric_parameter(self._forces).get_value()
        return [
            (body_index, forces[6 * k : 6 * k + 3], forces[6 * k + 3 : 6 * k + 6])
            for k, body_index in enumerate(self._body_indices)
            if active[k] > 0.5
        ]

    def _CalcForces(self, context, output):
        forces = []
        for body_index, F_W, p_BoBq_B in self._active(context):
            applied = ExternallyAppliedSpatialForce_[float]()
            applied.body_index = body_index
            applied.p_BoBq_B = p_BoBq_B
            applied.F_Bq_W = SpatialForce(tau=np.zeros(3), f=F_W)
            forces.append(applied)
        output.set_value(forces)

    def _CalcForceW(self, context, output):
        total = np.zeros(3)
        for _, F_W, _ in self._active(context):
            total += F_W
        output.SetFromVector(total)
