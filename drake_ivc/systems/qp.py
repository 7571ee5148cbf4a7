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

from dataclasses import dataclass

import numpy as np

FEASIBILITY_TOL = 1e-12  # scaled constraint units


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


def qp_filter(
    zmp_map, sole, *, u_nom, weights, margin_m=0.0, min_normal_force_N=1.0, torque=None,
    wrench=None,
):  # fmt: skip
    """The filtered u, the active edges, and whether it was feasible.

    ``torque``: (M, n, τ_max) adds |M u + n| ≤ τ_max (the computed torque
    within the limits). ``wrench``: (A, b) rows of the contact wrench
    (contact_wrench_constraints), on the ground. When the set is empty, the
    foot-load bound is dropped, then the torque and wrench rows: the
    solution returned keeps the ZMP edges (the least-violating choice) and
    feasible = False.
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
    result = least_distance(G, g)
    feasible = result.feasible
    if not feasible and len(b) > k:
        # Without the load bound, the torque and wrench rows kept.
        keep = np.r_[0 : k - 1, k : len(b)]
        result = least_distance(G[keep], g[keep])
        result.active = [int(keep[i]) for i in result.active]
    if not result.feasible:
        result = least_distance(G[: k - 1], g[: k - 1])
    u = u_nom + s * result.y
    edges = sorted(i for i in result.active if i < sole.num_edges)
    return u, edges, feasible
