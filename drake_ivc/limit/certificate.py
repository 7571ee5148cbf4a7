"""The certificate that a found recovery is real (docs/method.md §13):

1. ``check_fine``: the trajectory meets the dynamics and every constraint on
   a grid ten times finer than its knots, with the controller's own float
   ZMP model (not the optimizer's AutoDiff rows) and the sole itself (not
   the optimizer's inset).
2. ``replay``: the Drake plant (continuous, the scenario's integrator) run
   from the start state under computed torque with u = u_ff(t) +
   K_P (q_ref − q) + K_D (v_ref − v) held per control period: open loop would
   diverge like e^{ωT}. It must keep the ZMP of every applied u on the sole,
   the foot loaded, the torques within their limits, every link above the
   ground, and come to rest within the rest tolerance at the horizon.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from drake_ivc.limit.transcription import RecoveryProblem, Trajectory

# The sole is left beyond this, m (as simulation.ZMP_EXIT_TOLERANCE_M).
ZMP_TOLERANCE_M = 1e-6
# The replay's feedback around the found trajectory: ω_n = 20 rad/s, ζ = 1.
REPLAY_KP, REPLAY_KD = 400.0, 40.0
FINE = 10  # sub-steps per knot interval of the fine check


@dataclass
class Check:
    passed: bool
    reason: str  # the first failure, "" when passed
    worst_zmp_h_m: float  # max over the checked points of max_i h_i (≤ 0: inside)
    min_load_N: float
    final_state: np.ndarray | None = None  # the replay's (q, v) at its end


def _admissible(
    zmp_model, sole, problem: RecoveryProblem, clearance, plant, context, q, v, u, pulse=None
):  # fmt: skip
    """(max h of the ZMP, D, worst torque ratio, lowest link z) at one point
    (``pulse``: (ΔND, Δτ) of the problem's pulse acting there, ZmpModel.
    calc_pulse; None: no pulse)."""
    x = np.concatenate([q, v])
    zmp_map = zmp_model.calc(x)
    ND = zmp_map.ND_u @ u + zmp_map.ND_0
    d_tau = 0.0
    if pulse is not None:
        d_ND, d_tau = pulse
        ND = ND + d_ND
    D = float(ND[2])
    max_h = float(np.max(sole.h(ND[:2] / D))) if D > 0 else math.inf
    ratio = 0.0
    if problem.tau_max is not None:
        M, n = zmp_model.calc_dynamics(x)
        tau = M @ u + n + d_tau
        limited = np.isfinite(problem.tau_max)
        if limited.any():
            ratio = float(np.max(np.abs(tau[limited]) / problem.tau_max[limited]))
    lowest = math.inf
    if clearance is not None:
        plant.SetPositions(context, q)
        lowest = clearance.lowest_z(context)
    return max_h, D, ratio, lowest


def _limits_reason(problem: RecoveryProblem, q, v) -> str:
    tol = 1e-9
    if np.any(q < problem.q_lower - tol) or np.any(q > problem.q_upper + tol):
        return "joint limit"
    if np.any(np.abs(v) > problem.v_limit + tol):
        return "velocity limit"
    return ""


def _point_reason(problem, max_h, D, ratio, lowest) -> str:
    if not D >= problem.min_normal_force_N - 1e-6:
        return "foot unloaded"
    if max_h > ZMP_TOLERANCE_M:
        return "ZMP off the sole"
    if ratio > 1.0 + 1e-9:
        return "torque limit"
    if lowest < 0.0:
        return "link below ground"
    return ""


def _rest_reason(problem: RecoveryProblem, q, v) -> str:
    if (
        np.max(np.abs(q - problem.q_mean)) > problem.rest_q_rad
        or np.max(np.abs(v)) > problem.rest_v_rad_s
    ):
        return "not at rest at the horizon"
    return ""


def check_fine(
    trajectory: Trajectory, *, problem, zmp_model, sole, clearance, plant, fine: int = FINE
) -> Check:
    """Dynamics and constraints on a grid ``fine`` times finer than the knots."""
    rolled = trajectory.rolled_out()
    defect = max(
        float(np.max(np.abs(rolled.q - trajectory.q))),
        float(np.max(np.abs(rolled.v - trajectory.v))),
    )
    context = plant.CreateDefaultContext()
    worst, min_load = -math.inf, math.inf

    def result(reason):
        return Check(passed=not reason, reason=reason, worst_zmp_h_m=worst, min_load_N=min_load)

    if defect > 1e-6:
        return result(f"dynamics defect {defect:.2g}")
    t = rolled.t
    for k in range(len(rolled.u)):
        for j in range(fine + 1):
            s = t[k] + (t[k + 1] - t[k]) * j / fine
            q, v, _ = rolled.state_at(s)
            u = rolled.u[k]  # held to the interval's end
            reason = _limits_reason(problem, q, v)
            if reason:
                return result(reason)
            pulse = (
                zmp_model.calc_pulse(np.concatenate([q, v]), problem.pulse)
                if problem.pulsed(k) else None
            )  # fmt: skip
            max_h, D, ratio, lowest = _admissible(
                zmp_model, sole, problem, clearance, plant, context, q, v, u, pulse
            )
            worst, min_load = max(worst, max_h), min(min_load, D)
            reason = _point_reason(problem, max_h, D, ratio, lowest)
            if reason:
                return result(f"{reason} at t = {s:.3f} s")
    return result(_rest_reason(problem, rolled.q[-1], rolled.v[-1]))


class _Tracker(LeafSystem):
    """Computed torque around the found trajectory, held per control period;
    two discrete state groups, written at each control step: τ, and (max h
    of the applied u's ZMP, D, torque ratio, lowest link z). Both output
    ports are state output ports: the integrator reads τ without a Python
    callback."""

    def __init__(self, *, trajectory, problem, zmp_model, sole, clearance, plant, kp, kd):
        super().__init__()
        self._kp, self._kd = kp, kd
        n = plant.num_velocities()
        self._n = n
        self._args = (zmp_model, sole, problem, clearance, plant, plant.CreateDefaultContext())
        # The reference at every control step, once (the updates come at
        # whole periods from 0): (q_ref, v_ref, u_ff) by step.
        period = problem.period_s
        steps = int(round(trajectory.t[-1] / period)) + 1
        times = np.minimum(np.arange(steps) * period, trajectory.t[-1])
        self._reference = trajectory.states_at(times)
        self._period = period
        # The pulse's control steps (the known push fed forward: the joints
        # take J_Bqᵀ F_W off, so q̈ = u as planned).
        self._pulse_steps = 0 if problem.pulse is None else int(problem.pulse.periods)
        self._state_port = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._tau_index = self.DeclareDiscreteState(n)
        self._checks_index = self.DeclareDiscreteState(4)
        self.DeclarePeriodicDiscreteUpdateEvent(problem.period_s, 0.0, self._Update)
        self.DeclareStateOutputPort("state", self._checks_index)
        self.DeclareStateOutputPort("tau", self._tau_index)

    def _Update(self, context, discrete_state):
        x = self._state_port.Eval(context)
        n = self._n
        q, v = x[:n], x[n:]
        k = min(int(round(context.get_time() / self._period)), len(self._reference) - 1)
        reference = self._reference[k]
        q_ref, v_ref, u_ff = reference[:n], reference[n : 2 * n], reference[2 * n :]
        u = u_ff + self._kp * (q_ref - q) + self._kd * (v_ref - v)
        zmp_model = self._args[0]
        M, bias = zmp_model.calc_dynamics(x)
        pulse = zmp_model.calc_pulse(x, self._args[2].pulse) if k < self._pulse_steps else None
        max_h, D, ratio, lowest = _admissible(*self._args[:5], self._args[5], q, v, u, pulse)
        tau = M @ u + bias
        if pulse is not None:
            tau = tau + pulse[1]
        discrete_state.get_mutable_vector(self._tau_index).SetFromVector(tau)
        discrete_state.get_mutable_vector(self._checks_index).SetFromVector(
            [max_h, D, ratio, lowest]
        )


def replay(
    trajectory: Trajectory, *, scenario, problem, zmp_model, clearance=False, kp=REPLAY_KP,
    kd=REPLAY_KD,
) -> Check:  # fmt: skip
    """The Drake plant under feedback around ``trajectory`` from its start
    (``clearance``: check the link_below_ground rule too; kp = kd = 0: the
    open-loop u(t))."""
    from drake_ivc.diagram import connect_actuation
    from drake_ivc.robots.builder import add_robot

    builder = DiagramBuilder()
    robot = add_robot(builder, robot=scenario.robot, gravity=scenario.gravity)
    plant = robot.plant
    if robot.on_ground:
        raise ValueError("replay: the kernel is defined for the welded foot")
    tracker = builder.AddNamedSystem(
        "tracker",
        _Tracker(
            trajectory=trajectory, problem=problem, zmp_model=zmp_model, sole=robot.sole,
            clearance=robot.ground_clearance() if clearance else None, plant=plant,
            kp=kp, kd=kd,
        ),
    )  # fmt: skip
    builder.Connect(plant.get_state_output_port(), tracker.GetInputPort("estimated_state"))
    connect_actuation(builder, plant, tracker.GetOutputPort("tau"))
    if problem.pulse is not None:
        from drake_ivc.scenario.schema import PushConfig
        from drake_ivc.systems.pusher import Pusher

        pulse = problem.pulse
        duration = pulse.periods * problem.period_s
        push = PushConfig(
            time_s=0.0, duration_s=duration, body=pulse.body, p_BoBq_B=list(pulse.p_BoBq_B),
            impulse_Ns=[float(f) * duration for f in pulse.f_W],
        )  # fmt: skip
        pusher = builder.AddNamedSystem("pusher", Pusher(plant=plant, pushes=[push]))
        builder.Connect(
            pusher.GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port()
        )
    check_log = LogVectorOutput(tracker.GetOutputPort("state"), builder, problem.period_s)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    from pydrake.systems.analysis import ApplySimulatorConfig

    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, trajectory.q[0])
    plant.SetVelocities(plant_context, trajectory.v[0])
    simulator.AdvanceTo(trajectory.t[-1])
    checks = check_log.FindLog(context).data()  # (4, K): after each step
    worst = float(np.max(checks[0][1:])) if checks.shape[1] > 1 else -math.inf
    load = float(np.min(checks[1][1:])) if checks.shape[1] > 1 else math.inf

    q, v = plant.GetPositions(plant_context), plant.GetVelocities(plant_context)

    def result(reason):
        return Check(
            passed=not reason, reason=reason, worst_zmp_h_m=worst, min_load_N=load,
            final_state=np.concatenate([q, v]),
        )  # fmt: skip

    times = check_log.FindLog(context).sample_times()
    for j in range(1, checks.shape[1]):
        reason = _point_reason(problem, *checks[:, j])
        if reason:
            return result(f"{reason} at t = {times[j]:.3f} s")
    return result(_limits_reason(problem, q, v) or _rest_reason(problem, q, v))
