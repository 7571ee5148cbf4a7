"""The reconstructed 7-DOF humanoid (sdf/seven_dof_humanoid.sdf, sdf/README.md)."""

import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant

from drake_ivc.robots.clearance import GroundClearance
from drake_ivc.robots.loading import parse_robot
from drake_ivc.robots.point_masses import CalcPointMassZmpMap, point_masses
from drake_ivc.robots.sole import SolePolygon
from drake_ivc.scenario import load_scenario
from drake_ivc.simulation import simulate

MODEL = "package://drake_ivc/seven_dof_humanoid.sdf"
# The chosen layout's dance margin under perfect tracking, as the search
# reported it (scripts/search_seven_dof_layout.py, sdf/README.md step 7), m.
DANCE_MARGIN_M = 0.04439245


def test_model_loads_cleanly_with_the_thesis_masses(capfd):
    plant = MultibodyPlant(0.0)
    parse_robot(plant, model_file=MODEL, stance_foot_body="foot")
    plant.Finalize()
    assert "warning" not in capfd.readouterr().err.lower()
    masses = point_masses(plant)
    assert [pm.mass for pm in masses] == [1.0] * 8  # table A.3: eight 1 kg masses
    for i in range(1, 8):  # the dance's joint order
        assert plant.GetJointByName(f"q{i}").velocity_start() == i - 1
    np.testing.assert_array_equal(plant.MakeActuationMatrix(), np.eye(7))
    for pm in masses:  # point masses: zero inertia about the CoM
        body = plant.get_body(pm.body_index)
        M = body.default_spatial_inertia().Shift(pm.p_BoBcm_B)
        np.testing.assert_allclose(M.CalcRotationalInertia().CopyToFullMatrix3(), 0, atol=1e-12)


def test_one_second_of_the_dance_runs_without_warnings(capfd):
    result = simulate(load_scenario("seven_dof_dance", ["duration_s=1.0"]))
    assert "warning" not in capfd.readouterr().err.lower()
    assert result.summary["outcome"] == "balanced"
    assert result.summary["final_tracking_error_deg"] < 0.5


def test_dance_margin_regression():
    """Perfect tracking (our own evaluation, not the search's) and the closed
    loop both keep the nominal ZMP inside by the recorded margin."""
    plant = MultibodyPlant(0.0)
    parse_robot(plant, model_file=MODEL, stance_foot_body="foot")
    plant.mutable_gravity_field().set_gravity_vector([0, 0, -9.80665])
    plant.Finalize()
    scenario = load_scenario("seven_dof_dance")
    sole = SolePolygon(vertices=scenario.robot.sole_polygon)
    A = np.radians(scenario.reference.amplitude_deg)
    c = np.radians(scenario.reference.offset_deg)
    w = 2 * math.pi * np.array(scenario.reference.frequency_hz)
    context = plant.CreateDefaultContext()
    masses = point_masses(plant)
    worst = -np.inf
    for t in np.arange(0.0, 1.0, 0.001):  # one period
        plant.SetPositions(context, A * np.sin(w * t) + c)
        plant.SetVelocities(context, A * w * np.cos(w * t))
        zmp = CalcPointMassZmpMap(plant, context, masses).zmp(-A * w**2 * np.sin(w * t))
        worst = max(worst, float(sole.h(zmp).max()))
    assert -worst == pytest.approx(DANCE_MARGIN_M, abs=2e-4)
    run = simulate(load_scenario("seven_dof_dance")).summary
    assert run["corrective_steps"] == 0
    assert -run["max_zmp_violation_m"] == pytest.approx(DANCE_MARGIN_M, abs=1e-3)


def test_fall_monitor_stops_at_the_first_frame_below_ground():
    sets = ["robot.stop_on_foot_unloaded=false", "duration_s=4.0"]
    result = simulate(load_scenario("seven_dof_strong_push", sets))
    assert result.summary["fall_reason"] == "link_below_ground"
    plant = result.balance.plant
    clearance = GroundClearance(plant=plant, stance_foot_body="foot")
    context = plant.CreateDefaultContext()
    logs = result.logs
    heights = []
    for q in logs["q"][-50:]:
        plant.SetPositions(context, q)
        heights.append(clearance.lowest_z(context))
    # Every logged step before the stop is above ground; the stop comes within
    # one control period of the crossing.
    assert min(heights) >= 0.0
    assert heights[-1] < 0.05
    assert result.summary["fall_time_s"] - logs["t"][-1] <= 1e-3 + 1e-9
    # Negative control: the same run without the push does not fall.
    calm = simulate(load_scenario("seven_dof_strong_push", [*sets, "pushes=[]"]))
    assert calm.summary["outcome"] == "balanced"


def check_clearance_bounds(plant, stance_foot_body, rng, trials=400):
    """No body's points sink more than Σ_j D_bj |Δq_j| (the bound that lets the
    monitor skip exact checks), nor any point more than D Σ|Δq|, for random
    pairs of postures near and far apart; returns the tightest ratio seen."""
    clearance = GroundClearance(plant=plant, stance_foot_body=stance_foot_body)
    context = plant.CreateDefaultContext()
    rows = range(len(clearance._frames))
    tight = []
    for _ in range(trials):
        q = rng.uniform(-2.5, 2.5, plant.num_positions())
        dq = rng.normal(0.0, 10 ** rng.uniform(-4, 0), q.shape)
        plant.SetPositions(context, q)
        z = np.array([clearance._lowest_z_of(context, r) for r in rows])
        plant.SetPositions(context, q + dq)
        z_new = np.array([clearance._lowest_z_of(context, r) for r in rows])
        drop_bound = clearance._D @ np.abs(dq)
        assert np.all(z_new >= z - drop_bound - 1e-12)
        assert z_new.min() >= z.min() - clearance._reach * np.abs(dq).sum() - 1e-12
        tight.append(np.max((z - z_new) / drop_bound))
    return clearance, max(tight)


def test_ground_clearance_bound_holds_for_any_motion():
    plant = MultibodyPlant(0.0)
    parse_robot(plant, model_file=MODEL, stance_foot_body="foot")
    plant.Finalize()
    clearance, tight = check_clearance_bounds(plant, "foot", np.random.default_rng(7))
    assert 0.5 < clearance._reach < 20.0  # finite and not vacuous (metres)
    # Per body: tighter than the global bound, and not loose by orders of
    # magnitude.
    assert clearance._D.max() < clearance._reach
    assert tight > 0.2


def test_ground_clearance_bound_counts_offsets_carried_by_welds():
    # MJCF puts a nested body's offset into the weld's own pose, not into
    # its frames; the bound must still cover the head 0.6 m up.
    plant = MultibodyPlant(0.0)
    model = Path(__file__).parent / "data" / "welded_head.xml"
    parse_robot(plant, model_file=str(model), stance_foot_body="foot")
    plant.Finalize()
    clearance = GroundClearance(plant=plant, stance_foot_body="foot")
    assert clearance._reach >= 0.6
    context = plant.CreateDefaultContext()
    crossed = None
    for angle in np.linspace(0.0, 2.0, 201):
        q = np.array([angle])
        plant.SetPositions(context, q)
        if clearance.below_ground(context, q):
            crossed = angle
            break
        assert clearance.lowest_z(context) >= 0.0
    # The head is at z = 0.025 + 0.6 cos q: below ground past acos(−0.025/0.6).
    assert crossed == pytest.approx(math.acos(-0.025 / 0.6), abs=0.011)


def test_skipping_exact_ground_checks_changes_no_fall(monkeypatch):
    sets = ["robot.stop_on_foot_unloaded=false", "duration_s=4.0"]
    skipping = simulate(load_scenario("seven_dof_strong_push", sets))

    def every_step(self, plant_context, q):
        return self.lowest_z(plant_context) < 0.0

    monkeypatch.setattr(GroundClearance, "below_ground", every_step)
    exact = simulate(load_scenario("seven_dof_strong_push", sets))
    assert skipping.summary["fall_reason"] == exact.summary["fall_reason"] == "link_below_ground"
    assert skipping.summary["fall_time_s"] == exact.summary["fall_time_s"]
    np.testing.assert_array_equal(skipping.logs["q"], exact.logs["q"])


def test_a_fall_from_near_rest_is_caught_at_once():
    """Starting still, the skip bound must account for acceleration (q̈ = u):
    the nominal controller drives the knee to 100° and a link into the floor."""
    sets = [
        "controller.mode=nominal",
        "robot.stop_on_foot_unloaded=false",
        "start_on_reference=false",
        "reference.amplitude_deg=[0, 0, 0, 0, 0, 0, 0]",
        "reference.offset_deg=[5, 100, -20, 0, 20, -90, -90]",
        "duration_s=3",
    ]
    result = simulate(load_scenario("seven_dof_dance", sets))
    assert result.summary["fall_reason"] == "link_below_ground"
    plant = result.balance.plant
    clearance = GroundClearance(plant=plant, stance_foot_body="foot")
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, result.logs["q"][-1])
    assert 0.0 <= clearance.lowest_z(context) < 0.05  # stopped at the crossing


def test_joints_starting_at_90_degrees_do_not_trip_the_90_degree_rule():
    s = simulate(
        load_scenario("seven_dof_dance", ["robot.fall_rule=joint_beyond_90deg", "duration_s=1"])
    ).summary
    assert s["outcome"] == "balanced"  # the arms start at −90°


def test_logged_push_force_is_on_the_pulse_steps():
    result = simulate(load_scenario("seven_dof_strong_push", ["duration_s=1.1"]))
    t, f = result.logs["t"], result.logs["push_force"]
    acting = np.linalg.norm(f, axis=1) > 0
    expected = (t >= 1.0 - 1e-12) & (t < 1.01 - 1e-12)
    np.testing.assert_array_equal(acting, expected)
    np.testing.assert_allclose(f[acting].sum(axis=0) * 1e-3, [3.0, 0.0, 0.0], atol=1e-9)
