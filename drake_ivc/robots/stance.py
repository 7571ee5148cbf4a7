"""Standing a parsed robot on its stance foot, before Finalize: the foot
welded flat on the ground when the model has a floating base, an actuator
on every joint, no self-contact, and the sole from the foot's collision
geometry."""

from __future__ import annotations

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet
from pydrake.math import RigidTransform
from pydrake.multibody.tree import SpatialInertia

from drake_ivc.errors import ModelError
from drake_ivc.robots.upright import SOLE_MESH_TOLERANCE_M, rigid_foot, shape_points


def welded_to_world(plant, foot) -> bool:
    """True if a joint without degrees of freedom joins the foot to the world."""
    world = plant.world_body().index()
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        ends = {joint.parent_body().index(), joint.child_body().index()}
        if joint.num_velocities() == 0 and ends == {world, foot.index()}:
            return True
    return False


def foot_contact_points(plant, scene_graph, foot) -> np.ndarray:
    """The lowest candidate points of the collision geometry on the foot and
    on the bodies welded to it, in the foot's frame (3, N)."""
    inspector = scene_graph.model_inspector()
    down = np.array([0.0, 0.0, -1.0])
    points = [
        X_FB @ shape_points(inspector.GetShape(g), inspector.GetPoseInFrame(g), down)
        for body, X_FB in rigid_foot(plant, foot)
        for g in plant.GetCollisionGeometriesForBody(body)
    ]
    return np.hstack(points) if points else np.zeros((3, 0))


def sole_from_points(points_F) -> list[list[float]]:
    """The convex hull (x, y) of the points within SOLE_MESH_TOLERANCE_M of
    the lowest, in the foot frame, counter-clockwise."""
    from drake_ivc.robots.sole import convex_hull_indices

    if points_F.size == 0:
        raise ModelError(
            "the stance foot has no collision geometry to take the sole from; give "
            "robot.sole_polygon (its vertices in the foot's frame, m; the frame's origin "
            "is then put on the ground)"
        )
    z = points_F[2]
    low = points_F[:2, z <= z.min() + SOLE_MESH_TOLERANCE_M].T
    unique = np.unique(np.round(low, 12), axis=0)
    if len(unique) < 3:
        raise ModelError(
            "the stance foot's lowest contact points span no area; give robot.sole_polygon"
        )
    return unique[convex_hull_indices(unique)].tolist()


def resting_pose(contact_points_F) -> RigidTransform:
    """X_WF of a floating model's stance foot standing on the ground: its
    frame level, its lowest contact point on z = 0 and its x, y at the
    origin (the foot frame's origin when it has no contact geometry)."""
    z_min = float(contact_points_F[2].min()) if contact_points_F.size else 0.0
    return RigidTransform([0.0, 0.0, -z_min])


def weld_pose(plant, foot) -> RigidTransform:
    """X_WF of a foot the model file welds to the world (before Finalize)."""
    world = plant.world_body().index()
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        if joint.num_velocities() == 0 and {
            joint.parent_body().index(),
            joint.child_body().index(),
        } == {world, foot.index()}:
            X_PC = (
                joint.frame_on_parent().GetFixedPoseInBodyFrame()
                @ joint.X_FM()
                @ joint.frame_on_child().GetFixedPoseInBodyFrame().inverse()
            )
            return X_PC if joint.parent_body().index() == world else X_PC.inverse()
    raise ModelError(f"the stance foot {foot.name()!r} is not welded to the world")


def add_sole_body(plant, foot, R_FS):
    """A massless body welded to the foot at (R_FS, its origin): the sole
    frame S, z up, that the plants weld or float when the foot's own frame
    is not level on its sole (upright.find_sole_frame). Returns it."""
    name = f"{foot.name()}_sole"
    while plant.HasBodyNamed(name):
        name += "_"
    sole = plant.AddRigidBody(name, foot.model_instance(), SpatialInertia.Zero())
    plant.WeldFrames(foot.body_frame(), sole.body_frame(), RigidTransform(R_FS))
    return sole


def weld_free_foot(plant, foot, contact_points_F) -> RigidTransform:
    """Welds a floating model's stance foot to the world at its resting pose
    (resting_pose). Returns X_WF."""
    X_WF = resting_pose(contact_points_F)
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
