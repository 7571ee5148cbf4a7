"""The invariance controller: switch between u_nom and a corrective u.

Algorithms (thesis-spec §3), selected by ``algorithm``:

- ``nominal``: always u_nom (no ZMP logic; the negative control).
- ``basic`` (Algorithm 1): u_nom if its ZMP is inside, else the line
  controller of edge argmax h_cur. Chatters near corners.
- ``invariance`` (Algorithm 2): u_nom if inside; else try the line of edge
  I1 = argmax h_cur, then the line of I2 = argmax h(u1), then the corner.

h_cur is the ZMP distance of u_cur, the previous control step's output, at
the current state; u_cur is discrete state in the Context.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_ivc.corrective import (
    SOLUTIONS,
    SingularConstraint,
    line_gram,
    point_gram_solve,
)
from drake_ivc.qp import qp_filter
from drake_ivc.zmp import ZmpAffineMap

ALGORITHMS = ("nominal", "basic", "invariance", "qp")

MODE_NOMINAL, MODE_LINE, MODE_POINT = 0, 1, 2

# Indices into the ``diagnostics`` state/output vector.
DIAG_ZMP_X, DIAG_ZMP_Y, DIAG_MAX_H = 0, 1, 2  # ZMP of the applied u, m
DIAG_NOMINAL_ZMP_X, DIAG_NOMINAL_ZMP_Y, DIAG_NOMINAL_MAX_H = 3, 4, 5  # ZMP of u_nom, m
DIAG_CORNER_VERTEX = 6  # vertex held in point mode, else −1
DIAG_NONADJACENT = 7  # 1 if the corner's two edges were not adjacent
DIAG_SINGULAR = 8  # 1 if a constraint was singular and the switch fell back
DIAG_UNLOADED = 9  # 1 if the applied u needs D(u) ≤ 0 (foot would pull)
DIAG_NONFINITE = 10  # 1 if an input was NaN/inf (u held at its last value)
DIAG_INFEASIBLE = 11  # 1 if the QP's foot-load bound made it infeasible
DIAG_SIZE = 12


@dataclass
class Decision:
    """One control step's choice."""

    u: np.ndarray
    mode: int
    active_edges: tuple[int, int]  # edges whose constraint is imposed, −1 = none
    p_WZmp: np.ndarray  # ZMP of u (nan when the foot is unloaded)
    max_h: float  # max_i h_i of that ZMP (inf when unloaded)
    p_WZmp_nominal: np.ndarray  # ZMP of u_nom
    max_h_nominal: float
    corner_vertex: int = -1
    nonadjacent: bool = False
    singular: bool = False
    unloaded: bool = False
    nonfinite: bool = False
    infeasible: bool = False


def zmp_distances(zmp_map: ZmpAffineMap, sole, u) -> tuple[np.ndarray, np.ndarray]:
    """(p_WZmp, h) for command u; h = +inf on every edge if D(u) ≤ 0."""
    ND = zmp_map.ND_u @ u + zmp_map.ND_0  # (N_x, N_y, D)
    D = ND[2]
    if not D > 0.0:
        return np.full(2, np.nan), np.full(sole.num_edges, np.inf)
    p = ND[:2] / D
    return p, p @ sole.normals.T - sole.offsets


def decide(
    *,
    zmp_map: ZmpAffineMap,
    sole,
    u_nom,
    u_cur,
    algorithm: str,
    solution: str,
    weights,
    tolerance_m: float,
    margin_m: float = 0.0,
    min_normal_force_N: float = 1.0,
) -> Decision:
    """One step of Algorithm 1/2, the QP filter, or pass-through, as a pure
    function. ``margin_m`` and ``min_normal_force_N`` are the QP's."""
    if algorithm not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {algorithm!r}; expected one of {ALGORITHMS}")
    p_nom, h_nom = zmp_distances(zmp_map, sole, u_nom)
    max_h_nom = float(h_nom.max())
    if algorithm == "nominal" or (algorithm != "qp" and max_h_nom <= tolerance_m):
        # The common case, kept short: it runs at every control step.
        return Decision(
            u=u_nom,
            mode=MODE_NOMINAL,
            active_edges=(-1, -1),
            p_WZmp=p_nom,
            max_h=max_h_nom,
            p_WZmp_nominal=p_nom,
            max_h_nominal=max_h_nom,
            unloaded=not math.isfinite(max_h_nom),
        )

    def _decision(u, mode, edges, p, h, **flags) -> Decision:
        max_h = float(h.max())
        return Decision(
            u=np.asarray(u, dtype=float),
            mode=mode,
            active_edges=edges,
            p_WZmp=p,
            max_h=max_h,
            p_WZmp_nominal=p_nom,
            max_h_nominal=max_h_nom,
            unloaded=not math.isfinite(max_h),
            **flags,
        )

    if algorithm == "qp":
        u, edges, feasible = qp_filter(
            zmp_map,
            sole,
            u_nom=u_nom,
            weights=weights,
            margin_m=margin_m,
            min_normal_force_N=min_normal_force_N,
        )
        p, h = zmp_distances(zmp_map, sole, u)
        mode = (MODE_NOMINAL, MODE_LINE)[min(len(edges), 1)] if len(edges) < 2 else MODE_POINT
        padded = (*edges, -1, -1)[:2]
        return _decision(u, mode, padded, p, h, infeasible=not feasible)

    # The corrective candidates, as rank-1 (line) and rank-2 (point) updates.
    # Edge i's line constraint A u = b (corrective.line_constraint) is the row
    # L_i = c_i·(N_u; D_u), c_i = (n_i, −d_i), with b_i = −c_i·(N_0; D_0); with
    # E = (L; D_u) and e = E u + (c·(N_0; D_0); D_0) = D(u)·(h_1, …, h_k, 1),
    # the option's minimiser of ‖W⁻¹(u − u0)‖ on edge i is
    #     u_i = u0 − (e0_i / Q_ii) W² L_iᵀ,  e(u_i) = e0 − (e0_i / Q_ii) Q_:i,
    # Q = E W² Lᵀ, e0 = e(u0): testing a candidate needs no new product with
    # the map (the chosen one's ZMP is computed afresh). The corner is the two
    # edges through the vertex: the same point as point_constraint's, its rows
    # recombined by the invertible [n_a; n_b], so the same minimiser.
    k = sole.num_edges
    E = sole.edge_rows @ zmp_map.ND_u
    e_free = sole.edge_rows @ zmp_map.ND_0
    if solution == "least_norm":
        u0, s2 = np.zeros_like(u_nom), np.ones_like(u_nom)
    elif solution == "least_deviation":
        u0, s2 = u_nom, np.ones_like(u_nom)
    elif solution == "weighted":
        u0, s2 = u_nom, np.square(weights)
    else:
        raise ValueError(f"unknown solution option {solution!r}; expected one of {SOLUTIONS}")
    W2L = E[:k] * s2
    Q = E @ W2L.T
    e0 = E @ u0 + e_free

    def distances(e):
        return e[:k] / e[k] if e[k] > 0.0 else np.full(k, np.inf)

    def max_distance(e) -> float:
        return float(e[:k].max() / e[k]) if e[k] > 0.0 else math.inf

    def candidate(u, mode, edges, **flags) -> Decision:
        # The chosen u's ZMP and distances afresh (not from the updates).
        p, h = zmp_distances(zmp_map, sole, u)
        return _decision(u, mode, edges, p, h, **flags)

    def line(i):
        c = -e0[i] / line_gram(Q[i, i])
        return u0 + c * W2L[i], e0 + c * Q[:, i]

    I1 = int(np.argmax(distances(E @ u_cur + e_free)))
    try:
        u1, e1 = line(I1)
    except SingularConstraint:
        return _decision(u_nom, MODE_NOMINAL, (-1, -1), p_nom, h_nom, singular=True)
    max_h1 = max_distance(e1)
    if algorithm == "basic" or max_h1 <= tolerance_m or not math.isfinite(max_h1):
        # (Non-finite h: u1 would unload the foot; flagged, the run ends.)
        return candidate(u1, MODE_LINE, (I1, -1))

    # The largest violation among the other edges (h1[I1] = 0 up to rounding).
    h1 = distances(e1)
    h1[I1] = -np.inf
    I2 = int(np.argmax(h1))
    try:
        u2, e2 = line(I2)
    except SingularConstraint:
        return candidate(u1, MODE_LINE, (I1, -1), singular=True)
    if max_distance(e2) <= tolerance_m:
        return candidate(u2, MODE_LINE, (I2, -1))

    vertex, adjacent = sole.corner(I1, I2)
    a, b = sole.vertex_edges(vertex)
    try:
        y_a, y_b = point_gram_solve(Q[a, a], Q[a, b], Q[b, b], -e0[a], -e0[b])
    except SingularConstraint:
        # Keep the better of the two line solutions.
        if max_distance(e1) <= max_distance(e2):
            return candidate(u1, MODE_LINE, (I1, -1), singular=True)
        return candidate(u2, MODE_LINE, (I2, -1), singular=True)
    u3 = u0 + y_a * W2L[a] + y_b * W2L[b]
    return candidate(u3, MODE_POINT, (a, b), corner_vertex=vertex, nonadjacent=not adjacent)


class InvarianceSwitch(LeafSystem):
    """Chooses the applied auxiliary input u once per control period (ZOH).

    .. pydrake_system::

        name: InvarianceSwitch
        input_ports:
        - u_nom
        - zmp_affine_map
        output_ports:
        - u
        - mode
        - active_edges
        - diagnostics

    Every output is discrete state written by the periodic update (the only
    Python code the switch runs), so between updates the plant sees a held u.
    ``diagnostics`` holds the values named by the DIAG_* indices. Outputs
    sampled at t_k (by a logger) show the decision taken at t_{k−1}: Drake
    publishes before it runs the discrete updates due at the same time.

    Args:
        sole: the SolePolygon.
        nv: number of generalised velocities (the size of u).
        algorithm: one of ALGORITHMS.
        solution: one of corrective.SOLUTIONS.
        weights: diagonal of W (length nv).
        period_s: control period (s).
        tolerance_m: "inside" means max h ≤ tolerance_m (a ZMP held on an
            edge has h = 0 up to rounding).
        margin_m: the QP's required distance inside every edge (m).
        min_normal_force_N: the QP's lower bound on D(u) (N).
    """

    def __init__(
        self,
        *,
        sole,
        nv,
        algorithm,
        solution,
        weights,
        period_s,
        tolerance_m=1e-9,
        margin_m=0.0,
        min_normal_force_N=1.0,
    ):
        super().__init__()
        if algorithm not in ALGORITHMS:
            raise ValueError(f"unknown algorithm {algorithm!r}; expected one of {ALGORITHMS}")
        self._margin_m = margin_m
        self._min_normal_force_N = min_normal_force_N
        self._sole = sole
        self._nv = nv
        self._algorithm = algorithm
        self._solution = solution
        self._weights = np.asarray(weights, dtype=float)
        self._tolerance_m = tolerance_m
        self._u_nom_port = self.DeclareVectorInputPort("u_nom", nv)
        # The map as ZmpAffineMap.to_vector() lays it out.
        self._map_port = self.DeclareVectorInputPort("zmp_affine_map", 3 * (nv + 1))
        # u_cur starts at zero ("hold still"); the first update is at t = 0,
        # before the plant integrates at all.
        self._u_state = self.DeclareDiscreteState(nv)
        self._mode_state = self.DeclareDiscreteState(1)
        self._edges_state = self.DeclareDiscreteState(np.array([-1.0, -1.0]))
        diagnostics = np.zeros(DIAG_SIZE)
        diagnostics[DIAG_CORNER_VERTEX] = -1
        self._diagnostics_state = self.DeclareDiscreteState(diagnostics)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._Update)
        self._u_port = self.DeclareStateOutputPort("u", self._u_state)
        self._mode_port = self.DeclareStateOutputPort("mode", self._mode_state)
        self._edges_port = self.DeclareStateOutputPort("active_edges", self._edges_state)
        self._diagnostics_port = self.DeclareStateOutputPort("diagnostics", self._diagnostics_state)

    @property
    def diagnostics_state_index(self):
        return self._diagnostics_state

    @property
    def mode_state_index(self):
        return self._mode_state

    @property
    def u_state_index(self):
        return self._u_state

    def _Update(self, context, discrete_state):
        u_cur = self._u_port.Eval(context)  # the held u (a state copy)
        u_nom = self._u_nom_port.Eval(context)
        zmp_map = ZmpAffineMap.from_vector(self._map_port.Eval(context), self._nv)
        # (The update buffers are written through numpy views.)
        diagnostics = discrete_state.get_mutable_value(self._diagnostics_state)
        if not (math.isfinite(u_nom.sum()) and zmp_map.is_finite()):
            diagnostics[:] = 0.0
            diagnostics[DIAG_CORNER_VERTEX] = -1
            diagnostics[DIAG_NONFINITE] = 1
            return
        d = decide(
            zmp_map=zmp_map,
            sole=self._sole,
            u_nom=u_nom,
            u_cur=u_cur,
            algorithm=self._algorithm,
            solution=self._solution,
            weights=self._weights,
            tolerance_m=self._tolerance_m,
            margin_m=self._margin_m,
            min_normal_force_N=self._min_normal_force_N,
        )
        discrete_state.set_value(self._u_state, d.u)
        discrete_state.set_value(self._mode_state, (d.mode,))
        discrete_state.set_value(self._edges_state, d.active_edges)
        diagnostics[:] = (
            d.p_WZmp[0],
            d.p_WZmp[1],
            d.max_h,
            d.p_WZmp_nominal[0],
            d.p_WZmp_nominal[1],
            d.max_h_nominal,
            d.corner_vertex,
            d.nonadjacent,
            d.singular,
            d.unloaded,
            d.nonfinite,
            d.infeasible,
        )
