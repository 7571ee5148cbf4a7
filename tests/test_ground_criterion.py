"""The limit's ground to-rest criterion (limit/jobs.ground_to_rest,
docs/method.md §13): its CoP tolerance from the contact geometry
(robots/ground.cop_tolerance) checked against numbers written out here and
against the spheres' lowest points of a tilted foot computed from the
plant; a ground run's CoP trace judged with it (passes, the old 1e-6 m rule
fails it, shifted past the tolerance it fails); and the reference held from
a time on (reference.hold_from_s), which makes the ground run follow the
scenario's own run up to the push."""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import DiagramBuilder

from drake_ivc.batch.runner import Task
from drake_ivc.experiments.declarations import Variant
from drake_ivc.limit.ground_criterion import ground_judgement, judge_trace
from drake_ivc.limit.jobs import GROUND_TILT_DEG
from drake_ivc.robots.builder import add_robot
from drake_ivc.robots.ground import cop_tolerance
from drake_ivc.scenario import vary
from drake_ivc.scenario.schema import PushConfig
from drake_ivc.simulation import simulate
from drake_ivc.systems.foot_sensor import FootReading


@pytest.fixture(scope="module")
def seven_dof_ground():
    scenario = Variant("seven_dof_two_pushes", {"robot.contact": "ground"}).build()
    return scenario, add_robot(DiagramBuilder(), robot=scenario.robot, gravity=scenario.gravity)


def test_the_tolerance_is_the_spheres_r_sin_tilt_plus_friction_at_depth(seven_dof_ground):
    _, robot = seven_dof_ground
    tol = cop_tolerance(robot, tilt_deg=0.5)
    # The 7-DOF's foot has no collision geometry: 5 mm spheres at the sole's
    # vertices; μ = 1 (robot.friction); the ground 10⁴ times stiffer than the
    # foot, so a contact point sits δ/10001 below the surface; δ̄ = 1 mm.
    expected = 0.005 * math.sin(math.radians(0.5)) + 1.0 * 1e-3 / 10001
    assert tol["tolerance_m"] == pytest.approx(expected, rel=1e-12)
    assert 43.7e-6 < tol["tolerance_m"] < 43.8e-6
    assert tol["radius_m"] == 0.005 and tol["friction"] == 1.0
    # Tighter flatness, tighter tolerance.
    assert cop_tolerance(robot, tilt_deg=0.1)["tolerance_m"] < tol["tolerance_m"] / 4


def test_a_tilted_foots_contact_points_lie_r_sin_tilt_past_the_edge(seven_dof_ground):
    """The foot turned 0.5° about its +y edge's line (the -y side lifted):
    each sphere's lowest point, from the plant's own geometry poses, lies
    r sin(0.5°) past that edge, no further: inside the tolerance."""
    _, robot = seven_dof_ground
    plant, inspector = robot.sim_plant, robot.scene_graph.model_inspector()
    foot = plant.GetBodyByName(robot.stance_foot_body)
    sole = robot.sole
    edge = int(np.argmax(sole.normals[:, 1]))  # the +y edge, normal (0, 1)
    assert np.allclose(sole.normals[edge], [0.0, 1.0])
    y_edge = sole.offsets[edge]
    theta = math.radians(GROUND_TILT_DEG)
    pivot = RigidTransform([0.0, y_edge, 0.0])
    turn = pivot @ RigidTransform(RotationMatrix.MakeXRotation(-theta)) @ pivot.inverse()
    X_WF = turn @ robot.X_WF_flat
    lowest = []
    for g in plant.GetCollisionGeometriesForBody(foot):
        if inspector.GetProximityProperties(g) is None:
            continue
        r = inspector.GetShape(g).radius()
        centre = X_WF @ inspector.GetPoseInFrame(g).translation()
        lowest.append(centre - [0.0, 0.0, r])
    beyond = np.max(sole.h(np.array(lowest)[:, :2]), axis=1)
    assert beyond.max() == pytest.approx(0.005 * math.sin(theta), rel=1e-6)
    assert beyond.max() <= cop_tolerance(robot, tilt_deg=GROUND_TILT_DEG)["tolerance_m"]


@pytest.fixture(scope="module")
def held_from_start():
    """qp on the ground, the mean posture held from t = 0, through the first
    push (1 s, 2.6 N·s along x): flat, its CoP about 21 µm past the sole at
    1.52 s while the foot rocks 0.26° (a run the old 1e-6 m rule failed)."""
    scenario = Variant(
        "seven_dof_two_pushes",
        {"controller.mode": "qp", "robot.contact": "ground", "reference.amplitude_deg": {},
         "start_on_reference": False, "duration_s": 1.6},
    ).build()  # fmt: skip
    return simulate(scenario)


def test_a_flat_run_passes_and_the_same_trace_shifted_past_the_tolerance_fails(held_from_start):
    result = held_from_start
    assert result.summary["outcome"] == "balanced"
    judged = ground_judgement(result, t_push=3.0, tilt_deg=GROUND_TILT_DEG)
    assert judged["flat"] and judged["cop_inside"] and not judged["failed_before_push"]
    tolerance = judged["cop_tolerance_m"]
    worst = judged["max_cop_beyond_sole_m"]
    # Past the edge by more than the old rule allowed, within r sin(tilt).
    assert 1e-6 < worst < tolerance
    foot = FootReading(np.asarray(result.logs["foot"]).T)
    assert worst <= 0.005 * math.sin(math.radians(float(np.max(foot.tilt_deg)))) + 1e-7
    sole = result.balance.robot.sole
    cop = np.column_stack([foot.cop_x, foot.cop_y])
    trace = dict(t=result.logs["t"], normal_force_N=foot.normal_force_N, tilt_deg=foot.tilt_deg,
                 t_push=3.0, flat_deg=GROUND_TILT_DEG)  # fmt: skip
    assert not judge_trace(sole, cop=cop, tolerance_m=1e-6, **trace)["cop_inside"]
    # The worst sample moved outward along its edge's normal past the tolerance.
    k = int(np.argmax(np.max(sole.h(cop), axis=1)))
    normal = sole.normals[int(np.argmax(sole.h(cop[k])))]
    shifted = cop.copy()
    shifted[k] += (tolerance - worst + 1e-6) * normal
    out = judge_trace(sole, cop=shifted, tolerance_m=tolerance, **trace)
    assert not out["cop_inside"] and out["failed_before_push"]
    inward = cop.copy()
    inward[k] -= 1e-3 * normal
    assert judge_trace(sole, cop=inward, tolerance_m=tolerance, **trace)["cop_inside"]
    # A sample without contact fails, whatever its CoP.
    lifted = np.asarray(foot.normal_force_N, float).copy()
    lifted[len(lifted) // 2] = 0.5
    assert not judge_trace(sole, cop=cop, tolerance_m=tolerance,
                           **{**trace, "normal_force_N": lifted})["cop_inside"]  # fmt: skip


def _run(changes):
    return simulate(Variant("two_dof_sine", {"duration_s": 1.0, **changes}).build())


def test_the_reference_held_from_a_time_follows_the_sine_before_and_the_offset_after():
    plain = _run({})
    later = _run({"reference.hold_from_s": 5.0})  # after the run's end
    for name in ("q", "qdot", "u", "q_des"):
        assert np.array_equal(plain.logs[name], later.logs[name]), name
    held = _run({"reference.hold_from_s": 0.5})
    t = np.asarray(held.logs["t"])
    before = t < 0.5 - 1e-9
    assert np.array_equal(held.logs["q"][before], plain.logs["q"][before])
    assert np.array_equal(held.logs["q_des"][before], plain.logs["q_des"][before])
    offset = np.radians(held.scenario.reference.offset_deg)
    assert np.array_equal(held.logs["q_des"][~before], np.tile(offset, (int((~before).sum()), 1)))
    assert not np.allclose(held.logs["q"][~before], plain.logs["q"][~before])
    # A scenario field: in the stored runs' keys.
    assert Task.of(held.scenario).key != Task.of(plain.scenario).key


def test_a_reference_held_before_the_last_push_ends_can_stop_settled():
    push = PushConfig(time_s=0.2, impulse_Ns=[0.05, 0.0, 0.0], duration_s=0.01,
                      body="pendulum", p_BoBq_B=[0.0, 0.0, 0.0])  # fmt: skip
    pushed = {"pushes": [push], "stop_when_settled_deg": 0.5, "duration_s": 12.0}
    dancing = simulate(Variant("two_dof_sine", pushed).build())
    assert dancing.summary["settled_s"] is None  # the dance never settles
    held = simulate(Variant("two_dof_sine", {**pushed, "reference.hold_from_s": 0.2}).build())
    assert held.summary["settled_s"] is not None and held.summary["settled_s"] > 0.21
    # Held only after the last push's end: the settle rule cannot trust it.
    late = vary(held.scenario, {"reference.hold_from_s": 0.5, "duration_s": 1.0})
    assert simulate(late).summary["settled_s"] is None
