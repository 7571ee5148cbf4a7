"""Copies of a parsed robot's multibody tree, made with Drake's model API
instead of a second parse: the controller's models come from the same
bodies, frames and joints as the simulated plant (docs/method.md §2)."""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    BodyIndex,
    FixedOffsetFrame,
    PrismaticJoint,
    QuaternionFloatingJoint,
    RevoluteJoint,
    WeldJoint,
)

from drake_ivc.errors import ModelError


def _joint_copy(joint, frame_on_parent, frame_on_child):
    kind = joint.type_name()
    if kind == RevoluteJoint.kTypeName:
        twin = RevoluteJoint(
            joint.name(),
            frame_on_parent,
            frame_on_child,
            joint.revolute_axis(),
            joint.default_damping(),
        )
    elif kind == PrismaticJoint.kTypeName:
        twin = PrismaticJoint(
            joint.name(),
            frame_on_parent,
            frame_on_child,
            joint.translation_axis(),
            damping=joint.default_damping(),
        )
    elif kind == WeldJoint.kTypeName:
        return WeldJoint(joint.name(), frame_on_parent, frame_on_child, joint.X_FM())
    else:
        raise ModelError(
            f"joint {joint.name()!r} is a {kind} joint; the controller's model supports "
            "revolute, prismatic and fixed joints"
        )
    twin.set_position_limits(joint.position_lower_limits(), joint.position_upper_limits())
    twin.set_velocity_limits(joint.velocity_lower_limits(), joint.velocity_upper_limits())
    return twin


def copy_tree(
    plant, *, stance_foot_body: str, weld_foot: bool, X_WF=None, gravity=None
) -> MultibodyPlant:
    """A new continuous MultibodyPlant with the (finalized) plant's bodies,
    inertias, joints and gravity (or ``gravity``, m/s²), and no geometry.

    The joint between the stance foot and the world (a weld, or the floating
    joint of a plant on the ground) is dropped; with ``weld_foot`` the foot
    is welded back at X_WF (default: its default pose), otherwise it is left
    free (a QuaternionFloatingJoint from the world named ``<foot>_floating``,
    listed last).
    """
    copy = MultibodyPlant(0.0)
    world = plant.world_body()
    foot = plant.GetBodyByName(stance_foot_body)
    bodies = {world.index(): copy.world_body()}
    instances = {}
    for i in range(1, plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        name = plant.GetModelInstanceName(body.model_instance())
        if name not in instances:
            instances[name] = copy.AddModelInstance(name)
        bodies[body.index()] = copy.AddRigidBody(
            body.name(), instances[name], body.default_spatial_inertia()
        )

    def frame_copy(frame):
        twin_body = bodies[frame.body().index()]
        if frame.index() == frame.body().body_frame().index():
            return twin_body.body_frame()
        return copy.AddFrame(
            FixedOffsetFrame(frame.name(), twin_body.body_frame(), frame.GetFixedPoseInBodyFrame())
        )

    for joint_index in plant.GetJointIndices():
        joint = plant.get_joint(joint_index)
        ends = {joint.parent_body().index(), joint.child_body().index()}
        if ends == {world.index(), foot.index()}:
            continue  # the stance weld or floating joint: re-made below
        copy.AddJoint(
            _joint_copy(
                joint, frame_copy(joint.frame_on_parent()), frame_copy(joint.frame_on_child())
            )
        )
    if weld_foot:
        X_WF = X_WF if X_WF is not None else foot.EvalPoseInWorld(plant.CreateDefaultContext())
        copy.WeldFrames(copy.world_frame(), bodies[foot.index()].body_frame(), X_WF)
    else:
        # The foot is the floating base whatever way the joints are written.
        copy.AddJoint(
            QuaternionFloatingJoint(
                f"{stance_foot_body}_floating",
                copy.world_frame(),
                bodies[foot.index()].body_frame(),
            )
        )
    g = plant.gravity_field().gravity_vector() if gravity is None else gravity
    copy.mutable_gravity_field().set_gravity_vector(np.asarray(g, dtype=float))
    copy.Finalize()
    return copy
