"""Outer certificates: a start state that no admissible history brings to
rest (docs/method.md §13, "Certified out"). Re-verified by limit/verify.py,
which shares no code with this module.

The argument, for one supporting line of the sole (a line with the whole
sole on one side: an edge, or a line touching one vertex) with outward
unit normal n and offset d, a = ẑ × n along it:

- K = a · Σ m_i (c_i − e) × ċ_i, the moving masses' angular momentum about
  the line (e on it), tipping outward when positive. The foot is welded and
  still. The ground pushes up (D ≥ 0) at the ZMP p, on the sole, so
  n·p ≤ d, and the moment balance about the line gives

      K̇ = W h(c̄) + D (d − n·p) ≥ W h(c̄),

  W the weight, h(c̄) = n·c̄ − d the total CoM's signed distance beyond the
  line. Exact for any motion of the model (no reduced model).
- A point mass m on a sphere of radius L about a fixed pivot (the 2-DOF
  pendulum), at distance ρ from the line and angle φ from the vertical
  about it: α = ρ sin φ beyond the line, z = ρ cos φ high; K = m ρ² φ̇. Then
  d(½K²)/dφ = m ρ² K̇ ≥ −b(φ, ρ), b = −g m ρ² (m ρ sin φ + m₀ α₀) the most
  braking the sole allows at that place (m₀, α₀: the foot's mass and its
  CoM's distance beyond the line, negative).
- The other joint moves the mass off the plane perpendicular to the line
  and changes ρ at a given φ (the variable-height effect). The certificate
  bounds ρ over a range [ρ_lo, ρ_hi](φ): ρ_hi is the sphere's farthest point
  from the line at φ (the plane through the pivot), ρ_lo comes from how far
  the mass can be along the line (|β − β_A| ≤ B) and from the fall rule
  (the mass above the pivot's height). β̄(φ) = max b over the range, bounded
  on cells of φ by interval arithmetic.
- Where β̄ < 0 on every cell beyond a hill φ_T (the mass so far out that no
  place in the range brakes), φ > φ_T with K ≥ 0 is a trap: K grows, φ
  grows, the rest posture (below φ_T) is never reached.
- Out (``energy``): φ₀ ≤ φ_T, K₀ > 0 and ½K₀² > U + ½K_tol², U = ∫ β̄⁺ from
  φ₀ to φ_T (an upper bound on the braking work): K cannot fall to zero
  before φ_T, nor be at rest at the horizon (|K| ≤ K_tol there).
- Out (``beyond``): φ₀ > φ_T and K₀ ≥ 0 (the trap), or K₀ < 0 and
  ½K₀² < R = ∫ |β̄| from φ_T to φ₀ (not enough momentum to come back over
  the hill).
- The region. B for one line comes from every other line's hill: a
  recoverable history from a start inside a hill never passes it (the trap),
  so the mass stays where every such line's φ ≤ φ_T. That region bounds B,
  which shrinks the ρ ranges and the hills: iterated from the sphere and the
  fall rule alone (each step sound given the one before), lines whose hill
  the start is beyond left out.

That braking bound is only for a model whose moving mass is one point
mass on a sphere (``sphere_model``). Any other welded model of revolute
joints (the 7-DOF, G1) gets the momentum budget below (MomentumBound):
the same inequality K̇ ≥ W h(c̄) integrated over the horizon, with the
CoM's reach inside the line bounded by the links' chain lengths. Sound,
and hundreds of times above the kernel (docs/method.md §13 says what a
tight bound is missing).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass

import numpy as np

# Cells of φ for the braking bound, rad.
CELL_RAD = math.radians(0.05)
# Supporting lines: a normal every this many degrees, plus every edge's.
LINE_STEP_DEG = 1.0
# Region iterations (each sound given the last); stops earlier once stable.
ITERATIONS = 10
# Float slack in the region's polygon, m.
SLACK = 1e-9
# A certificate needs this relative margin (the verifier's bounds are its
# own, a little looser).
MIN_MARGIN = 1e-3


@dataclass(frozen=True)
class SphereModel:
    """The simulated model, as the certificate uses it: a point mass on a
    sphere about a fixed pivot, a welded foot, vertical gravity, the sole."""

    body: str
    mass_kg: float
    pivot: tuple  # (x, y, z), m
    radius_m: float
    foot_mass_kg: float
    foot_com_xy: tuple
    g: float
    floor_z: float  # the lowest the fall rule lets the mass be, m
    vertices: tuple  # the sole, ((x, y), ...), m
    joints: int  # how many joints move the mass (each moves it at most L·|Δq|)
    q_mean: tuple  # the rest posture, rad
    rest_q_rad: float
    rest_v_rad_s: float

    def to_data(self) -> dict:
        return json.loads(json.dumps(asdict(self)))


def _welded_robot(scenario):
    """(the scenario's robot built alone, None), or (None, why an outer
    argument about the welded foot under vertical gravity does not apply)."""
    from pydrake.systems.framework import DiagramBuilder

    from drake_ivc.robots.builder import add_robot

    if scenario.robot.contact != "welded":
        return None, "the kernel is defined for the welded foot"
    gravity = np.asarray(scenario.gravity, float)
    if abs(gravity[0]) > 0 or abs(gravity[1]) > 0 or gravity[2] >= 0:
        return None, "gravity is not vertical"
    return add_robot(DiagramBuilder(), robot=scenario.robot, gravity=scenario.gravity), None


def sphere_model(scenario) -> tuple[SphereModel | None, str]:
    """The model's SphereModel, or None and why it does not apply."""
    from pydrake.multibody.tree import BodyIndex

    from drake_ivc.robots.upright import rigid_foot
    from drake_ivc.scenario import bind

    robot, why = _welded_robot(scenario)
    if robot is None:
        return None, why
    if scenario.robot.fall_rule != "joint_beyond_90deg":
        return None, "the mass's lowest height needs the fall rule |q| <= 90 deg"
    plant = robot.plant
    context = plant.CreateDefaultContext()
    n = plant.num_velocities()
    if n != 2 or plant.num_positions() != 2:
        return None, f"{n} joints: the certificate is for a point mass moved by two joints"
    stance = plant.GetBodyByName(scenario.robot.stance_foot_body)
    foot = {b.index() for b, _ in rigid_foot(plant, stance)}
    moving, m0, x0 = [], 0.0, np.zeros(2)
    for i in range(1, plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        M = body.CalcSpatialInertiaInBodyFrame(context)
        if M.get_mass() <= 0.0:
            continue
        if body.index() in foot:
            X = body.EvalPoseInWorld(context)
            m0 += M.get_mass()
            x0 += M.get_mass() * (X @ M.get_com())[:2]
            continue
        inertia = M.Shift(M.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
        if np.max(np.abs(inertia)) > 1e-12:
            return None, f"body {body.name()!r} has a rotational inertia (not a point mass)"
        moving.append(body)
    if len(moving) != 1:
        return None, f"{len(moving)} moving bodies with mass: the certificate needs one"
    body = moving[0]
    mass = body.CalcSpatialInertiaInBodyFrame(context).get_mass()
    x0 = x0 / m0 if m0 > 0 else np.zeros(2)

    def mass_at(q):
        plant.SetPositions(context, q)
        M = body.CalcSpatialInertiaInBodyFrame(context)
        return body.EvalPoseInWorld(context) @ M.get_com()

    joints = [
        plant.get_joint(j) for j in plant.GetJointIndices() if plant.get_joint(j).num_velocities()
    ]
    plant.SetPositions(context, np.zeros(2))
    pivots = [j.frame_on_child().CalcPoseInWorld(context).translation() for j in joints]
    pivot = pivots[0]
    if any(np.linalg.norm(p - pivot) > 1e-12 for p in pivots):
        return None, "the joints do not meet at one point"
    L = float(np.linalg.norm(mass_at(np.zeros(2)) - pivot))
    rng = np.random.default_rng(0)
    for q in rng.uniform(-math.pi / 2, math.pi / 2, size=(64, 2)):
        # The mass at the pivot plus L R_x(q1) R_y(q2) ẑ (OuterBound.mass_state):
        # on the sphere, and |q| <= 90 deg keeps it above the pivot
        # (z − z_A = L cos q1 cos q2).
        s1, c1, s2, c2 = math.sin(q[0]), math.cos(q[0]), math.sin(q[1]), math.cos(q[1])
        expected = pivot + L * np.array([s2, -s1 * c2, c1 * c2])
        if np.max(np.abs(mass_at(q) - expected)) > 1e-9:
            return None, "the mass is not at L R_x(q1) R_y(q2) z above one pivot"
    joint_vectors = bind(scenario, plant)
    lim = scenario.limit
    model = SphereModel(
        body=body.name(), mass_kg=float(mass), pivot=tuple(float(a) for a in pivot),
        radius_m=L, foot_mass_kg=float(m0), foot_com_xy=tuple(float(a) for a in x0),
        g=float(-scenario.gravity[2]), floor_z=float(pivot[2]),
        vertices=tuple(tuple(float(a) for a in v) for v in robot.sole.vertices), joints=n,
        q_mean=tuple(float(a) for a in joint_vectors.offset),
        rest_q_rad=math.radians(lim.rest_tolerance_deg),
        rest_v_rad_s=math.radians(lim.rest_tolerance_deg_s),
    )  # fmt: skip
    return model, ""


def support_lines(vertices, step_deg: float = LINE_STEP_DEG) -> np.ndarray:
    """Rows (n_x, n_y, d): a normal every step_deg and every edge's, d the
    sole's support n·v max over its vertices."""
    v = np.asarray(vertices, float)
    angles = list(np.radians(np.arange(0.0, 360.0, step_deg)))
    edges = np.roll(v, -1, axis=0) - v
    angles += [math.atan2(-e[0], e[1]) for e in edges]  # outward for a CCW polygon
    normals = np.column_stack([np.cos(angles), np.sin(angles)])
    return np.column_stack([normals, np.max(normals @ v.T, axis=1)])


def _clip(polygon: np.ndarray, n, c) -> np.ndarray:
    """The convex polygon ∩ {x: n·x ≤ c} (Sutherland–Hodgman, one plane)."""
    if len(polygon) == 0:
        return polygon
    s = polygon @ n - c
    out = []
    k = len(polygon)
    for i in range(k):
        j = (i + 1) % k
        if s[i] <= 0:
            out.append(polygon[i])
        if (s[i] < 0 < s[j]) or (s[j] < 0 < s[i]):
            t = s[i] / (s[i] - s[j])
            out.append(polygon[i] + t * (polygon[j] - polygon[i]))
    return np.array(out) if out else np.zeros((0, 2))


class OuterBound:
    """Outer certificates for one SphereModel (see the module's docstring)."""

    def __init__(self, model: SphereModel):
        self.model = model
        self.lines = support_lines(model.vertices)
        n = self.lines[:, :2]
        d = self.lines[:, 2]
        A = np.asarray(model.pivot)
        self._n, self._d = n, d
        self._a = np.column_stack([-n[:, 1], n[:, 0]])  # ẑ × n
        self.alpha_A = n @ A[:2] - d  # the pivot beyond the line (negative)
        self.beta_A = self._a @ A[:2]
        self.alpha_0 = n @ np.asarray(model.foot_com_xy) - d  # the foot's CoM
        L, h = model.radius_m, A[2]
        self._c0 = self.alpha_A**2 + h**2
        # φ cells: wide enough for every line (z ≥ floor > 0 keeps |φ| < 90°).
        lim = math.atan2(float(np.max(np.abs(self.alpha_A))) + L, model.floor_z)
        count = int(math.ceil(2 * lim / CELL_RAD))
        self.edges = np.linspace(-lim, lim, count + 1)
        self._rest = self._rest_box()
        self._regions: dict = {}
        self._first = None
        self.records: dict = {}  # region_key -> region_record

    # The rest box: where φ may be, and how large |K| may be, at rest.
    def _rest_box(self):
        m = self.model
        c, _ = self.mass_state(np.asarray(m.q_mean), np.zeros(m.joints))
        alpha = self._n @ c[:2] - self._d
        rho = np.hypot(alpha, c[2])
        move = m.joints * m.radius_m * m.rest_q_rad  # the mass moves at most this
        phi_max = np.arctan2(alpha, c[2]) + move / np.maximum(rho - move, 1e-9)
        speed = m.joints * m.radius_m * m.rest_v_rad_s
        k_tol = m.mass_kg * (rho + move) * speed
        return phi_max, k_tol

    def mass_state(self, q, v):
        """(c, ċ) of the mass: the pivot plus L R_x(q1) R_y(q2) ẑ, as
        sphere_model checked against the plant."""
        m = self.model
        q1, q2 = q
        A = np.asarray(m.pivot)
        L = m.radius_m
        s1, c1, s2, c2 = math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2)
        c = A + L * np.array([s2, -s1 * c2, c1 * c2])
        dc_dq1 = L * np.array([0.0, -c1 * c2, -s1 * c2])
        dc_dq2 = L * np.array([c2, s1 * s2, -c1 * s2])
        return c, dc_dq1 * v[0] + dc_dq2 * v[1]

    def braking_bounds(self, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(β̄, empty) per line and φ cell: an upper bound on the braking b
        over the cell and the ρ range that |β − β_A| ≤ B allows; empty where
        no point of the sphere is in the cell."""
        m = self.model
        L, h, floor = m.radius_m, m.pivot[2], m.floor_z
        E = self.edges
        sa, sb = np.sin(E[:-1]), np.sin(E[1:])
        ca, cb = np.cos(E[:-1]), np.cos(E[1:])
        c_lo = np.minimum(ca, cb)
        c_hi = np.where((E[:-1] < 0) & (E[1:] > 0), 1.0, np.maximum(ca, cb))
        aA = self.alpha_A[:, None]
        P_lo = np.where(aA < 0, aA * sb, aA * sa) + h * c_lo
        P_hi = np.where(aA < 0, aA * sa, aA * sb) + h * c_hi
        c0 = self._c0[:, None]
        rho_hi = P_hi + np.sqrt(np.maximum(P_hi**2 + L * L - c0, 0.0))
        k_lo = (L * L - np.asarray(B, float) ** 2)[:, None] - c0
        rho_s = np.where(k_lo > 0, P_lo + np.sqrt(np.maximum(P_lo**2 + k_lo, 0.0)), 0.0)
        rho_lo = np.maximum(rho_s, floor / c_hi)
        empty = rho_lo > rho_hi
        s_lo = np.broadcast_to(sa, rho_lo.shape)
        mass, m0 = m.mass_kg, m.foot_mass_kg
        a0 = self.alpha_0[:, None]

        def f(rho):
            return m.g * mass * (-mass * s_lo * rho**3 - m0 * a0 * rho**2)

        best = np.maximum(f(rho_lo), f(rho_hi))
        with np.errstate(divide="ignore", invalid="ignore"):
            star = np.where(s_lo > 0, -2 * m0 * a0 / (3 * mass * s_lo), -1.0)
        inside = (star > rho_lo) & (star < rho_hi)
        best = np.where(inside, np.maximum(best, f(np.where(inside, star, 0.0))), best)
        return best, empty

    def hills(self, B: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(φ_T, β̄, empty) per line: φ_T one cell above the lower edge of the
        trailing run of cells where β̄ < 0 (or empty), a cell's margin for
        the verifier; the top edge where there is none."""
        best, empty = self.braking_bounds(B)
        negative = (best < 0) | empty
        # Index of the last cell that is not negative (−1 if none).
        rev = negative[:, ::-1]
        run = np.where(rev.all(axis=1), rev.shape[1], np.argmin(rev, axis=1))
        last = rev.shape[1] - 1 - run
        return self.edges[np.minimum(last + 2, len(self.edges) - 1)], best, empty

    def _polygon(self, hills, excluded) -> np.ndarray:
        """Where the mass's ground projection can be: every line not
        excluded, its φ ≤ its hill (α ≤ z tan φ_T, z between the floor and
        the sphere's top), inside the sphere's square."""
        m = self.model
        A = np.asarray(m.pivot)
        top = A[2] + m.radius_m
        L = m.radius_m
        poly = A[:2] + L * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
        for j in range(len(self.lines)):
            if j in excluded or not hills[j] < self.edges[-1]:
                continue
            t = math.tan(hills[j])
            reach = (top if t >= 0 else m.floor_z) * t
            poly = _clip(poly, self._n[j], self._d[j] + reach + SLACK)
        return poly

    def _extent(self, poly) -> np.ndarray:
        """B per line: how far along the line from the pivot the polygon
        reaches (at most L)."""
        L = self.model.radius_m
        if len(poly) == 0:
            return np.zeros(len(self.lines))
        along = np.abs(poly @ self._a.T - self.beta_A[None, :])
        return np.minimum(np.max(along, axis=0) + SLACK, L)

    def _step(self, B, hills) -> dict:
        """One region step's numbers: B, the hills (no higher than ``hills``),
        the braking bounds under B and their running integrals over φ."""
        hills_new, best, empty = self.hills(B)
        width = np.diff(self.edges)
        zero = np.zeros((len(self.lines), 1))
        pos = np.where(empty, 0.0, np.maximum(best, 0.0)) * width
        neg = np.where(empty, 0.0, np.maximum(-best, 0.0)) * width
        return {
            "B": B,
            "hills": np.minimum(hills, hills_new),
            "pos": pos,
            "C_pos": np.concatenate([zero, np.cumsum(pos, axis=1)], axis=1),
            "C_neg": np.concatenate([zero, np.cumsum(neg, axis=1)], axis=1),
        }

    def regions(self, phi0):
        """The region chain for a start with angles ``phi0`` per line, step by
        step (_step's numbers and the steps so far: lines excluded, hills),
        each step sound given the one before. Memoized by the excluded sets
        met."""
        if self._first is None:
            B = np.full(len(self.lines), self.model.radius_m)
            self._first = self._step(B, np.full(len(self.lines), np.inf))
        step = self._first
        excluded = frozenset(np.flatnonzero(phi0 > step["hills"]).tolist())
        steps = [{"excluded": excluded, "hills": step["hills"]}]
        yield {**step, "steps": list(steps)}
        for _ in range(ITERATIONS):
            key = tuple(s["excluded"] for s in steps)
            if key not in self._regions:
                polygon = self._polygon(step["hills"], excluded)
                B = np.minimum(step["B"], self._extent(polygon))
                self._regions[key] = self._step(B, step["hills"])
            new = self._regions[key]
            grown = excluded | frozenset(np.flatnonzero(phi0 > new["hills"]).tolist())
            steps.append({"excluded": grown, "hills": new["hills"]})
            stable = (
                grown == excluded
                and np.array_equal(new["hills"], step["hills"])
                and np.allclose(new["B"], step["B"], rtol=0.0, atol=1e-6)
            )
            step, excluded = new, grown
            yield {**step, "steps": list(steps)}
            if stable:
                return

    def state_angles(self, q, v):
        """(φ0, ρ0, K0) per line of the start (q, v)."""
        c, cdot = self.mass_state(q, v)
        alpha = self._n @ c[:2] - self._d
        alpha_dot = self._n @ cdot[:2]
        z, z_dot = c[2], cdot[2]
        K0 = self.model.mass_kg * (z * alpha_dot - alpha * z_dot)
        return np.arctan2(alpha, z), np.hypot(alpha, z), K0

    def certificate(self, q, v) -> dict | None:
        """The strongest outer certificate of the start (q, v) at the first
        region step that gives one, or None; its ``region`` names the
        chain's record in ``self.records`` (region_record)."""
        q, v = np.asarray(q, float), np.asarray(v, float)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            return None
        phi0, rho0, K0 = self.state_angles(q, v)
        for step, region in enumerate(self.regions(phi0)):
            found = self._certify(region, phi0, K0)
            if found is None:
                continue
            i, kind, bound, margin = found
            return {
                "kind": kind,
                "line": i,
                "n": [float(self._n[i, 0]), float(self._n[i, 1])],
                "d_m": float(self._d[i]),
                "phi0_rad": float(phi0[i]),
                "rho0_m": float(rho0[i]),
                "K0": float(K0[i]),
                "K_tol": float(self._rest[1][i]),
                "hill_rad": float(region["hills"][i]),
                "bound": float(bound),
                "margin": float(margin),
                "B_m": float(region["B"][i]),
                "q": [float(a) for a in q],
                "v": [float(a) for a in v],
                "region": self._record(region),
                "step": step,
            }
        return None

    def _record(self, region) -> str:
        key = region_key(region)
        if key not in self.records:
            self.records[key] = region_record(region)
        return key

    def _certify(self, region, phi0, K0):
        """(line, kind, bound, margin) of the strongest certificate under one
        region step, or None."""
        hills, pos = region["hills"], region["pos"]
        C_pos, C_neg = region["C_pos"], region["C_neg"]
        phi_rest, k_tol = self._rest
        E = self.edges
        width = np.diff(E)
        lines = len(self.lines)
        usable = hills > phi_rest  # the rest posture below the hill
        energy0 = 0.5 * K0**2
        margin = np.full(lines, -np.inf)
        kind = np.array([""] * lines, dtype=object)
        bound = np.full(lines, np.nan)
        k0 = np.clip(np.searchsorted(E, phi0, side="right") - 1, 0, len(width) - 1)
        kh = np.searchsorted(E, hills)  # hills are cell edges
        rows = np.arange(lines)
        # Energy: φ0 ≤ φ_T, K0 > 0, ½K0² > U + ½K_tol² (U from φ0's cell on).
        U = C_pos[rows, kh] - C_pos[rows, k0] - pos[rows, k0] * (phi0 - E[k0]) / width[k0]
        U = np.maximum(U, 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            e_margin = (energy0 - 0.5 * k_tol**2 - U) / energy0
        take = usable & (phi0 <= hills) & (K0 > 0) & (e_margin > MIN_MARGIN)
        margin[take], kind[take], bound[take] = e_margin[take], "energy", U[take]
        # Beyond the hill: moving out (the trap), or moving back too slowly
        # (R: the braking work from the hill to φ0's cell's start).
        beyond = usable & (phi0 > hills)
        out_moving = beyond & (K0 >= 0)
        margin[out_moving], kind[out_moving], bound[out_moving] = 1.0, "beyond", 0.0
        R = C_neg[rows, k0] - C_neg[rows, kh]
        with np.errstate(divide="ignore", invalid="ignore"):
            r_margin = (R - energy0) / R
        back = beyond & (K0 < 0) & (R > 0) & (r_margin > MIN_MARGIN)
        margin[back], kind[back], bound[back] = r_margin[back], "beyond", R[back]
        i = int(np.argmax(margin))
        if not margin[i] > MIN_MARGIN:
            return None
        return i, str(kind[i]), float(bound[i]), float(margin[i])


def region_record(region: dict) -> dict:
    """A region chain as plain data (for the verifier): per step the lines
    excluded and the hills (rad, per line)."""
    return {
        "steps": [
            {"excluded": sorted(s["excluded"]), "hills_rad": [float(h) for h in s["hills"]]}
            for s in region["steps"]
        ]
    }


def region_key(region: dict) -> str:
    """A short name of a region chain (the excluded sets met)."""
    return "|".join(",".join(str(j) for j in sorted(s["excluded"])) for s in region["steps"])


# The momentum budget (docs/method.md §13, "Certified out: any model") -------
#
# For any welded model: about a supporting line of the sole (on the ground,
# z = 0; outward normal n, offset d, a = ẑ × n along it) the robot's angular
# momentum K = a · H_e (e on the line; the ZMP model's copy: point masses or
# inertias, as zmp.method says) obeys K̇ = W h(c̄) + D (d − n·p) ≥ W h(c̄)
# with the ZMP p on the sole and D ≥ 0 (friction acts in the ground plane
# and has no moment about a line in it). At rest |K| ≤ K_tol. So a history
# that is at rest at some t* ≤ T has K0 − K_tol ≤ W ∫ (−h)⁺ dt ≤ W T d_max,
# d_max a bound on how far inside the line the CoM can be in any posture:
# each moving body's CoM lies within its chain length R_i of the first
# joint's origin A_i on the welded foot (the triangle inequality along the
# chain of revolute joints). Out when K0 > K_tol + W T d_max⁺.


@dataclass(frozen=True)
class MomentumModel:
    """The simulated model's numbers that the momentum budget uses."""

    zmp_method: str
    mass_kg: float  # the whole robot, the foot included
    g: float
    horizon_s: float
    vertices: tuple
    foot_mass_kg: float
    foot_com: tuple  # (x, y, z), m
    bodies: tuple  # per moving body with mass: (name, mass, A_i (x, y, z), R_i)
    # Per velocity j, the bodies it moves: (m_i, R_ij from joint j's origin to
    # the CoM, R_i, A_i, λ_i the largest principal inertia or 0 for point
    # masses), for the bound on |K| at rest (MomentumBound._budget).
    columns: tuple
    rest_v_rad_s: float

    def to_data(self) -> dict:
        return json.loads(json.dumps(asdict(self)))


def _chains(plant):
    """Per body: the path of joints from the world out to it, each as (joint,
    the frame on the side the path enters, the frame on the side it leaves),
    starting at the first joint with a velocity (before it, everything is
    welded to the world); raises ValueError for a moving joint the triangle
    inequality does not cover (only revolute joints: their two frames share
    an origin). The joints' parent and child need not point outwards (a
    model's tree re-rooted at the welded foot)."""
    from collections import deque

    edges = {}
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        if joint.num_velocities() > 0 and joint.type_name() != "revolute":
            raise ValueError(f"joint {joint.name()!r} is {joint.type_name()}, not revolute")
        P, C = joint.parent_body().index(), joint.child_body().index()
        edges.setdefault(P, []).append((joint, joint.frame_on_parent(), joint.frame_on_child(), C))
        edges.setdefault(C, []).append((joint, joint.frame_on_child(), joint.frame_on_parent(), P))
    world = plant.world_body().index()
    paths = {world: []}
    queue = deque([world])
    while queue:
        b = queue.popleft()
        for joint, enter, leave, other in edges.get(b, []):
            if other not in paths:
                paths[other] = [*paths[b], (joint, enter, leave)]
                queue.append(other)
    chains = {}
    for b, path in paths.items():
        moving = [k for k, (joint, _, _) in enumerate(path) if joint.num_velocities() > 0]
        chains[b] = path[moving[0] :] if moving else []
    return chains


def momentum_model(scenario) -> tuple[MomentumModel | None, str]:
    """The model's MomentumModel, or None and why the budget does not apply."""
    from pydrake.multibody.tree import BodyIndex

    robot, why = _welded_robot(scenario)
    if robot is None:
        return None, why
    plant = robot.plant
    context = plant.CreateDefaultContext()
    try:
        chains = _chains(plant)
    except ValueError as error:
        return None, str(error)
    world = plant.world_frame()
    foot_mass, foot_moment = 0.0, np.zeros(3)
    bodies, per_body = [], {}
    for i in range(1, plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        M = body.CalcSpatialInertiaInBodyFrame(context)
        mass = M.get_mass()
        if mass <= 0.0:
            continue
        c = plant.CalcPointsPositions(context, body.body_frame(), M.get_com(), world)[:, 0]
        chain = chains[body.index()]
        if not chain:  # welded to the foot: never moves
            foot_mass += mass
            foot_moment += mass * c
            continue
        # Points along the chain, each pair fixed on one body: joint origins
        # (a revolute joint's two frames share theirs), then the CoM.
        points = []
        for _, enter, leave in chain:
            points.append(enter.CalcPoseInWorld(context).translation())
            points.append(leave.CalcPoseInWorld(context).translation())
        points.append(c)
        steps = np.linalg.norm(np.diff(np.array(points), axis=0), axis=1)
        R = float(np.sum(steps))
        A = points[0]
        inertia = M.Shift(M.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
        # The point-mass ZMP's copy has no rotational inertia.
        point_mass = scenario.zmp.method == "point_mass"
        lam = 0.0 if point_mass else float(np.max(np.linalg.eigvalsh(inertia)))
        # From each joint of the chain to the CoM: R_ij (the joint's origin
        # is the chain's point 2k).
        for k, (joint, _, _) in enumerate(chain):
            if joint.num_velocities() == 0:
                continue
            R_ij = float(np.sum(steps[2 * k :]))
            per_body.setdefault(joint.velocity_start(), []).append(
                (float(mass), R_ij, R, tuple(float(a) for a in A), lam)
            )
        bodies.append((body.name(), float(mass), tuple(float(a) for a in A), R))
    n = plant.num_velocities()
    lim = scenario.limit
    model = MomentumModel(
        zmp_method=scenario.zmp.method,
        mass_kg=float(foot_mass + sum(b[1] for b in bodies)),
        g=float(-scenario.gravity[2]), horizon_s=float(lim.horizon_s),
        vertices=tuple(tuple(float(a) for a in v) for v in robot.sole.vertices),
        foot_mass_kg=float(foot_mass),
        foot_com=tuple(float(a) for a in foot_moment / max(foot_mass, 1e-300)),
        bodies=tuple(bodies), columns=tuple(tuple(per_body.get(j, ())) for j in range(n)),
        rest_v_rad_s=math.radians(lim.rest_tolerance_deg_s),
    )  # fmt: skip
    return model, ""


class MomentumBound:
    """Outer certificates by the momentum budget, for any welded model (the
    block comment above). ``certificate(q, v)`` as OuterBound's."""

    def __init__(self, model: MomentumModel, scenario):
        from pydrake.systems.framework import DiagramBuilder

        from drake_ivc.robots.builder import add_robot

        self.model = model
        self.lines = support_lines(model.vertices)
        self.records: dict = {}
        robot = add_robot(DiagramBuilder(), robot=scenario.robot, gravity=scenario.gravity)
        self._zmp = robot.zmp_model(model.zmp_method)
        n, d = self.lines[:, :2], self.lines[:, 2]
        self._n, self._d = n, d
        self._a = np.column_stack([-n[:, 1], n[:, 0], np.zeros(len(n))])  # ẑ × n
        self.d_max, self.k_tol = self._budget()
        W, T = model.mass_kg * model.g, model.horizon_s
        self.budget = self.k_tol + W * T * np.maximum(self.d_max, 0.0)

    def _budget(self):
        """(d_max, K_tol) per line."""
        m = self.model
        n, d = self._n, self._d
        inside = m.foot_mass_kg * (d - n @ np.asarray(m.foot_com)[:2])
        for _, mass, A, R in m.bodies:
            inside = inside + mass * (d - n @ np.asarray(A)[:2] + R)
        d_max = inside / m.mass_kg

        def far(A):  # |A − e|, e the point of the line nearest A (on z = 0)
            return np.hypot(n @ np.asarray(A)[:2] - d, A[2])

        # |a · ∂H_e/∂v_j| ≤ Σ over bodies outboard of j of m_i R_ij |c_i − e| + λ_i,
        # |c_i − e| ≤ R_i + |A_i − e| (ċ_i = u_j × (c_i − o_j) per unit v_j).
        k_tol = np.zeros(len(d))
        for column in m.columns:
            for mass, R_ij, R, A, lam in column:
                k_tol += mass * R_ij * (R + far(A)) + lam
        return d_max, m.rest_v_rad_s * k_tol

    def momenta(self, q, v) -> np.ndarray:
        """K0 per line: a · H_e of the ZMP model's copy at (q, v)."""
        x = np.concatenate([q, v])
        L_cm = self._zmp.calc_angular_momentum(x)
        mass, c, cdot = self._zmp.calc_com(x)
        e = np.column_stack([self._n * self._d[:, None], np.zeros(len(self._d))])
        H = L_cm[None, :] + np.cross(c[None, :] - e, mass * cdot[None, :])
        return np.sum(self._a * H, axis=1)

    def certificate(self, q, v) -> dict | None:
        q, v = np.asarray(q, float), np.asarray(v, float)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            return None
        K0 = self.momenta(q, v)
        with np.errstate(divide="ignore", invalid="ignore"):
            margin = np.where(K0 > 0, (K0 - self.budget) / K0, -np.inf)
        i = int(np.argmax(margin))
        if not margin[i] > MIN_MARGIN:
            return None
        m = self.model
        return {
            "kind": "momentum",
            "line": i,
            "n": [float(self._n[i, 0]), float(self._n[i, 1])],
            "d_m": float(self._d[i]),
            "K0": float(K0[i]),
            "K_tol": float(self.k_tol[i]),
            "weight_N": float(m.mass_kg * m.g),
            "horizon_s": m.horizon_s,
            "d_max_m": float(self.d_max[i]),
            "bound": float(self.budget[i]),
            "margin": float(margin[i]),
            "q": [float(a) for a in q],
            "v": [float(a) for a in v],
            "region": None,
            "step": 0,
        }
