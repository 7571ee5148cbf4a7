"""The robot builder: one parse of the model gives every plant the diagram
needs: the simulated plant (welded at the stance foot, or on the ground with
a floating base: robots/ground.py) and the controller's models made from it
(robots/tree_copy.py): its welded-foot plant and the ZMP model's
floating-foot copy."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import BodyIndex

from drake_ivc.errors import ModelError
from drake_ivc.robots.clearance import GroundClearance
from drake_ivc.robots.ground import (
    DEFAULT_GROUND_TIME_STEP_S,
    add_ground_contact,
    float_foot,
    foot_inertia_fix,
)
from drake_ivc.robots.loading import ankle_position, check_fixed_base, parse_robot
from drake_ivc.robots.sole import SolePolygon
from drake_ivc.robots.stance import (
    add_missing_actuators,
    add_sole_body,
    filter_self_collisions,
    foot_contact_points,
    resting_pose,
    rigid_foot,
    sole_from_points,
    weld_pose,
    welded_to_world,
)
from drake_ivc.robots.tree_copy import copy_tree
from drake_ivc.robots.upright import (
    check_leg,
    check_sole_area,
    find_sole_frame,
    root_bodies,
    zero_configuration,
)
from drake_ivc.robots.zmp_model import ZmpModel


@dataclass
class Robot:
    """A built robot: the simulated plant and what the controller derives
    from it."""

    plant: object  # the controller's finalized MultibodyPlant (stance foot welded)
    stance_foot_body: str
    sole: SolePolygon  # in the world (ground) frame
    p_WAnkle: np.ndarray
    sole_F: list = field(default_factory=list)  # the sole used, in the foot's frame (x, y), m
    actuated_joints: list = field(default_factory=list)  # joints given an actuator here
    effort_limits: dict = field(default_factory=dict)  # the model file's, joint name -> N·m
    # The plant in the diagram: ``plant`` itself when welded; on the ground,
    # the floating one (its joints' state selected for the controller).
    sim_plant: object = None
    contact: str = "welded"
    # On the ground: the foot's spatial inertia to set in each context when
    # the model's foot has none to rotate with (ground.foot_inertia_fix).
    foot_inertia: object = None
    # On the ground: the foot's contact points in its frame (3, N): its
    # collision shapes' lowest candidates, or the sole's vertices; the
    # stiffness of each (N/m); the foot's pose flat with them on z = 0.
    contact_points_F: np.ndarray | None = None
    contact_stiffness: float = 0.0
    X_WF_flat: object = None
    # The body the scenario names (stance_foot_body is its sole frame when
    # the plants weld or float that instead: robots/upright.py).
    named_foot_body: str = ""
    sole_frame: dict = field(default_factory=dict)  # how the foot stands, for details.json
    locked_joints: dict = field(default_factory=dict)  # name -> {"angle_deg", "why"}
    base_body: str | None = None  # a floating model's base (its torso, pelvis)
    up_in_base: np.ndarray | None = None  # the world's up in the base frame at q = 0
    scene_graph: object = field(default=None, repr=False)  # the sim plant's geometry
    _geometry: dict | None = field(default=None, repr=False)  # start.link_geometry's
    _clearance: GroundClearance | None = field(default=None, repr=False)

    def __post_init__(self):
        if self.sim_plant is None:
            self.sim_plant = self.plant
        if not self.named_foot_body:
            self.named_foot_body = self.stance_foot_body

    @property
    def on_ground(self) -> bool:
        return self.contact == "ground"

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


def add_robot(
    builder, *, robot, gravity, sim_gravity=None, sim_friction=None, controller_copy=False
) -> Robot:
    """Parses ``robot`` (a scenario RobotConfig) once into a continuous plant
    in ``builder``, with the given gravity vector (m/s²). The simulated plant
    may differ from the controller's model (docs/method.md §14): its gravity
    ``sim_gravity`` (a tilted ground), its sole's friction ``sim_friction``;
    ``controller_copy`` gives a welded run a controller's plant of its own
    (a copy, whose parameters the simulated plant's Context can leave
    behind), as the ground always has. A floating-base
    model (a published URDF) has its stance foot welded flat on the ground
    and an actuator added on every joint without one; robot–robot contact
    is filtered; an empty ``robot.sole_polygon`` takes the sole from the
    foot's collision geometry."""
    ground = robot.contact == "ground"
    time_step = robot.time_step_s or (DEFAULT_GROUND_TIME_STEP_S if ground else 0.0)
    config = MultibodyPlantConfig(time_step=time_step)
    if time_step > 0:
        # SAP regularises stiff flat contact ("lagged" and "similar" are
        # reported unstable there); point contact, one point per sphere.
        config.discrete_contact_approximation = "sap"
        config.contact_model = "point"
        # Contact results computed from the context as it is (the step about
        # to be taken, with its input), not stored after each step: a reading
        # at t_k is then the forces over [t_k, t_{k+1}] under the decision of
        # t_k, and the plant's step reuses the same solve (15 % faster than
        # the sampled copy, measured on the 7-DOF dance).
        config.use_sampled_output_ports = False
    plant, scene_graph = AddMultibodyPlant(config, builder)
    parsed = parse_robot(
        plant, model_file=robot.model_file, stance_foot_body=robot.stance_foot_body,
        locked_joints=getattr(robot, "locked_joints", None),
    )  # fmt: skip
    named = plant.GetBodyByName(robot.stance_foot_body)
    stand = _stand(plant, scene_graph, parsed.instance, named, robot)
    foot, sole_F, X_WF = stand.foot, stand.sole_F, stand.X_WF
    if ground:
        foot_bodies = [body for body, _ in rigid_foot(plant, foot)]
        mass = sum(
            plant.get_body(BodyIndex(i)).default_mass() for i in range(1, plant.num_bodies())
        )
        stiffness, sole_points = add_ground_contact(
            plant, scene_graph, foot_bodies, sole_F=sole_F, total_mass=mass, gravity=gravity,
            friction=sim_friction or robot.friction, sole_z=stand.sole_z, sole_body=foot,
        )  # fmt: skip
        if sole_points is not None:  # spheres at the sole's vertices
            stand.contact_points_F = sole_points
        # Its default pose flat; each run starts it settled (diagram.configure).
        float_foot(plant, foot, X_WF)
    elif not stand.file_welded:
        plant.WeldFrames(plant.world_frame(), foot.body_frame(), X_WF)
    actuated = add_missing_actuators(plant)
    # A file's transmissions give actuators its effort limits, at which
    # Drake's continuous plant would clamp (q̈ = u broken): none kept.
    plant.RemoveAllJointActuatorEffortLimits()
    filter_self_collisions(plant, scene_graph, parsed.instance)
    g_sim = gravity if sim_gravity is None else sim_gravity
    plant.mutable_gravity_field().set_gravity_vector(np.asarray(g_sim, dtype=float))
    plant.Finalize()
    if ground:
        control = copy_tree(
            plant, stance_foot_body=foot.name(), weld_foot=True, X_WF=X_WF, gravity=gravity
        )
    else:
        check_fixed_base(plant, model_file=robot.model_file, stance_foot_body=foot.name())
        control = plant
        if controller_copy:
            control = copy_tree(
                plant, stance_foot_body=foot.name(), weld_foot=True, gravity=gravity
            )
    p_WAnkle = ankle_position(control, control.CreateDefaultContext(), foot.name())
    vertices_W = sole_in_world(control, foot.name(), sole_F)
    sole = SolePolygon(vertices=vertices_W, p_WAnkle_xy=p_WAnkle[:2])
    contact_points_F = stand.contact_points_F
    return Robot(
        plant=control,
        stance_foot_body=foot.name(),
        sole=sole,
        p_WAnkle=p_WAnkle,
        sole_F=[list(v) for v in sole_F],
        actuated_joints=actuated,
        effort_limits=parsed.effort_limits,
        sim_plant=plant,
        contact=robot.contact,
        foot_inertia=foot_inertia_fix(plant, foot, sole_F) if ground else None,
        contact_points_F=contact_points_F
        if contact_points_F.size
        else np.vstack([np.asarray(sole_F, dtype=float).T, np.zeros(len(sole_F))]),
        contact_stiffness=stiffness if ground else 0.0,
        X_WF_flat=X_WF if ground else None,
        named_foot_body=robot.stance_foot_body,
        sole_frame=stand.describe(),
        locked_joints=parsed.locked_joints,
        base_body=stand.base,
        up_in_base=stand.up_in_base,
        scene_graph=scene_graph,
    )


@dataclass
class _Stand:
    """How the stance foot stands: the body the plants weld or float (the
    named foot, or its sole frame), the sole in that body's frame and where
    it rests."""

    foot: object  # the stance body
    sole_F: list
    X_WF: object  # RigidTransform of the stance body
    contact_points_F: np.ndarray  # the foot's contact candidates in its frame (3, N)
    file_welded: bool
    sole_z: float = 0.0  # the sole's height in the stance body's frame, m
    sole: object = None  # upright.SoleFrame (floating models)
    named: str = ""
    base: str | None = None  # the model's base body (floating models)
    up_in_base: np.ndarray | None = None  # up at the zero configuration, in the base

    def describe(self) -> dict:
        """For details.json: the stance body, and how its up was decided."""
        if self.sole is None:
            return {"body": self.foot.name(), "welded_by": "the model file"}
        return {
            "body": self.foot.name(),
            "named": self.named,
            "sole_normal_F": [float(x) for x in self.sole.up_F],
            "sole_normal": self.sole.how,
            "sole_geometry": self.sole.source,
        }


def _stand(plant, scene_graph, instance, named, robot) -> _Stand:
    """Before Finalize: the thesis's models keep the weld of their file; a
    floating model's foot must end a leg, its up is found (upright.py), and
    its sole frame becomes the stance body when the foot's own frame is not
    level on the sole."""
    if welded_to_world(plant, named):
        points = foot_contact_points(plant, scene_graph, named)
        sole_F = robot.sole_polygon or sole_from_points(points)
        return _Stand(named, sole_F, weld_pose(plant, named), points, True)
    check_leg(plant, instance, named)
    frame = find_sole_frame(
        plant, scene_graph, named, sole_normal_F=getattr(robot, "sole_normal_F", None)
    )
    foot = add_sole_body(plant, named, frame.R_FS) if frame.turned else named
    points = frame.points_S
    if robot.sole_polygon:
        sole_F = robot.sole_polygon
    elif frame.source == "none":
        raise ModelError(
            f"the stance foot {named.name()!r} has no collision or visual geometry to take "
            "the sole from; give robot.sole_polygon (its vertices in the foot's frame, m; "
            "the frame's origin is then put on the ground)"
        )
    else:
        try:
            sole_F = sole_from_points(points)
        except ModelError:  # its lowest points span no area
            sole_F = []
        check_sole_area(np.asarray(sole_F, dtype=float).reshape(-1, 2), named.name())
    # The contact candidates are the collision shapes' alone (the ground
    # touches no visual mesh).
    collision = frame.source == "collision"
    sole_z = float(points[2].min()) if points.size else 0.0
    base = root_bodies(plant, instance)
    up_in_base = None
    if base:
        X_FB = zero_configuration(plant, named).get(base[0].index())
        if X_FB is not None:
            up_in_base = X_FB.rotation().inverse() @ frame.up_F
    return _Stand(
        foot,
        sole_F,
        resting_pose(points),
        points if collision else np.zeros((3, 0)),
        False,
        sole_z=sole_z,
        sole=frame,
        named=named.name(),
        base=base[0].name() if base else None,
        up_in_base=up_in_base,
    )
