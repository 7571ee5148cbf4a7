"""The stance foot on real ground (robot.contact: ground, docs/method.md §11).

The simulated plant is discrete (SAP) with a floating base at the stance
foot, which rests flat on a ground half-space through point contacts: the
model's own foot collision geometry where it has some (G1's four spheres),
else spheres at the sole polygon's vertices. The controller keeps its
welded-foot model, a copy of the same tree with the foot welded where it
rests (robots/tree_copy.py), fed with the joint positions and velocities
selected from the floating state.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import (
    AddContactMaterial,
    Box,
    ProximityProperties,
    Role,
    RoleAssign,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import CoulombFriction
from pydrake.multibody.tree import BodyIndex, QuaternionFloatingJoint, SpatialInertia

CONTACTS = ("welded", "ground")
# The plant's step on the ground when the scenario leaves it at 0, s
# (docs/method.md §11: the thesis scenarios' outcomes do not change at half
# of it).
DEFAULT_GROUND_TIME_STEP_S = 1e-3
# The contact stiffness is chosen so that the whole weight on two contact
# points (the ZMP on an edge) sinks them this far, m; at rest, on all of
# them, they sink less (≤ 0.1 mm asked). Softer, the foot rocks: 0.5° with
# the ZMP 1 mm from an edge of the thesis's sole at 0.37 mm on two points.
EDGE_PENETRATION_M = 1e-4
# Radius of the spheres put at a sole's vertices when the foot has no
# collision geometry of its own, m (their lowest points are the vertices).
SOLE_SPHERE_RADIUS_M = 0.005
# The ground is this many times stiffer than the foot: rigid, to the contact.
GROUND_STIFFNESS_FACTOR = 1e4
GROUND_SIZE_M, GROUND_DEPTH_M = 40.0, 1.0


def float_foot(plant, foot, X_WF: RigidTransform):
    """Replaces a weld of the foot to the world (a foot-rooted model) by a
    floating joint; a floating-base model gets one at the foot, so the tree
    is rooted there whatever way its joints are written. Its default pose is
    X_WF. Returns the joint."""
    world = plant.world_body().index()
    for j in list(plant.GetJointIndices()):
        joint = plant.get_joint(j)
        ends = {joint.parent_body().index(), joint.child_body().index()}
        if ends == {world, foot.index()}:
            plant.RemoveJoint(joint)
    joint = plant.AddJoint(
        QuaternionFloatingJoint(f"{foot.name()}_floating", plant.world_frame(), foot.body_frame())
    )
    joint.SetDefaultPose(X_WF)
    return joint


def _contact_properties(*, stiffness, friction) -> ProximityProperties:
    properties = ProximityProperties()
    AddContactMaterial(None, stiffness, CoulombFriction(friction, friction), properties)
    return properties


def add_ground_contact(
    plant, scene_graph, foot_bodies, *, sole_F, total_mass, gravity, friction, sole_z=0.0,
    sole_body=None,
):  # fmt: skip
    """The ground half-space on the world body, and the foot's contact
    geometry: its own collision shapes where they are all spheres (their
    proximity properties replaced), else spheres whose lowest points are the
    sole's vertices at height sole_z, on ``sole_body`` (the first of
    foot_bodies by default; the sole's frame): point contact gives one
    point per shape pair, so a mesh or a box would rest on one point and
    rock. The stiffness puts the penetration at EDGE_PENETRATION_M under
    the robot's weight on two contact points. Returns (the stiffness of each
    point, N/m; the contact points in the sole body's frame, (3, N), or None
    where the foot's own spheres are kept)."""
    own = [(body, g) for body in foot_bodies for g in plant.GetCollisionGeometriesForBody(body)]
    # By value, now: the plant's lists hold references into vectors that
    # registering a geometry moves (the ids in ``own`` are used before that).
    foot_ids = {g.get_value() for _, g in own}
    inspector = scene_graph.model_inspector()
    spheres = all(isinstance(inspector.GetShape(g), Sphere) for _, g in own)
    weight = total_mass * float(np.linalg.norm(gravity))
    stiffness = weight / (2 * EDGE_PENETRATION_M)
    properties = _contact_properties(stiffness=stiffness, friction=friction)
    points = None
    if own and spheres:
        for _, g in own:
            scene_graph.AssignRole(plant.get_source_id(), g, properties, RoleAssign.kReplace)
    else:
        # The foot's other shapes leave the contact (their illustration kept).
        for _, g in own:
            scene_graph.RemoveRole(plant.get_source_id(), g, Role.kProximity)
        body = sole_body if sole_body is not None else foot_bodies[0]
        r = SOLE_SPHERE_RADIUS_M
        for i, (x, y) in enumerate(sole_F):
            plant.RegisterCollisionGeometry(
                body, RigidTransform([x, y, sole_z + r]), Sphere(r), f"sole_contact_{i}",
                properties,
            )  # fmt: skip
        points = np.vstack([np.asarray(sole_F, dtype=float).T, np.full(len(sole_F), sole_z)])
    # Every other collision shape of the robot (a link that may reach the
    # ground) the same material: Drake's point contact aborts the process on
    # a shape without a stiffness.
    for i in range(plant.num_bodies()):
        for g in list(plant.GetCollisionGeometriesForBody(plant.get_body(BodyIndex(i)))):
            if g.get_value() in foot_ids:
                continue
            props = inspector.GetProximityProperties(g)
            if props is None or not props.HasProperty("material", "point_contact_stiffness"):
                scene_graph.AssignRole(plant.get_source_id(), g, properties, RoleAssign.kReplace)
    ground = _contact_properties(stiffness=GROUND_STIFFNESS_FACTOR * stiffness, friction=friction)
    # A 40 m slab, top at z = 0: the half-space as far as a foot can tell
    # (Drake warns about a HalfSpace, which deformable contact cannot use).
    plant.RegisterCollisionGeometry(
        plant.world_body(),
        RigidTransform([0.0, 0.0, -GROUND_DEPTH_M / 2]),
        Box(GROUND_SIZE_M, GROUND_SIZE_M, GROUND_DEPTH_M),
        "ground",
        ground,
    )
    return stiffness, points


# The deepest any foot contact point is taken to sink, m, in the CoP
# tolerance's friction term (cop_tolerance): ten times EDGE_PENETRATION_M,
# the whole weight twenty times over on two points.
COP_TOLERANCE_DEPTH_M = 10 * EDGE_PENETRATION_M


def cop_tolerance(robot, *, tilt_deg: float) -> dict:
    """How far past the sole polygon's edges the contact centre of pressure
    (FootSensor's) can lie while the foot stands on it tilted less than
    ``tilt_deg``, from the contact geometry (docs/method.md §13):

    - the contact points are the spheres' lowest points, c − r ẑ_W for a
      centre c = p + r R ẑ_F above a sole point p: r |(R ẑ_F)_xy| = r sin(tilt)
      from p horizontally, in any direction, so up to r_max sin(tilt_deg)
      past the polygon whose vertices (or whose inside) the points p are;
    - the sensor's CoP is the contact wrench's moment balance on z = 0:
      Σ (p_i f_iz − z_i f_i,xy) / Σ f_iz, and a point contact acts at
      depth |z_i| = δ_i k_foot / (k_foot + k_ground) below the surface
      (Drake's stiffness-weighted point; measured 1.1e-8 m at δ = 1.1e-4 m),
      with |f_i,xy| ≤ μ f_iz: at most μ δ̄ k_foot / (k_foot + k_ground),
      δ̄ = COP_TOLERANCE_DEPTH_M.

    Returns {"tolerance_m", "sphere_term_m", "friction_term_m", "radius_m",
    "friction", "depth_m"}: the largest sphere radius, the largest μ of
    the foot's and the ground's. ValueError when the foot's contact shapes
    are not all spheres (the builder makes them so)."""
    import math

    from drake_ivc.robots.upright import rigid_foot

    plant, scene_graph = robot.sim_plant, robot.scene_graph
    inspector = scene_graph.model_inspector()
    foot = plant.GetBodyByName(robot.stance_foot_body)
    radii, mus, stiffness = [], [], []
    for body, _ in rigid_foot(plant, foot):
        for g in plant.GetCollisionGeometriesForBody(body):
            props = inspector.GetProximityProperties(g)
            if props is None:
                continue
            shape = inspector.GetShape(g)
            if not isinstance(shape, Sphere):
                raise ValueError(f"cop_tolerance: the foot's contact shape {shape} is no sphere")
            radii.append(shape.radius())
            friction = props.GetProperty("material", "coulomb_friction")
            mus.append(max(friction.static_friction(), friction.dynamic_friction()))
            stiffness.append(props.GetProperty("material", "point_contact_stiffness"))
    if not radii:
        raise ValueError("cop_tolerance: the stance foot has no contact spheres")
    (ground_id,) = [
        g for g in plant.GetCollisionGeometriesForBody(plant.world_body())
        if inspector.GetName(g).endswith("ground")
    ]  # fmt: skip
    ground = inspector.GetProximityProperties(ground_id)
    ground_friction = ground.GetProperty("material", "coulomb_friction")
    mu = max(*mus, ground_friction.static_friction(), ground_friction.dynamic_friction())
    k_ground = ground.GetProperty("material", "point_contact_stiffness")
    k_foot = max(stiffness)
    r = max(radii)
    sphere_term = r * math.sin(math.radians(tilt_deg))
    friction_term = mu * COP_TOLERANCE_DEPTH_M * k_foot / (k_foot + k_ground)
    return {
        "tolerance_m": sphere_term + friction_term, "sphere_term_m": sphere_term,
        "friction_term_m": friction_term, "radius_m": r, "friction": mu,
        "depth_m": COP_TOLERANCE_DEPTH_M,
    }  # fmt: skip


def settled_pose(X_WF_flat, p_FC, p_WCop_xy, *, weight, stiffness) -> RigidTransform:
    """The foot's pose under the robot's weight with the centre of pressure
    at p_WCop_xy: each contact point on a linear spring, the penetrations a
    plane δ(x, y) = a + b x + c y (x, y from the foot's origin) whose forces
    k δ_i sum to the weight and have their centre at p_WCop_xy. The foot
    sinks by a and turns by (−c, b) about its x and y axes from X_WF_flat
    (its frame level, the contact points on z = 0). With the centre beyond
    the contact points (a start that cannot stand), the weight is shared
    evenly."""
    p = np.asarray(p_FC, dtype=float)[:2].T  # in the foot frame = world axes, flat
    c = np.asarray(p_WCop_xy, dtype=float) - X_WF_flat.translation()[:2]
    A = np.column_stack([np.ones(len(p)), p])
    G = A.T @ A  # Σ [1, x, y]ᵀ [1, x, y]
    a, b, cy = np.linalg.solve(G, (weight / stiffness) * np.array([1.0, *c]))
    depth = A @ np.array([a, b, cy])
    if np.any(depth < 0) or not np.all(np.isfinite(depth)):
        a, b, cy = weight / (stiffness * len(p)), 0.0, 0.0
    from pydrake.math import RollPitchYaw

    turn = RigidTransform(RollPitchYaw(-cy, b, 0.0), [0.0, 0.0, -a])
    return RigidTransform(X_WF_flat.translation()) @ turn @ RigidTransform(X_WF_flat.rotation())


def foot_inertia_fix(plant, foot, sole_F):
    """The foot's spatial inertia to set in a context when the model gives it
    none to rotate with (the thesis's point-mass foot): a uniform slab of the
    sole's extent, 25 mm thick, of the foot's mass about its own mass centre
    (mass and CoM unchanged; a welded foot never needed it). None when the
    model's foot can rotate already, on its own or with the bodies welded
    to it (a massless sole frame under a real foot)."""
    from drake_ivc.robots.upright import rigid_foot

    M = foot.default_spatial_inertia()
    inertia = M.CalcRotationalInertia().CopyToFullMatrix3()
    if np.linalg.eigvalsh(inertia).min() > 1e-9 or M.get_mass() <= 0:
        return None
    for body, _ in rigid_foot(plant, foot):
        M_B = body.default_spatial_inertia()
        I_B = M_B.CalcRotationalInertia().CopyToFullMatrix3()
        if body.index() != foot.index() and np.linalg.eigvalsh(I_B).min() > 1e-9:
            return None
    points = np.asarray(sole_F, dtype=float)
    lx, ly = np.ptp(points[:, 0]), np.ptp(points[:, 1])
    slab = SpatialInertia.SolidBoxWithMass(M.get_mass(), lx, ly, 0.025)
    return SpatialInertia.MakeFromCentralInertia(
        M.get_mass(), M.get_com(), slab.CalcRotationalInertia()
    )


def joint_selector(sim_plant, control_plant) -> np.ndarray:
    """S with x_joints = S x_sim: the control plant's (q, v), by joint name,
    out of the floating plant's state."""
    nq, nv = control_plant.num_positions(), control_plant.num_velocities()
    S = np.zeros((nq + nv, sim_plant.num_positions() + sim_plant.num_velocities()))
    for j in control_plant.GetJointIndices():
        joint = control_plant.get_joint(j)
        if joint.num_velocities() != 1:
            continue
        twin = sim_plant.GetJointByName(joint.name())
        S[joint.position_start(), twin.position_start()] = 1.0
        S[nq + joint.velocity_start(), sim_plant.num_positions() + twin.velocity_start()] = 1.0
    return S


def actuation_selector(sim_plant, control_plant) -> np.ndarray:
    """P with actuation = P τ: each of the floating plant's actuators takes
    the generalized force of its joint in the control plant's order."""
    P = np.zeros((sim_plant.num_actuators(), control_plant.num_velocities()))
    for a in sim_plant.GetJointActuatorIndices():
        actuator = sim_plant.get_joint_actuator(a)
        twin = control_plant.GetJointByName(actuator.joint().name())
        P[actuator.input_start(), twin.velocity_start()] = 1.0
    return P
