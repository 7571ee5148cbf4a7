"""Independent calculations the tests compare the product code with: the
corrective constraints written out as the thesis writes them, A u = b, and
their solution options by the scaled minimum-norm formula."""

from __future__ import annotations

import numpy as np

from drake_ivc.systems.corrective import (
    SINGULAR_RCOND,
    SOLUTIONS,
    SingularConstraint,
    line_gram,
    point_gram_solve,
)
from drake_ivc.systems.zmp import ZmpAffineMap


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


def reaction_zmp(plant, plant_context, weld) -> np.ndarray:
    """CoP on z = 0 of the plant's own reaction force at the stance weld
    (world <- foot): CoP_x = −M_y/F_z, CoP_y = M_x/F_z about the origin."""
    F = plant.get_reaction_forces_output_port().Eval(plant_context)[int(weld.index())]
    X_WJ = weld.frame_on_child().CalcPoseInWorld(plant_context)
    R = X_WJ.rotation().matrix()
    f_W, n_W = R @ F.translational(), R @ F.rotational()
    n_O = n_W + np.cross(X_WJ.translation(), f_W)
    return np.array([-n_O[1], n_O[0]]) / f_W[2]
