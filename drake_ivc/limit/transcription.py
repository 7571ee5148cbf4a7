"""Recovery by trajectory optimization: does some admissible command history
bring a state to rest? (docs/method.md §13)

With computed torque on the welded robot q̈ = u exactly, and the controller
holds u over each control period. So the transcription holds u_k over knot
intervals that are whole numbers of control periods, and its dynamics are
exact: q_{k+1} = q_k + h_k v_k + h_k²/2 u_k, v_{k+1} = v_k + h_k u_k (linear
equality constraints). What is nonlinear is the admissibility of u at a
state: the ZMP on the sole, the foot loaded, the computed torque within its
limits. Those rows are evaluated at both ends of every interval (the state
moves while u is held) with their gradients from one C++ AutoDiff inverse
dynamics call of the ZMP model's floating copy (WrenchRows): derivatives in
(q, v, u) at once, no Python AutoDiff arithmetic.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.multibody.tree import MultibodyForces_
from pydrake.solvers import MathematicalProgram, SnoptSolver, SolverOptions

from drake_ivc.robots.zmp_model import pulse_generalized_force

# Constraint rows are scaled to O(1): ZMP rows per (weight × 1 cm).
_ZMP_ROW_SCALE_M = 0.01


@dataclass(frozen=True)
class Pulse:
    """A push modelled inside the transcription, not as a velocity jump: the
    force F_W (N, world) at point Bq of ``body`` (p_BoBq_B, m) over the first
    ``periods`` control periods from the start state (knot intervals of
    their own: with_pulse). The ground's wrench then includes it, so the ZMP rows keep a
    real foot flat through the pulse too (docs/method.md §13)."""

    body: str
    p_BoBq_B: tuple[float, float, float]
    f_W: tuple[float, float, float]
    periods: int


@dataclass(frozen=True)
class RecoveryProblem:
    """Everything that decides a recovery solve besides the start state
    (made by problem_of(scenario, robot); plain numbers, picklable)."""

    period_s: float  # the control period (u held over it)
    intervals: tuple[int, ...]  # knot intervals, in control periods
    q_mean: np.ndarray  # the posture to come to rest at, rad
    rest_q_rad: float  # |q_N − q_mean| ≤ this at the horizon
    rest_v_rad_s: float  # |v_N| ≤ this
    margin_m: float  # the ZMP kept this far inside every edge (between knots it moves)
    min_normal_force_N: float
    q_lower: np.ndarray
    q_upper: np.ndarray
    v_limit: np.ndarray  # |v| ≤ this (inf: none)
    tau_max: np.ndarray | None  # |τ| ≤ this (None: no torque limits)
    weight_N: float
    solver_iterations: int = 300
    rest_shrink: float = 0.5  # the optimizer aims at this fraction of the rest box
    pulse: Pulse | None = None  # acting over the first intervals (with_pulse)
    # The links above the ground at each interval's middle too (the fine
    # check's points lie between the knots).
    clearance_mid: bool = False

    def pulsed(self, k: int) -> bool:
        """Whether the pulse acts over knot interval k (with_pulse aligns
        the intervals with its end)."""
        return self.pulse is not None and sum(self.intervals[: k + 1]) <= self.pulse.periods

    @property
    def num_knots(self) -> int:
        return len(self.intervals)

    @property
    def knot_times(self) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum(self.intervals) * self.period_s])

    @property
    def horizon_s(self) -> float:
        return float(sum(self.intervals) * self.period_s)


def knot_intervals(*, period_s, horizon_s, fine_s, knot_s, coarse_knot_s) -> tuple[int, ...]:
    """Intervals (in control periods) of knot_s up to fine_s, then of
    coarse_knot_s up to the horizon (the last one cut to fit)."""
    fine = max(1, round(knot_s / period_s))
    coarse = max(1, round(coarse_knot_s / period_s))
    total = round(horizon_s / period_s)
    split = min(total, round(fine_s / period_s))
    intervals = [fine] * (split // fine)
    rest = split - sum(intervals)
    if rest:
        intervals.append(rest)
    remaining = total - sum(intervals)
    intervals += [coarse] * (remaining // coarse)
    if remaining % coarse:
        intervals.append(remaining % coarse)
    return tuple(intervals)


def with_pulse(problem: RecoveryProblem, pulse: Pulse) -> RecoveryProblem:
    """The problem with the pulse over intervals of its own, as long as the
    first knot's (the last one cut to end with the pulse), the horizon after
    it unchanged."""
    fine, periods = int(problem.intervals[0]), int(pulse.periods)
    during = [fine] * (periods // fine) + ([periods % fine] if periods % fine else [])
    return dataclasses.replace(
        problem, pulse=pulse, intervals=tuple(during) + tuple(problem.intervals)
    )


class WrenchRows:
    """The admissibility rows c(q, v, u) ≤ 0 and their Jacobian, from the
    ground wrench the ZMP model's floating copy needs (its foot held):

    - each edge i: n_i·(N_x, N_y) − (d_i − margin) D (the ZMP inside, times D);
    - D_min − D (the foot loaded);
    - ±τ_j − τ_max,j for joints with a torque limit.

    One evaluation is one AutoDiff inverse dynamics call (gravity through the
    force elements) with derivatives in the 3n directions (q, v, u). With
    ``pulsed``, the problem's pulse acts too: what the ground and the joints
    supply is the inverse dynamics less J_Bqᵀ F_W.
    """

    def __init__(self, *, zmp_model, sole, problem: RecoveryProblem):
        floating = zmp_model.floating_copy()
        copy = floating.plant
        self._ad = copy.ToAutoDiffXd()
        self._context = self._ad.CreateDefaultContext()
        # The float copy's parameters (lumped point masses) and held foot.
        self._context.SetTimeStateAndParametersFrom(floating.context)
        self._forces = MultibodyForces_[AutoDiffXd](self._ad)
        n = problem.q_mean.shape[0]
        self.n = n
        nq, nv = copy.num_positions(), copy.num_velocities()
        q_index = floating.qv_index[:n]
        v_index = floating.qv_index[n:] - nq
        self._q_index, self._v_index = q_index, v_index
        self._q_full = floating.qv_full[:nq].copy()
        self._v_full = np.zeros(nv)
        self._a_full = np.zeros(nv)
        seed = np.arange(n)
        self._Dq = np.zeros((nq, 3 * n))
        self._Dq[q_index, seed] = 1.0
        self._Dv = np.zeros((nv, 3 * n))
        self._Dv[v_index, n + seed] = 1.0
        self._Da = np.zeros((nv, 3 * n))
        self._Da[v_index, 2 * n + seed] = 1.0
        base = floating.base
        # (N_x, N_y, D) = S (n_Fo, f); rows: edges, load.
        S = floating.wrench_to_zmp
        d = sole.offsets - problem.margin_m
        W, L = problem.weight_N, _ZMP_ROW_SCALE_M
        edge = (sole.normals @ S[:2] - np.outer(d, S[2])) / (W * L)
        load = -S[2][None, :] / W
        self._E = np.vstack([edge, load])  # applied to the base wrench
        self._e0 = np.zeros(len(self._E))
        self._e0[-1] = problem.min_normal_force_N / W
        self._base_rows = np.arange(nv)[base]
        self._torque = None
        if problem.tau_max is not None and np.any(np.isfinite(problem.tau_max)):
            limited = np.flatnonzero(np.isfinite(problem.tau_max))
            self._torque = (v_index[limited], problem.tau_max[limited])
        self._pulse = problem.pulse
        self.num_edges = sole.num_edges
        self.num_rows = len(self._E) + (0 if self._torque is None else 2 * len(self._torque[1]))

    def eval(self, q, v, u, pulsed: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """(c, ∂c/∂(q, v, u)) at one state and command (``pulsed``: with the
        problem's pulse acting)."""
        self._q_full[self._q_index] = q
        self._v_full[self._v_index] = v
        self._a_full[self._v_index] = u
        ad, context = self._ad, self._context
        ad.SetPositions(context, InitializeAutoDiff(self._q_full, self._Dq))
        ad.SetVelocities(context, InitializeAutoDiff(self._v_full, self._Dv))
        ad.CalcForceElementsContribution(context, self._forces)
        tau = ad.CalcInverseDynamics(
            context, InitializeAutoDiff(self._a_full, self._Da), self._forces
        )
        if pulsed:
            tau = tau - pulse_generalized_force(ad, context, self._pulse)
        value = ExtractValue(tau)[:, 0]
        grad = ExtractGradient(tau)
        w, dw = value[self._base_rows], grad[self._base_rows]
        c = self._E @ w + self._e0
        J = self._E @ dw
        if self._torque is not None:
            rows, tau_max = self._torque
            t, dt = value[rows] / tau_max, grad[rows] / tau_max[:, None]
            c = np.concatenate([c, t - 1.0, -t - 1.0])
            J = np.vstack([J, dt, -dt])
        return c, J


class ClearanceRows:
    """The link_below_ground rule as rows c(q) = −z_j(q) ≤ 0 over the
    clearance check's points (robots/clearance.py), with their Jacobian
    −∂z/∂q from the welded plant."""

    def __init__(self, *, plant, clearance):
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        self._frames = clearance._frames
        self.num_rows = sum(p_BQ.shape[1] for _, p_BQ in self._frames)

    def eval(self, q) -> tuple[np.ndarray, np.ndarray]:
        from pydrake.multibody.tree import JacobianWrtVariable

        plant, context = self._plant, self._context
        plant.SetPositions(context, q)
        world = plant.world_frame()
        c, J = [], []
        for frame, p_BQ in self._frames:
            c.append(-plant.CalcPointsPositions(context, frame, p_BQ, world)[2])
            Jv = plant.CalcJacobianTranslationalVelocity(
                context, JacobianWrtVariable.kQDot, frame, p_BQ, world, world
            )  # (3k, n): rows x, y, z of each point in turn
            J.append(-Jv[2::3])
        return np.concatenate(c), np.vstack(J)


@dataclass
class Trajectory:
    """A command history held over knot intervals and the states it gives."""

    t: np.ndarray  # knot times (N + 1), from the start state
    q: np.ndarray  # (N + 1, n)
    v: np.ndarray  # (N + 1, n)
    u: np.ndarray  # (N, n), held over [t_k, t_{k+1})

    def state_at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, v, u) at time t, exact for q̈ = u held."""
        k = int(np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.u) - 1))
        s = t - self.t[k]
        u = self.u[k]
        return self.q[k] + s * self.v[k] + 0.5 * s * s * u, self.v[k] + s * u, u

    def states_at(self, times) -> np.ndarray:
        """state_at at many times at once: rows (q, v, u)."""
        times = np.asarray(times, float)
        k = np.clip(np.searchsorted(self.t, times, side="right") - 1, 0, len(self.u) - 1)
        s = (times - self.t[k])[:, None]
        u = self.u[k]
        return np.hstack([self.q[k] + s * self.v[k] + 0.5 * s * s * u, self.v[k] + s * u, u])

    def rolled_out(self) -> Trajectory:
        """The states recomputed from q_0, v_0 and u alone (exact dynamics)."""
        q, v = [self.q[0]], [self.v[0]]
        for k, h in enumerate(np.diff(self.t)):
            q.append(q[-1] + h * v[-1] + 0.5 * h * h * self.u[k])
            v.append(v[-1] + h * self.u[k])
        return Trajectory(t=self.t, q=np.array(q), v=np.array(v), u=self.u)


@dataclass
class SolveResult:
    found: bool  # the solver reported success (feasible to its tolerance)
    trajectory: Trajectory
    solver: str
    status: str
    wall_s: float


def warm_start(problem: RecoveryProblem, x0, logs=None) -> Trajectory:
    """An initial guess: a controller's logged run resampled at the knots
    (u: the mean over each interval), where it exists and is finite; beyond
    it, a straight blend to rest at the mean posture over one second."""
    n = problem.q_mean.shape[0]
    t = problem.knot_times
    q0, v0 = np.asarray(x0[:n], float), np.asarray(x0[n:], float)
    blend = np.clip(t / 1.0, 0.0, 1.0)[:, None]
    s = blend * blend * (3 - 2 * blend)  # smoothstep
    q = q0 + s * (problem.q_mean - q0) + (1 - s) * np.outer(np.minimum(t, 0.2), v0)
    v = np.gradient(q, t, axis=0)
    if logs is not None and len(logs["t"]) > 1:
        ts = logs["t"] - logs["t"][0]
        ok = np.all(np.isfinite(logs["q"]), axis=1) & np.all(np.isfinite(logs["qdot"]), axis=1)
        last = ts[ok][-1] if ok.any() else -1.0
        for j in range(n):
            inside = t <= last
            q[inside, j] = np.interp(t[inside], ts, logs["q"][:, j])
            v[inside, j] = np.interp(t[inside], ts, logs["qdot"][:, j])
    u = np.diff(v, axis=0) / np.diff(t)[:, None]
    return Trajectory(t=t, q=q, v=v, u=u)


def solve_recovery(
    problem: RecoveryProblem, rows: WrenchRows, x0, *, guess: Trajectory | None = None,
    clearance: ClearanceRows | None = None, iterations: int | None = None,
) -> SolveResult:  # fmt: skip
    """The transcription solved by SNOPT from ``guess`` (default warm_start);
    ``clearance``: every link above the ground at every knot too;
    ``iterations``: SNOPT's major iterations (default the problem's)."""
    start = time.perf_counter()
    n, N = rows.n, problem.num_knots
    h = np.asarray(problem.intervals, float) * problem.period_s
    prog = MathematicalProgram()
    q = prog.NewContinuousVariables(N + 1, n, "q")
    v = prog.NewContinuousVariables(N + 1, n, "v")
    u = prog.NewContinuousVariables(N, n, "u")
    x0 = np.asarray(x0, float)
    prog.AddBoundingBoxConstraint(x0[:n], x0[:n], q[0])
    prog.AddBoundingBoxConstraint(x0[n:], x0[n:], v[0])
    eye = np.eye(n)
    for k in range(N):
        # [q_k, v_k, u_k, q_{k+1}, v_{k+1}]: the exact double-integrator step.
        A = np.block(
            [
                [eye, h[k] * eye, 0.5 * h[k] ** 2 * eye, -eye, 0 * eye],
                [0 * eye, eye, h[k] * eye, 0 * eye, -eye],
            ]
        )
        prog.AddLinearEqualityConstraint(
            A, np.zeros(2 * n), np.concatenate([q[k], v[k], u[k], q[k + 1], v[k + 1]])
        )
    for k in range(1, N + 1):
        prog.AddBoundingBoxConstraint(problem.q_lower, problem.q_upper, q[k])
        prog.AddBoundingBoxConstraint(-problem.v_limit, problem.v_limit, v[k])
    shrink = problem.rest_shrink
    prog.AddBoundingBoxConstraint(
        problem.q_mean - shrink * problem.rest_q_rad,
        problem.q_mean + shrink * problem.rest_q_rad,
        q[N],
    )
    prog.AddBoundingBoxConstraint(
        np.full(n, -shrink * problem.rest_v_rad_s), np.full(n, shrink * problem.rest_v_rad_s), v[N]
    )
    m = rows.num_rows

    def admissible_at(pulsed):
        def f(z):
            # z = (q, v, u), float or AutoDiff: the rows and their chain rule.
            if z.dtype == object:
                value = ExtractValue(z)[:, 0]
                c, J = rows.eval(value[:n], value[n : 2 * n], value[2 * n :], pulsed)
                return InitializeAutoDiff(c, J @ ExtractGradient(z))
            return rows.eval(z[:n], z[n : 2 * n], z[2 * n :], pulsed)[0]

        return f

    admissible = {False: admissible_at(False), True: admissible_at(True)}

    def admissible_mid(h_k, pulsed):
        # At the interval's middle: (q, v) = (q_k + h/2 v_k + h²/8 u_k, v_k + h/2 u_k).
        eye_n, zero = np.eye(n), np.zeros((n, n))
        T = np.block(
            [
                [eye_n, 0.5 * h_k * eye_n, h_k * h_k / 8 * eye_n],
                [zero, eye_n, 0.5 * h_k * eye_n],
                [zero, zero, eye_n],
            ]
        )

        def f(z):
            if z.dtype == object:
                value = T @ ExtractValue(z)[:, 0]
                c, J = rows.eval(value[:n], value[n : 2 * n], value[2 * n :], pulsed)
                return InitializeAutoDiff(c, J @ T @ ExtractGradient(z))
            y = T @ z
            return rows.eval(y[:n], y[n : 2 * n], y[2 * n :], pulsed)[0]

        return f

    lower, upper = np.full(m, -np.inf), np.zeros(m)
    for k in range(N):
        # u_k admissible where it starts, in the middle and where it ends
        # (the ZMP drifts while u is held), with the pulse where it acts.
        on = problem.pulsed(k)
        rows_k = admissible[on]
        prog.AddConstraint(rows_k, lower, upper, np.concatenate([q[k], v[k], u[k]]))
        prog.AddConstraint(rows_k, lower, upper, np.concatenate([q[k + 1], v[k + 1], u[k]]))
        prog.AddConstraint(
            admissible_mid(h[k], on), lower, upper, np.concatenate([q[k], v[k], u[k]])
        )
    if clearance is not None:

        def above(z):
            if z.dtype == object:
                c, J = clearance.eval(ExtractValue(z)[:, 0])
                return InitializeAutoDiff(c, J @ ExtractGradient(z))
            return clearance.eval(z)[0]

        bound = np.zeros(clearance.num_rows)
        for k in range(1, N + 1):
            prog.AddConstraint(above, np.full(clearance.num_rows, -np.inf), bound, q[k])
        if problem.clearance_mid:

            def above_mid(h_k):
                # q at the interval's middle: q_k + h/2 v_k + h²/8 u_k.
                T = np.hstack([np.eye(n), 0.5 * h_k * np.eye(n), h_k * h_k / 8 * np.eye(n)])

                def f(z):
                    if z.dtype == object:
                        c, J = clearance.eval(T @ ExtractValue(z)[:, 0])
                        return InitializeAutoDiff(c, J @ T @ ExtractGradient(z))
                    return clearance.eval(T @ z)[0]

                return f

            for k in range(N):
                prog.AddConstraint(
                    above_mid(h[k]), np.full(clearance.num_rows, -np.inf), bound,
                    np.concatenate([q[k], v[k], u[k]]),
                )  # fmt: skip
    # No cost: a feasibility problem (SNOPT stops at the first admissible
    # history; an effort cost made the 7-DOF solves five times slower).
    guess = guess if guess is not None else warm_start(problem, x0)
    prog.SetInitialGuess(q, guess.q)
    prog.SetInitialGuess(v, guess.v)
    prog.SetInitialGuess(u, guess.u)
    options = SolverOptions()
    solver = SnoptSolver()
    sid = solver.solver_id()
    options.SetOption(sid, "Major feasibility tolerance", 1e-7)
    options.SetOption(sid, "Major optimality tolerance", 1e-3)
    iterations = iterations or problem.solver_iterations
    options.SetOption(sid, "Major iterations limit", iterations)
    options.SetOption(sid, "Iterations limit", 50 * iterations)
    result = solver.Solve(prog, None, options)
    info = result.get_solver_details().info
    trajectory = Trajectory(
        t=problem.knot_times,
        q=result.GetSolution(q),
        v=result.GetSolution(v),
        u=result.GetSolution(u),
    )
    return SolveResult(
        found=bool(result.is_success()),
        trajectory=trajectory,
        solver="SNOPT",
        status=f"{result.get_solution_result().name} (info {info})",
        wall_s=time.perf_counter() - start,
    )


def problem_of(scenario, robot, *, q_mean, horizon_s=None) -> RecoveryProblem:
    """The recovery problem for a scenario's robot and limit keys."""
    lim = scenario.limit
    plant = robot.plant
    period = scenario.controller.period_s
    horizon = horizon_s if horizon_s is not None else lim.horizon_s
    q_lower = plant.GetPositionLowerLimits().copy()
    q_upper = plant.GetPositionUpperLimits().copy()
    if scenario.robot.fall_rule == "joint_beyond_90deg":
        q_lower = np.maximum(q_lower, -math.pi / 2)
        q_upper = np.minimum(q_upper, math.pi / 2)
    from drake_ivc.scenario import torque_limits

    tau_max = torque_limits(scenario, plant, robot.effort_limits)
    context = plant.CreateDefaultContext()
    weight = plant.CalcTotalMass(context) * float(np.linalg.norm(scenario.gravity))
    return RecoveryProblem(
        period_s=period,
        intervals=knot_intervals(
            period_s=period,
            horizon_s=horizon,
            fine_s=lim.fine_s,
            knot_s=lim.knot_s,
            coarse_knot_s=lim.coarse_knot_s,
        ),
        q_mean=np.asarray(q_mean, float),
        rest_q_rad=math.radians(lim.rest_tolerance_deg),
        rest_v_rad_s=math.radians(lim.rest_tolerance_deg_s),
        margin_m=lim.margin_m,
        min_normal_force_N=scenario.controller.min_normal_force_N,
        q_lower=q_lower,
        q_upper=q_upper,
        v_limit=np.minimum(np.abs(plant.GetVelocityLowerLimits()), plant.GetVelocityUpperLimits()),
        tau_max=tau_max,
        weight_N=weight,
        solver_iterations=lim.solver_iterations,
    )
