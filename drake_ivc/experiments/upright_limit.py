"""Thesis 4.1.2: the largest upright start (a, a) that recovers, by
bisection, and where the nominal sine task's ZMP first leaves the sole."""

from __future__ import annotations

from dataclasses import dataclass

from drake_ivc.experiments.experiment import Experiment, RunSummary
from drake_ivc.experiments.sweeps import bisect_upright_limit, nominal_first_exit
from drake_ivc.report.claims import Claim


@dataclass
class FirstExit:
    """Where and when the nominal sine task's ZMP first leaves the sole."""

    t_s: float
    p_WZmp_m: list[float]
    edge: int
    edge_vertices_m: list[list[float]]


@dataclass
class UprightLimit:
    largest_recovering_a_deg: float
    smallest_falling_a_deg: float
    recovering: RunSummary  # the run at the largest recovering a
    falling: RunSummary  # the run at the smallest falling a
    tolerance_deg: float
    nominal_sine_first_exit: FirstExit


def compute(*, tolerance_deg: float) -> UprightLimit:
    bracket = bisect_upright_limit(lo=0.0, hi=30.0, tol=tolerance_deg)
    return UprightLimit(
        largest_recovering_a_deg=bracket["largest_recovering_a_deg"],
        smallest_falling_a_deg=bracket["smallest_falling_a_deg"],
        recovering=RunSummary.of(bracket["recovering"]),
        falling=RunSummary.of(bracket["falling"]),
        tolerance_deg=tolerance_deg,
        nominal_sine_first_exit=FirstExit(**nominal_first_exit()),
    )


def claims(limit: UprightLimit, needed) -> list[Claim]:
    rec, fall = limit.recovering, limit.falling
    ok = (
        rec.corrective_steps > 0
        and rec.outcome == "balanced"
        and fall.outcome == "fell"
        and not fall.zmp_left_sole
    )
    return [
        Claim(
            "4.1.2",
            "Upright from rest at (a, a), W = I: a small a recovers with the corrective "
            "controller used; a slightly larger a falls although the ZMP never leaves the sole.",
            {
                "largest_recovering_a_deg": limit.largest_recovering_a_deg,
                "smallest_falling_a_deg": limit.smallest_falling_a_deg,
                "recovering_corrective_steps": rec.corrective_steps,
                "falling_fall_reason": fall.fall_reason,
                "falling_fall_time_s": fall.fall_time_s,
                "falling_max_zmp_violation_m": fall.max_zmp_violation_m,
            },
            ["fig/fig_4_1_upright_joints.png", "fig/fig_4_1_upright_falling_zmp.png"],
            "reproduced" if ok else "differs",
            f"bisection to {limit.tolerance_deg:g} deg; a fall is a joint beyond 90 deg or "
            "the foot unloaded "
            "(D(u) <= 0, the ground would have to pull)",
        )
    ]


EXPERIMENT = Experiment(
    name="upright_limit",
    scenarios=("two_dof_upright", "two_dof_sine"),
    settings=lambda preset, needed: {"tolerance_deg": preset.upright_tolerance_deg},
    compute=compute,
    result=UprightLimit,
    claims=claims,
    meta=lambda limit: {"largest recovering upright start a (deg)": limit.largest_recovering_a_deg},
)
