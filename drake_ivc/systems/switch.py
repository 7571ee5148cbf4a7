"""The invariance switch: u_nom, or a corrective u that holds the ZMP on the
sole's edge or corner (docs/method.md §5).

Filters (each controller mode, drake_ivc/modes, runs one of them):

- ``nominal``: always u_nom (no ZMP logic; the negative control).
- ``basic`` (Algorithm 1): u_nom if its ZMP is inside, else the line
  controller of edge argmax h_cur. Chatters near corners.
- ``invariance`` (Algorithm 2): u_nom if inside; else try the line of edge
  I1 = argmax h_cur, then the line of I2 = argmax h(u1), then the corner.
- ``qp``: every edge at once (docs/method.md §6).
- ``capture``: the qp filter plus a soft control-barrier row per edge on the
  capture point (docs/method.md §12).

h_cur is the ZMP distance of u_cur, the previous control step's output, at
the current state; u_cur is discrete state in the Context.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from operator import attrgetter

import numpy as np
from pydrake.common.containers import namedview
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_ivc.systems.corrective import SingularConstraint, line_gram, point_gram_solve
from drake_ivc.systems.qp import (
    CAPTURE_MOMENTUM_SHARE,
    capture_constraints,
    contact_wrench_constraints,
    qp_filter,
)
from drake_ivc.systems.zmp import COM_STATE_SIZE, ZmpAffineMap

# The filters this switch implements, by name (a mode's ``filter``).
FILTERS = ("nominal", "basic", "invariance", "qp", "capture")
# The filters that solve the QP at every step.
QP_FILTERS = ("qp", "capture")

# What the switch applies (the ``mode`` output): u_nom, a line, a corner.
MODE_NOMINAL, MODE_LINE, MODE_POINT = 0, 1, 2

# The ``diagnostics`` state and output, by name (a Decision's fields).
Diagnostics = namedview(
    "Diagnostics",
    [
        "zmp_x",  # ZMP of the applied u, m
        "zmp_y",
        "max_h",  # max_i h_i of that ZMP, m (inf when the foot is unloaded)
        "nominal_zmp_x",  # ZMP of u_nom, m
        "nominal_zmp_y",
        "nominal_max_h",
        "corner_vertex",  # the sole vertex held in point mode, else −1
        "nonadjacent",  # 1 if the corner's two edges were not adjacent
        "singular",  # 1 if a constraint was singular and the switch fell back
        "unloaded",  # 1 if the applied u needs D(u) ≤ 0 (the foot would pull)
        "nonfinite",  # 1 if an input was NaN/inf (u held at its last value)
        "infeasible",  # 1 if the QP's foot-load bound made it infeasible
    ],
)
_diagnostics_of = attrgetter(*Diagnostics.get_fields())


@dataclass
class Decision:
    """One control step's choice; the fields after ``active_edges`` are the
    Diagnostics, by the same names."""

    u: np.ndarray
    mode: int
    active_edges: tuple[int, int]  # edges whose constraint is imposed, −1 = none
    zmp_x: float
    zmp_y: float
    max_h: float
    nominal_zmp_x: float
    nominal_zmp_y: float
    nominal_max_h: float
    corner_vertex: int = -1
    nonadjacent: bool = False
    singular: bool = False
    unloaded: bool = False
    nonfinite: bool = False
    infeasible: bool = False

    @property
    def p_WZmp(self) -> np.ndarray:  # ZMP of u (nan when the foot is unloaded)
        return np.array([self.zmp_x, self.zmp_y])

    def diagnostics(self) -> tuple:
        """The values of Diagnostics' fields, in its order."""
        return _diagnostics_of(self)


def zmp_distances(zmp_map: ZmpAffineMap, sole, u) -> tuple[np.ndarray, np.ndarray]:
    """(p_WZmp, h) for command u; h = +inf on every edge if D(u) ≤ 0."""
    ND = zmp_map.ND_u @ u + zmp_map.ND_0  # (N_x, N_y, D)
    D = ND[2]
    if not D > 0.0:
        return np.full(2, np.nan), np.full(sole.num_edges, np.inf)
    p = ND[:2] / D
    return p, p @ sole.normals.T - sole.offsets


@dataclass(slots=True)
class SwitchConfig:
    """What decide() needs besides the state (the scenario's controller keys).
    In the InvarianceSwitch, mode and solution are fixed when it is built and
    the rest is a numeric parameter of its context (set_config())."""

    mode: str  # the filter: one of FILTERS
    solution: str  # one of corrective.SOLUTIONS
    weights: np.ndarray  # diagonal of W
    tolerance_m: float  # "inside" means max h ≤ tolerance_m
    margin_m: float = 0.0  # distance kept inside every edge, m
    min_normal_force_N: float = 1.0  # the QP's lower bound on D(u), N
    capture_rate: float = 0.0  # capture: the barrier's rate γ, 1/s (0: ω at the state)
    # capture: the share κ of the angular momentum the barrier's ξ_κ gives back
    capture_momentum_share: float = CAPTURE_MOMENTUM_SHARE


def _make(u, mode, edges, p, h, p_nom, max_h_nom, **flags) -> Decision:
    max_h = float(h.max())
    return Decision(
        u=np.asarray(u, dtype=float),
        mode=mode,
        active_edges=edges,
        zmp_x=p[0],
        zmp_y=p[1],
        max_h=max_h,
        nominal_zmp_x=p_nom[0],
        nominal_zmp_y=p_nom[1],
        nominal_max_h=max_h_nom,
        unloaded=not math.isfinite(max_h),
        **flags,
    )


def decide(
    *, zmp_map: ZmpAffineMap, sole, u_nom, u_cur, config: SwitchConfig, torque=None,
    held_sole=None, wrench=None, capture=None,
) -> Decision:  # fmt: skip
    """One step of Algorithm 1/2, the QP filter, or pass-through, as a pure
    function of the map at the current state, u_nom and the held u_cur.
    ``torque``: (M, n, τ_max) at the state, for the QP's torque rows;
    ``wrench``: the QP's contact-wrench rows (A, b) on the ground;
    ``capture`` (capture mode): a dict of qp.capture_constraints' mass,
    p_WCcm, v_WCcm, W_u, w_0 and gravity at the state.
    ``held_sole``: Algorithms 1 and 2's polygon, the sole inset by the
    margin (sole.inset(config.margin_m)); the ZMPs and h reported are the
    sole's."""
    if config.mode in ("basic", "invariance") and config.margin_m > 0:
        held = held_sole if held_sole is not None else sole.inset(config.margin_m)
        d = decide(
            zmp_map=zmp_map, sole=held, u_nom=u_nom, u_cur=u_cur,
            config=dataclasses.replace(config, margin_m=0.0),
        )  # fmt: skip
        _, h = zmp_distances(zmp_map, sole, d.u)
        _, h_nom = zmp_distances(zmp_map, sole, u_nom)
        d.max_h, d.nominal_max_h = float(h.max()), float(h_nom.max())
        return d
    p_nom, h_nom = zmp_distances(zmp_map, sole, u_nom)
    max_h_nom = float(h_nom.max())
    if config.mode == "nominal" or (
        config.mode not in QP_FILTERS and max_h_nom <= config.tolerance_m
    ):
        # The common case, kept short: it runs at every control step.
        return _make(u_nom, MODE_NOMINAL, (-1, -1), p_nom, h_nom, p_nom, max_h_nom)
    if config.mode in QP_FILTERS:
        soft = None
        if config.mode == "capture":
            if capture is None:
                raise ValueError("decide: the capture mode needs the CoM state (capture=)")
            soft = capture_constraints(
                **capture, sole=sole, margin_m=config.margin_m, rate=config.capture_rate,
                momentum_share=config.capture_momentum_share,
            )  # fmt: skip
        return _qp_decision(zmp_map, sole, u_nom, config, p_nom, max_h_nom, torque, wrench, soft)
    return _CorrectiveCandidates(zmp_map, sole, u_nom, config, p_nom, h_nom).choose(u_cur)


def _qp_decision(
    zmp_map, sole, u_nom, config, p_nom, max_h_nom, torque, wrench, soft=None
) -> Decision:  # fmt: skip
    u, edges, feasible = qp_filter(
        zmp_map,
        sole,
        u_nom=u_nom,
        weights=config.weights,
        margin_m=config.margin_m,
        min_normal_force_N=config.min_normal_force_N,
        torque=torque,
        wrench=wrench,
        soft=soft,
    )
    p, h = zmp_distances(zmp_map, sole, u)
    mode = (MODE_NOMINAL, MODE_LINE, MODE_POINT)[min(len(edges), 2)]
    if config.mode == "capture" and mode == MODE_NOMINAL and not np.array_equal(u, u_nom):
        # Corrective exactly when u ≠ u_nom: a barrier (or torque, wrench,
        # load) row active without a ZMP edge is reported as a line step
        # with no active edge.
        mode = MODE_LINE
    padded = (*edges, -1, -1)[:2]
    return _make(u, mode, padded, p, h, p_nom, max_h_nom, infeasible=not feasible)


class _CorrectiveCandidates:
    """Algorithms 1 and 2's candidates as rank-1 (line) and rank-2 (corner)
    updates of the stacked edge distances (docs/method.md §5).

    Edge i's line constraint A u = b is the row L_i = c_i·(N_u; D_u),
    c_i = (n_i, −d_i); with E = (L; D_u) and e(u) = E u + (c·(N_0; D_0); D_0)
    = D(u)·(h_1, …, h_k, 1), the solution option's minimiser of
    ‖W⁻¹(u − u0)‖ on edge i is u_i = u0 − (e0_i / Q_ii) W² L_iᵀ, with
    e(u_i) = e0 − (e0_i / Q_ii) Q_:i, Q = E W² Lᵀ, e0 = e(u0): testing a
    candidate needs no new product with the map. The corner is the two edges
    through the held vertex.
    """

    def __init__(self, zmp_map, sole, u_nom, config, p_nom, h_nom):
        self._zmp_map, self._sole, self._config = zmp_map, sole, config
        self._u_nom, self._p_nom, self._h_nom = u_nom, p_nom, h_nom
        self._max_h_nom = float(h_nom.max())
        self._k = k = sole.num_edges
        self._E = E = sole.edge_rows @ zmp_map.ND_u
        self._e_free = sole.edge_rows @ zmp_map.ND_0
        if config.solution == "least_norm":
            self._u0, s2 = np.zeros_like(u_nom), np.ones_like(u_nom)
        elif config.solution == "least_deviation":
            self._u0, s2 = u_nom, np.ones_like(u_nom)
        else:  # weighted
            self._u0, s2 = u_nom, np.square(config.weights)
        self._W2L = E[:k] * s2
        self._Q = E @ self._W2L.T
        self._e0 = E @ self._u0 + self._e_free

    def _distances(self, e):
        k = self._k
        return e[:k] / e[k] if e[k] > 0.0 else np.full(k, np.inf)

    def _max_distance(self, e) -> float:
        k = self._k
        return float(e[:k].max() / e[k]) if e[k] > 0.0 else math.inf

    def _line(self, i):
        c = -self._e0[i] / line_gram(self._Q[i, i])
        return self._u0 + c * self._W2L[i], self._e0 + c * self._Q[:, i]

    def _decision(self, u, mode, edges, **flags) -> Decision:
        # The chosen u's ZMP and distances afresh (not from the updates).
        p, h = zmp_distances(self._zmp_map, self._sole, u)
        return _make(u, mode, edges, p, h, self._p_nom, self._max_h_nom, **flags)

    def choose(self, u_cur) -> Decision:
        tolerance = self._config.tolerance_m
        I1 = int(np.argmax(self._distances(self._E @ u_cur + self._e_free)))
        try:
            u1, e1 = self._line(I1)
        except SingularConstraint:
            p_nom = self._p_nom
            return _make(
                self._u_nom, MODE_NOMINAL, (-1, -1), p_nom, self._h_nom, p_nom,
                self._max_h_nom, singular=True,
            )  # fmt: skip
        max_h1 = self._max_distance(e1)
        if self._config.mode == "basic" or max_h1 <= tolerance or not math.isfinite(max_h1):
            # (Non-finite h: u1 would unload the foot; flagged, the run ends.)
            return self._decision(u1, MODE_LINE, (I1, -1))
        # The largest violation among the other edges (h1[I1] = 0 up to rounding).
        h1 = self._distances(e1)
        h1[I1] = -np.inf
        I2 = int(np.argmax(h1))
        try:
            u2, e2 = self._line(I2)
        except SingularConstraint:
            return self._decision(u1, MODE_LINE, (I1, -1), singular=True)
        if self._max_distance(e2) <= tolerance:
            return self._decision(u2, MODE_LINE, (I2, -1))
        return self._corner(I1, I2, (u1, e1), (u2, e2))

    def _corner(self, I1, I2, line1, line2) -> Decision:
        vertex, adjacent = self._sole.corner(I1, I2)
        a, b = self._sole.vertex_edges(vertex)
        Q, e0 = self._Q, self._e0
        try:
            y_a, y_b = point_gram_solve(Q[a, a], Q[a, b], Q[b, b], -e0[a], -e0[b])
        except SingularConstraint:
            # Keep the better of the two line solutions.
            (u1, e1), (u2, e2) = line1, line2
            if self._max_distance(e1) <= self._max_distance(e2):
                return self._decision(u1, MODE_LINE, (I1, -1), singular=True)
            return self._decision(u2, MODE_LINE, (I2, -1), singular=True)
        u3 = self._u0 + y_a * self._W2L[a] + y_b * self._W2L[b]
        return self._decision(
            u3, MODE_POINT, (a, b), corner_vertex=vertex, nonadjacent=not adjacent
        )


class InvarianceSwitch(LeafSystem):
    """Chooses the applied auxiliary input u once per control period (ZOH).

    .. pydrake_system::

        name: InvarianceSwitch
        input_ports:
        - u_nom
        - zmp_affine_map
        - torque_map (optional)
        - contact_wrench_map (optional)
        - com_state (optional)
        output_ports:
        - u
        - mode
        - active_edges
        - diagnostics

    With a continuous plant every output is discrete state written by the
    periodic update (the only Python code the switch runs), so between
    updates the plant sees a held u, and outputs sampled at t_k (by a
    logger) show the decision taken at t_{k−1}: Drake publishes before it
    runs the discrete updates due at the same time. With a discrete plant
    (``discrete_plant``) the outputs are the decision of t_k itself,
    computed once per step from the inputs; the update stores it.
    ``diagnostics`` holds the Diagnostics fields.

    Args:
        sole: the SolePolygon.
        nv: number of generalised velocities (the size of u).
        config: a SwitchConfig (its mode and solution fixed, the rest the
            default of the parameter).
        period_s: control period (s).
        tau_max: the torque limits (nv, N·m) for the QP's torque rows: an
            input port ``torque_map`` (M then n, the estimator's) is declared.
        contact: on the ground, for the QP's contact-wrench rows: a dict of
            contact_wrench_constraints' friction, p_WFo, centre and
            yaw_radius_m; an input port ``contact_wrench_map`` (W_u row by
            row, then w_0, the estimator's) is declared.
        gravity: g_W (m/s²), for the capture mode, which declares the input
            ports ``com_state`` (m, p_WCcm, v_WCcm: the estimator's) and
            ``contact_wrench_map`` (for c̈(u), on the weld too).
        discrete_plant: for a plant that steps at t_k itself (reading its
            inputs as the context is before the updates due at t_k): the
            outputs are then the decision of t_k, computed from the inputs
            (cached, once per step), and the update at t_k stores it as the
            memory of the next decision. A sample at t_k shows the decision
            applied from t_k.
    """

    def __init__(
        self, *, sole, nv, config: SwitchConfig, period_s, tau_max=None, discrete_plant=False,
        contact=None, gravity=None,
    ):  # fmt: skip
        super().__init__()
        capture = config.mode == "capture"
        if capture and gravity is None:
            raise ValueError("InvarianceSwitch: the capture mode needs gravity")
        self._sole = sole
        self._nv = nv
        self._period_s = period_s
        self._mode, self._solution = config.mode, config.solution
        self._parameters = self.DeclareNumericParameter(BasicVector(self._parameter_vector(config)))
        # Algorithms 1 and 2's polygon: the sole inset by the margin, made
        # when the margin is set (set_config), not at every step.
        self._held_sole = self.DeclareAbstractParameter(
            Value[object](sole.inset(config.margin_m) if config.margin_m > 0 else sole)
        )
        self._u_nom_port = self.DeclareVectorInputPort("u_nom", nv)
        # The map as ZmpAffineMap.to_vector() lays it out.
        self._map_port = self.DeclareVectorInputPort("zmp_affine_map", 3 * (nv + 1))
        self._tau_max = None if tau_max is None else np.asarray(tau_max, dtype=float)
        self._torque_port = (
            self.DeclareVectorInputPort("torque_map", nv * nv + nv) if tau_max is not None else None
        )
        self._contact = contact
        self._wrench_port = (
            self.DeclareVectorInputPort("contact_wrench_map", 6 * nv + 6)
            if contact is not None or capture
            else None
        )
        self._gravity = None if gravity is None else np.asarray(gravity, dtype=float)
        self._com_port = (
            self.DeclareVectorInputPort("com_state", COM_STATE_SIZE) if capture else None
        )
        # u_cur starts at zero ("hold still"); the first update is at t = 0,
        # before the plant integrates at all.
        self._u_state = self.DeclareDiscreteState(nv)
        self._mode_state = self.DeclareDiscreteState(1)
        self._edges_state = self.DeclareDiscreteState(np.array([-1.0, -1.0]))
        initial = Diagnostics(np.zeros(len(Diagnostics.get_fields())))
        initial.corner_vertex = -1
        self._diagnostics_state = self.DeclareDiscreteState(initial[:])
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._Update)
        self._decision_port = None
        if not discrete_plant:
            self._u_port = self.DeclareStateOutputPort("u", self._u_state)
            self._mode_port = self.DeclareStateOutputPort("mode", self._mode_state)
            self._edges_port = self.DeclareStateOutputPort("active_edges", self._edges_state)
            self._diagnostics_port = self.DeclareStateOutputPort(
                "diagnostics", self._diagnostics_state
            )
            return
        # (u, mode, edges, diagnostics) of t_k, then one port per part.
        sizes = [nv, 1, 2, len(Diagnostics.get_fields())]
        self._decision_port = self.DeclareVectorOutputPort(
            "decision", int(np.sum(sizes)), self._CalcDecision
        )
        bounds = np.cumsum([0, *sizes])
        ports = []
        names = ("u", "mode", "active_edges", "diagnostics")
        for name, lo, hi in zip(names, bounds[:-1], bounds[1:], strict=True):
            ports.append(
                self.DeclareVectorOutputPort(
                    name,
                    int(hi - lo),
                    lambda context, out, lo=lo, hi=hi: out.SetFromVector(
                        self._decision_port.Eval(context)[lo:hi]
                    ),
                )
            )
        self._u_port, self._mode_port, self._edges_port, self._diagnostics_port = ports

    @staticmethod
    def _parameter_vector(config: SwitchConfig) -> np.ndarray:
        return np.concatenate(
            [
                config.weights,
                [
                    config.tolerance_m,
                    config.margin_m,
                    config.min_normal_force_N,
                    config.capture_rate,
                ],
            ]
        )

    def set_config(self, context, config: SwitchConfig) -> None:
        """Writes config's weights, tolerance, margin and load bound into this
        system's context; its mode and solution must be the built ones."""
        if (config.mode, config.solution) != (self._mode, self._solution):
            raise ValueError("set_config: mode and solution are fixed when the switch is built")
        context.get_mutable_numeric_parameter(self._parameters).SetFromVector(
            self._parameter_vector(config)
        )
        held = self._sole.inset(config.margin_m) if config.margin_m > 0 else self._sole
        context.get_mutable_abstract_parameter(self._held_sole).set_value(held)

    def _config(self, context) -> SwitchConfig:
        p = context.get_numeric_parameter(self._parameters).get_value()
        nv = self._nv
        return SwitchConfig(
            self._mode, self._solution, p[:nv], p[nv], p[nv + 1], p[nv + 2], p[nv + 3]
        )

    @property
    def diagnostics_state_index(self):
        return self._diagnostics_state

    @property
    def mode_state_index(self):
        return self._mode_state

    def _decide(self, context) -> Decision | None:
        """The decision at this context (None if an input is not finite)."""
        u_cur = self._u_state_value(context)  # the held u
        u_nom = self._u_nom_port.Eval(context)
        zmp_map = ZmpAffineMap.from_vector(self._map_port.Eval(context), self._nv)
        if not (math.isfinite(u_nom.sum()) and zmp_map.is_finite()):
            return None
        config = self._config(context)
        torque = None
        if self._torque_port is not None:
            nv = self._nv
            vector = self._torque_port.Eval(context)
            torque = (vector[: nv * nv].reshape(nv, nv), vector[nv * nv :], self._tau_max)
        wrench = capture = None
        if self._wrench_port is not None:
            vector, nv = self._wrench_port.Eval(context), self._nv
            W_u, w_0 = vector[: 6 * nv].reshape(6, nv), vector[6 * nv :]
            if self._contact is not None:
                wrench = contact_wrench_constraints(W_u, w_0, **self._contact)
            if self._com_port is not None:
                com = self._com_port.Eval(context)
                if not math.isfinite(com.sum() + w_0.sum()):
                    return None
                capture = dict(
                    mass=com[0], p_WCcm=com[1:4], v_WCcm=com[4:7], L_WCcm=com[7:10],
                    p_WFo=com[10:13], W_u=W_u, w_0=w_0, gravity=self._gravity,
                )  # fmt: skip
        return decide(
            zmp_map=zmp_map, sole=self._sole, u_nom=u_nom, u_cur=u_cur, config=config,
            torque=torque, held_sole=context.get_abstract_parameter(self._held_sole).get_value(),
            wrench=wrench, capture=capture,
        )  # fmt: skip

    def _u_state_value(self, context):
        return context.get_discrete_state(self._u_state).get_value()

    def _CalcDecision(self, context, output):
        vector = output.get_mutable_value()
        nv = self._nv
        t = context.get_time() / self._period_s
        if abs(t - round(t)) > 1e-6:
            # Between control instants (a plant step shorter than the
            # period): the decision of the last instant, held.
            vector[:nv] = self._u_state_value(context)
            vector[nv] = context.get_discrete_state(self._mode_state).GetAtIndex(0)
            vector[nv + 1 : nv + 3] = context.get_discrete_state(self._edges_state).get_value()
            vector[nv + 3 :] = context.get_discrete_state(self._diagnostics_state).get_value()
            return
        d = self._decide(context)
        if d is None:
            # u held at its last value, flagged.
            vector[:nv] = self._u_state_value(context)
            vector[nv] = context.get_discrete_state(self._mode_state).GetAtIndex(0)
            vector[nv + 1 : nv + 3] = -1.0
            view = Diagnostics(vector[nv + 3 :])
            vector[nv + 3 :] = 0.0
            view.corner_vertex = -1
            view.nonfinite = 1
            return
        vector[:nv] = d.u
        vector[nv] = d.mode
        vector[nv + 1 : nv + 3] = d.active_edges
        vector[nv + 3 :] = d.diagnostics()

    def _Update(self, context, discrete_state):
        # (The update buffers are written through numpy views.)
        diagnostics = discrete_state.get_mutable_value(self._diagnostics_state)
        if self._decision_port is not None:
            # The decision of t_k, as the plant stepping at t_k read it.
            vector, nv = self._decision_port.Eval(context), self._nv
            discrete_state.set_value(self._u_state, vector[:nv])
            discrete_state.set_value(self._mode_state, vector[nv : nv + 1])
            discrete_state.set_value(self._edges_state, vector[nv + 1 : nv + 3])
            diagnostics[:] = vector[nv + 3 :]
            return
        d = self._decide(context)
        if d is None:
            view = Diagnostics(diagnostics)
            diagnostics[:] = 0.0
            view.corner_vertex = -1
            view.nonfinite = 1
            return
        discrete_state.set_value(self._u_state, d.u)
        discrete_state.set_value(self._mode_state, (d.mode,))
        discrete_state.set_value(self._edges_state, d.active_edges)
        diagnostics[:] = d.diagnostics()
