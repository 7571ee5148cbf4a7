"""Which way is up for a floating model's stance foot, found from the foot's
own geometry rather than assumed (docs/method.md §11.1), and what a stance
foot must be: the end of a leg, with a sole.

The foot is the composite of its body and every body welded to it (a sole
frame, a force-sensor link). Its sole frame S has its origin at the named
frame F's origin and its z axis along the sole's normal, pointing up into
the foot: the frame F itself when F's z is that normal (every built-in model,
G1, and the sole frames Romeo, iCub and Talos name); else F turned by R_FS
(human.urdf is y up; iCub's foot body has z down). Each of F's six axes is
tried as up: the sole is then the convex hull of the geometry's points
within SOLE_MESH_TOLERANCE_M of the lowest, and the axis chosen is the one
whose sole has an area and the robot's centre of mass (at the model's zero
configuration) most nearly straight above it. robot.sole_normal_F says it
where that is ambiguous.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Box, Capsule, Convex, Cylinder, Ellipsoid, Mesh, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.tree import BodyIndex, WeldJoint

from drake_ivc.errors import ModelError

# Mesh vertices this close to the lowest count as the sole, m.
SOLE_MESH_TOLERANCE_M = 1e-3
# A sole narrower than this (its least width across) is a point foot, m.
POINT_FOOT_WIDTH_M = 0.01
# Up is ambiguous when the best axis has the centre of mass more than 30°
# from straight above the sole's centre (a humanoid standing at its zero
# configuration: 5–10°), or a second axis comes within this cos of it.
UP_MIN_COS, UP_MARGIN_COS = math.cos(math.radians(30.0)), 0.25

_AXES = {
    "+z": np.array([0.0, 0.0, 1.0]),
    "-z": np.array([0.0, 0.0, -1.0]),
    "+x": np.array([1.0, 0.0, 0.0]),
    "-x": np.array([-1.0, 0.0, 0.0]),
    "+y": np.array([0.0, 1.0, 0.0]),
    "-y": np.array([0.0, -1.0, 0.0]),
}


def rotation_to(up_F) -> RotationMatrix:
    """R_FS with z_S = up_F: the least rotation from z_F (180° about x_F
    for −z_F)."""
    u = np.asarray(up_F, dtype=float) / np.linalg.norm(up_F)
    axis = np.cross([0.0, 0.0, 1.0], u)
    s, c = float(np.linalg.norm(axis)), float(u[2])
    if s < 1e-12:
        return RotationMatrix() if c > 0 else RotationMatrix.MakeXRotation(math.pi)
    from pydrake.common.eigen_geometry import AngleAxis

    return RotationMatrix(AngleAxis(math.atan2(s, c), axis / s))


@functools.lru_cache(maxsize=256)
def _mesh_vertices(path: str) -> np.ndarray:
    import trimesh

    return np.asarray(trimesh.load(path, force="mesh").vertices, dtype=float)


def _circle(radius, z, k=32) -> np.ndarray:
    a = np.linspace(0.0, 2 * math.pi, k, endpoint=False)
    return np.vstack([radius * np.cos(a), radius * np.sin(a), np.full(k, z)])


def shape_points(shape, X_FG, down_F) -> np.ndarray:
    """Candidate lowest points of one shape, in the foot frame F (3, k), when
    ``down_F`` points into the ground: a sphere's lowest point, a mesh's
    vertices, a box's corners, a cylinder's rims."""
    down = np.asarray(down_F, dtype=float)
    if isinstance(shape, Sphere):
        return (X_FG.translation() + shape.radius() * down)[:, None]
    if isinstance(shape, (Mesh, Convex)):
        vertices = _mesh_vertices(shape.source().path())
        return X_FG @ (shape.scale3()[:, None] * vertices.T)
    if isinstance(shape, Box):
        half = np.asarray(shape.size()) / 2
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return X_FG @ (corners * half).T
    if isinstance(shape, Cylinder):
        r, h = shape.radius(), shape.length() / 2
        return X_FG @ np.hstack([_circle(r, -h), _circle(r, h)])
    if isinstance(shape, Capsule):
        r, h = shape.radius(), shape.length() / 2
        ends = X_FG @ np.array([[0.0, 0.0], [0.0, 0.0], [-h, h]])
        return ends + r * down[:, None]
    if isinstance(shape, Ellipsoid):
        # The lowest point of x²/a² + y²/b² + z²/c² = 1 along down (in G).
        R_GF = X_FG.rotation().inverse()
        d = R_GF @ down
        abc = np.array([shape.a(), shape.b(), shape.c()])
        p_G = abc**2 * d / np.linalg.norm(abc * d)
        return (X_FG @ p_G)[:, None]
    raise ModelError(
        f"the stance foot's shape {type(shape).__name__} cannot give the sole; "
        "give robot.sole_polygon"
    )


def rigid_foot(plant, foot) -> list:
    """The foot and the bodies fixed to it by weld joints (a force-sensor
    link, a sole frame), each as (body, X_FB); before or after Finalize.
    Drake keeps such bodies apart, so their geometry and joints count as the
    foot's."""
    return [(plant.get_body(i), X) for i, X in _walk(plant, foot, welds_only=True).items()]


def _joint_pose(joint) -> RigidTransform:
    """X_PC of a joint at its zero configuration (a weld at its fixed pose)."""
    X_FM = joint.X_FM() if joint.type_name() == WeldJoint.kTypeName else RigidTransform()
    return (
        joint.frame_on_parent().GetFixedPoseInBodyFrame()
        @ X_FM
        @ joint.frame_on_child().GetFixedPoseInBodyFrame().inverse()
    )


def _walk(plant, foot, *, welds_only: bool) -> dict:
    """X_FB of the bodies reached from the foot through welds (and, unless
    welds_only, revolute and prismatic joints at zero), never through the
    world. Body index -> X_FB."""
    world = plant.world_body().index()
    joints = []
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        weld = joint.type_name() == WeldJoint.kTypeName
        if weld or (not welds_only and joint.type_name() in ("revolute", "prismatic")):
            joints.append((joint, _joint_pose(joint)))
    found = {foot.index(): RigidTransform()}
    todo = [foot.index()]
    while todo:
        b = todo.pop()
        for joint, X_PC in joints:
            parent, child = joint.parent_body().index(), joint.child_body().index()
            if parent == b and child not in found and child != world:
                found[child] = found[b] @ X_PC
                todo.append(child)
            elif child == b and parent not in found and parent != world:
                found[parent] = found[b] @ X_PC.inverse()
                todo.append(parent)
    return found


def zero_configuration(plant, foot) -> dict:
    """X_FB of every body joined to the foot, at the model's zero
    configuration (before or after Finalize). Body index -> X_FB."""
    return _walk(plant, foot, welds_only=False)


def com_in_foot(plant, foot) -> np.ndarray | None:
    """The robot's centre of mass in the foot frame at the zero configuration."""
    total, moment = 0.0, np.zeros(3)
    for index, X_FB in zero_configuration(plant, foot).items():
        body = plant.get_body(index)
        m = body.default_mass()
        if m > 0 and math.isfinite(m):
            total += m
            moment += m * (X_FB @ np.asarray(body.default_com()))
    return moment / total if total > 0 else None


def foot_geometry(plant, scene_graph, foot) -> tuple[list, str]:
    """The foot composite's shapes as (shape, X_FG): its collision geometry,
    else its visual geometry, else none; and which ("collision" | "visual" |
    "none")."""
    inspector = scene_graph.model_inspector()
    for source, geometries in (
        ("collision", plant.GetCollisionGeometriesForBody),
        ("visual", plant.GetVisualGeometriesForBody),
    ):
        shapes = [
            (inspector.GetShape(g), X_FB @ inspector.GetPoseInFrame(g))
            for body, X_FB in rigid_foot(plant, foot)
            for g in geometries(body)
        ]
        if shapes:
            return shapes, source
    return [], "none"


def geometry_points(shapes, down_F) -> np.ndarray:
    if not shapes:
        return np.zeros((3, 0))
    return np.hstack([shape_points(shape, X_FG, down_F) for shape, X_FG in shapes])


def _hull_area(xy: np.ndarray) -> tuple[float, np.ndarray]:
    """(area, hull vertices) of 2D points (area 0 below three corners)."""
    from drake_ivc.robots.sole import convex_hull_indices

    unique = np.unique(np.round(xy, 12), axis=0)
    if len(unique) < 3:
        return 0.0, unique
    hull = unique[convex_hull_indices(unique)]
    if len(hull) < 3:
        return 0.0, hull
    x, y = hull[:, 0], hull[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)), hull


def least_width(hull: np.ndarray) -> float:
    """The least width across a convex polygon (0 for fewer than 3 corners)."""
    if len(hull) < 3:
        return 0.0
    widths = []
    for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True):
        e = b - a
        n = np.array([e[1], -e[0]]) / np.linalg.norm(e)
        widths.append(float(np.max(np.abs((hull - a) @ n))))
    return min(widths)


@dataclass
class SoleFrame:
    """The stance foot's sole frame S (origin at F's, z_S = up_F)."""

    up_F: np.ndarray  # the sole's normal, up into the foot, in F
    R_FS: RotationMatrix
    points_S: np.ndarray  # the geometry's candidate lowest points in S (3, N)
    source: str  # where they come from: collision | visual | none
    how: str  # found | given (robot.sole_normal_F) | assumed (no geometry: F's z)

    @property
    def turned(self) -> bool:
        return not np.array_equal(self.up_F, _AXES["+z"])


def _candidate(shapes, up, com_F):
    """(cos, points_S, least width) of up as the sole's normal: how nearly
    the centre of mass stands straight above the sole's centre (−inf where
    the lowest points span no area)."""
    points_F = geometry_points(shapes, -up)
    R_SF = rotation_to(up).inverse()
    points_S = points_F if up[2] == 1.0 else R_SF.matrix() @ points_F
    z = points_S[2]
    low = points_S[:2, z <= z.min() + SOLE_MESH_TOLERANCE_M].T
    area, hull = _hull_area(low)
    if area <= 0.0 or com_F is None:
        return -np.inf, points_S, 0.0
    centre = np.array([*hull.mean(axis=0), z.min()])
    d = R_SF.matrix() @ com_F - centre
    return float(d[2] / np.linalg.norm(d)), points_S, least_width(hull)


def find_sole_frame(plant, scene_graph, foot, *, sole_normal_F=None) -> SoleFrame:
    """The foot's sole frame: from robot.sole_normal_F where given, else the
    axis of F the geometry says (module docstring). Before Finalize."""
    shapes, source = foot_geometry(plant, scene_graph, foot)
    if sole_normal_F is not None and len(sole_normal_F):
        up = np.asarray(sole_normal_F, dtype=float)
        norm = np.linalg.norm(up)
        if up.shape != (3,) or not norm > 0 or not np.all(np.isfinite(up)):
            raise ModelError(
                f"robot.sole_normal_F must be a non-zero 3-vector, got {list(sole_normal_F)}"
            )
        up = up / norm
        if np.allclose(up, _AXES["+z"], rtol=0, atol=1e-15):
            up = _AXES["+z"]
        R_SF = rotation_to(up).inverse()
        points = geometry_points(shapes, -up)
        points_S = points if up[2] == 1.0 else R_SF.matrix() @ points
        return SoleFrame(up, rotation_to(up), points_S, source, "given")
    if not shapes:
        return SoleFrame(_AXES["+z"], RotationMatrix(), np.zeros((3, 0)), source, "assumed")
    com_F = com_in_foot(plant, foot)
    scored = sorted(
        ((*_candidate(shapes, up, com_F), name) for name, up in _AXES.items()),
        key=lambda c: -c[0],
    )
    best_cos, points_S, width, name = scored[0]
    if not math.isfinite(best_cos) or width < POINT_FOOT_WIDTH_M:
        # A point (or a line) of a foot: F's z kept, for check_sole_area to name it.
        points_S = geometry_points(shapes, -_AXES["+z"])
        return SoleFrame(_AXES["+z"], RotationMatrix(), points_S, source, "assumed")
    second = next((c for c in scored[1:] if c[2] >= POINT_FOOT_WIDTH_M), None)
    rival = second is not None and math.isfinite(second[0])
    rival = rival and second[0] > best_cos - UP_MARGIN_COS
    if best_cos < UP_MIN_COS or rival:

        def angle(cos):
            return f"{math.degrees(math.acos(min(1.0, cos))):.0f}°"

        raise ModelError(
            f"cannot tell which way is up for the stance foot {foot.name()!r}: the robot's "
            f"centre of mass stands {angle(best_cos)} off the sole's normal along its "
            f"frame's {name} axis"
            + (f", {angle(second[0])} along {second[3]}" if rival else "")
            + "; give robot.sole_normal_F (the sole's normal, up into the foot, in its frame)"
        )
    up = _AXES[name]
    return SoleFrame(up, rotation_to(up), points_S, source, "found")


def check_sole_area(sole_S, foot_name: str) -> None:
    """A sole taken from geometry must be one: a point foot (solo12, Bolt,
    Cassie) has none to balance on."""
    hull = np.asarray(sole_S, dtype=float)
    width = least_width(hull)
    if width < POINT_FOOT_WIDTH_M:
        extent = np.ptp(hull, axis=0) if len(hull) else np.zeros(2)
        raise ModelError(
            f"the stance foot {foot_name!r} is a point, with no sole to balance on (its lowest "
            f"geometry spans {1000 * extent[0]:.1f} × {1000 * extent[1]:.1f} mm, "
            f"{1000 * width:.1f} mm across); choose a foot with a sole"
        )


def root_bodies(plant, instance) -> list:
    """The model's base: its bodies no joint has as child (before Finalize:
    the floating base of a published model)."""
    children = {plant.get_joint(j).child_body().index() for j in plant.GetJointIndices()}
    return [
        plant.get_body(b)
        for b in plant.GetBodyIndices(instance)
        if b not in children and b != plant.world_body().index()
    ]


def _rigid_groups(plant) -> dict:
    """Body index -> a representative of its group of welded bodies."""
    parent = {}

    def find(b):
        while parent.setdefault(b, b) != b:
            b = parent[b]
        return b

    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        if joint.type_name() == WeldJoint.kTypeName:
            a, b = find(joint.parent_body().index()), find(joint.child_body().index())
            parent[a] = b
    return {BodyIndex(i): find(BodyIndex(i)) for i in range(plant.num_bodies())}


def candidate_feet(plant, instance, limit: int = 8) -> list[str]:
    """Bodies that could be a stance foot: with collision geometry (any
    geometry in a model without collision shapes), ending a chain of moving
    joints from the base (one moving joint joins their rigid group to the
    rest) below the base, lowest first at the zero configuration along the
    model's z."""
    world = plant.world_body().index()
    group = _rigid_groups(plant)
    degree: dict = {}
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        ends = (joint.parent_body().index(), joint.child_body().index())
        if joint.type_name() == WeldJoint.kTypeName or world in ends:
            continue
        for b in ends:
            degree[group[b]] = degree.get(group[b], 0) + 1
    bodies = [plant.get_body(b) for b in plant.GetBodyIndices(instance)]
    has_collision = any(plant.GetCollisionGeometriesForBody(b) for b in bodies)
    geometries = (
        plant.GetCollisionGeometriesForBody if has_collision else plant.GetVisualGeometriesForBody
    )
    roots = root_bodies(plant, instance)
    root_groups = {group[r.index()] for r in roots}
    ends: dict = {}
    for body in bodies:
        g = group[body.index()]
        if degree.get(g) != 1 or g in root_groups or not geometries(body):
            continue
        if g not in ends or body.default_mass() > ends[g].default_mass():
            ends[g] = body
    if not ends:
        return []
    # Legs end below the base (along the model's z, ROS's up) by more than a
    # quarter of the robot's height at its zero configuration: hands do not.
    base = roots[0] if roots else bodies[0]
    poses = zero_configuration(plant, base)
    z = {index: X.translation()[2] for index, X in poses.items()}
    span = max(z.values()) - min(z.values())
    height = {b: z.get(b.index(), 0.0) for b in ends.values()}
    legs = [b for b in ends.values() if height[b] < -0.25 * span]
    ordered = sorted(legs, key=lambda b: (height[b], b.name()))
    return [b.name() for b in ordered[:limit]]


def check_leg(plant, instance, foot) -> None:
    """A floating model's stance foot ends a leg: it is not the base."""
    composite = {b.index() for b, _ in rigid_foot(plant, foot)}
    bases = [r for r in root_bodies(plant, instance) if r.index() in composite]
    if bases:
        candidates = candidate_feet(plant, instance)
        raise ModelError(
            f"the stance foot {foot.name()!r} is the model's base ({bases[0].name()!r}): no "
            "leg chain joins it to the rest of the robot"
            + (
                f"; candidate stance feet: {', '.join(candidates)}"
                if candidates
                else "; no body of the model ends a leg below its base"
            )
        )
