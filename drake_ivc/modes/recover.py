"""``recover``: a receding-horizon plan back to the reference, above the QP
filter (docs/method.md §15).

Computed torque makes u the joint acceleration (q̈ = u), so the robot the
plan predicts is a double integrator, exactly: with u held over each knot
of the MPC period P, the knot states are linear in the knots' u. The only
nonlinear rows are the ZMP's (an affine ratio in u whose coefficients
depend on the state) and the torque's (M(q) u + n(q, q̇)); both are linear
in u at a given state, and the plan writes them at the states the previous
plan predicted (one QP per tick, SQP-like; a fresh plan: at the nominal's
predicted states). One QP per tick, solved by OSQP through Drake's
MathematicalProgram, warm-started from the previous plan.

Timing (nothing is free): the plan solved at tick T from the measured x(T)
starts at T + P, from the state x(T + P) predicted under the command
applied over [T, T + P); so the control step at t uses the plan of the
last tick at or before t − P, its knot floor((t − start)/P). The 1 kHz loop
applies that knot's u plus a PD on the plan's own trajectory; the QP
filter stays underneath on every step.

Where nothing is near a limit the plan stays off: at each tick the
nominal closed loop (u_nom's PD on the reference, extrapolated over the
horizon) is predicted, and only when its ZMP comes within
``engage_margin_m`` of an edge (or its torques beyond their limits) does
the mode plan; it stops once the nominal's prediction is clear by
``release_margin_m`` again. A failed solve falls back to u_nom (under the
filter) for that plan's period and is counted (``fallback``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.solvers import (
    ClarabelSolver,
    LinearConstraint,
    LinearEqualityConstraint,
    MathematicalProgram,
    OsqpSolver,
    SolverOptions,
)
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_ivc.modes import ControllerMode, ModeStyle, options_of
from drake_ivc.systems.qp import torque_constraints, zmp_constraints
from drake_ivc.systems.zmp import ZmpAffineMap

# The ``status`` output, by index.
STATUS_FIELDS = (
    "planned",  # 1 if this step applies a plan (else u_nom passes)
    "fallback",  # 1 if this step's plan failed to solve (u_nom under the filter)
    "plan_tick_s",  # the tick whose solve made the applied plan, s (nan: none)
    "knot_start_s",  # the start of the applied knot, s (nan: none)
    "solve_ms",  # wall time of the latest tick's solve, ms (nan: no solve)
    "engaged",  # 1 while the latest tick planned
)
STATUS = {name: k for k, name in enumerate(STATUS_FIELDS)}
# Times are compared at this resolution (the periods are whole milliseconds).
_TIME_EPS = 1e-9


@dataclass
class RecoverOptions:
    """The recover mode's options (``controller.options``)."""

    period_s: float = 0.02  # the MPC period P: one tick, one knot, and the latency, s
    horizon_s: float = 1.0  # the plan's horizon (whole periods), s
    margin_m: float = 0.0005  # the planned ZMP kept this far inside every edge, m
    engage_margin_m: float = 0.005  # plan when the nominal's ZMP comes this close, m
    release_margin_m: float = 0.008  # stop once it keeps this far inside again, m
    feedback_bandwidth_rad_s: float = 10.0  # the PD on the plan's trajectory: kp = ω², kd = 2ω
    terminal_q_weight: float = 1e4  # (rad/s²)² per rad² of q_N − q_ref at the horizon
    terminal_v_weight: float = 1e3  # (rad/s²)² per (rad/s)² of v_N − v_ref
    smoothness_weight: float = 1e-3  # on (u_j − u_{j−1}), against u_nom's tracking's 1
    solver: float = 0  # 0: Clarabel (interior point), 1: OSQP (ADMM, warm-started)
    max_iterations: float = 200  # the solver's iterations per solve (1: every solve fails)


@dataclass(frozen=True)
class Plan:
    """A plan in a Context: its knots' u (N, nv) from ``start_s``, the knot
    states it predicts (N + 1, 2nv), the tick that solved it."""

    valid: bool
    start_s: float
    tick_s: float
    fallback: bool
    U: np.ndarray
    X: np.ndarray


class _PlanLayout:
    """A Plan as one discrete-state vector: (valid, start, tick, fallback, U, X)."""

    def __init__(self, N: int, nv: int):
        self.N, self.nv = N, nv
        self.size = 4 + N * nv + (N + 1) * 2 * nv

    def empty(self) -> np.ndarray:
        vector = np.zeros(self.size)
        vector[1:3] = np.nan
        return vector

    def read(self, vector) -> Plan:
        N, nv = self.N, self.nv
        U = vector[4 : 4 + N * nv].reshape(N, nv)
        X = vector[4 + N * nv :].reshape(N + 1, 2 * nv)
        return Plan(bool(vector[0]), float(vector[1]), float(vector[2]), bool(vector[3]), U, X)

    def write(self, plan: Plan) -> np.ndarray:
        head = [float(plan.valid), plan.start_s, plan.tick_s, float(plan.fallback)]
        return np.concatenate([head, np.ravel(plan.U), np.ravel(plan.X)])


def select_knot(t: float, active: Plan, pending: Plan, period_s: float):
    """The plan the control step at t applies, and its knot: each plan
    applies over [start, start + P) only (the next tick's plan takes over,
    or none: u_nom), so the knot is its first. The pending plan from its
    start on (at a tick, the step reads the context before the tick's update
    promotes it), else the active one; (None, −1) when neither covers t."""
    for plan in (pending, active):
        if plan.valid and plan.start_s - _TIME_EPS <= t < plan.start_s + period_s - _TIME_EPS:
            return plan, int(math.floor((t - plan.start_s) / period_s + _TIME_EPS))
    return None, -1


def integrator_maps(N: int, P: float):
    """The exact double integrator with u held over each knot: q_j = q_0 +
    jP v_0 + Σ_i Lq[j, i] u_i, v_j = v_0 + Σ_i Lv[j, i] u_i (per joint),
    j = 0..N."""
    j = np.arange(N + 1)[:, None]
    i = np.arange(N)[None, :]
    Lq = np.where(i < j, P * P * (j - i - 0.5), 0.0)
    Lv = np.where(i < j, P, 0.0)
    return Lq, Lv


def sine_extrapolation(q, v, a, omega, tau):
    """q_des, q̇_des, q̈_des at t + τ (τ a vector of offsets) of a reference
    A sin(ωt) + c per joint, from its values at t and ω alone (c = q + a/ω²;
    ω = 0: held)."""
    tau = np.asarray(tau, dtype=float)[:, None]
    safe = np.where(omega > 0, omega, 1.0)
    c = np.where(omega > 0, q + a / (safe * safe), q)
    s, co = np.sin(omega * tau), np.cos(omega * tau)
    dq = q - c
    q_t = c + dq * co + np.where(omega > 0, v / safe, 0.0) * s + np.where(omega > 0, 0.0, v) * tau
    v_t = -dq * omega * s + v * co
    a_t = -dq * omega * omega * co - v * omega * s
    return q_t, v_t, a_t


class RecoveryPlanner(LeafSystem):
    """The recover mode's command: u_nom, or the plan's u with a PD on the
    plan's trajectory, for the QP filter to keep close to.

    .. pydrake_system::

        name: RecoveryPlanner
        input_ports:
        - estimated_state
        - desired_state
        - desired_acceleration
        - u_nom
        output_ports:
        - u_command
        - status

    The active and pending plans, and the latest tick's solve time and
    engagement, are discrete state written by a periodic update at the MPC
    period (module docstring); ``u_command`` and ``status`` are computed
    from that state, the state input and the time.

    Args:
        zmp_model: the controller's ZmpModel (ZMP maps, M and n at a state).
        sole: the SolePolygon.
        kp, kd: the nominal's gains (its PD, predicted over the horizon).
        omega: the reference's angular frequencies (rad/s) to extrapolate it.
        options: RecoverOptions.
        min_normal_force_N: the foot's load kept at least this, N.
        tau_max: torque limits (nv, N·m; inf: none), or None.
        q_lower, q_upper: joint limits (rad; inf: none).
    """

    def __init__(
        self, *, zmp_model, sole, kp, kd, omega, options: RecoverOptions,
        min_normal_force_N=1.0, tau_max=None, q_lower=None, q_upper=None,
    ):  # fmt: skip
        super().__init__()
        nv = len(kp)
        self._nv = nv
        self._zmp_model, self._sole = zmp_model, sole
        self._kp, self._kd = np.asarray(kp, float), np.asarray(kd, float)
        self._omega = np.asarray(omega, float)
        self._options = options
        P = float(options.period_s)
        self._P = P
        self._N = N = max(1, int(round(options.horizon_s / P)))
        self._min_normal_force_N = float(min_normal_force_N)
        self._tau_max = None if tau_max is None else np.asarray(tau_max, float)
        lower = np.full(nv, -np.inf) if q_lower is None else np.asarray(q_lower, float)
        upper = np.full(nv, np.inf) if q_upper is None else np.asarray(q_upper, float)
        self._q_lower, self._q_upper = lower, upper
        w = options.feedback_bandwidth_rad_s
        self._feedback_kp, self._feedback_kd = w * w, 2.0 * w
        self._Lq, self._Lv = integrator_maps(N, P)
        self._solver_options = SolverOptions()
        if options.solver == 0:
            self._solver = ClarabelSolver()
            # Tolerances of 1e-6 (Clarabel's are 1e-8): the plan's rows are in
            # metres of ZMP, and the filter underneath holds the sole exactly.
            settings = (("max_iter", int(options.max_iterations)), ("tol_gap_abs", 1e-6),
                        ("tol_gap_rel", 1e-6), ("tol_feas", 1e-6))  # fmt: skip
        else:
            self._solver = OsqpSolver()
            settings = (("max_iter", int(options.max_iterations)), ("eps_abs", 1e-5),
                        ("eps_rel", 1e-5), ("verbose", 0))  # fmt: skip
        for name, value in settings:
            self._solver_options.SetOption(self._solver.id(), name, value)

        self._state_port = self.DeclareVectorInputPort("estimated_state", 2 * nv)
        self._desired_state_port = self.DeclareVectorInputPort("desired_state", 2 * nv)
        self._desired_acceleration_port = self.DeclareVectorInputPort("desired_acceleration", nv)
        self._u_nom_port = self.DeclareVectorInputPort("u_nom", nv)
        self._layout = _PlanLayout(N, nv)
        self._active_state = self.DeclareDiscreteState(self._layout.empty())
        self._pending_state = self.DeclareDiscreteState(self._layout.empty())
        # (solve_ms, engaged) of the latest tick.
        self._tick_state = self.DeclareDiscreteState(np.array([np.nan, 0.0]))
        self.DeclarePeriodicDiscreteUpdateEvent(P, 0.0, self._Tick)
        self._command_port = self.DeclareVectorOutputPort("u_command", nv, self._CalcCommand)
        self._status_port = self.DeclareVectorOutputPort(
            "status", len(STATUS_FIELDS), self._CalcStatus
        )

    @property
    def period_s(self) -> float:
        return self._P

    @property
    def num_knots(self) -> int:
        return self._N

    # The plan the step at t applies -----------------------------------------

    def _plans(self, context) -> tuple[Plan, Plan]:
        return (
            self._layout.read(context.get_discrete_state(self._active_state).get_value()),
            self._layout.read(context.get_discrete_state(self._pending_state).get_value()),
        )

    def _CalcCommand(self, context, output: BasicVector):
        t = context.get_time()
        plan, j = select_knot(t, *self._plans(context), self._P)
        if plan is None:
            output.SetFromVector(self._u_nom_port.Eval(context))
            return
        nv = self._nv
        tau = t - (plan.start_s + j * self._P)
        u_j, x_j = plan.U[j], plan.X[j]
        q_plan = x_j[:nv] + x_j[nv:] * tau + 0.5 * u_j * tau * tau
        v_plan = x_j[nv:] + u_j * tau
        x = self._state_port.Eval(context)
        output.SetFromVector(
            u_j + self._feedback_kp * (q_plan - x[:nv]) + self._feedback_kd * (v_plan - x[nv:])
        )

    def _CalcStatus(self, context, output: BasicVector):
        t = context.get_time()
        active, pending = self._plans(context)
        plan, j = select_knot(t, active, pending, self._P)
        status = np.zeros(len(STATUS_FIELDS))
        status[STATUS["plan_tick_s"]] = status[STATUS["knot_start_s"]] = np.nan
        if plan is not None:
            status[STATUS["planned"]] = 1.0
            status[STATUS["plan_tick_s"]] = plan.tick_s
            status[STATUS["knot_start_s"]] = plan.start_s + j * self._P
        else:
            # A failed plan covering t: the filter alone runs this step.
            for failed in (pending, active):
                if failed.fallback and (
                    failed.start_s - _TIME_EPS <= t < failed.start_s + self._P - _TIME_EPS
                ):
                    status[STATUS["fallback"]] = 1.0
                    break
        solve_ms, engaged = context.get_discrete_state(self._tick_state).get_value()
        status[STATUS["solve_ms"]] = solve_ms
        status[STATUS["engaged"]] = engaged
        output.SetFromVector(status)

    # The tick ------------------------------------------------------------

    def _Tick(self, context, discrete_state):
        t = context.get_time()
        active, pending = self._plans(context)
        # The pending plan starts now: it becomes the active one (an empty
        # one too: the plan of T − 2P has had its period).
        active = pending
        x = self._state_port.Eval(context).copy()
        nv, P, N = self._nv, self._P, self._N
        u_now = self._command_port.Eval(context)
        if not (math.isfinite(x.sum()) and math.isfinite(u_now.sum())):
            discrete_state.set_value(self._active_state, self._layout.write(active))
            discrete_state.set_value(self._pending_state, self._layout.empty())
            discrete_state.set_value(self._tick_state, [np.nan, 0.0])
            return
        # x(T + P) under the command applied over [T, T + P) (held).
        x0 = np.concatenate([x[:nv] + P * x[nv:] + 0.5 * P * P * u_now, x[nv:] + P * u_now])
        desired = self._desired_state_port.Eval(context)
        offsets = P + P * np.arange(N + 1)  # the knots' times after T
        q_ref, v_ref, a_ref = sine_extrapolation(
            desired[:nv], desired[nv:], self._desired_acceleration_port.Eval(context),
            self._omega, offsets,
        )  # fmt: skip
        X_nom, U_nom = self._nominal_prediction(x0, q_ref, v_ref, a_ref)
        nominal_h = self._worst_row(X_nom, U_nom)
        _, was_engaged = context.get_discrete_state(self._tick_state).get_value()
        margin = self._options.release_margin_m if was_engaged else self._options.engage_margin_m
        if nominal_h <= -margin:
            discrete_state.set_value(self._active_state, self._layout.write(active))
            discrete_state.set_value(self._pending_state, self._layout.empty())
            discrete_state.set_value(self._tick_state, [np.nan, 0.0])
            return
        # The rows' states: the last plan's prediction, shifted one knot,
        # where it is fresh; else the nominal's.
        if pending.valid:
            X_lin = np.vstack([pending.X[1:], pending.X[-1:]])
            U_guess = np.vstack([pending.U[1:], pending.U[-1:]])
        else:
            X_lin, U_guess = X_nom, U_nom
        X_lin = X_lin.copy()
        X_lin[0] = x0
        start = time.perf_counter()
        U = self._solve(x0, X_lin, U_guess, q_ref, v_ref, a_ref)
        solve_ms = 1e3 * (time.perf_counter() - start)
        if U is None:
            new = Plan(False, t + P, t, True, np.zeros((N, nv)), np.zeros((N + 1, 2 * nv)))
        else:
            new = Plan(True, t + P, t, False, U, self._predict(x0, U))
        discrete_state.set_value(self._active_state, self._layout.write(active))
        discrete_state.set_value(self._pending_state, self._layout.write(new))
        discrete_state.set_value(self._tick_state, [solve_ms, 1.0])

    def _predict(self, x0, U) -> np.ndarray:
        """The knot states (N + 1, 2nv) of the double integrator under U."""
        nv, P = self._nv, self._P
        j = np.arange(self._N + 1)[:, None]
        q = x0[:nv] + j * P * x0[nv:] + self._Lq @ U
        v = x0[nv:] + self._Lv @ U
        return np.hstack([q, v])

    def _nominal_prediction(self, x0, q_ref, v_ref, a_ref):
        """u_nom's PD closed loop on the double integrator, held per knot."""
        nv, P, N = self._nv, self._P, self._N
        X = np.empty((N + 1, 2 * nv))
        U = np.empty((N, nv))
        X[0] = x0
        for j in range(N):
            q, v = X[j, :nv], X[j, nv:]
            u = a_ref[j] + self._kp * (q_ref[j] - q) + self._kd * (v_ref[j] - v)
            U[j] = u
            X[j + 1, :nv] = q + P * v + 0.5 * P * P * u
            X[j + 1, nv:] = v + P * u
        return X, U

    def _rows(self, x, margin_m):
        """(A, b) of A u ≤ b at state x: the ZMP's edges with the margin and
        the load, per unit of the foot's load (m, not N·m); the torque rows
        per unit of their limits."""
        zmp_map = ZmpAffineMap.from_vector(self._zmp_model.calc_vector(x), self._nv)
        A, b = zmp_constraints(
            zmp_map, self._sole, margin_m=margin_m, min_normal_force_N=self._min_normal_force_N
        )
        scale = max(abs(zmp_map.D_0), 1e-9)
        A, b = A / scale, b / scale
        if self._tau_max is not None:
            M, n = self._zmp_model.calc_dynamics(x)
            A_t, b_t = torque_constraints(M, n, self._tau_max)
            limit = np.tile(self._tau_max[np.isfinite(self._tau_max)], 2)
            A, b = np.vstack([A, A_t / limit[:, None]]), np.concatenate([b, b_t / limit])
        return A, b

    def _worst_row(self, X, U) -> float:
        """The nominal's worst row over the horizon, in metres of ZMP (its
        edges and load; a torque row beyond its limit counts as +inf)."""
        worst = -np.inf
        k = self._sole.num_edges
        for j in range(len(U)):
            zmp_map = ZmpAffineMap.from_vector(self._zmp_model.calc_vector(X[j]), self._nv)
            ND = zmp_map.ND_u @ U[j] + zmp_map.ND_0
            if not ND[2] > self._min_normal_force_N:
                return np.inf
            h = (ND[:2] / ND[2]) @ self._sole.normals.T - self._sole.offsets
            worst = max(worst, float(h[:k].max()))
            if self._tau_max is not None:
                M, n = self._zmp_model.calc_dynamics(X[j])
                if np.any(np.abs(M @ U[j] + n) > self._tau_max):
                    return np.inf
        return worst

    def _solve(self, x0, X_lin, U_guess, q_ref, v_ref, a_ref):
        """One QP of the plan, sparse: the knots' u and states as variables,
        the double integrator as equalities; its U (N, nv), or None where
        the solver fails."""
        N, nv, P = self._N, self._nv, self._P
        o = self._options
        kp, kd, eye = self._kp, self._kd, np.eye(nv)
        prog = MathematicalProgram()
        U = prog.NewContinuousVariables(N, nv, "u")
        Q = prog.NewContinuousVariables(N, nv, "q")  # knots 1..N
        V = prog.NewContinuousVariables(N, nv, "v")
        # u_nom's tracking at knot j: r = u_j + K_P q_j + K_D v_j − c_j.
        c = a_ref[:N] + kp * q_ref[:N] + kd * v_ref[:N]
        S = np.hstack([eye, np.diag(kp), np.diag(kd)])
        H_track = 2.0 * S.T @ S
        q0, v0 = x0[:nv], x0[nv:]
        # Knot 0: q_0, v_0 known.
        prog.AddQuadraticCost(2.0 * eye, -2.0 * (c[0] - kp * q0 - kd * v0), U[0], is_convex=True)
        for j in range(1, N):
            variables = np.concatenate([U[j], Q[j - 1], V[j - 1]])
            prog.AddQuadraticCost(H_track, -2.0 * S.T @ c[j], variables, is_convex=True)
        # The terminal state, and the knots' differences.
        prog.AddQuadraticCost(
            2.0 * o.terminal_q_weight * eye, -2.0 * o.terminal_q_weight * q_ref[N], Q[N - 1],
            is_convex=True,
        )  # fmt: skip
        prog.AddQuadraticCost(
            2.0 * o.terminal_v_weight * eye, -2.0 * o.terminal_v_weight * v_ref[N], V[N - 1],
            is_convex=True,
        )  # fmt: skip
        w = o.smoothness_weight
        D = np.hstack([eye, -eye])
        for j in range(1, N):
            prog.AddQuadraticCost(
                2.0 * w * D.T @ D, np.zeros(2 * nv), np.concatenate([U[j], U[j - 1]]),
                is_convex=True,
            )  # fmt: skip
        # The double integrator, u held over each knot.
        A_q = np.hstack([-eye, eye, P * eye, 0.5 * P * P * eye])
        A_v = np.hstack([-eye, eye, P * eye])
        dynamics_q = LinearEqualityConstraint(A_q, np.zeros(nv))
        dynamics_v = LinearEqualityConstraint(A_v, np.zeros(nv))
        # (Constraint objects: prog.AddLinear*Constraint(A, ...) looks for
        # scipy at every call.)
        prog.AddConstraint(
            LinearEqualityConstraint(np.hstack([eye, -0.5 * P * P * eye]), q0 + P * v0),
            np.concatenate([Q[0], U[0]]),
        )
        prog.AddConstraint(
            LinearEqualityConstraint(np.hstack([eye, -P * eye]), v0), np.concatenate([V[0], U[0]])
        )
        for j in range(1, N):
            # −q_{j+1} + q_j + P v_j + ½P² u_j = 0, −v_{j+1} + v_j + P u_j = 0
            prog.AddConstraint(dynamics_q, np.concatenate([Q[j], Q[j - 1], V[j - 1], U[j]]))
            prog.AddConstraint(dynamics_v, np.concatenate([V[j], V[j - 1], U[j]]))
        for j in range(N):
            A, b = self._rows(X_lin[j], o.margin_m)
            prog.AddConstraint(LinearConstraint(A, np.full(len(b), -np.inf), b), U[j])
        limited = np.isfinite(self._q_lower) | np.isfinite(self._q_upper)
        if np.any(limited):
            # The joint limits (a side the start is already beyond left free).
            lo = np.where(self._q_lower <= q0, self._q_lower, -np.inf)
            hi = np.where(self._q_upper >= q0, self._q_upper, np.inf)
            for j in range(N):
                prog.AddBoundingBoxConstraint(lo[limited], hi[limited], Q[j][limited])
        X_guess = self._predict(x0, U_guess)
        guess = np.zeros(prog.num_vars())
        prog.SetDecisionVariableValueInVector(U, U_guess, guess)
        prog.SetDecisionVariableValueInVector(Q, X_guess[1:, :nv], guess)
        prog.SetDecisionVariableValueInVector(V, X_guess[1:, nv:], guess)
        result = self._solver.Solve(prog, guess, self._solver_options)
        if not result.is_success():
            return None
        solution = result.GetSolution(U)
        if not np.all(np.isfinite(solution)):
            return None
        return solution


def _structure(scenario) -> list:
    """The planner predicts with the nominal's gains and the reference's
    sines, fixed when built: a diagram is reused only while they are."""
    return [dataclasses.asdict(scenario.controller), dataclasses.asdict(scenario.reference)]


def _add_planner(wiring):
    """The planner upstream of the switch: fed with the controller's state,
    the reference and u_nom; its status logged."""
    options = options_of(wiring.scenario.controller)
    robot, joints = wiring.robot, wiring.joints
    plant = robot.plant
    omega = np.where(
        np.asarray(joints.amplitude) != 0, 2 * np.pi * np.asarray(joints.frequency_hz), 0.0
    )
    planner = wiring.builder.AddNamedSystem(
        "recovery_planner",
        RecoveryPlanner(
            zmp_model=robot.zmp_model(wiring.scenario.zmp.method),
            sole=robot.sole,
            kp=joints.kp,
            kd=joints.kd,
            omega=omega,
            options=options,
            min_normal_force_N=wiring.scenario.controller.min_normal_force_N,
            tau_max=wiring.tau_max,
            q_lower=plant.GetPositionLowerLimits(),
            q_upper=plant.GetPositionUpperLimits(),
        ),
    )
    builder = wiring.builder
    builder.Connect(wiring.state_port, planner.GetInputPort("estimated_state"))
    builder.Connect(wiring.desired_state_port, planner.GetInputPort("desired_state"))
    builder.Connect(wiring.desired_acceleration_port, planner.GetInputPort("desired_acceleration"))
    builder.Connect(wiring.u_nom_port, planner.GetInputPort("u_nom"))
    wiring.logged["recover_status"] = planner.GetOutputPort("status")
    return planner.GetOutputPort("u_command")


def run_details(logs) -> dict:
    """The run's plan counts and solve times (details.json): steps that
    applied a plan, steps that fell back to the filter alone after a failed
    solve (``mpc_fallback_steps``), and each tick's solve time, ms."""
    status = logs["recover_status"]
    per_tick = _per_tick(status[:, STATUS["solve_ms"]])
    return {
        "mpc_planned_steps": int(np.count_nonzero(status[:, STATUS["planned"]])),
        "mpc_fallback_steps": int(np.count_nonzero(status[:, STATUS["fallback"]])),
        "mpc_solves": len(per_tick),
        "mpc_solve_ms_p50": float(np.percentile(per_tick, 50)) if len(per_tick) else None,
        "mpc_solve_ms_p99": float(np.percentile(per_tick, 99)) if len(per_tick) else None,
        "mpc_solve_ms_max": float(np.max(per_tick)) if len(per_tick) else None,
    }


def _per_tick(solve_ms) -> np.ndarray:
    """One solve time per tick that solved: the status holds the latest
    tick's value until the next tick (nan where that tick did not solve)."""
    changed = np.flatnonzero(np.isfinite(solve_ms))
    if not len(changed):
        return np.zeros(0)
    # A tick's value holds until the next tick; sample one per run of equal
    # values that starts a new tick (consecutive ticks differ in wall time).
    first = changed[np.r_[True, (np.diff(changed) > 1) | (np.diff(solve_ms[changed]) != 0)]]
    return solve_ms[first]


MODE = ControllerMode(
    name="recover",
    description="a receding-horizon plan back to the reference (OSQP) above the QP filter",
    filter="qp",
    add_command=_add_planner,
    options=RecoverOptions,
    style=ModeStyle(colour="tab:red", label="recover"),
    details=run_details,
    structure=_structure,
)
