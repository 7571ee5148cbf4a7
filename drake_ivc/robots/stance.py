"""Standing a parsed robot on its stance foot, before Finalize: the foot
welded flat on the ground when the model has a floating base, an actuator
on every joint, no self-contact, and the sole from the foot's collision
geometry."""

from __future__ import annotations

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet, Mesh, Sphere
from pydrake.math import RigidTransform

from drake_ivc.errors import ModelError

# Mesh vertices this close to the lowest count as the sole, m.
SOLE_MESH_TOLERANCE_M = 1e-3


def welded_to_world(plant, foot) -> bool:
    """True if a joint without degrees of freedom joins the foot to the world."""
    world = plant.world_body().index()
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        ends = {joint.parent_body().index(), joint.child_body().index()}
        if joint.num_velocities() == 0 and ends == {world, foot.index()}:
            return True
    return False


def _shape_points(shape, X_FG) -> np.ndarray:
    """Candidate lowest points of one collision shape, in the foot frame F
    (3, k); assumes the foot frame level on the ground."""
    if isinstance(shape, Sphere):
        return (X_FG.translation() - [0.0, 0.0, shape.radius()])[:, None]
    if isinstance(shape, Mesh):
        import trimesh

        vertices = np.asarray(trimesh.load(shape.source().path(), force="mesh").vertices)
        return X_FG @ (shape.scale3()[:, None] * vertices.T)
    if hasattr(shape, "size"):  # Box: its eight corners
        half = np.asarray(shape.size()) / 2
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return X_FG @ (corners * half).T
    raise ModelError(
        f"the stance foot's collision shape {type(shape).__name__} cannot give the sole; "
        "give robot.sole_polygon"
    )


def foot_contact_points(plant, scene_graph, foot) -> np.ndarray:
    """The foot's collision geometry's lowest candidate points, in its frame (3, N)."""
    inspector = scene_graph.model_inspector()
    ids = plant.GetCollisionGeometriesForBody(foot)
    if not ids:
        return np.zeros((3, 0))
    return np.hstack(
        [_shape_points(inspector.GetShape(g), inspector.GetPoseInFrame(g)) for g in ids]
    )


def sole_from_points(points_F) -> list[list[float]]:
    """The convex hull (x, y) of the points within SOLE_MESH_TOLERANCE_M of
    the lowest, in the foot frame, counter-clockwise."""
    from drake_ivc.robots.sole import convex_hull_indices

    z = points_F[2]
    low = points_F[:2, z <= z.min() + SOLE_MESH_TOLERANCE_M].T
    unique = np.unique(np.round(low, 12), axis=0)
    if len(unique) < 3:
        raise ModelError(
            "the stance foot's lowest contact points span no area; give robot.sole_polygon"
        )
    return unique[convex_hull_indices(unique)].tolist()


def weld_free_foot(plant, foot, contact_points_F) -> RigidTransform:
    """Welds a floating model's stance foot to the world, its frame level and
    its lowest contact point on z = 0 (its default pose otherwise keeps
    its x, y at the origin). Returns X_WF."""
    z_min = float(contact_points_F[2].min()) if contact_points_F.size else 0.0
    X_WF = RigidTransform([0.0, 0.0, -z_min])
    plant.WeldFrames(plant.world_frame(), foot.body_frame(), X_WF)
    return X_WF


def add_missing_actuators(plant) -> list[str]:
    """An actuator on every one-degree-of-freedom joint without one; returns
    the joints so actuated. Unlimited: Drake 1.51's continuous plant clamps
    actuation at an actuator's effort limit (measured on G1: q̈ − u up to
    114 rad/s² with the URDF's limits, 1e-13 without), which would break
    q̈ = u silently; the file's limits are kept in Robot.effort_limits."""
    actuated = {
        plant.get_joint_actuator(a).joint().index() for a in plant.GetJointActuatorIndices()
    }
    added = []
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        if joint.num_velocities() == 1 and joint.index() not in actuated:
            plant.AddJointActuator(joint.name(), joint, np.inf)
            added.append(joint.name())
    return added


def filter_self_collisions(plant, scene_graph, instance) -> None:
    """No robot–robot contact: meshes of neighbouring links overlap, and a
    contact force would break q̈ = u."""
    ids = [
        g
        for body_index in plant.GetBodyIndices(instance)
        for g in plant.GetCollisionGeometriesForBody(plant.get_body(body_index))
    ]
    if ids:
        scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeWithin(GeometrySet(ids))
        )
