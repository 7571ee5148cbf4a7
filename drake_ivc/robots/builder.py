"""The robot builder: one parse of the model gives every plant the diagram
needs. Today that is the simulated plant, welded at the stance foot, and the
controller's copies made from it (robots/tree_copy.py): the ZMP model's
floating-foot copy. A floating-base plant on the ground would be one more
product of the same parse."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig

from drake_ivc.errors import ModelError
from drake_ivc.robots.clearance import GroundClearance
from drake_ivc.robots.loading import ankle_position, check_fixed_base, parse_robot
from drake_ivc.robots.sole import SolePolygon
from drake_ivc.robots.stance import (
    add_missing_actuators,
    filter_self_collisions,
    foot_contact_points,
    sole_from_points,
    weld_free_foot,
    welded_to_world,
)
from drake_ivc.robots.zmp_model import ZmpModel


@dataclass
class Robot:
    """A built robot: the simulated plant and what the controller derives
    from it."""

    plant: object  # the finalized MultibodyPlant (stance foot welded)
    stance_foot_body: str
    sole: SolePolygon  # in the world (ground) frame
    p_WAnkle: np.ndarray
    sole_F: list = field(default_factory=list)  # the sole used, in the foot's frame (x, y), m
    actuated_joints: list = field(default_factory=list)  # joints given an actuator here
    effort_limits: dict = field(default_factory=dict)  # the model file's, joint name -> N·m
    _clearance: GroundClearance | None = field(default=None, repr=False)

    def zmp_model(self, method: str) -> ZmpModel:
        """The controller's ZMP map (a copy of the tree with the foot free)."""
        return ZmpModel(plant=self.plant, stance_foot_body=self.stance_foot_body, method=method)

    def ground_clearance(self) -> GroundClearance:
        """The link_below_ground check, made once per robot and reset for
        each run (its skip bound remembers the last exact check)."""
        if self._clearance is None:
            self._clearance = GroundClearance(
                plant=self.plant, stance_foot_body=self.stance_foot_body
            )
        self._clearance.reset()
        return self._clearance


def sole_in_world(plant, stance_foot_body: str, vertices_F) -> np.ndarray:
    """The sole's vertices, given in the stance foot's frame F (x, y), on the
    ground plane: F must be welded level (z_F = z_W)."""
    X_WF = plant.GetBodyByName(stance_foot_body).EvalPoseInWorld(plant.CreateDefaultContext())
    z_F_W = X_WF.rotation().matrix()[:, 2]
    if not np.allclose(z_F_W, [0.0, 0.0, 1.0], atol=1e-9):
        raise ModelError(
            f"the stance foot {stance_foot_body!r} must be welded level (its frame's z axis "
            "up) for robot.sole_polygon"
        )
    try:
        points = np.asarray(vertices_F, dtype=float)
    except (TypeError, ValueError):
        return vertices_F  # SolePolygon names the problem
    if points.ndim != 2 or points.shape[1] != 2:
        return vertices_F
    # The vertices at the foot frame's height: only x, y are kept.
    p_FV = np.column_stack([points, np.zeros(len(points))])
    return (X_WF @ p_FV.T)[:2].T


def add_robot(builder, *, robot, gravity) -> Robot:
    """Parses ``robot`` (a scenario RobotConfig) once into a continuous plant
    in ``builder``, with the given gravity vector (m/s²). A floating-base
    model (a published URDF) has its stance foot welded flat on the ground
    and an actuator added on every joint without one; robot–robot contact
    is filtered; an empty ``robot.sole_polygon`` takes the sole from the
    foot's collision geometry."""
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    parsed = parse_robot(
        plant, model_file=robot.model_file, stance_foot_body=robot.stance_foot_body
    )
    foot = plant.GetBodyByName(robot.stance_foot_body)
    contact_points_F = foot_contact_points(plant, scene_graph, foot)
    if not welded_to_world(plant, foot):
        weld_free_foot(plant, foot, contact_points_F)
    actuated = add_missing_actuators(plant)
    filter_self_collisions(plant, scene_graph, parsed.instance)
    plant.mutable_gravity_field().set_gravity_vector(np.asarray(gravity, dtype=float))
    plant.Finalize()
    check_fixed_base(plant, model_file=robot.model_file, stance_foot_body=robot.stance_foot_body)
    p_WAnkle = ankle_position(plant, plant.CreateDefaultContext(), robot.stance_foot_body)
    sole_F = robot.sole_polygon or sole_from_points(contact_points_F)
    vertices_W = sole_in_world(plant, robot.stance_foot_body, sole_F)
    sole = SolePolygon(vertices=vertices_W, p_WAnkle_xy=p_WAnkle[:2])
    return Robot(
        plant=plant,
        stance_foot_body=robot.stance_foot_body,
        sole=sole,
        p_WAnkle=p_WAnkle,
        sole_F=[list(v) for v in sole_F],
        actuated_joints=actuated,
        effort_limits=parsed.effort_limits,
    )
