"""Experiment (not part of the package): Algorithm 2's corrective branch as
one numba kernel, timed against the numpy decide() on seven_dof_two_pushes.

    .venv/bin/pip install numba
    .venv/bin/python docs/experiments/numba_decide.py numpy
    .venv/bin/python docs/experiments/numba_decide.py numba

Covers algorithm "invariance"/"basic" with the "weighted" or
"least_deviation" option (u0 = u_nom), which is what the scenario uses.
Measured in session 2 (docs/performance.md): the same results to 1e-14 rad;
min over 8 runs 3–10 µs lower per control step (about 147 -> 141).
"""

import math
import sys

import numba
import numpy as np
from drake_ivc.corrective import POINT_SIN2_FLOOR, SINGULAR_RCOND

from drake_ivc import invariance_switch as sw
from drake_ivc import simulation
from drake_ivc.scenario import load_scenario


@numba.njit(cache=True)
def corrective(ND_u, ND_0, rows, vtab, atab, u_cur, u0, s2, basic, tol, rcond2, sin2):  # noqa: N803
    k = rows.shape[0] - 1
    nv = ND_u.shape[1]
    E = np.zeros((k + 1, nv))
    ef = np.zeros(k + 1)
    for i in range(k + 1):
        for c in range(3):
            r = rows[i, c]
            ef[i] += r * ND_0[c]
            for j in range(nv):
                E[i, j] += r * ND_u[c, j]
    W2L = np.empty((k, nv))
    for i in range(k):
        for j in range(nv):
            W2L[i, j] = E[i, j] * s2[j]
    Q = np.zeros((k + 1, k))
    for a in range(k + 1):
        for i in range(k):
            acc = 0.0
            for j in range(nv):
                acc += E[a, j] * W2L[i, j]
            Q[a, i] = acc
    e0 = ef.copy()
    ec = ef.copy()
    for a in range(k + 1):
        for j in range(nv):
            e0[a] += E[a, j] * u0[j]
            ec[a] += E[a, j] * u_cur[j]
    # I1
    I1 = 0
    if ec[k] > 0.0:
        best = -np.inf
        for i in range(k):
            h = ec[i] / ec[k]
            if h > best:
                best = h
                I1 = i
    u = u0.copy()
    g = Q[I1, I1]
    if not g > 1e-300:
        return u, 0, -1, -1, -1, False, True  # singular: nominal fallback
    c1 = -e0[I1] / g
    e1 = e0 + c1 * Q[:, I1]
    u1 = u0 + c1 * W2L[I1]
    m1 = math.inf
    if e1[k] > 0.0:
        m1 = -np.inf
        for i in range(k):
            m1 = max(m1, e1[i] / e1[k])
    if basic or m1 <= tol or not math.isfinite(m1):
        return u1, 1, I1, -1, -1, False, False
    I2 = -1
    best = -np.inf
    for i in range(k):
        if i != I1:
            h = e1[i] / e1[k]
            if h > best:
                best = h
                I2 = i
    g = Q[I2, I2]
    if not g > 1e-300:
        return u1, 1, I1, -1, -1, False, True
    c2 = -e0[I2] / g
    e2 = e0 + c2 * Q[:, I2]
    u2 = u0 + c2 * W2L[I2]
    m2 = math.inf
    if e2[k] > 0.0:
        m2 = -np.inf
        for i in range(k):
            m2 = max(m2, e2[i] / e2[k])
    if m2 <= tol:
        return u2, 1, I2, -1, -1, False, False
    v = vtab[I1, I2]
    adj = atab[I1, I2]
    a = (v - 1) % k
    b = v
    A, B, C = Q[a, a], Q[a, b], Q[b, b]
    det = A * C - B * B
    lam = 0.5 * (A + C) + math.hypot(0.5 * (A - C), B)
    ya = yb = 0.0
    ok = det > rcond2 * lam * lam and det > sin2 * A * C
    if ok:
        ya = (C * -e0[a] - B * -e0[b]) / det
        yb = (A * -e0[b] - B * -e0[a]) / det
        ok = math.isfinite(ya) and math.isfinite(yb)
    if not ok:
        if m1 <= m2:
            return u1, 1, I1, -1, -1, False, True
        return u2, 1, I2, -1, -1, False, True
    u3 = u0 + ya * W2L[a] + yb * W2L[b]
    return u3, 2, a, b, v, not adj, False


NUMPY_DECIDE = sw.decide
_tables = {}


def decide(*, zmp_map, sole, u_nom, u_cur, algorithm, solution, weights, tolerance_m, **_):
    p_nom, h_nom = sw.zmp_distances(zmp_map, sole, u_nom)
    max_h_nom = float(h_nom.max())
    if algorithm in ("nominal", "qp") or max_h_nom <= tolerance_m or solution == "least_norm":
        return NUMPY_DECIDE(
            zmp_map=zmp_map,
            sole=sole,
            u_nom=u_nom,
            u_cur=u_cur,
            algorithm=algorithm,
            solution=solution,
            weights=weights,
            tolerance_m=tolerance_m,
        )
    if id(sole) not in _tables:
        k = sole.num_edges
        vertex, adjacent = np.full((k, k), -1, np.int64), np.zeros((k, k), np.bool_)
        for i in range(k):
            for j in range(k):
                if i != j:
                    vertex[i, j], adjacent[i, j] = sole.corner(i, j)
        _tables[id(sole)] = (vertex, adjacent)
    vertex, adjacent = _tables[id(sole)]
    s2 = np.square(weights) if solution == "weighted" else np.ones_like(u_nom)
    u, mode, e1, e2, v, nonadjacent, singular = corrective(
        zmp_map.ND_u,
        zmp_map.ND_0,
        sole.edge_rows,
        vertex,
        adjacent,
        u_cur,
        u_nom,
        s2,
        algorithm == "basic",
        tolerance_m,
        SINGULAR_RCOND**2,
        POINT_SIN2_FLOOR,
    )
    p, h = (p_nom, h_nom) if mode == 0 else sw.zmp_distances(zmp_map, sole, u)
    max_h = float(h.max())
    return sw.Decision(
        u=u_nom if mode == 0 else u,
        mode=mode,
        active_edges=(e1, e2),
        p_WZmp=p,
        max_h=max_h,
        p_WZmp_nominal=p_nom,
        max_h_nominal=max_h_nom,
        corner_vertex=v,
        nonadjacent=nonadjacent,
        singular=singular,
        unloaded=not math.isfinite(max_h),
    )


if __name__ == "__main__":
    if sys.argv[1:] == ["numba"]:
        sw.decide = decide
    walls = []
    for _ in range(8):
        result = simulation.simulate(load_scenario("seven_dof_two_pushes"))
        walls.append(result.summary["wall_s"])
    n = len(result.logs["t"])
    print(
        f"{sys.argv[1:]}: min {1e6 * min(walls) / n:.1f}, "
        f"median {1e6 * sorted(walls)[4] / n:.1f} us per control step; "
        f"fell at {result.summary['fall_time_s']} s"
    )
