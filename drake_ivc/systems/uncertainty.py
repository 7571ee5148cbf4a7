"""What the controller is not told (docs/method.md §14): the sample and hold
between the plant and the controller, with the sensors' and actuators'
noise and bias, and the plant's own centre of pressure at the weld (the
true ZMP, beside the controller's belief).

The delays are Drake's DiscreteTimeDelay and the torque lag its
FirstOrderLowPassFilter (wired in diagram.py); the noise is drawn here from
the seed in the Context and the control step's index alone, so a run
depends on its seed and not on how often a port is evaluated.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

# A time within this many periods of t_k counts as the control instant t_k.
_INSTANT_TOLERANCE = 1e-6


class SampleHold(LeafSystem):
    """y_k = u(t_k) + b + σ ⊙ N_k, held over [t_k, t_{k+1}), with N_k standard
    normal draws of (seed, stream, k): the sensing (or the actuation) of one
    control period.

    .. pydrake_system::

        name: SampleHold
        input_ports:
        - u
        output_ports:
        - y
        - sample

    ``sample`` is y_k computed from the input as the context is at t_k
    (before the updates due then), the value the update at t_k stores.
    With ``transparent`` ``y`` is that sample at a control instant (so a
    system updating at t_k reads y_k, not y_{k−1}: no extra period of delay
    along a chain of discrete systems) and the stored sample between
    instants; otherwise ``y`` is the stored sample alone (a continuous
    plant integrating from t_k reads y_k after the update).

    Args:
        size: the signal's size.
        period_s: the control period T (s).
        stream: separates this block's draws from another's of the same seed.
        transparent: see above.
    """

    def __init__(self, *, size: int, period_s: float, stream: int, transparent: bool):
        super().__init__()
        self._size, self._period_s, self._stream = size, period_s, stream
        # (b, σ, seed): set per run (set_noise), one diagram for every seed.
        self._parameters = self.DeclareNumericParameter(BasicVector(np.zeros(2 * size + 1)))
        self._input_port = self.DeclareVectorInputPort("u", size)
        self._held_state = self.DeclareDiscreteState(size)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._Update)
        self._sample_port = self.DeclareVectorOutputPort("sample", size, self._CalcSample)
        if transparent:
            self._y_port = self.DeclareVectorOutputPort("y", size, self._CalcTransparent)
        else:
            self._y_port = self.DeclareStateOutputPort("y", self._held_state)

    def set_noise(self, context, *, bias, sigma, seed: int) -> None:
        """The bias b and standard deviations σ (each a number or one per
        entry) and the seed, into this system's context."""
        p = np.concatenate(
            [
                np.broadcast_to(np.asarray(bias, dtype=float), (self._size,)),
                np.broadcast_to(np.asarray(sigma, dtype=float), (self._size,)),
                [float(seed)],
            ]
        )
        context.get_mutable_numeric_parameter(self._parameters).SetFromVector(p)

    def set_held(self, context, value) -> None:
        """The stored sample (what ``y`` shows before the first update)."""
        context.SetDiscreteState(self._held_state, np.asarray(value, dtype=float))

    def noise(self, seed: int, k: int) -> np.ndarray:
        """N_k: the standard normal draws of control step k."""
        rng = np.random.default_rng([int(seed), self._stream, int(k)])
        return rng.standard_normal(self._size)

    def _CalcSample(self, context, output):
        p = context.get_numeric_parameter(self._parameters).get_value()
        n = self._size
        y = self._input_port.Eval(context) + p[:n]
        sigma = p[n : 2 * n]
        if np.any(sigma):
            k = round(context.get_time() / self._period_s)
            y = y + sigma * self.noise(p[2 * n], k)
        output.SetFromVector(y)

    def _CalcTransparent(self, context, output):
        k = context.get_time() / self._period_s
        if abs(k - round(k)) <= _INSTANT_TOLERANCE:
            output.SetFromVector(self._sample_port.Eval(context))
        else:
            output.SetFromVector(context.get_discrete_state(self._held_state).get_value())

    def _Update(self, context, discrete_state):
        discrete_state.set_value(self._held_state, self._sample_port.Eval(context))


class WeldReactionCop(LeafSystem):
    """The plant's own centre of pressure on the ground plane z = 0 from its
    reaction wrench at the weld of the foot to the world: the true ZMP of a
    welded run, whatever the controller believes.

    .. pydrake_system::

        name: WeldReactionCop
        input_ports:
        - reaction_forces
        output_ports:
        - p_WCop

    ``p_WCop`` is (x, y, f_z): the CoP (m) and the normal force (N); the CoP
    is NaN when f_z ≤ 0 (the ground would pull).

    Args:
        plant: the finalized, welded MultibodyPlant.
        weld: its joint between the world (parent) and the foot (child).
    """

    def __init__(self, *, plant, weld):
        super().__init__()
        self._weld_index = int(weld.index())
        # The weld is fixed: its child frame's pose in the world, once.
        X_WJ = weld.frame_on_child().CalcPoseInWorld(plant.CreateDefaultContext())
        self._R_WJ = X_WJ.rotation().matrix()
        self._p_WJ = X_WJ.translation()
        self._reaction_port = self.DeclareAbstractInputPort(
            "reaction_forces", plant.get_reaction_forces_output_port().Allocate()
        )
        self.DeclareVectorOutputPort("p_WCop", 3, self._CalcCop)

    def _CalcCop(self, context, output):
        F_CJc_Jc = self._reaction_port.Eval(context)[self._weld_index]
        f_W = self._R_WJ @ F_CJc_Jc.translational()
        # The moment about the world origin (on the ground plane).
        n_O = self._R_WJ @ F_CJc_Jc.rotational() + np.cross(self._p_WJ, f_W)
        f_z = f_W[2]
        if not f_z > 0:
            output.SetFromVector([np.nan, np.nan, f_z])
            return
        output.SetFromVector([-n_O[1] / f_z, n_O[0] / f_z, f_z])


def weld_to_world(plant, foot_body_name: str):
    """The plant's joint welding the foot (or the body the foot is welded
    through) to the world, as its child: the one joint whose parent is the
    world."""
    world = plant.world_body().index()
    joints = [
        plant.get_joint(j)
        for j in plant.GetJointIndices()
        if plant.get_joint(j).parent_body().index() == world
    ]
    if len(joints) != 1 or joints[0].num_velocities() != 0:
        raise ValueError(f"the plant has no single weld of {foot_body_name!r} to the world")
    return joints[0]
