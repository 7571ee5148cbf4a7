"""Every robot of the registry with a one-leg scenario (the report's
"Robots" section): under nominal control its welded ZMP leaves the sole;
under invariance control the welded ZMP stays on the sole and, on real
ground, the foot stays flat (tilt < 0.5°). Each runs 1.5 s here (its first
swing's peak is at 0.5 s; human_description's nominal ZMP first leaves the
sole at 1.385 s, towards the heel), the whole scenario in the report."""

import pytest

from drake_ivc.experiments import robot_registry
from drake_ivc.simulation import simulate

ROBOTS = robot_registry.having("one_leg")
SECONDS = 1.5


def test_the_registry_has_every_published_humanoid():
    assert {"g1", "talos", "romeo", "icub", "human_description", "alexander"} <= set(ROBOTS)


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_invariance_holds_where_nominal_control_leaves_the_sole(name):
    variant = ROBOTS[name]
    run = {
        (mode, contact): simulate(
            variant.build(
                {"duration_s": SECONDS, "controller.mode": mode, "robot.contact": contact}
            )
        ).summary
        for mode, contact in (("nominal", "welded"), ("invariance", "welded"),
                              ("invariance", "ground"))
    }  # fmt: skip
    nominal, welded, ground = run.values()
    assert nominal["zmp_left_sole"] and nominal["max_zmp_violation_m"] > 1e-3
    assert welded["outcome"] == "balanced" and not welded["zmp_left_sole"]
    assert welded["corrective_steps"] > 0  # the filter had something to do
    assert ground["outcome"] == "balanced" and ground["max_foot_tilt_deg"] < 0.5
