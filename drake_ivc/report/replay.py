"""A self-contained 3D replay of a run: Drake's Meshcat, recorded as an
animation and saved with StaticHtml() (no server needed to view it).

A robot with visual geometry (a published model's meshes) is drawn with it,
by Drake's MeshcatVisualizer recording; one without it (the thesis's point
masses) as simple shapes built from the plant's kinematics: a sphere per
point mass, a rod from each joint to the next joint and to the link's mass.
Both show the sole on the ground, the applied ZMP as a red marker (the
nominal one grey) and a push as an arrow while it acts.
"""

from __future__ import annotations

import logging

import numpy as np
from pydrake.geometry import (
    Convex,
    Cylinder,
    Mesh,
    Meshcat,
    MeshcatAnimation,
    MeshcatParams,
    Rgba,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.tree import BodyIndex

from drake_ivc.io import write_text
from drake_ivc.robots.point_masses import point_masses

LINK_COLOUR = Rgba(0.3, 0.45, 0.7, 1.0)
MASS_COLOUR = Rgba(0.15, 0.2, 0.35, 1.0)


def _segment_pose(p_a, p_b) -> tuple[RigidTransform, float]:
    """Pose of a z-aligned cylinder from p_a to p_b, and its length."""
    d = np.asarray(p_b) - np.asarray(p_a)
    length = float(np.linalg.norm(d))
    if length < 1e-9:
        return RigidTransform(p_a), 0.0
    z = d / length
    return RigidTransform(RotationMatrix.MakeFromOneVector(z, 2), (p_a + p_b) / 2), length


def robot_sketch(plant):
    """The robot as simple shapes fixed on its moving bodies:
    [(body, masses [(p_B, mass)], rods [(a_B, b_B)])]. Rods run from a body's
    inboard joint to its outboard joints and to its point mass."""
    context = plant.CreateDefaultContext()
    masses = {pm.body_index: pm for pm in point_masses(plant)}
    joints = [plant.get_joint(j) for j in plant.GetJointIndices()]
    sketch = []
    for i in range(plant.num_bodies()):
        body = plant.get_body(type(plant.world_body().index())(i))
        if plant.IsAnchored(body):
            continue
        frame = body.body_frame()
        inboard = [j for j in joints if j.child_body().index() == body.index()]
        origin = (
            inboard[0].frame_on_child().CalcPose(context, frame).translation()
            if inboard
            else np.zeros(3)
        )
        targets = [
            j.frame_on_parent().CalcPose(context, frame).translation()
            for j in joints
            if j.parent_body().index() == body.index()
        ]
        body_masses = []
        if body.index() in masses:
            pm = masses[body.index()]
            body_masses.append((pm.p_BoBcm_B, pm.mass))
            targets.append(pm.p_BoBcm_B)
        rods = [(origin, t) for t in targets if np.linalg.norm(t - origin) > 1e-6]
        if body_masses or rods:
            sketch.append((body, body_masses, rods))
    return sketch


def _rigid_parts(plant):
    """(body, [(name, X_BS, shape, rgba)]) for every moving body."""
    parts = []
    for body, masses, rods in robot_sketch(plant):
        shapes = [
            (f"mass{k}", RigidTransform(p), Sphere(0.02 + 0.008 * m), MASS_COLOUR)
            for k, (p, m) in enumerate(masses)
        ]
        for k, (a, b) in enumerate(rods):
            X_BS, length = _segment_pose(a, b)
            shapes.append((f"rod{k}", X_BS, Cylinder(0.008, length), LINK_COLOUR))
        parts.append((body, shapes))
    return parts


def _quiet_meshcat() -> Meshcat:
    drake_log = logging.getLogger("drake")
    level = drake_log.level
    drake_log.setLevel(logging.WARNING)  # not "Meshcat listening ..." per replay
    try:
        meshcat = Meshcat(MeshcatParams(host="localhost", show_stats_plot=False))
    finally:
        drake_log.setLevel(level)
    meshcat.Delete()
    return meshcat


def _set_scene(meshcat, sole, parts) -> list[str]:
    """Ground, sole outline, the robot's parts (sketch mode), ZMP markers,
    push arrow."""
    meshcat.SetObject("ground", Cylinder(0.6, 0.002), Rgba(0.85, 0.85, 0.85, 1.0))
    meshcat.SetTransform("ground", RigidTransform([0.07, 0.0, -0.0015]))
    closed = np.vstack([sole.vertices, sole.vertices[:1]])
    outline = np.vstack([closed.T, np.full(len(closed), 0.0005)])
    meshcat.SetLine("sole", outline, 3.0, Rgba(0.1, 0.5, 0.1, 1.0))
    for body, shapes in parts:
        for name, _, shape, rgba in shapes:
            meshcat.SetObject(f"robot/{body.name()}/{name}", shape, rgba)
    meshcat.SetObject("zmp", Sphere(0.008), Rgba(0.85, 0.1, 0.1, 1.0))
    meshcat.SetObject("zmp_nominal", Sphere(0.006), Rgba(0.5, 0.5, 0.5, 0.8))
    meshcat.SetObject("push", Cylinder(0.006, 0.15), Rgba(0.95, 0.55, 0.0, 1.0))
    return ["ground", "sole", *(f"robot/{body.name()}" for body, _ in parts)] + [
        "zmp",
        "zmp_nominal",
        "push",
    ]


def _set_push(animation, frame, plant, context, pushes, t, force) -> None:
    """The arrow at the push acting at t (the logged force says whether one is)."""
    acting = bool(np.linalg.norm(force) > 0)
    if acting:
        push = next((p for p in pushes if p.time_s <= t < p.time_s + p.duration_s), pushes[0])
        body = plant.GetBodyByName(push.body)
        p_W = plant.EvalBodyPoseInWorld(context, body) @ np.asarray(push.p_BoBq_B)
        direction = force / np.linalg.norm(force)
        X, _ = _segment_pose(p_W - 0.15 * direction, p_W)
        animation.SetTransform(frame, "push", X)
    animation.SetProperty(frame, "push", "visible", acting)


def has_visual_meshes(diagram, plant) -> bool:
    """True if a body's visual geometry holds a mesh (a published model's
    look); the thesis's models have none."""
    inspector = diagram.GetSubsystemByName("scene_graph").model_inspector()
    return any(
        isinstance(inspector.GetShape(g), (Mesh, Convex))
        for i in range(plant.num_bodies())
        for g in plant.GetVisualGeometriesForBody(plant.get_body(BodyIndex(i)))
    )


class _MeshRobot:
    """The robot's own visual geometry in Meshcat, posed per frame by a
    recording MeshcatVisualizer on a second copy of the robot (the run's
    diagram has no visualizer)."""

    def __init__(self, meshcat, scenario, frames_per_second):
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role, SceneGraph
        from pydrake.systems.framework import DiagramBuilder

        from drake_ivc.robots.builder import add_robot

        builder = DiagramBuilder()
        self.plant = add_robot(builder, robot=scenario.robot, gravity=scenario.gravity).plant
        (scene_graph,) = [s for s in builder.GetSystems() if isinstance(s, SceneGraph)]
        params = MeshcatVisualizerParams(
            role=Role.kIllustration, prefix="robot", publish_period=1.0 / frames_per_second
        )
        self._visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()
        self._plant_context = self.plant.GetMyMutableContextFromRoot(self._context)
        self._visualizer_context = self._visualizer.GetMyContextFromRoot(self._context)
        self.animation = self._visualizer.StartRecording(set_transforms_while_recording=False)

    def pose(self, time_s, q) -> None:
        """Poses the copy at the run's positions (on the ground: the
        floating plant's, the foot's pose included)."""
        self._context.SetTime(time_s)
        self.plant.SetPositions(self._plant_context, q)
        self._visualizer.ForcedPublish(self._visualizer_context)

    def finish(self) -> None:
        self._visualizer.StopRecording()
        self._visualizer.PublishRecording()


def write_replay(result, path, *, frames_per_second: int = 30, meshes=None) -> list[str]:
    """Writes the replay HTML of a SimulationResult; returns the object paths.
    ``meshes``: draw the model's visual geometry (default: when it has meshes)."""
    # On the ground, the floating plant: the foot tilts and slides.
    ground = "q_sim" in result.logs
    plant = result.balance.sim_plant if ground else result.balance.plant
    positions = result.logs["q_sim"] if ground else result.logs["q"]
    logs = result.logs
    meshcat = _quiet_meshcat()
    if meshes is None:
        meshes = has_visual_meshes(result.balance.diagram, plant)
    parts = [] if meshes else _rigid_parts(plant)
    names = _set_scene(meshcat, result.balance.sole, parts)
    if meshes:
        robot = _MeshRobot(meshcat, result.scenario, frames_per_second)
        animation, frame_of = robot.animation, robot.animation.frame
        names.append("robot")
    else:
        robot, animation = None, MeshcatAnimation(frames_per_second)
    context = plant.CreateDefaultContext()
    t = logs["t"]
    pushes = result.scenario.pushes if result.scenario else []
    frame_times = np.arange(0.0, t[-1] if len(t) else 0.0, 1.0 / frames_per_second)
    for index, time_s in enumerate(frame_times):
        frame = frame_of(time_s) if robot else index
        k = min(int(np.searchsorted(t, time_s)), len(t) - 1)
        plant.SetPositions(context, positions[k])
        if robot:
            robot.pose(time_s, positions[k])
        for body, shapes in parts:
            X_WB = plant.EvalBodyPoseInWorld(context, body)
            for name, X_BS, _, _ in shapes:
                animation.SetTransform(frame, f"robot/{body.name()}/{name}", X_WB @ X_BS)
        animation.SetTransform(frame, "zmp", RigidTransform([*logs["zmp_applied"][k], 0.001]))
        animation.SetTransform(
            frame, "zmp_nominal", RigidTransform([*logs["zmp_nominal"][k], 0.001])
        )
        if pushes:
            _set_push(animation, frame, plant, context, pushes, t[k], logs["push_force"][k])
        else:
            animation.SetProperty(frame, "push", "visible", False)
    if robot:
        robot.finish()
    else:
        meshcat.SetAnimation(animation)
    target = plant.CalcCenterOfMassPositionInWorld(context)
    meshcat.SetCameraPose(
        camera_in_world=target + [1.25, -1.6, 0.55], target_in_world=[*target[:2], 0.6 * target[2]]
    )
    write_text(path, meshcat.StaticHtml())
    return names
