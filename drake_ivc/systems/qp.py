"""The QP safety filter (beyond the thesis): every edge at once
(docs/method.md §6).

Each control step: minimise ‖W⁻¹(u − u_nom)‖² subject to h_i(u) ≤ −margin for
every edge i, written linearly by multiplying with the positive denominator,

    (n_i·N_u − (d_i − margin) D_u) u ≤ (d_i − margin) D_0 − n_i·N_0,

and D(u) ≥ D_min (the foot stays loaded). With y = W⁻¹(u − u_nom) this is the
least-distance problem min ½‖y‖² s.t. G y ≤ g, solved exactly by the dual
active-set method of Goldfarb and Idnani (for the identity Hessian): start at
the unconstrained optimum y = 0 and add the most violated constraint, keeping
the multipliers non-negative. A handful of constraints and at most nv + 1
active ones make this exact and fast; tests check it against a brute-force
enumeration of active sets and against Drake's MathematicalProgram.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FEASIBILITY_TOL = 1e-12  # scaled constraint units
# The capture mode's slack weight ρ: a soft row's violation s costs ½ρs²
# beside ½‖y‖² (y = W⁻¹(u − u_nom), rad/s²; s in m/s).
SLACK_WEIGHT = 1e6
# The capture mode's momentum share κ (docs/method.md §12): its barrier is on
# ξ_κ = ξ − κ σ(L)/(m c_z ω). κ = λ/(λ + ω) if the upper body's angular
# momentum is given back at the rate λ; ½: at the pendulum's own rate ω.
CAPTURE_MOMENTUM_SHARE = 0.5


@dataclass
class QpResult:
    y: np.ndarray
    active: list[int]  # indices of the constraints active at the solution
    multipliers: np.ndarray  # λ ≥ 0 of the active constraints
    feasible: bool


def least_distance(G: np.ndarray, g: np.ndarray, *, tol: float = FEASIBILITY_TOL) -> QpResult:
    """min ½‖y‖² s.t. G y ≤ g (Goldfarb–Idnani with H = I)."""
    n = G.shape[1]
    y = np.zeros(n)
    active: list[int] = []
    lam = np.zeros(0)
    scale = np.maximum(np.linalg.norm(G, axis=1), 1e-300)
    for _ in range(4 * (len(g) + n) + 10):
        violation = (G @ y - g) / scale
        if active:
            violation[active] = -np.inf
        p = int(np.argmax(violation))
        if not violation[p] > tol:
            return QpResult(y=y, active=active, multipliers=lam, feasible=True)
        lam_p = 0.0
        while True:
            a = G[p]
            if active:
                N = G[active].T  # n × m
                r = np.linalg.lstsq(N, a, rcond=None)[0]
                z = a - N @ r
            else:
                r = np.zeros(0)
                z = a.copy()
            zz = float(z @ z)
            s = float(a @ y - g[p])
            t2 = s / zz if zz > 1e-14 * max(float(a @ a), 1e-300) else np.inf
            blocking = [(lam[j] / r[j], j) for j in range(len(active)) if r[j] > 1e-14]
            t1, j1 = min(blocking) if blocking else (np.inf, -1)
            if not np.isfinite(t1) and not np.isfinite(t2):
                return QpResult(y=y, active=active, multipliers=lam, feasible=False)
            t = min(t1, t2)
            if np.isfinite(t2):
                y = y - t * z
            lam = lam - t * r
            lam_p += t
            if t2 <= t1:
                active = [*active, p]
                lam = np.append(lam, lam_p)
                break
            # A multiplier reached zero first: drop that constraint, retry p.
            del active[j1]
            lam = np.delete(lam, j1)
    return QpResult(y=y, active=active, multipliers=lam, feasible=False)


def zmp_constraints(zmp_map, sole, *, margin_m: float, min_normal_force_N: float):
    """Rows (A, b) of A u ≤ b: every edge's h_i ≤ −margin, then D(u) ≥ D_min."""
    d = sole.offsets - margin_m
    A_edges = sole.normals @ zmp_map.N_u - np.outer(d, zmp_map.D_u)
    b_edges = d * zmp_map.D_0 - sole.normals @ zmp_map.N_0
    A = np.vstack([A_edges, -zmp_map.D_u])
    b = np.append(b_edges, zmp_map.D_0 - min_normal_force_N)
    return A, b


def torque_constraints(M, n, tau_max):
    """Rows (A, b) of A u ≤ b for |M u + n| ≤ τ_max (joints with a finite limit)."""
    limited = np.isfinite(tau_max)
    M, n, tau_max = M[limited], n[limited], tau_max[limited]
    return np.vstack([M, -M]), np.concatenate([tau_max - n, tau_max + n])


def contact_wrench_constraints(W_u, w_0, *, friction, p_WFo, centre, yaw_radius_m):
    """Rows (A, b) of A u ≤ b keeping the ground's wrench w = W_u u + w_0 on
    the foot (rows n about the foot origin p_WFo, then f; world frame)
    inside what a flat sole with Coulomb friction μ can supply, beside the
    ZMP rows: the inner friction pyramid |f_x|, |f_y| ≤ μ f_z / √2, and the
    yaw moment about the sole's centre |n_z| ≤ μ f_z r (r: the centre's
    distance to the nearest edge, a disc of friction the sole surely
    holds)."""
    n_u, f_u = W_u[:3], W_u[3:]
    n_0, f_0 = w_0[:3], w_0[3:]
    # The moment about the centre c: n_c = n + (p_WFo − c) × f; its z row.
    r = np.asarray(p_WFo, dtype=float) - np.array([*centre, 0.0])
    nz_u = n_u[2] + r[0] * f_u[1] - r[1] * f_u[0]
    nz_0 = n_0[2] + r[0] * f_0[1] - r[1] * f_0[0]
    k = friction / np.sqrt(2.0)
    rows, rhs = [], []
    for sign in (1.0, -1.0):
        for axis in (0, 1):  # ±f_axis − k f_z ≤ 0
            rows.append(sign * f_u[axis] - k * f_u[2])
            rhs.append(-(sign * f_0[axis] - k * f_0[2]))
        rows.append(sign * nz_u - friction * yaw_radius_m * f_u[2])
        rhs.append(-(sign * nz_0 - friction * yaw_radius_m * f_0[2]))
    return np.array(rows), np.array(rhs)


def capture_point_map(*, mass, p_WCcm, v_WCcm, W_u, w_0, gravity):
    """(ω, ξ, J, ξ̇_0): the capture point ξ = c_xy + ċ_xy/ω, ω = √(−g_z / c_z)
    (the sole on z = 0), and its rate ξ̇(u) = J u + ξ̇_0; None when the CoM is
    not above the ground.

    c̈ is affine in u through the ground's force on the foot, c̈ = f/m + g,
    f the rows 3..5 of w = W_u u + w_0 (ZmpModel.calc_wrench); then
    ξ̇ = ċ_xy + c̈_xy/ω + ċ_xy ċ_z/(2 ω c_z), the last term from ω's own rate
    (ω̇ = −ω ċ_z / (2 c_z))."""
    c, v = np.asarray(p_WCcm, dtype=float), np.asarray(v_WCcm, dtype=float)
    g_z = float(gravity[2])
    if not (c[2] > 0.0 and g_z < 0.0):
        return None
    omega = math.sqrt(-g_z / c[2])
    xi = c[:2] + v[:2] / omega
    J = W_u[3:5] / (mass * omega)
    xi_dot_0 = (
        v[:2] * (1.0 + v[2] / (2.0 * omega * c[2]))
        + (w_0[3:5] / mass + np.asarray(gravity[:2], dtype=float)) / omega
    )
    return omega, xi, J, xi_dot_0


def _skew(r):
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


# σ(L) = (−L_y, L_x): how a centroidal angular momentum's rate moves c̈_xy
# (c̈_xy = ω² (c_xy − p) + σ(L̇) / (m c_z), the sole on z = 0).
_SIGMA = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])


def capture_constraints(
    *, sole, margin_m=0.0, rate=0.0, momentum_share=0.0, L_WCcm=None, p_WFo=None, **com
):  # fmt: skip
    """Rows (A, b) of A u ≤ b: the capture point's control-barrier condition
    n_i·ξ̇(u) ≤ γ (d_i − margin − n_i·ξ) for every sole edge i (docs/method.md
    §12); no rows when the CoM is not above the ground. ``com``:
    capture_point_map's arguments. γ = ``rate`` (1/s), or ω when rate is 0.

    ``momentum_share`` κ > 0 (with the centroidal angular momentum
    ``L_WCcm`` and the wrench map's moment point ``p_WFo``): the barrier is
    on ξ_κ = ξ − κ σ(L) / (m c_z ω) instead, the capture point once a share
    κ of the upper body's angular momentum has been given back (κ = 1: all
    of it at once), with L̇(u) = n_Fo(u) + (p_Fo − c) × f(u) from the same
    wrench map (gravity has no moment about the CoM). Without ``L_WCcm``,
    the rows are ξ's."""
    cp = capture_point_map(**com)
    if cp is None:
        return np.zeros((0, np.shape(com["W_u"])[1])), np.zeros(0)
    omega, xi, J, xi_dot_0 = cp
    if momentum_share > 0.0 and L_WCcm is not None:
        W_u, w_0 = np.asarray(com["W_u"]), np.asarray(com["w_0"])
        c, v = np.asarray(com["p_WCcm"], float), np.asarray(com["v_WCcm"], float)
        k = momentum_share / (com["mass"] * c[2] * omega)
        R = _skew(np.asarray(p_WFo, float) - c)
        L_dot_u = W_u[:3] + R @ W_u[3:]
        L_dot_0 = w_0[:3] + R @ w_0[3:]
        shift = k * (_SIGMA @ np.asarray(L_WCcm, float))
        xi = xi - shift
        J = J - k * (_SIGMA @ L_dot_u)
        # d/dt 1/(c_z ω) = −(ċ_z / (2 c_z)) / (c_z ω).
        xi_dot_0 = xi_dot_0 - k * (_SIGMA @ L_dot_0) + shift * v[2] / (2.0 * c[2])
    gamma = rate if rate > 0.0 else omega
    n = sole.normals
    return n @ J, gamma * (sole.offsets - margin_m - n @ xi) - n @ xi_dot_0


def qp_filter(
    zmp_map, sole, *, u_nom, weights, margin_m=0.0, min_normal_force_N=1.0, torque=None,
    wrench=None, soft=None, slack_weight=SLACK_WEIGHT,
):  # fmt: skip
    """The filtered u, the active edges, and whether it was feasible.

    ``torque``: (M, n, τ_max) adds |M u + n| ≤ τ_max (the computed torque
    within the limits). ``wrench``: (A, b) rows of the contact wrench
    (contact_wrench_constraints), on the ground. When the set is empty, the
    foot-load bound is dropped, then the torque and wrench rows: the
    solution returned keeps the ZMP edges (the least-violating choice) and
    feasible = False.

    ``soft``: (A_s, b_s) rows A_s u ≤ b_s + s_j kept softly (the capture
    mode's), one slack s_j ≥ 0 each, costing ½ ρ s_j² beside ½‖y‖²
    (ρ = ``slack_weight``): solved in the same least-distance problem with
    the scaled slacks √ρ s_j as extra columns of y and rows −√ρ s_j ≤ 0.
    They never make it infeasible and are kept in every fallback.
    """
    s = np.asarray(weights, dtype=float)
    A, b = zmp_constraints(zmp_map, sole, margin_m=margin_m, min_normal_force_N=min_normal_force_N)
    k = len(b)  # the edges, then the load bound
    if torque is not None:
        A_t, b_t = torque_constraints(*torque)
        A, b = np.vstack([A, A_t]), np.concatenate([b, b_t])
    if wrench is not None:
        A, b = np.vstack([A, wrench[0]]), np.concatenate([b, wrench[1]])
    G = A * s  # A W
    g = b - A @ u_nom
    hard = len(b)
    if soft is not None and len(soft[1]):
        G, g = _with_slacks(G, g, soft[0] * s, soft[1] - soft[0] @ u_nom, slack_weight)
    always = np.arange(hard, len(g))  # the soft rows and their slacks' signs
    result = least_distance(G, g)
    feasible = result.feasible
    if not feasible and hard > k:
        # Without the load bound, the torque and wrench rows kept.
        keep = np.r_[0 : k - 1, k:hard, always]
        result = _solve_rows(G, g, keep)
    if not result.feasible:
        result = _solve_rows(G, g, np.r_[0 : k - 1, always])
    if len(always) and result.active:
        # A soft row and the hard ZMP row of the same edge are nearly
        # parallel in y (apart from the small slack column): the active set's
        # rows are ill-conditioned and the iteration's incremental steps leave
        # them off by up to 1e-6. The optimum is the least-norm solution of
        # the active rows as equalities: computed afresh.
        active = result.active
        result.y = np.linalg.lstsq(G[active], g[active], rcond=None)[0]
    u = u_nom + s * result.y[: len(s)]
    edges = sorted(i for i in result.active if i < sole.num_edges)
    return u, edges, feasible


def _with_slacks(G, g, G_soft, g_soft, slack_weight):
    """The least-distance rows with one scaled slack column per soft row:
    G_soft y − y_s,j / √ρ ≤ g_soft,j and −y_s,j ≤ 0 (hard rows: zeros)."""
    m, j = G.shape[0], len(g_soft)
    n = G.shape[1]
    # Filled in place (np.block's bookkeeping cost more than the QP): the
    # same entries, bit for bit (the negated identities' zeros are −0.0).
    full = np.zeros((m + 2 * j, n + j))
    full[:m, :n] = G
    full[m : m + j, :n] = G_soft
    full[m:, n:] = -0.0
    slack = np.eye(j) / math.sqrt(slack_weight)
    np.fill_diagonal(full[m : m + j, n:], -slack.diagonal())
    np.fill_diagonal(full[m + j :, n:], -1.0)
    rhs = np.zeros(m + 2 * j)
    rhs[:m] = g
    rhs[m : m + j] = g_soft
    return full, rhs


def _solve_rows(G, g, keep) -> QpResult:
    result = least_distance(G[keep], g[keep])
    result.active = [int(keep[i]) for i in result.active]
    return result
