"""Re-verification of outer certificates (docs/method.md §13, "Certified
out"), by code that shares none with limit/outer.py, which makes them:

- the model from the Drake plant on its own (the pivot fitted as the
  centre of the sphere through the mass's positions, the masses, the sole,
  the fall rule's floor checked at other random postures);
- the start's angle φ₀ and momentum K₀ about the line from the plant's
  kinematics (positions and the translational Jacobian), not a formula;
- the line checked to hold the whole sole on its side;
- the region's polygon from every pair of its constraint lines (not by
  clipping), its along-line reach B;
- the ρ range at a given φ from the sphere's equation solved for the height
  z (not for ρ), widened over a cell by a Lipschitz bound (not interval
  arithmetic), on cells of half the width starting at the hill or the
  start;
- every hill of every region step re-checked (β̄ < 0 on every cell above
  it), and the certificate's inequality decided with these numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

CELL_RAD = math.radians(0.025)
TOLERANCE = 1e-9  # for comparing the certificate's numbers with ours


@dataclass(frozen=True)
class PlantModel:
    mass: float
    pivot: np.ndarray
    L: float
    foot_mass: float
    foot_xy: np.ndarray
    g: float
    floor: float
    vertices: np.ndarray
    q_mean: np.ndarray
    tol_q: float
    tol_v: float
    plant: object
    context: object
    frame: object
    p_com: np.ndarray


def _welded_vertical(scenario, welded_message: str):
    """(robot, g_W): the scenario's robot built on its own, refused unless
    its foot is welded and gravity vertical (this module's own build, apart
    from limit/outer.py's: the verifier is independent code)."""
    from pydrake.systems.framework import DiagramBuilder

    from drake_ivc.robots.builder import add_robot

    if scenario.robot.contact != "welded":
        raise ValueError(welded_message)
    g_vec = np.asarray(scenario.gravity, float)
    if np.any(g_vec[:2] != 0.0) or not g_vec[2] < 0:
        raise ValueError("gravity is not vertical")
    return add_robot(DiagramBuilder(), robot=scenario.robot, gravity=scenario.gravity), g_vec


def plant_model(scenario) -> PlantModel:
    """The model's numbers, taken from its Drake plant (raises ValueError
    where the certificate's assumptions do not hold)."""
    from pydrake.multibody.tree import BodyIndex

    from drake_ivc.scenario import bind

    rule = "the certificate needs the welded foot and the |q| <= 90 deg rule"
    if scenario.robot.fall_rule != "joint_beyond_90deg":
        raise ValueError(rule)
    robot, g_vec = _welded_vertical(scenario, rule)
    plant = robot.plant
    context = plant.CreateDefaultContext()
    world = plant.world_frame()
    still = []  # bodies welded to the world (do not move with q)
    moving = []
    for i in range(1, plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        spatial = body.CalcSpatialInertiaInBodyFrame(context)
        if spatial.get_mass() == 0.0:
            continue
        affected = plant.GetBodiesKinematicallyAffectedBy(
            [plant.get_joint(j).index() for j in plant.GetJointIndices()
             if plant.get_joint(j).num_velocities() > 0]
        )  # fmt: skip
        (moving if body.index() in affected else still).append((body, spatial))
    if len(moving) != 1 or plant.num_velocities() != 2:
        raise ValueError("the certificate needs one moving point mass on two joints")
    body, spatial = moving[0]
    I_cm = spatial.Shift(spatial.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
    if np.any(I_cm != 0.0):
        raise ValueError("the moving body is not a point mass")
    foot_mass = sum(s.get_mass() for _, s in still)
    foot_xy = np.zeros(2)
    if foot_mass > 0:
        foot_xy = sum(
            s.get_mass()
            * plant.CalcPointsPositions(context, b.body_frame(), s.get_com(), world)[:2, 0]
            for b, s in still
        ) / foot_mass  # fmt: skip
    p_com = spatial.get_com()

    def position(q):
        plant.SetPositions(context, q)
        return plant.CalcPointsPositions(context, body.body_frame(), p_com, world)[:, 0]

    rng = np.random.default_rng(12345)
    samples = rng.uniform(-math.pi / 2, math.pi / 2, size=(40, 2))
    points = np.array([position(q) for q in samples])
    # The sphere's centre: 2 (p_i − p_0)·A = |p_i|² − |p_0|².
    A, *_ = np.linalg.lstsq(
        2 * (points[1:] - points[0]), np.sum(points[1:] ** 2 - points[0] ** 2, axis=1), rcond=None
    )
    radii = np.linalg.norm(points - A, axis=1)
    L = float(np.mean(radii))
    if np.max(np.abs(radii - L)) > 1e-9:
        raise ValueError("the mass does not move on a sphere")
    heights = points[:, 2] - A[2]
    expected = L * np.cos(samples[:, 0]) * np.cos(samples[:, 1])
    if np.max(np.abs(heights - expected)) > 1e-9:
        raise ValueError("|q| <= 90 deg does not keep the mass above its pivot")
    lim = scenario.limit
    return PlantModel(
        mass=spatial.get_mass(), pivot=A, L=L, foot_mass=foot_mass, foot_xy=foot_xy,
        g=float(-g_vec[2]), floor=float(A[2]), vertices=np.asarray(robot.sole.vertices, float),
        q_mean=np.asarray(bind(scenario, plant).offset, float),
        tol_q=math.radians(lim.rest_tolerance_deg), tol_v=math.radians(lim.rest_tolerance_deg_s),
        plant=plant, context=context, frame=body.body_frame(), p_com=p_com,
    )  # fmt: skip


def _mass_state(model: PlantModel, q, v):
    from pydrake.multibody.tree import JacobianWrtVariable

    plant, context, world = model.plant, model.context, model.plant.world_frame()
    plant.SetPositions(context, q)
    c = plant.CalcPointsPositions(context, model.frame, model.p_com, world)[:, 0]
    J = plant.CalcJacobianTranslationalVelocity(
        context, JacobianWrtVariable.kV, model.frame, model.p_com, world, world
    )
    return c, J @ np.asarray(v, float)


class _Line:
    """One supporting line and the numbers the braking bound needs."""

    def __init__(self, model: PlantModel, n, d):
        n = np.asarray(n, float)
        if abs(np.linalg.norm(n) - 1.0) > 1e-12:
            raise ValueError("a line's normal is not a unit vector")
        if np.any(model.vertices @ n > d + 1e-12):
            raise ValueError("a line does not hold the sole on its side")
        self.n, self.d = n, float(d)
        self.along = np.array([-n[1], n[0]])
        self.alpha_A = float(n @ model.pivot[:2] - d)
        self.beta_A = float(self.along @ model.pivot[:2])
        self.h = float(model.pivot[2])
        self.c0 = self.alpha_A**2 + self.h**2
        self.alpha_0 = float(n @ model.foot_xy - d)
        self.top = math.atan2(self.alpha_A + model.L, model.floor)

    def angles(self, model, c, cdot):
        """(φ, K) of the mass at position c, velocity ċ about this line."""
        alpha, z = float(self.n @ c[:2] - self.d), float(c[2])
        K = model.mass * (z * float(self.n @ cdot[:2]) - alpha * float(cdot[2]))
        return math.atan2(alpha, z), K


def _larger_root_height(line, L, t, delta2):
    """The larger root z of (z t − α_A)² + δ² + (z − h)² = L² (NaN: none)."""
    a2 = 1.0 + t * t
    a1 = -2.0 * (line.alpha_A * t + line.h)
    a0 = line.alpha_A**2 + line.h**2 + delta2 - L * L
    disc = a1 * a1 - 4 * a2 * a0
    with np.errstate(invalid="ignore"):
        return np.where(disc >= 0, (-a1 + np.sqrt(np.maximum(disc, 0.0))) / (2 * a2), np.nan)


def _cell_bounds(model: PlantModel, line, B, lo, hi):
    """(upper bound of the braking b on each cell [lo, hi], empty); ``line``
    a _Line or a _Lines (then B and the cells are per line, by row)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    mid = 0.5 * (lo + hi)
    t = np.tan(mid)
    sec = np.sqrt(1.0 + t * t)
    lip = 2.0 * np.sqrt(line.c0) * 0.5 * (hi - lo)
    B2 = np.asarray(B, float) ** 2
    rho_hi = _larger_root_height(line, model.L, t, 0.0) * sec + lip
    rho_low = np.where(
        line.c0 + B2 - model.L**2 < 0, _larger_root_height(line, model.L, t, B2) * sec - lip, 0.0
    )
    cos_max = np.where((lo <= 0) & (hi >= 0), 1.0, np.maximum(np.cos(lo), np.cos(hi)))
    rho_lo = np.maximum(np.nan_to_num(rho_low, nan=0.0), model.floor / cos_max)
    rho_hi = np.nan_to_num(rho_hi, nan=-1.0)
    empty = rho_lo > rho_hi
    s = np.sin(lo)
    m, m0, a0 = model.mass, model.foot_mass, line.alpha_0

    def b(rho):
        return -model.g * m * rho * rho * (m * rho * s + m0 * a0)

    best = np.maximum(b(rho_lo), b(rho_hi))
    with np.errstate(divide="ignore", invalid="ignore"):
        star = np.where(s > 0, -2.0 * m0 * a0 / (3.0 * m * s), np.nan)
    within = (star > rho_lo) & (star < rho_hi)
    best = np.where(within, np.maximum(best, b(np.where(within, star, 0.0))), best)
    return best, empty


class _Lines:
    """The lines' numbers as column arrays (for _cell_bounds by row)."""

    def __init__(self, lines):
        for name in ("alpha_A", "h", "c0", "alpha_0", "top"):
            setattr(self, name, np.array([getattr(ln, name) for ln in lines])[:, None])


def _hills_hold(model, lines: _Lines, B, hills) -> bool:
    """β̄ < 0 (or no point of the sphere) on every cell above every hill
    (a hill at or above its line's top claims nothing)."""
    hills = np.asarray(hills, float)[:, None]
    span = np.maximum(lines.top - hills, 0.0)
    count = int(math.ceil(float(np.max(span)) / CELL_RAD)) + 1
    k = np.arange(count)[None, :]
    lo = np.minimum(hills + CELL_RAD * k, lines.top)
    hi = np.minimum(hills + CELL_RAD * (k + 1), lines.top)
    best, empty = _cell_bounds(model, lines, np.asarray(B, float)[:, None], lo, hi)
    real = hi > lo
    return bool(np.all((best < 0) | empty | ~real))


def _cells(start, stop):
    count = max(1, int(math.ceil((stop - start) / CELL_RAD)))
    edges = np.minimum(start + CELL_RAD * np.arange(count + 1), stop)
    return edges[:-1], edges[1:]


def _reach(model, lines, hills, excluded):
    """B per line: the region's polygon (every pair of its constraint lines,
    the vertices that meet all constraints) and its reach along each line."""
    top = model.pivot[2] + model.L
    A, L = model.pivot[:2], model.L
    normals = [
        np.array([1.0, 0.0]),
        np.array([-1.0, 0.0]),
        np.array([0.0, 1.0]),
        np.array([0.0, -1.0]),
    ]
    offsets = [A[0] + L, -A[0] + L, A[1] + L, -A[1] + L]
    for j, (line, hill) in enumerate(zip(lines, hills, strict=True)):
        if j in excluded or not hill < line.top:
            continue
        t = math.tan(hill)
        normals.append(line.n)
        offsets.append(line.d + (top if t >= 0 else model.floor) * t)
    N, c = np.array(normals), np.array(offsets)
    i, j = np.triu_indices(len(N), 1)
    det = N[i, 0] * N[j, 1] - N[i, 1] * N[j, 0]
    ok = np.abs(det) > 1e-12
    i, j, det = i[ok], j[ok], det[ok]
    x = (c[i] * N[j, 1] - c[j] * N[i, 1]) / det
    y = (N[i, 0] * c[j] - N[j, 0] * c[i]) / det
    points = np.column_stack([x, y])
    feasible = np.concatenate([
        np.all(chunk @ N.T <= c[None, :] + 1e-9, axis=1)
        for chunk in np.array_split(points, max(1, len(points) // 4000))
    ])  # fmt: skip
    points = points[feasible]
    along = np.array([ln.along for ln in lines])
    beta_A = np.array([ln.beta_A for ln in lines])
    reach = np.max(np.abs(points @ along.T - beta_A[None, :]), axis=0) + 1e-9
    return np.minimum(reach, L)


class Verifier:
    """Re-verifies the outer certificates of one scenario."""

    def __init__(self, scenario, lines):
        self.model = plant_model(scenario)
        self.lines = [_Line(self.model, row[:2], row[2]) for row in lines]
        self._columns = _Lines(self.lines)
        self._steps: dict = {}

    def _rest(self, line: _Line):
        """(the largest φ at rest, the largest |K| at rest) about a line."""
        model = self.model
        c, cdot = _mass_state(model, model.q_mean, np.zeros(2))
        phi, _ = line.angles(model, c, cdot)
        rho = math.hypot(float(line.n @ c[:2] - line.d), float(c[2]))
        move = 2 * model.L * model.tol_q
        return phi + math.asin(min(1.0, move / rho)), model.mass * (
            rho + move
        ) * 2 * model.L * model.tol_v

    def _region(self, record, phi0, upto: int):
        """B after each step of the record up to ``upto``, each step's hills
        re-checked; raises ValueError where a claim fails."""
        steps = record["steps"]
        B = np.full(len(self.lines), self.model.L)
        Bs = []
        for k in range(upto + 1):
            key = (tuple(tuple(s["excluded"]) for s in steps[: k + 1]), k)
            if key not in self._steps:
                if k > 0:
                    prev = steps[k - 1]
                    B = np.minimum(B, _reach(self.model, self.lines, prev["hills_rad"],
                                             set(prev["excluded"])))  # fmt: skip
                if not _hills_hold(self.model, self._columns, B, steps[k]["hills_rad"]):
                    raise ValueError(f"a hill of region step {k} does not hold")
                self._steps[key] = B.copy()
            B = self._steps[key]
            Bs.append(B)
            # Every line whose hill the start is beyond must be left out.
            beyond = {j for j, hill in enumerate(steps[k]["hills_rad"]) if phi0[j] > hill}
            if not beyond <= set(steps[k]["excluded"]):
                raise ValueError(f"region step {k} keeps a line whose hill the start is beyond")
        return Bs

    def verify(self, certificate: dict, records: dict) -> tuple[bool, str]:
        """(passed, why not) for one certificate (outer.OuterBound.certificate's)."""
        model = self.model
        q, v = np.asarray(certificate["q"], float), np.asarray(certificate["v"], float)
        i = certificate["line"]
        line = self.lines[i]
        if (
            np.max(np.abs(line.n - certificate["n"])) > TOLERANCE
            or abs(line.d - certificate["d_m"]) > TOLERANCE
        ):
            return False, "the certificate's line is not the region's"
        c, cdot = _mass_state(model, q, v)
        phi0_all = np.array([ln.angles(model, c, cdot)[0] for ln in self.lines])
        phi0, K0 = line.angles(model, c, cdot)
        if abs(phi0 - certificate["phi0_rad"]) > 1e-7 or abs(K0 - certificate["K0"]) > 1e-7 * max(
            1.0, abs(K0)
        ):
            return False, f"the start's angle or momentum differ: {phi0}, {K0}"
        try:
            Bs = self._region(records[certificate["region"]], phi0_all, certificate["step"])
        except ValueError as error:
            return False, str(error)
        step = records[certificate["region"]]["steps"][certificate["step"]]
        hill, B = step["hills_rad"][i], Bs[-1][i]
        phi_rest, k_tol = self._rest(line)
        if not hill > phi_rest:
            return False, "the rest posture is not below the hill"
        energy = 0.5 * K0 * K0
        if certificate["kind"] == "energy":
            if not (phi0 <= hill and K0 > 0):
                return False, "energy: the start is not below the hill moving out"
            lo, hi = _cells(phi0, hill)
            best, empty = _cell_bounds(model, line, B, lo, hi)
            U = float(np.sum(np.where(empty, 0.0, np.maximum(best, 0.0)) * (hi - lo)))
            if not energy > U + 0.5 * k_tol * k_tol:
                return (
                    False,
                    f"energy: ½K0² = {energy:.6g} not above U + ½K_tol² = {U + 0.5 * k_tol**2:.6g}",
                )
            return True, ""
        if certificate["kind"] == "beyond":
            if not phi0 > hill:
                return False, "beyond: the start is not beyond the hill"
            if K0 >= 0:
                return True, ""
            lo, hi = _cells(hill, phi0)
            best, empty = _cell_bounds(model, line, B, lo, hi)
            if np.any(best[~empty] >= 0):
                return False, "beyond: a cell between the hill and the start brakes"
            R = float(np.sum(np.where(empty, 0.0, -best) * (hi - lo)))
            if not energy < R:
                return False, f"beyond: ½K0² = {energy:.6g} not below R = {R:.6g}"
            return True, ""
        return False, f"unknown certificate kind {certificate['kind']!r}"


# The momentum budget's certificates (outer.MomentumBound), re-verified ------


class MomentumVerifier:
    """Re-verifies momentum-budget certificates from the Drake plant, by its
    own route: the joints that move each body from
    GetBodiesKinematicallyAffectedBy (ordered root first by how many bodies
    each moves), every joint checked revolute with its origin fixed on both
    sides at random postures, the chain lengths between joint origins
    checked constant there, K0 summed body by body from positions and
    Jacobians (not the momentum or the ZMP model's copy)."""

    def __init__(self, scenario, lines):
        from pydrake.multibody.tree import BodyIndex

        robot, g_vec = _welded_vertical(scenario, "the certificate needs the welded foot")
        plant = robot.plant
        self.plant, self.context = plant, plant.CreateDefaultContext()
        self.point_mass = scenario.zmp.method == "point_mass"
        self.g = float(-g_vec[2])
        self.T = float(scenario.limit.horizon_s)
        self.tol_v = math.radians(scenario.limit.rest_tolerance_deg_s)
        vertices = np.asarray(robot.sole.vertices, float)
        self.lines = []
        for row in lines:
            n, d = np.asarray(row[:2], float), float(row[2])
            if abs(np.linalg.norm(n) - 1.0) > 1e-12:
                raise ValueError("a line's normal is not a unit vector")
            if np.any(vertices @ n > d + 1e-12):
                raise ValueError("a line does not hold the sole on its side")
            self.lines.append((n, d))
        joints = [plant.get_joint(j) for j in plant.GetJointIndices()
                  if plant.get_joint(j).num_velocities() > 0]  # fmt: skip
        for joint in joints:
            if joint.type_name() != "revolute":
                raise ValueError(f"joint {joint.name()!r} is not revolute")
        moved = {j.index(): set(plant.GetBodiesKinematicallyAffectedBy([j.index()]))
                 for j in joints}  # fmt: skip
        context, world = self.context, plant.world_frame()
        rng = np.random.default_rng(2024)
        postures = [rng.uniform(-3.0, 3.0, plant.num_positions()) for _ in range(4)]

        def origins(joint):
            out = []
            for q in postures:
                plant.SetPositions(context, q)
                frames = (joint.frame_on_parent(), joint.frame_on_child())
                out.append([f.CalcPoseInWorld(context).translation() for f in frames])
            return np.array(out)  # (posture, side, xyz)

        origin = {}
        for joint in joints:
            o = origins(joint)
            if np.max(np.abs(o[:, 0] - o[:, 1])) > 1e-9:
                raise ValueError(f"joint {joint.name()!r}: its two frames' origins differ")
            origin[joint.index()] = o[:, 0]
        self.bodies = []  # (body, spatial inertia, mass, A, R, {joint index: R_ij})
        self.still_mass, still_moment = 0.0, np.zeros(3)
        for i in range(1, plant.num_bodies()):
            body = plant.get_body(BodyIndex(i))
            spatial = body.CalcSpatialInertiaInBodyFrame(context)
            mass = spatial.get_mass()
            if mass == 0.0:
                continue
            mine = sorted((j for j in joints if body.index() in moved[j.index()]),
                          key=lambda j: -len(moved[j.index()]))  # fmt: skip
            com = []
            for q in postures:
                plant.SetPositions(context, q)
                com.append(plant.CalcPointsPositions(
                    context, body.body_frame(), spatial.get_com(), world)[:, 0])  # fmt: skip
            com = np.array(com)
            if not mine:
                if np.max(np.abs(com - com[0])) > 1e-9:
                    raise ValueError(f"body {body.name()!r} moves with no joint")
                self.still_mass += mass
                still_moment += mass * com[0]
                continue
            points = [origin[j.index()] for j in mine] + [com]
            A = points[0]
            if np.max(np.abs(A - A[0])) > 1e-9:
                raise ValueError(f"the first joint of {body.name()!r} moves")
            pairs = zip(points[:-1], points[1:], strict=True)
            steps = [np.linalg.norm(b - a, axis=1) for a, b in pairs]
            if any(np.max(s) - np.min(s) > 1e-9 for s in steps):
                raise ValueError(f"a chain length of {body.name()!r} is not constant")
            lengths = [float(np.max(s)) for s in steps]
            R = float(sum(lengths))
            R_ij = {j.index(): float(sum(lengths[k:])) for k, j in enumerate(mine)}
            self.bodies.append((body, spatial, mass, A[0], R, R_ij))
        self.mass = self.still_mass + sum(b[2] for b in self.bodies)
        self.still_com = still_moment / self.still_mass if self.still_mass > 0 else np.zeros(3)
        self.joints = joints

    def _K0(self, q, v, n, d) -> float:
        from pydrake.multibody.tree import JacobianWrtVariable

        plant, context, world = self.plant, self.context, self.plant.world_frame()
        plant.SetPositions(context, q)
        e = np.array([n[0] * d, n[1] * d, 0.0])
        axis = np.array([-n[1], n[0], 0.0])  # ẑ × n
        H = np.zeros(3)
        for body, spatial, mass, *_ in self.bodies:
            p = spatial.get_com()
            c = plant.CalcPointsPositions(context, body.body_frame(), p, world)[:, 0]
            Jv = plant.CalcJacobianTranslationalVelocity(
                context, JacobianWrtVariable.kV, body.body_frame(), p, world, world
            )
            H += mass * np.cross(c - e, Jv @ v)
            if not self.point_mass:
                Jw = plant.CalcJacobianAngularVelocity(
                    context, JacobianWrtVariable.kV, body.body_frame(), world, world
                )
                R_WB = body.EvalPoseInWorld(context).rotation().matrix()
                I_B = spatial.Shift(p).CalcRotationalInertia().CopyToFullMatrix3()
                H += R_WB @ I_B @ R_WB.T @ (Jw @ v)
        return float(axis @ H)

    def _budget(self, n, d) -> tuple[float, float, float]:
        """(d_max, K_tol, bound) about the line."""
        inside = self.still_mass * (d - n @ self.still_com[:2])
        k_tol = 0.0
        for _, spatial, mass, A, R, R_ij in self.bodies:
            inside += mass * (d - n @ A[:2] + R)
            lam = 0.0
            if not self.point_mass:
                inertia = spatial.Shift(spatial.get_com()).CalcRotationalInertia()
                lam = float(np.max(np.linalg.eigvalsh(inertia.CopyToFullMatrix3())))
            far = math.hypot(float(n @ A[:2] - d), float(A[2])) + R  # |c_i − e| ≤ this
            k_tol += sum(mass * r * far + lam for r in R_ij.values())
        d_max = inside / self.mass
        k_tol *= self.tol_v
        return d_max, k_tol, k_tol + self.mass * self.g * self.T * max(d_max, 0.0)

    def verify(self, certificate: dict, records=None) -> tuple[bool, str]:
        if certificate.get("kind") != "momentum":
            return False, f"not a momentum certificate: {certificate.get('kind')!r}"
        n, d = self.lines[certificate["line"]]
        if (
            np.max(np.abs(n - certificate["n"])) > TOLERANCE
            or abs(d - certificate["d_m"]) > TOLERANCE
        ):
            return False, "the certificate's line is not the verifier's"
        q, v = np.asarray(certificate["q"], float), np.asarray(certificate["v"], float)
        K0 = self._K0(q, v, n, d)
        if abs(K0 - certificate["K0"]) > 1e-7 * max(1.0, abs(K0)):
            return False, f"the start's momentum differs: {K0} against {certificate['K0']}"
        _, _, bound = self._budget(n, d)
        if not K0 > bound:
            return False, f"K0 = {K0:.6g} not above the budget {bound:.6g}"
        return True, ""
