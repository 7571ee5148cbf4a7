"""How far the robot is above the ground: the link_below_ground fall rule
(docs/method.md §8)."""

from __future__ import annotations

import math

import numpy as np

from drake_ivc.errors import ModelError
from drake_ivc.robots.point_masses import point_masses


class GroundClearance:
    """The lowest height of any moving link's point mass or joint origin
    (the link_below_ground rule).

    An exact check costs a kinematics call per body, so ``below_ground``
    first asks whether any point can have reached the ground since the last
    exact check at q_ref with clearance z_ref: a rotation Δq_j about joint j
    moves a point by at most r_j |Δq_j|, r_j its distance from the axis, so
    no point has sunk more than D Σ_j |q_j − q_ref,j|, D bounding every r_j
    (_reach_bound). That bound holds whatever moved the robot (pushes
    included), so skipping while it leaves clearance finds every crossing at
    the same step an every-step check would. Models with any non-revolute joint
    are checked exactly at every step.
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
        self.reset()

    def reset(self) -> None:
        """Forgets the last exact check (a new run starts)."""
        self._q_ref = None
        self._z_ref = 0.0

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

    def lowest_z(self, plant_context) -> float:
        world = self._plant.world_frame()
        return min(
            float(self._plant.CalcPointsPositions(plant_context, frame, p_BQ, world)[2].min())
            for frame, p_BQ in self._frames
        )

    def below_ground(self, plant_context, q) -> bool:
        """True once a point is below z = 0 at positions q (the context's)."""
        if self._q_ref is not None and self._z_ref > self._reach * np.abs(q - self._q_ref).sum():
            return False
        self._z_ref = self.lowest_z(plant_context)
        self._q_ref = q.copy()
        return self._z_ref < 0.0
