"""The corrective controllers: hold the ZMP on an edge line or at a corner.

"ZMP on the line {r : n·r = d}" and "ZMP at the point c" are ratios of
affine functions of u; multiplied out by the (positive) denominator they are
linear, A u = b (thesis-spec §2). A u = b is under-determined, and three
solution options pick one u:

1. ``least_norm``:      u = A⁺ b                              (min ‖u‖)
2. ``least_deviation``: u = A⁺ b + (I − A⁺A) u_nom             (min ‖u − u_nom‖)
3. ``weighted``:        u = W (AW)⁺ b + (I − W (AW)⁺ A) u_nom  (min ‖W⁻¹(u − u_nom)‖)
"""

from __future__ import annotations

import math

import numpy as np

from drake_ivc.zmp import ZmpAffineMap

SOLUTIONS = ("least_norm", "least_deviation", "weighted")

# Relative singular-value floor below which a constraint counts as singular
# (for example a pendulum lying along an edge normal, where A loses rank).
SINGULAR_RCOND = 1e-9
# Two rows count as dependent when sin² of their angle is below this (the
# 2×2 closed form cannot resolve less: see point_gram_solve).
POINT_SIN2_FLOOR = 1e-12


class SingularConstraint(Exception):
    """A u = b has (numerically) dependent or zero rows."""


def line_constraint(zmp_map: ZmpAffineMap, normal, offset: float):
    """One row: A = n·N_u − d D_u, b = d D_0 − n·N_0, i.e. c (N, D) with
    c = (n_x, n_y, −d) applied to the stacked map."""
    c = np.array((normal[0], normal[1], -offset), dtype=float)
    A = (c @ zmp_map.ND_u)[np.newaxis, :]
    b = -(c @ zmp_map.ND_0)[np.newaxis]
    return A, b


def point_constraint(zmp_map: ZmpAffineMap, p_WCorner_xy):
    """Two rows: A = N_u − c D_uᵀ, b = c D_0 − N_0, i.e. C (N, D) with
    C = [I₂ | −c] applied to the stacked map."""
    C = np.array(((1.0, 0.0, -p_WCorner_xy[0]), (0.0, 1.0, -p_WCorner_xy[1])), dtype=float)
    return C @ zmp_map.ND_u, -(C @ zmp_map.ND_0)


def solve(A, b, *, u_nom, solution: str, weights=None) -> np.ndarray:
    """The u satisfying A u = b chosen by the named solution option.

    ``weights`` is the diagonal of W (used by ``weighted`` only). All three
    options are the minimum-norm solution of a scaled problem,
    u = u₀ + S (A S)⁺ (b − A u₀), with (u₀, S) = (0, I), (u_nom, I),
    (u_nom, W); (A S)⁺ = (A S)ᵀ ((A S)(A S)ᵀ)⁻¹ for full row rank.
    """
    nv = A.shape[1]
    if solution == "least_norm":
        u0, s = np.zeros(nv), np.ones(nv)
    elif solution == "least_deviation":
        u0, s = u_nom, np.ones(nv)
    elif solution == "weighted":
        u0, s = u_nom, np.asarray(weights, dtype=float)
    else:
        raise ValueError(f"unknown solution option {solution!r}; expected one of {SOLUTIONS}")
    AS = A * s  # A W for diagonal W
    G = AS @ AS.T
    residual = b - A @ u0
    rows = G.shape[0]
    # The line (1 row) and point (2 rows) cases in closed form, with the
    # same checks decide() uses (it calls line_gram/point_gram_solve itself;
    # this function is the reference the property tests compare it with).
    if rows == 1:
        y = residual / line_gram(G[0, 0])
    elif rows == 2:
        y = np.array(point_gram_solve(G[0, 0], G[0, 1], G[1, 1], residual[0], residual[1]))
    else:
        sigma = np.linalg.svd(AS, compute_uv=False)
        if sigma[-1] <= SINGULAR_RCOND * max(sigma[0], 1e-300):
            raise SingularConstraint(f"constraint matrix rank-deficient (singular values {sigma})")
        y = np.linalg.solve(G, residual)
    return u0 + s * (AS.T @ y)


def line_gram(g: float) -> float:
    """g = (AW)(AW)ᵀ of one row, checked: SingularConstraint if the row is 0."""
    if not g > 1e-300:
        raise SingularConstraint("constraint row is zero")
    return g


def point_gram_solve(a: float, b01: float, c: float, r0: float, r1: float):
    """G⁻¹ r for the 2×2 G = [[a, b01], [b01, c]] = (AW)(AW)ᵀ of two rows;
    SingularConstraint if the rows are (numerically) parallel or zero."""
    det = a * c - b01 * b01
    lam_max = 0.5 * (a + c) + math.hypot(0.5 * (a - c), b01)
    # Two tests, both false for NaN: σ_min/σ_max > rcond (λ_min/λ_max =
    # det/λ_max², the rows' scales far apart), and det/(a c) = sin² of the
    # angle between the rows above a floor (the closed form rounds det by
    # about eps·a·c, so rows closer than ~1e-6 rad to parallel cannot be told
    # from dependent ones).
    if not (det > SINGULAR_RCOND**2 * lam_max * lam_max and det > POINT_SIN2_FLOOR * a * c):
        raise SingularConstraint(f"constraint rows dependent (Gram {a}, {b01}, {c})")
    y0, y1 = (c * r0 - b01 * r1) / det, (a * r1 - b01 * r0) / det
    if not (math.isfinite(y0) and math.isfinite(y1)):
        raise SingularConstraint("constraint solution overflows")
    return y0, y1
