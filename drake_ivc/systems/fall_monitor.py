"""The fall rules, checked after every integrator step as the Simulator's
monitor (docs/method.md §8): the run ends at the first fall, or early once
it has settled, or (an UnrecoverableRule) once it can no longer count as
recovered."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import EventStatus

from drake_ivc.systems.foot_sensor import FootReading
from drake_ivc.systems.switch import MODE_NOMINAL, Diagnostics

FALL_RULES = ("joint_beyond_90deg", "link_below_ground")
# "Settled" (stop_when_settled_deg) also needs the ZMP this far inside, m.
SETTLED_ZMP_MARGIN_M = 0.01
_RIGHT_ANGLE = math.pi / 2


@dataclass
class Outcome:
    """How a run ended, and when it first did what the rules watch (s)."""

    fall_reason: str | None = None
    fall_time_s: float | None = None
    joint_beyond_90deg_s: float | None = None
    settled_s: float | None = None
    foot_unloaded_s: float | None = None
    # When an UnrecoverableRule ended the run, and why ("zmp_left_sole",
    # "joint_limit").
    unrecoverable_s: float | None = None
    unrecoverable_reason: str | None = None


@dataclass(frozen=True)
class FootRule:
    """On the ground: the foot sensor's reading port and the limits beyond
    which the foot counts as tipped, slipped or lifted."""

    reading_port: object
    tilt_deg: float
    slip_m: float
    lift_m: float


@dataclass(frozen=True)
class SettleRule:
    """Stop early (balanced) once |q − q_target| and |q̇| are below
    tolerance_rad after ``after_s``, with u_nom in charge."""

    q_target: np.ndarray
    tolerance_rad: float
    after_s: float


@dataclass(frozen=True)
class UnrecoverableRule:
    """Stop (the outcome as the logs say) at the first control step after
    which limit/kernel.recovered cannot hold, once that step is in the logs:
    the applied ZMP of a loaded step more than ``zmp_tolerance_m`` outside
    the sole (None: not watched), or a joint's logged state beyond
    [lower, upper] by more than ``tolerance``. Checked only at the control
    steps t_k = k·period_s, where the logs are sampled: the held decision
    (of t_{k−1}) is logged by then; the state at t_k is logged once t_{k+1}
    is reached, so that stop waits one period."""

    period_s: float
    zmp_tolerance_m: float | None
    q_lower: np.ndarray
    q_upper: np.ndarray
    v_lower: np.ndarray
    v_upper: np.ndarray
    tolerance: float


class FallMonitor:
    """``simulator.set_monitor(monitor)``; its Outcome is filled as it runs.

    Args:
        diagram: the root diagram (for ReachedTermination).
        plant: the controller's joint-space plant.
        state_port: the diagram's port of the joints' (q, v).
        switch: the InvarianceSwitch.
        clearance: a GroundClearance for the link_below_ground rule, else
            None (the 90° rule).
        q0: the initial positions (joints starting at or beyond 90°, such as
            arms at −90°, are not counted by the 90° rule).
        settle: a SettleRule, or None.
        stop_on_unloaded: end the run when the foot would unload.
        foot: a FootRule on the ground, else None.
        unrecoverable: an UnrecoverableRule, or None.
    """

    def __init__(
        self, *, diagram, plant, state_port, switch, clearance, q0, settle, stop_on_unloaded,
        foot=None, unrecoverable=None,
    ):  # fmt: skip
        self.outcome = Outcome()
        self._diagram = diagram
        self._plant = plant
        self._foot = foot
        # The plant's context for the ground check when it is not the
        # diagram's (on the ground: positions set before each check).
        self._own_context = (
            None if state_port.get_system() is plant else plant.CreateDefaultContext()
        )
        self._switch = switch
        self._clearance = clearance
        self._settle = settle
        self._stop_on_unloaded = stop_on_unloaded
        self._unrecoverable = unrecoverable
        self._pending = None  # a reason seen in a state not logged yet
        self._watch_limits = unrecoverable is not None and bool(
            np.isfinite(
                np.concatenate([unrecoverable.q_lower, unrecoverable.q_upper,
                                unrecoverable.v_lower, unrecoverable.v_upper])
            ).any()
        )  # fmt: skip
        self._nq = plant.num_positions()
        # |q| beyond these counts for the 90° rule (noted, not stopping, when
        # the fall rule is another one).
        self._limits = np.where(np.abs(q0) >= _RIGHT_ANGLE - 1e-9, np.inf, _RIGHT_ANGLE)
        self._state_port = state_port
        # The stored decision's diagnostics (with a discrete plant the
        # switch's output port would compute the next decision, after the
        # plant's step, for nothing).
        self._diagnostics_index = switch.diagnostics_state_index
        self._contexts = {}  # the subsystem contexts, looked up once per root context
        self._did_nothing = EventStatus.DidNothing()  # returned after most steps

    def _subcontexts(self, root_context):
        key = id(root_context)
        if key not in self._contexts:
            self._contexts.clear()
            self._contexts[key] = (
                self._state_port.get_system().GetMyContextFromRoot(root_context),
                self._switch.GetMyContextFromRoot(root_context),
                None
                if self._foot is None
                else self._foot.reading_port.get_system().GetMyContextFromRoot(root_context),
            )
        return self._contexts[key]

    def _fall_reason(self, root_context, plant_context, x, diagnostics, any_beyond):
        outcome = self.outcome
        if not math.isfinite(x.sum()) or diagnostics.nonfinite:
            return "numerical_failure"
        if self._clearance is None:
            if any_beyond:
                return "joint_beyond_90deg"
        else:
            if self._own_context is not None:
                self._plant.SetPositions(self._own_context, x[: self._nq])
                plant_context = self._own_context
            if self._clearance.below_ground(plant_context, x[: self._nq]):
                return "link_below_ground"
        if diagnostics.unloaded:
            # D(u) ≤ 0: the foot would have to pull on the ground; it lifts off.
            if outcome.foot_unloaded_s is None:
                outcome.foot_unloaded_s = root_context.get_time()
            if self._stop_on_unloaded:
                return "foot_unloaded"
        return None

    def _settled(self, root_context, switch_context, x, diagnostics) -> bool:
        rule, nq = self._settle, self._nq
        return (
            diagnostics.max_h < -SETTLED_ZMP_MARGIN_M
            and root_context.get_time() > rule.after_s
            and np.abs(x[:nq] - rule.q_target).max() < rule.tolerance_rad
            and np.abs(x[nq:]).max() < rule.tolerance_rad
            and switch_context.get_discrete_state(self._switch.mode_state_index).GetAtIndex(0)
            == MODE_NOMINAL
        )

    def _unrecoverable_reason(self, root_context, x, diagnostics):
        rule = self._unrecoverable
        steps = root_context.get_time() / rule.period_s
        if abs(steps - round(steps)) > 1e-6:
            return None  # between control steps: nothing new in the logs
        if self._pending is not None:
            return self._pending
        if (
            rule.zmp_tolerance_m is not None
            and not diagnostics.unloaded
            and diagnostics.max_h > rule.zmp_tolerance_m
        ):
            return "zmp_left_sole"
        if not self._watch_limits:
            return None
        nq, tol = self._nq, rule.tolerance
        q, v = x[:nq], x[nq:]
        if (
            (q < rule.q_lower - tol).any()
            or (q > rule.q_upper + tol).any()
            or (v < rule.v_lower - tol).any()
            or (v > rule.v_upper + tol).any()
        ):
            self._pending = "joint_limit"  # logged at the next control step
        return None

    def _foot_reason(self, sensor_context):
        rule = self._foot
        r = FootReading(rule.reading_port.Eval(sensor_context))
        if r.other_contacts > 0 and self._clearance is not None:
            return "link_below_ground"  # a link's own geometry on the ground
        if r.tilt_deg > rule.tilt_deg:
            return "foot_tipped"
        if r.slip_m > rule.slip_m:
            return "foot_slipped"
        if r.lift_m > rule.lift_m:
            return "foot_lifted"
        return None

    def __call__(self, root_context):
        # Runs after every integrator step: the joints' state port (a state
        # copy the loggers have just evaluated) and the switch's state, no
        # Python calc.
        plant_context, switch_context, sensor_context = self._subcontexts(root_context)
        x = self._state_port.Eval(plant_context)
        diagnostics = Diagnostics(
            switch_context.get_discrete_state(self._diagnostics_index).get_value()
        )
        any_beyond = bool((np.abs(x[: self._nq]) > self._limits).any())
        reason = self._fall_reason(root_context, plant_context, x, diagnostics, any_beyond)
        if reason is None and sensor_context is not None:
            reason = self._foot_reason(sensor_context)
        outcome = self.outcome
        if any_beyond and outcome.joint_beyond_90deg_s is None:
            outcome.joint_beyond_90deg_s = root_context.get_time()
        if reason is not None:
            outcome.fall_reason = reason
            outcome.fall_time_s = root_context.get_time()
            return EventStatus.ReachedTermination(self._diagram, reason)
        if self._unrecoverable is not None:
            why = self._unrecoverable_reason(root_context, x, diagnostics)
            if why is not None:
                outcome.unrecoverable_s = root_context.get_time()
                outcome.unrecoverable_reason = why
                return EventStatus.ReachedTermination(self._diagram, f"unrecoverable: {why}")
        if self._settle is not None and self._settled(root_context, switch_context, x, diagnostics):
            outcome.settled_s = root_context.get_time()
            return EventStatus.ReachedTermination(self._diagram, "settled")
        return self._did_nothing
