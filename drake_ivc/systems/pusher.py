"""Pushes: short constant-force pulses on a body, as spatial forces
(docs/method.md §7).

A push delivers the impulse J (N·s, world frame) as F = J / duration over
[time_s, time_s + duration_s). The force is discrete state changed only by
events at the pulse edges, so the Simulator lands exactly on every edge and no
integrator step straddles one: the delivered impulse is exact whatever the
step size.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.systems.framework import LeafSystem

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
        self._pushes = []
        for push in pushes:
            # Checked by scenario.check and scenario.bind.
            F_W = np.asarray(push.impulse_Ns, dtype=float) / push.duration_s
            body_index = plant.GetBodyByName(push.body).index()
            p_BoBq_B = np.asarray(push.p_BoBq_B, dtype=float)
            self._pushes.append((push.time_s, push.duration_s, F_W, body_index, p_BoBq_B))
        # Which pushes act now (1/0 each); changed only at the pulse edges.
        self._active_state = self.DeclareDiscreteState(max(len(self._pushes), 1))
        for start, duration, *_ in self._pushes:
            for edge in (start, start + duration):
                self.DeclarePeriodicDiscreteUpdateEvent(_NEVER_AGAIN_S, edge, self._UpdateActive)
        self._forces_port = self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce_[float]()]),
            self._CalcForces,
            prerequisites_of_calc={self.xd_ticket()},
        )
        self._force_W_port = self.DeclareVectorOutputPort(
            "force_W", 3, self._CalcForceW, prerequisites_of_calc={self.xd_ticket()}
        )

    def _UpdateActive(self, context, discrete_state):
        t = context.get_time()
        active = np.zeros(max(len(self._pushes), 1))
        for k, (start, duration, *_) in enumerate(self._pushes):
            # The event at the end edge fires at start + duration exactly.
            active[k] = 1.0 if start <= t < start + duration else 0.0
        discrete_state.get_mutable_vector(self._active_state).SetFromVector(active)

    def _active(self, context):
        active = context.get_discrete_state(self._active_state).get_value()
        return [push for k, push in enumerate(self._pushes) if active[k] > 0.5]

    def _CalcForces(self, context, output):
        forces = []
        for _, _, F_W, body_index, p_BoBq_B in self._active(context):
            applied = ExternallyAppliedSpatialForce_[float]()
            applied.body_index = body_index
            applied.p_BoBq_B = p_BoBq_B
            applied.F_Bq_W = SpatialForce(tau=np.zeros(3), f=F_W)
            forces.append(applied)
        output.set_value(forces)

    def _CalcForceW(self, context, output):
        total = np.zeros(3)
        for _, _, F_W, _, _ in self._active(context):
            total += F_W
        output.SetFromVector(total)
