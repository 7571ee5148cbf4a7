"""``recover``: a receding-horizon plan back to the reference, above the QP
filter (docs/method.md §15).

Computed torque makes u the joint acceleration (q̈ = u), so the robot the
plan predicts is a double integrator, exactly: with u held over each knot
(the first one MPC period P long, later ones growing to cover the horizon
with few knots), the knot states are affine in the knots' u. The only
nonlinear rows are the ZMP's (an affine ratio in u whose coefficients
depend on the state) and the torque's (M(q) u + n(q, q̇)). Each tick
linearises them, in u *and* in the knot's state, at the trajectory the last
plan's u (shifted by one period) leads to from the predicted start (a fresh
plan: the nominal's): x_j − x̄_j is linear in u − ū, so the rows are linear
in all the u, one SQP step per tick (real-time iteration). Each knot's rows
are relaxed by a slack with a heavy cost, so the QP stays feasible. One
sparse QP per tick (u and states, the integrator as equalities), built
once and updated, solved by Clarabel through Drake's MathematicalProgram.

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
from pydrake.multibody.tree import MultibodyForces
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

    period_s: float = 0.02  # the MPC period P: one tick, the first knot, and the latency, s
    horizon_s: float = 1.0  # the plan's horizon, s
    knots: float = 20  # knots over the horizon: the first P long, then growing (≥ horizon/P: all P)
    margin_m: float = 0.0005  # the planned ZMP kept this far inside every edge, m
    engage_margin_m: float = 0.005  # plan when the nominal's ZMP comes this close, m
    release_margin_m: float = 0.008  # stop once it keeps this far inside again, m
    feedback_bandwidth_rad_s: float = 10.0  # the PD on the plan's trajectory: kp = ω², kd = 2ω
    terminal_q_weight: float = 1e4  # (rad/s²)² per rad² of q_N − q_ref at the horizon
    terminal_v_weight: float = 1e3  # (rad/s²)² per (rad/s)² of v_N − v_ref
    smoothness_weight: float = 1e-3  # on (u_j − u_{j−1}), against u_nom's tracking's 1
    state_aware: float = 1  # 1: the rows linearised in the knots' states too (SQP); 0: in u only
    trust_region_rad_s2: float = math.inf  # |u_j − ū_j| bound around the linearisation, rad/s²
    slack_weight: float = 1e5  # per metre a knot's rows exceed their bounds (L1, and squared)
    row_window_m: float = 0.03  # write the edges the linearised ZMP is within this of, m
    sqp_iterations: float = 1  # QPs per tick, each re-linearised at the last one's answer
    solver: float = 0  # 0: Clarabel (interior point), 1: OSQP (ADMM, warm-started)
    max_iterations: float = 200  # the solver's iterations per solve (1: every solve fails)
    # 1: the measured contact wrench fed back into the filter's ZMP rows (§15)
    wrench_feedback: float = 0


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


def knot_spacing(period_s: float, horizon_s: float, knots: int) -> np.ndarray:
    """The knots' lengths h_0..h_{N−1}, s: all P where ``knots`` P cover the
    horizon (then N = horizon / P), else h_0 = P and h_j = P r^j with the
    growth r that makes them sum to the horizon (later knots coarser: only
    the first is ever applied, the rest are the plan's look-ahead)."""
    uniform = max(1, int(round(horizon_s / period_s)))
    knots = int(knots)
    if knots >= uniform or knots < 2:
        return np.full(uniform, float(period_s))
    ratio = horizon_s / period_s
    lo, hi = 1.0, 2.0
    while (hi**knots - 1.0) / (hi - 1.0) < ratio:
        hi *= 2.0
    for _ in range(100):  # Σ r^j = horizon / P, by bisection
        r = 0.5 * (lo + hi)
        lo, hi = (r, hi) if (r**knots - 1.0) / (r - 1.0) < ratio else (lo, r)
    return period_s * (0.5 * (lo + hi)) ** np.arange(knots)


def integrator_maps(N: int, P: float, spacing=None):
    """The exact double integrator with u held over each knot: q_j = q_0 +
    t_j v_0 + Σ_i Lq[j, i] u_i, v_j = v_0 + Σ_i Lv[j, i] u_i (per joint),
    j = 0..N, t_j the knot's start; knots all P long, or ``spacing`` (N,):
    Lq[j, i] = h_i (t_j − t_i − h_i/2), Lv[j, i] = h_i for i < j."""
    h = np.full(N, float(P)) if spacing is None else np.asarray(spacing, dtype=float)
    t = np.concatenate([[0.0], np.cumsum(h)])
    j = np.arange(len(h) + 1)[:, None]
    i = np.arange(len(h))[None, :]
    Lq = np.where(i < j, h[None, :] * (t[:, None] - t[None, :-1] - 0.5 * h[None, :]), 0.0)
    Lv = np.where(i < j, h[None, :] + 0.0 * j, 0.0)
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


class _RowModel:
    """The plan's rows at a state and command, and their derivatives in
    both: y(x, u) = (N_x, N_y, D, τ) by one inverse dynamics of the ZMP
    model's floating copy (its foot held, the base rows are the ground's
    wrench, §2; the joint rows the torques), the rows g = C y + c ≤ 0 (the
    edges' n_i·N − (d_i − margin) D, the load's D_min − D, the torques'
    ±τ − τ_max), per unit of the robot's weight (m) or of the limits.

    ∂y/∂u is the copy's mass matrix (y is affine in u); ∂y/∂x by forward
    differences, one inverse dynamics per state entry (about 10 µs each: a
    tenth of one ``calc_vector``, which rebuilds the whole map)."""

    _STEP = 1e-6  # the differences' step, rad and rad/s

    def __init__(self, zmp_model, sole, *, margin_m, min_normal_force_N, tau_max):
        # The model's own copy (foot held, point masses or inertias as the
        # ZMP method says) in a context of its own: ZmpModel's cache untouched.
        floating = zmp_model.floating_copy()
        self._copy = copy = floating.plant
        self._context = floating.context
        self._forces = MultibodyForces(copy)
        self._qv_full = floating.qv_full
        self._qv_index = floating.qv_index
        self._columns = floating.joint_columns
        self._base = floating.base
        self._wrench_to_zmp = floating.wrench_to_zmp
        self._nv = nv = floating.nv
        self._vd = np.zeros(copy.num_velocities())
        weight = float(floating.mass * np.linalg.norm(floating.gravity))
        k = sole.num_edges
        d = sole.offsets - margin_m
        # g = C y + c: edges, load, then torques (limited joints, + and −).
        C = np.zeros((k + 1, 3 + nv))
        C[:k, :2], C[:k, 2] = sole.normals, -d
        C[k, 2] = -1.0
        c = np.zeros(k + 1)
        c[k] = min_normal_force_N
        C, c = C / weight, c / weight
        self._num_zmp_rows = k + 1
        if tau_max is not None and np.any(np.isfinite(tau_max)):
            limited = np.flatnonzero(np.isfinite(tau_max))
            T = np.zeros((2 * len(limited), 3 + nv))
            T[np.arange(len(limited)), 3 + limited] = 1.0 / tau_max[limited]
            T[len(limited) + np.arange(len(limited)), 3 + limited] = -1.0 / tau_max[limited]
            C, c = np.vstack([C, T]), np.concatenate([c, -np.ones(2 * len(limited))])
        self._C, self._c = C, c
        self._num_edges = k
        self._weight = weight
        self._margin_m = float(margin_m)

    @property
    def num_rows(self) -> int:
        return len(self._c)

    def _set(self, x) -> np.ndarray:
        qv = self._qv_full
        qv[self._qv_index] = x
        self._copy.SetPositionsAndVelocities(self._context, qv)

    def _y(self, u, gravity=True) -> np.ndarray:
        """y at the context's state and the joints' accelerations u (the
        gravity forces recomputed unless only the velocities changed)."""
        copy, context, forces = self._copy, self._context, self._forces
        if gravity:
            copy.CalcForceElementsContribution(context, forces)
        vd = self._vd
        vd[self._columns] = u
        tau = copy.CalcInverseDynamics(context, vd, forces)
        return np.concatenate([self._wrench_to_zmp @ tau[self._base], tau[self._columns]])

    def value(self, x, u) -> np.ndarray:
        """y(x, u)."""
        self._set(x)
        return self._y(u)

    def rows(self, x, u, window_m=math.inf):
        """(g, G_x, G_u, keep): the rows' values at (x, u), their
        derivatives, and which rows are near enough to write (``_near``).
        Where only the load row is (no edge, no torque near), its
        derivative in x is left zero (the load is far from its bound)."""
        x = np.array(x, dtype=float)
        self._set(x)
        y = self._y(u)
        keep = self._near(y, window_m)
        M = self._copy.CalcMassMatrix(self._context)
        columns = self._columns
        Y_u = np.vstack([self._wrench_to_zmp @ M[self._base, columns], M[columns][:, columns]])
        C = self._C
        k, nv = self._num_edges, self._nv
        Y_x = np.zeros((len(y), len(x)))
        if np.any(keep[:k]) or np.any(keep[k + 1 :]):
            step = self._STEP
            for i in range(len(x)):
                saved = x[i]
                x[i] = saved + step
                self._set(x)
                Y_x[:, i] = (self._y(u, gravity=i <= nv) - y) / step
                x[i] = saved
            self._set(x)
        return C @ y + self._c, C @ Y_x, C @ Y_u, keep

    def _near(self, y, window_m) -> np.ndarray:
        """The rows worth writing at y: the edges the ZMP is within
        ``window_m`` of (h_i > −window), the load, and the torques above
        half their limits; the others are far from binding within one SQP
        step (and the filter underneath holds every edge at every step)."""
        g = self._C @ y + self._c
        k = self._num_edges
        keep = np.ones(len(g), dtype=bool)
        if y[2] > 0.0:
            keep[:k] = g[:k] * self._weight / y[2] - self._margin_m > -window_m
        keep[k + 1 :] = g[k + 1 :] > -0.5
        return keep

    def worst(self, x, u) -> float:
        """The worst row at (x, u) in metres of ZMP (h_i = n_i·z − d_i, the
        ZMP's own distance, as the filter measures it); +inf where the foot
        would unload or a torque exceed its limit."""
        y = self.value(x, u)
        g = self._C @ y + self._c
        k = self._num_edges
        if g[k] >= 0.0 or np.any(g[k + 1 :] > 0.0):
            return math.inf
        return float(np.max(g[:k]) * self._weight / y[2]) - self._margin_m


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
        self._h = knot_spacing(P, options.horizon_s, options.knots)
        self._N = N = len(self._h)
        self._t = np.concatenate([[0.0], np.cumsum(self._h)])  # knot starts after the plan's
        self._min_normal_force_N = float(min_normal_force_N)
        self._tau_max = None if tau_max is None else np.asarray(tau_max, float)
        lower = np.full(nv, -np.inf) if q_lower is None else np.asarray(q_lower, float)
        upper = np.full(nv, np.inf) if q_upper is None else np.asarray(q_upper, float)
        self._q_lower, self._q_upper = lower, upper
        w = options.feedback_bandwidth_rad_s
        self._feedback_kp, self._feedback_kd = w * w, 2.0 * w
        self._Lq, self._Lv = integrator_maps(N, P, self._h)
        # A plan a period later reads the last one's u at its knots' times.
        self._shift = np.minimum(
            np.searchsorted(self._t, P + self._t[:N] + _TIME_EPS, side="right") - 1, N - 1
        )
        self._row_model = _RowModel(
            zmp_model, sole, margin_m=options.margin_m,
            min_normal_force_N=min_normal_force_N, tau_max=self._tau_max,
        )  # fmt: skip
        self._qp = self._program()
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
        offsets = P + self._t  # the knots' times after T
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
        # The linearisation: the last plan's u at the new knots' times where
        # it is fresh (else the nominal's), and the states it leads to from
        # x0 on the integrator (so x_j − x̄_j is linear in u − ū).
        U_guess = pending.U[self._shift] if pending.valid else U_nom
        start = time.perf_counter()
        U = U_guess
        for _ in range(max(1, int(self._options.sqp_iterations))):
            U = self._solve(x0, U, q_ref, v_ref, a_ref)
            if U is None:
                break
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
        nv = self._nv
        q = x0[:nv] + self._t[:, None] * x0[nv:] + self._Lq @ U
        v = x0[nv:] + self._Lv @ U
        return np.hstack([q, v])

    def _nominal_prediction(self, x0, q_ref, v_ref, a_ref):
        """u_nom's PD closed loop on the double integrator, held per knot."""
        nv, N = self._nv, self._N
        X = np.empty((N + 1, 2 * nv))
        U = np.empty((N, nv))
        X[0] = x0
        for j in range(N):
            q, v, h = X[j, :nv], X[j, nv:], self._h[j]
            u = a_ref[j] + self._kp * (q_ref[j] - q) + self._kd * (v_ref[j] - v)
            U[j] = u
            X[j + 1, :nv] = q + h * v + 0.5 * h * h * u
            X[j + 1, nv:] = v + h * u
        return X, U

    def _worst_row(self, X, U) -> float:
        """The nominal's worst row over the horizon, in metres of ZMP (its
        edges and load; a torque row beyond its limit counts as +inf)."""
        worst = -np.inf
        for j in range(len(U)):
            worst = max(worst, self._row_model.worst(X[j], U[j]))
            if worst == math.inf:
                break
        return worst

    def _program(self):
        """The sparse QP, built once: variables z = (u_0..u_{N−1}, x_1..x_N,
        one slack per knot), the integrator as equalities; the Hessian and
        the integrator are fixed, each solve updates the gradient, the
        start's row of the integrator, the rows and the bounds."""
        N, nv, o = self._N, self._nv, self._options
        nx = 2 * nv
        n_u, n_x = N * nv, N * nx
        nz = n_u + n_x + N
        iu = lambda j: slice(j * nv, (j + 1) * nv)  # noqa: E731
        ix = lambda j: slice(n_u + (j - 1) * nx, n_u + j * nx)  # noqa: E731 (j ≥ 1)
        w = self._h / self._P
        eye = np.eye(nv)
        S = np.hstack([eye, np.diag(self._kp), np.diag(self._kd)])
        H = np.zeros((nz, nz))
        H[iu(0), iu(0)] += 2.0 * w[0] * eye
        for j in range(1, N):
            index = np.r_[np.arange(j * nv, (j + 1) * nv), np.arange(ix(j).start, ix(j).stop)]
            H[np.ix_(index, index)] += 2.0 * w[j] * S.T @ S
        xN = ix(N)
        H[xN.start : xN.start + nv, xN.start : xN.start + nv] += 2.0 * o.terminal_q_weight * eye
        H[xN.start + nv : xN.stop, xN.start + nv : xN.stop] += 2.0 * o.terminal_v_weight * eye
        for j in range(1, N):
            H[iu(j), iu(j)] += 2.0 * o.smoothness_weight * eye
            H[iu(j - 1), iu(j - 1)] += 2.0 * o.smoothness_weight * eye
            H[iu(j), iu(j - 1)] -= 2.0 * o.smoothness_weight * eye
            H[iu(j - 1), iu(j)] -= 2.0 * o.smoothness_weight * eye
        H[n_u + n_x :, n_u + n_x :] = 2.0 * o.slack_weight * np.eye(N)
        # x_{j+1} − F_j x_j − G_j u_j = 0 (x_0 known: F_0 x_0 on the right).
        E = np.zeros((n_x, nz))
        for j in range(N):
            h = self._h[j]
            F = np.block([[eye, h * eye], [np.zeros((nv, nv)), eye]])
            G = np.vstack([0.5 * h * h * eye, h * eye])
            rows = slice(j * nx, (j + 1) * nx)
            E[rows, ix(j + 1)] = np.eye(nx)
            E[rows, iu(j)] = -G
            if j:
                E[rows, ix(j)] = -F
        prog = MathematicalProgram()
        z = prog.NewContinuousVariables(nz, "z")
        # The Hessian fixed, its gradient a linear cost of its own: a tick
        # updates nz numbers, not the nz × nz matrix.
        prog.AddQuadraticCost(H, np.zeros(nz), z, is_convex=True)
        cost = prog.AddLinearCost(np.zeros(nz), 0.0, z)
        dynamics = LinearEqualityConstraint(E, np.zeros(n_x))
        prog.AddConstraint(dynamics, z)
        rows = LinearConstraint(np.zeros((1, nz)), [-np.inf], [0.0])
        prog.AddConstraint(rows, z)
        bounds = prog.AddBoundingBoxConstraint(np.full(nz, -np.inf), np.full(nz, np.inf), z)
        h0 = self._h[0]
        F0 = np.block([[eye, h0 * eye], [np.zeros((nv, nv)), eye]])
        return {
            "E": E, "F0": F0, "S": S, "w": w, "n_u": n_u, "n_x": n_x, "nz": nz, "iu": iu,
            "ix": ix, "prog": prog, "z": z, "cost": cost, "dynamics": dynamics, "rows": rows,
            "bounds": bounds, "H": H,
        }  # fmt: skip

    def _solve(self, x0, U_bar, q_ref, v_ref, a_ref):
        """The plan's QP, sparse (``_program``): the rows at knot j in
        u_j and (state-aware) x_j − x̄_j, x̄ the states ū leads to from x0;
        its U (N, nv), or None where the solver fails."""
        N, nv, o, sp = self._N, self._nv, self._options, self._qp
        nx, n_u, n_x, nz = 2 * nv, sp["n_u"], sp["n_x"], sp["nz"]
        iu, ix = sp["iu"], sp["ix"]
        q0, v0 = x0[:nv], x0[nv:]
        kp, kd, w = self._kp, self._kd, sp["w"]
        c = a_ref[:N] + kp * q_ref[:N] + kd * v_ref[:N]
        g = np.zeros(nz)
        g[iu(0)] = -2.0 * w[0] * (c[0] - kp * q0 - kd * v0)
        for j in range(1, N):
            grad = -2.0 * w[j] * sp["S"].T @ c[j]
            g[iu(j)] += grad[:nv]
            g[ix(j)] += grad[nv:]
        xN = ix(N)
        g[xN.start : xN.start + nv] += -2.0 * o.terminal_q_weight * q_ref[N]
        g[xN.start + nv : xN.stop] += -2.0 * o.terminal_v_weight * v_ref[N]
        g[n_u + n_x :] = o.slack_weight
        sp["cost"].evaluator().UpdateCoefficients(g, 0.0)
        rhs = np.zeros(n_x)
        rhs[:nx] = sp["F0"] @ x0
        sp["dynamics"].set_bounds(rhs, rhs)  # (E fixed: the start's rows only)
        X_bar = self._predict(x0, U_bar)
        model = self._row_model
        A = np.zeros((N * model.num_rows, nz))
        ub = np.empty(len(A))
        row = 0
        for j in range(N):
            g_j, G_x, G_u, keep = model.rows(X_bar[j], U_bar[j], o.row_window_m)
            if not (np.all(np.isfinite(g_j)) and np.all(np.isfinite(G_x))):
                return None
            g_j, G_x, G_u = g_j[keep], G_x[keep], G_u[keep]
            block = slice(row, row + len(g_j))
            A[block, iu(j)] = G_u
            b = G_u @ U_bar[j] - g_j
            if j and o.state_aware:
                A[block, ix(j)] = G_x
                b += G_x @ X_bar[j]
            A[block, n_u + n_x + j] = -1.0
            ub[block] = b
            row += len(g_j)
        sp["rows"].UpdateCoefficients(A[:row], np.full(row, -np.inf), ub[:row])
        radius = o.trust_region_rad_s2
        U_vec = U_bar.ravel()
        lower = np.concatenate([U_vec - radius, np.full(n_x, -np.inf), np.zeros(N)])
        upper = np.concatenate([U_vec + radius, np.full(n_x, np.inf), np.full(N, np.inf)])
        limited = np.isfinite(self._q_lower) | np.isfinite(self._q_upper)
        if np.any(limited):
            # The joint limits on knots 1..N (a side the start is already
            # beyond left free).
            lo = np.where(self._q_lower <= q0, self._q_lower, -np.inf)
            hi = np.where(self._q_upper >= q0, self._q_upper, np.inf)
            for j in range(1, N + 1):
                lower[ix(j).start : ix(j).start + nv] = lo
                upper[ix(j).start : ix(j).start + nv] = hi
        sp["bounds"].evaluator().set_bounds(lower, upper)
        guess = np.concatenate([U_vec, X_bar[1:].ravel(), np.zeros(N)])
        result = self._solver.Solve(sp["prog"], guess, self._solver_options)
        if not result.is_success():
            return None
        solution = result.GetSolution(sp["z"])
        if not np.all(np.isfinite(solution)):
            return None
        return solution[:n_u].reshape(N, nv)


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
    description="a receding-horizon plan back to the reference (SQP, Clarabel) above the QP filter",
    filter="qp",
    add_command=_add_planner,
    options=RecoverOptions,
    style=ModeStyle(colour="tab:red", label="recover"),
    details=run_details,
    structure=_structure,
)
