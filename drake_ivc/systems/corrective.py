"""The corrective controllers: hold the ZMP on an edge line or at a corner
(docs/method.md §4).

"ZMP on the line {r : n·r = d}" and "ZMP at the point c" are ratios of
affine functions of u; multiplied out by the (positive) denominator they are
linear, A u = b. A u = b is under-determined, and three
solution options pick one u:

1. ``least_norm``:      u = A⁺ b                              (min ‖u‖)
2. ``least_deviation``: u = A⁺ b + (I − A⁺A) u_nom             (min ‖u − u_nom‖)
3. ``weighted``:        u = W (AW)⁺ b + (I − W (AW)⁺ A) u_nom  (min ‖W⁻¹(u − u_nom)‖)
"""

from __future__ import annotations

import math

SOLUTIONS = ("least_norm", "least_deviation", "weighted")

# Relative singular-value floor below which a constraint counts as singular
# (for example a pendulum lying along an edge normal, where A loses rank).
SINGULAR_RCOND = 1e-9
# Two rows count as dependent when sin² of their angle is below this (the
# 2×2 closed form cannot resolve less: see point_gram_solve).
POINT_SIN2_FLOOR = 1e-12


class SingularConstraint(Exception):
    """A u = b has (numerically) dependent or zero rows."""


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
