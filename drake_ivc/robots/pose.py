"""A statically balanced posture: the joint angles nearest a guess whose
centre of mass lies over the sole's centroid, some joints held where the
user puts them (a lifted leg, say), within the model's joint limits. A small
inverse-kinematics step with Drake's InverseKinematics."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.inverse_kinematics import ComPositionConstraint, InverseKinematics
from pydrake.solvers import Solve

from drake_ivc.errors import ScenarioError
from drake_ivc.robots.published import did_you_mean


@dataclass
class Posture:
    q: np.ndarray  # rad, the plant's position order
    by_joint_deg: dict  # joint name -> deg, every one-degree-of-freedom joint
    com_offset_m: float  # |CoM_xy − sole centroid|
    lowest_link_z_m: float  # the clearance of every moving link (the fall rule's points)


def balanced_posture(robot, *, guess_q, fixed_deg: dict, tolerance_m: float = 1e-3) -> Posture:
    """The posture nearest ``guess_q`` (rad) with the CoM over the sole's
    area centroid within ``tolerance_m`` and the joints in ``fixed_deg``
    (name -> deg) held there."""
    plant = robot.plant
    ik = InverseKinematics(plant, with_joint_limits=True)
    q = ik.q()
    p_WCom = ik.prog().NewContinuousVariables(3, "p_WCom")
    ik.prog().AddConstraint(
        ComPositionConstraint(plant, None, plant.world_frame(), ik.context()),
        np.concatenate([q, p_WCom]),
    )
    centroid = robot.sole.area_centroid()
    # A box inside the tolerance's disc, 1 % in: rounding to 1e-6° moves the CoM.
    half = 0.99 * tolerance_m / math.sqrt(2.0)
    ik.prog().AddBoundingBoxConstraint(centroid - half, centroid + half, p_WCom[:2])
    guess = np.array(guess_q, dtype=float)
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    for name, deg in fixed_deg.items():
        if not plant.HasJointNamed(name) or plant.GetJointByName(name).num_positions() != 1:
            moving = [
                plant.get_joint(j).name()
                for j in plant.GetJointIndices()
                if plant.get_joint(j).num_positions() == 1
            ]
            raise ScenarioError(
                f"pose: the model has no one-degree-of-freedom joint {name!r}"
                + did_you_mean(name, moving)
            )
        i = plant.GetJointByName(name).position_start()
        guess[i] = math.radians(deg)
        if not lower[i] <= guess[i] <= upper[i]:
            raise ScenarioError(
                f"pose: --fix {name}={deg:g} is outside the joint's limits "
                f"[{math.degrees(lower[i]):.3f}°, {math.degrees(upper[i]):.3f}°]"
            )
        ik.prog().AddBoundingBoxConstraint(guess[i], guess[i], q[i])
    ik.prog().AddQuadraticErrorCost(np.eye(len(guess)), guess, q)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, guess)
    start = np.concatenate([guess, plant.CalcCenterOfMassPositionInWorld(context)])
    result = Solve(ik.prog(), start)
    if not result.is_success():
        # The constraint missed: the CoM where the solver stopped.
        plant.SetPositions(context, result.GetSolution(q))
        reached = np.linalg.norm(plant.CalcCenterOfMassPositionInWorld(context)[:2] - centroid)
        raise ScenarioError(
            f"pose: no posture found with the CoM within {1000 * tolerance_m:g} mm of the "
            f"sole's centroid ({result.get_solution_result()}; the solver stopped "
            f"{1000 * reached:.1f} mm from it, the joints inside their limits and as --fix "
            "holds them); hold fewer joints or start nearer"
        )
    # In degrees to 6 decimals, as the user will write it, and inside the
    # limits after that rounding (the solver may end 1e-9 beyond a bound).
    lower, upper = np.degrees(lower), np.degrees(upper)
    q_deg = np.round(np.degrees(result.GetSolution(q)), 6)
    q_deg = np.clip(
        q_deg, np.ceil((lower + 1e-9) * 1e6) / 1e6, np.floor((upper - 1e-9) * 1e6) / 1e6
    )
    q_star = np.radians(q_deg)
    plant.SetPositions(context, q_star)
    com = plant.CalcCenterOfMassPositionInWorld(context)
    by_joint = {
        plant.get_joint(j).name(): float(q_deg[plant.get_joint(j).position_start()])
        for j in plant.GetJointIndices()
        if plant.get_joint(j).num_positions() == 1
    }
    clearance = robot.ground_clearance()
    return Posture(
        q=q_star,
        by_joint_deg=by_joint,
        com_offset_m=float(np.linalg.norm(com[:2] - centroid)),
        lowest_link_z_m=clearance.lowest_z(context),
    )
