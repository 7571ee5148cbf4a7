"""How far the robot is above the ground: the link_below_ground fall rule
(docs/method.md §8)."""

from __future__ import annotations

import math

import numpy as np
from pydrake.multibody.tree import BodyIndex

from drake_ivc.errors import ModelError
from drake_ivc.robots.point_masses import point_masses


class GroundClearance:
    """The lowest height of any moving link's point mass or joint origin
    (the link_below_ground rule).

    An exact check costs a kinematics call per body, so ``below_ground``
    first asks, per body, whether its points can have reached the ground
    since the last exact check at q_ref with clearances z_ref: a rotation
    Δq_j about joint j moves a point by at most r_j |Δq_j|, r_j its distance
    from the axis, so a body's points have sunk at most Σ_j D_bj |q_j −
    q_ref,j|, D_bj bounding r_j for the joints between the foot and body b
    (_reach_matrix; 0 for the others: an arm's swing does not move the
    lifted foot). That bound holds whatever moved the robot (pushes
    included), so skipping while it leaves clearance finds every crossing at
    the same step an every-step check would. Models with any non-revolute
    joint are checked exactly at every step.
    """

    def __init__(self, *, plant, stance_foot_body: str):
        self._plant = plant
        foot = plant.GetBodyByName(stance_foot_body).index()
        points: dict = {}
        for pm in point_masses(plant):
            if pm.p_WBcm_anchored is None:
                points.setdefault(pm.body_index, []).append(pm.p_BoBcm_B)
        for joint_index in plant.GetJointIndices():
            joint = plant.get_joint(joint_index)
            if joint.num_velocities() > 0 and joint.child_body().index() != foot:
                frame = joint.frame_on_child()
                X_BJ = frame.GetFixedPoseInBodyFrame()
                points.setdefault(joint.child_body().index(), []).append(X_BJ.translation())
        frames = [(plant.get_body(b).body_frame(), np.column_stack(p)) for b, p in points.items()]
        # Points that never move (on the ankle's axes) keep their height: drop
        # them after checking it, so they do not pin the clearance near zero.
        context = plant.CreateDefaultContext()
        rng = np.random.default_rng(0)
        samples = [rng.uniform(-3, 3, plant.num_positions()) for _ in range(3)]
        world = plant.world_frame()
        self._frames = []
        for frame, p_BQ in frames:
            seen = []
            for q in samples:
                plant.SetPositions(context, q)
                seen.append(plant.CalcPointsPositions(context, frame, p_BQ, world))
            moving = np.any(np.abs(np.array(seen) - seen[0]).max(axis=0) > 1e-12, axis=0)
            if np.any(~moving & (seen[0][2] < 0.0)):
                raise ModelError(
                    "a fixed point of the robot (on the ankle axes) is below the ground"
                )
            if moving.any():
                self._frames.append((frame, p_BQ[:, moving]))
        self._reach = self._reach_bound(plant)
        self._D = self._reach_matrix(plant, [frame.body() for frame, _ in self._frames])
        self.reset()

    def reset(self) -> None:
        """Forgets the last exact check (a new run starts)."""
        self._q_ref = np.zeros(self._plant.num_positions())
        self._z_ref = np.full(len(self._frames), -np.inf)  # every body checked first

    def _reach_matrix(self, plant, bodies) -> np.ndarray:
        """D (bodies × positions): D_bj bounds the distance from joint j's
        axis to any point of interest on body b, for j between the foot and
        b: the sum of the diameters of the rigid groups (bodies joined by
        welds) on the path from j to b. All columns D (the global bound)
        where a joint is not revolute."""
        nq = plant.num_positions()
        if not math.isfinite(self._reach):
            return np.full((len(bodies), nq), np.inf)
        joints = [
            plant.get_joint(j)
            for j in plant.GetJointIndices()
            if plant.get_joint(j).num_velocities() > 0
        ]
        moved = {
            joint.position_start(): {
                int(b) for b in plant.GetBodiesKinematicallyAffectedBy([joint.index()])
            }
            for joint in joints
        }
        diameter = self._group_diameters(plant)
        D = np.zeros((len(bodies), nq))
        for row, body in enumerate(bodies):
            for j, bodies_moved in moved.items():
                if int(body.index()) not in bodies_moved:
                    continue
                # Groups on the path from joint j to the body: moved by j, and
                # the body is moved by every joint that moves them.
                D[row, j] = sum(
                    d
                    for group, d in diameter.items()
                    if group[0] in bodies_moved
                    and all(int(body.index()) in moved[k] for k in moved if group[0] in moved[k])
                )
        return D

    @staticmethod
    def _group_diameters(plant) -> dict:
        """Per rigid group (bodies joined by welds, as a sorted tuple of body
        indices), the largest distance between its key points: body
        origins, mass centres and joint frames (a weld's offset included)."""
        context = plant.CreateDefaultContext()
        world = plant.world_body().index()
        key: dict = {}
        for pm in point_masses(plant):
            body = plant.get_body(pm.body_index)
            key.setdefault(int(pm.body_index), []).append(
                plant.CalcPointsPositions(
                    context, body.body_frame(), pm.p_BoBcm_B, plant.world_frame()
                )[:, 0]
            )
        for joint_index in plant.GetJointIndices():
            joint = plant.get_joint(joint_index)
            for frame in (joint.frame_on_parent(), joint.frame_on_child()):
                key.setdefault(int(frame.body().index()), []).append(
                    frame.CalcPoseInWorld(context).translation()
                )
        diameters = {}
        for b in range(plant.num_bodies()):
            welded = plant.GetBodiesWeldedTo(plant.get_body(BodyIndex(b)))
            group = tuple(sorted(int(x.index()) for x in welded))
            if world in group or group in diameters:
                continue
            points = [p for i in group for p in key.get(i, [])]
            points += [
                plant.get_body(BodyIndex(i)).EvalPoseInWorld(context).translation() for i in group
            ]
            P = np.array(points)
            diameters[group] = float(np.linalg.norm(P[:, None, :] - P[None, :, :], axis=2).max())
        return diameters

    @staticmethod
    def _reach_bound(plant) -> float:
        """D: no point of interest is farther than D from any joint axis
        that moves it. A path from a joint's axis to a point crosses bodies
        (each at most its diameter over its origin, joint frames and mass
        centres, all fixed in the body) and joints (no offset across a
        revolute joint; a weld's own offset, where MJCF puts body offsets).
        Infinite with a prismatic or other joint: every step is then checked
        exactly."""
        context = plant.CreateDefaultContext()
        world = plant.world_frame()
        points: dict = {}  # body index -> world positions of its key points
        total = 0.0
        for pm in point_masses(plant):
            body = plant.get_body(pm.body_index)
            p = plant.CalcPointsPositions(context, body.body_frame(), pm.p_BoBcm_B, world)
            points.setdefault(pm.body_index, []).append(p[:, 0])
        for joint_index in plant.GetJointIndices():
            joint = plant.get_joint(joint_index)
            if joint.num_velocities() > 0 and joint.type_name() != "revolute":
                return math.inf
            ends = []
            for frame in (joint.frame_on_parent(), joint.frame_on_child()):
                p = frame.CalcPoseInWorld(context).translation()
                points.setdefault(frame.body().index(), []).append(p)
                ends.append(p)
            if joint.num_velocities() == 0:
                total += float(np.linalg.norm(ends[1] - ends[0]))
        for body_index, ps in points.items():
            ps.append(plant.get_body(body_index).EvalPoseInWorld(context).translation())
            P = np.array(ps)
            total += float(np.linalg.norm(P[:, None, :] - P[None, :, :], axis=2).max())
        return total

    def _lowest_z_of(self, plant_context, row: int) -> float:
        frame, p_BQ = self._frames[row]
        world = self._plant.world_frame()
        return float(self._plant.CalcPointsPositions(plant_context, frame, p_BQ, world)[2].min())

    def lowest_z(self, plant_context) -> float:
        return min(self._lowest_z_of(plant_context, row) for row in range(len(self._frames)))

    def lowest_by_body(self, plant_context) -> dict:
        """Body name -> the height of its lowest point of interest (its mass
        centre, the joint origins on it)."""
        return {
            frame.body().name(): self._lowest_z_of(plant_context, row)
            for row, (frame, _) in enumerate(self._frames)
        }

    def below_ground(self, plant_context, q) -> bool:
        """True once a point is below z = 0 at positions q (the context's)."""
        # One product per step; all bodies are checked again together once
        # any might have sunk to the ground (measured on G1: once in 5000
        # steps of the dance, once in 80 after the 6 N·s push).
        if (self._D @ np.abs(q - self._q_ref) < self._z_ref).all():
            return False
        self._z_ref = np.array(
            [self._lowest_z_of(plant_context, r) for r in range(len(self._frames))]
        )
        self._q_ref = q.copy()
        return bool(self._z_ref.min() < 0.0)
