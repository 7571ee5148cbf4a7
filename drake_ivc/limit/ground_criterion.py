"""The ground to-rest criterion's judgement of a run on real ground
(limit/jobs.ground_to_rest, docs/method.md §13): the foot in contact, its
contact centre of pressure on the sole within the contact geometry's
tolerance (robots/ground.cop_tolerance) and the foot flat, throughout;
and the same before the push alone (a run that fails there fails at every
impulse)."""

from __future__ import annotations

import numpy as np

# In contact: the contact's normal force above this, N.
CONTACT_FORCE_N = 1.0


def judge_trace(sole, *, t, cop, normal_force_N, tilt_deg, t_push, flat_deg, tolerance_m):
    """The criterion on traces (k samples): ``cop`` (k, 2), m; the normal
    force, N; the tilt, deg. In contact above CONTACT_FORCE_N, the CoP at
    most ``tolerance_m`` past every edge of ``sole`` (a SolePolygon), the
    tilt below ``flat_deg``."""
    t = np.asarray(t, float)
    contact = np.asarray(normal_force_N, float) > CONTACT_FORCE_N
    tilt = np.asarray(tilt_deg, float)
    with np.errstate(invalid="ignore"):
        beyond = np.max(sole.h(np.asarray(cop, float)), axis=1)
        on_sole = beyond <= tolerance_m  # nan (no contact): not on it
    good = contact & on_sole & (tilt < flat_deg)
    before = t < t_push - 1e-9
    return {
        "cop_inside": bool(contact.all() and on_sole.all()),
        "flat": bool(tilt.size and tilt.max() < flat_deg),
        "failed_before_push": bool(not good[before].all()),
        "max_foot_tilt_deg": float(tilt.max()) if tilt.size else float("nan"),
        "max_cop_beyond_sole_m": float(np.nanmax(beyond)) if contact.any() else float("nan"),
        "cop_tolerance_m": float(tolerance_m),
    }


def ground_judgement(result, *, t_push: float, tilt_deg: float) -> dict:
    """judge_trace on a ground run (simulation.simulate's result), with the
    tolerance of its robot's contact geometry at the flatness limit
    ``tilt_deg``."""
    from drake_ivc.robots.ground import cop_tolerance
    from drake_ivc.systems.foot_sensor import FootReading

    foot = FootReading(np.asarray(result.logs["foot"]).T)
    robot = result.balance.robot
    return judge_trace(
        robot.sole, t=result.logs["t"], cop=np.column_stack([foot.cop_x, foot.cop_y]),
        normal_force_N=foot.normal_force_N, tilt_deg=foot.tilt_deg, t_push=t_push,
        flat_deg=tilt_deg, tolerance_m=cop_tolerance(robot, tilt_deg=tilt_deg)["tolerance_m"],
    )  # fmt: skip
