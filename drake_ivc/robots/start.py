"""What a start and a posture must be (docs/method.md §11.1): every link
above the ground and, for a floating model, the robot standing up; and the
constraints ``drake-ivc pose`` promises. Each failure is one line naming the
link, the joint or the number that missed (ScenarioError)."""

from __future__ import annotations

import functools
import math

import numpy as np
from pydrake.geometry import Box, Capsule, Convex, Cylinder, Ellipsoid, Mesh, Sphere
from pydrake.multibody.tree import BodyIndex

from drake_ivc.errors import ScenarioError
from drake_ivc.robots.point_masses import point_masses
from drake_ivc.robots.upright import rigid_foot

# A link this far below z = 0 makes a start impossible, m (a foot resting on
# the ground sits at 0 to rounding).
GROUND_TOLERANCE_M = 1e-3
# A floating model lies down when its base is tilted beyond this from
# upright, deg, or its centre of mass is lower than this share of its reach.
LYING_TILT_DEG = 60.0
LYING_COM_SHARE = 0.25
# pose: the swing foot at least this high, m; the base within this of upright, deg.
SWING_CLEARANCE_M = 0.03
TORSO_TILT_LIMIT_DEG = 30.0
# Beyond a joint limit by more than rounding, rad (or m).
LIMIT_TOLERANCE = 1e-9


@functools.lru_cache(maxsize=512)
def _hull_vertices(path: str) -> np.ndarray:
    import trimesh

    mesh = trimesh.load(path, force="mesh")
    try:
        return np.asarray(mesh.convex_hull.vertices, dtype=float)
    except Exception:  # noqa: BLE001 - a degenerate mesh: all its vertices
        return np.asarray(mesh.vertices, dtype=float)


def _shape_points(shape, X_BG):
    """(points (3, k), sphere centres (3, m), radii (m,)) of one collision
    shape in its body's frame: a point set whose lowest point is the shape's
    (exactly, or on a 32-gon for round edges)."""
    none = np.zeros((3, 0))
    if isinstance(shape, Sphere):
        return none, X_BG.translation()[:, None], np.array([shape.radius()])
    if isinstance(shape, Capsule):
        h = shape.length() / 2
        ends = X_BG @ np.array([[0.0, 0.0], [0.0, 0.0], [-h, h]])
        return none, ends, np.full(2, shape.radius())
    if isinstance(shape, (Mesh, Convex)):
        vertices = _hull_vertices(shape.source().path())
        return X_BG @ (shape.scale3()[:, None] * vertices.T), none, np.zeros(0)
    if isinstance(shape, Box):
        half = np.asarray(shape.size()) / 2
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return X_BG @ (corners * half).T, none, np.zeros(0)
    if isinstance(shape, (Cylinder, Ellipsoid)):
        if isinstance(shape, Cylinder):
            r, h = shape.radius(), shape.length() / 2
            a = np.linspace(0.0, 2 * math.pi, 32, endpoint=False)
            rim = np.vstack([r * np.cos(a), r * np.sin(a), np.zeros(32)])
            points = np.hstack([rim + [[0], [0], [-h]], rim + [[0], [0], [h]]])
        else:
            u, v = np.meshgrid(np.linspace(0, math.pi, 9), np.linspace(0, 2 * math.pi, 16))
            points = np.vstack(
                [
                    shape.a() * (np.sin(u) * np.cos(v)).ravel(),
                    shape.b() * (np.sin(u) * np.sin(v)).ravel(),
                    shape.c() * np.cos(u).ravel(),
                ]
            )
        return X_BG @ points, none, np.zeros(0)
    return none, none, np.zeros(0)  # a half-space or a shape without extent


def link_geometry(robot) -> dict:
    """Body name -> the collision shapes' points in its frame, for every body
    but the stance foot's (made once per robot)."""
    if robot._geometry is not None:
        return robot._geometry
    sim = robot.sim_plant
    geometry = {}
    if robot.scene_graph is not None:
        inspector = robot.scene_graph.model_inspector()
        foot = {b.name() for b, _ in rigid_foot(sim, sim.GetBodyByName(robot.stance_foot_body))}
        for i in range(1, sim.num_bodies()):
            body = sim.get_body(BodyIndex(i))
            ids = sim.GetCollisionGeometriesForBody(body)
            if body.name() in foot or not ids or not robot.plant.HasBodyNamed(body.name()):
                continue
            parts = [_shape_points(inspector.GetShape(g), inspector.GetPoseInFrame(g)) for g in ids]
            geometry[body.name()] = (
                np.hstack([p[0] for p in parts]),
                np.hstack([p[1] for p in parts]),
                np.concatenate([p[2] for p in parts]),
            )
    robot._geometry = geometry
    return geometry


def lowest_links(robot, context) -> list:
    """(z, body name, what) of every moving link's lowest point at the
    control plant's context, lowest first: its mass centre and joint origins
    (the link_below_ground rule's points) and its collision geometry."""
    plant = robot.plant
    world = plant.world_frame()
    lowest = {
        name: (z, "its mass centre or a joint origin")
        for name, z in robot.ground_clearance().lowest_by_body(context).items()
    }
    for name, (points, centres, radii) in link_geometry(robot).items():
        frame = plant.GetBodyByName(name).body_frame()
        if plant.IsAnchored(frame.body()):
            continue
        z = []
        if points.size:
            z.append(plant.CalcPointsPositions(context, frame, points, world)[2].min())
        if centres.size:
            p_WC = plant.CalcPointsPositions(context, frame, centres, world)
            z.append((p_WC[2] - radii).min())
        if z and min(z) < lowest.get(name, (math.inf,))[0]:
            lowest[name] = (float(min(z)), "its collision geometry")
    return sorted((z, name, what) for name, (z, what) in lowest.items())


def _context(robot, q):
    context = robot.plant.CreateDefaultContext()
    robot.plant.SetPositions(context, np.asarray(q, dtype=float))
    return context


def base_tilt_deg(robot, context) -> float | None:
    """The angle between the base's up (its zero-configuration up) and the
    world's, deg; None for a model welded by its file."""
    if robot.base_body is None or robot.up_in_base is None:
        return None
    X_WB = robot.plant.GetBodyByName(robot.base_body).EvalPoseInWorld(context)
    up_W = X_WB.rotation().matrix() @ robot.up_in_base
    return math.degrees(math.acos(max(-1.0, min(1.0, float(up_W[2])))))


def check_start(robot, q) -> None:
    """A start the plant can begin from: no link below the ground; a
    floating model not lying down. ScenarioError otherwise."""
    context = _context(robot, q)
    z, name, what = (lowest_links(robot, context) or [(0.0, "", "")])[0]
    if z < -GROUND_TOLERANCE_M:
        raise ScenarioError(
            f"impossible start: link {name!r} is {1000 * -z:.1f} mm below the ground ({what}); "
            "change initial_q_deg, or the stance foot"
        )
    tilt = base_tilt_deg(robot, context)
    if tilt is None:
        return
    if tilt > LYING_TILT_DEG:
        raise ScenarioError(
            f"impossible start: the robot lies down (its base {robot.base_body!r} is tilted "
            f"{tilt:.0f}° from upright)"
        )
    plant = robot.plant
    com = plant.CalcCenterOfMassPositionInWorld(context)
    reach = max(
        float(
            np.linalg.norm(
                plant.CalcPointsPositions(
                    context,
                    plant.get_body(pm.body_index).body_frame(),
                    pm.p_BoBcm_B,
                    plant.world_frame(),
                )[:, 0]
                - com
            )
        )  # fmt: skip
        for pm in point_masses(plant)
    )
    if com[2] < LYING_COM_SHARE * reach:
        raise ScenarioError(
            f"impossible start: the robot lies down (its centre of mass is {1000 * com[2]:.0f} mm "
            f"above the ground, its links reach {1000 * reach:.0f} mm from it)"
        )


def _stance_leg(plant, foot_name: str, base_name: str | None) -> set:
    """The bodies from the stance foot to the base (its leg), the foot's
    composite included."""
    foot = plant.GetBodyByName(foot_name)
    leg = {b.index() for b, _ in rigid_foot(plant, foot)}
    if base_name is None:
        return leg
    world = plant.world_body().index()
    parent = {foot.index(): None}
    todo = [foot.index()]
    while todo:
        b = todo.pop()
        for j in plant.GetJointIndices():
            joint = plant.get_joint(j)
            ends = (joint.parent_body().index(), joint.child_body().index())
            if b in ends:
                other = ends[1] if ends[0] == b else ends[0]
                if other != world and other not in parent:
                    parent[other] = b
                    todo.append(other)
    b = plant.GetBodyByName(base_name).index()
    while b is not None and b in parent:
        leg.add(b)
        b = parent[b]
    return leg


def check_posture(robot, q, *, com_offset_m: float, tolerance_m: float) -> None:
    """pose's constraints at q, in order: the CoM over the sole's centroid
    within tolerance_m, every joint inside its limits and, for a floating
    model, the swing foot (the lowest link off the stance leg) at least
    SWING_CLEARANCE_M up and the base within TORSO_TILT_LIMIT_DEG of
    upright. ScenarioError naming the first missed."""
    plant = robot.plant
    if not com_offset_m <= tolerance_m + 1e-9:
        raise ScenarioError(
            f"pose: the CoM is {1000 * com_offset_m:.2f} mm from the sole's centroid (asked: "
            f"within {1000 * tolerance_m:.2f} mm)"
        )
    q = np.asarray(q, dtype=float)
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        if joint.num_positions() != 1:
            continue
        i = joint.position_start()
        if not lower[i] - LIMIT_TOLERANCE <= q[i] <= upper[i] + LIMIT_TOLERANCE:
            raise ScenarioError(
                f"pose: joint {joint.name()!r} at {math.degrees(q[i]):.3f}° is outside its limits "
                f"[{math.degrees(lower[i]):.3f}°, {math.degrees(upper[i]):.3f}°]"
            )
    if robot.base_body is None:
        return
    context = _context(robot, q)
    leg = _stance_leg(plant, robot.stance_foot_body, robot.base_body)
    leg = {plant.get_body(b).name() for b in leg}
    off_leg = [(z, name) for z, name, _ in lowest_links(robot, context) if name not in leg]
    if off_leg and off_leg[0][0] < SWING_CLEARANCE_M:
        z, name = off_leg[0]
        raise ScenarioError(
            f"pose: the swing foot is down: link {name!r} is {1000 * z:.1f} mm above the ground "
            f"(asked: at least {1000 * SWING_CLEARANCE_M:.0f} mm); --fix the swing leg's joints "
            "to lift it"
        )
    tilt = base_tilt_deg(robot, context)
    if tilt is not None and tilt > TORSO_TILT_LIMIT_DEG:
        raise ScenarioError(
            f"pose: the torso (base {robot.base_body!r}) is tilted {tilt:.1f}° from upright "
            f"(asked: within {TORSO_TILT_LIMIT_DEG:.0f}°)"
        )
