"""The stance foot on real ground (robot.contact: ground): the discrete
plant against the continuous one, the ground against a weld, what the plant
measures against independent calculations, and the fall reasons."""

import json

import numpy as np
import pytest

from drake_ivc.cli import main
from drake_ivc.scenario import load_scenario
from drake_ivc.simulation import simulate
from drake_ivc.systems.foot_sensor import FootReading

GROUND = "robot.contact=ground"


@pytest.fixture(scope="module")
def dance_runs():
    """2 s of seven_dof_dance: continuous welded, discrete welded (1 ms),
    on the ground (1 ms)."""
    base = ["duration_s=2.0"]
    return {
        "continuous": simulate(load_scenario("seven_dof_dance", base)),
        "discrete": simulate(load_scenario("seven_dof_dance", [*base, "robot.time_step_s=0.001"])),
        "ground": simulate(load_scenario("seven_dof_dance", [*base, GROUND])),
    }


def test_done_when_the_dance_stands_flat_on_the_ground(capsys):
    assert main(["run", "seven_dof_dance", "--set", GROUND, "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["outcome"] == "balanced"
    assert summary["max_foot_tilt_deg"] < 0.5 and summary["max_cop_error_m"] < 0.005
    # Welded: the ground keys are null.
    assert main(["run", "two_dof_sine", "--set", "duration_s=0.1", "--json"]) == 0
    welded = json.loads(capsys.readouterr().out)
    assert welded["max_foot_tilt_deg"] is None and welded["foot_slip_m"] is None


def test_continuous_against_discrete_welded_is_the_integrators_share(dance_runs):
    """The same welded robot, RK3 against the discrete plant's semi-implicit
    Euler at the same 1 ms step: q̈ = u holds in both, the discretisation
    differs by O(h) per unit time. Measured: 1.9e-3 rad over 2 s (the arms'
    20° swings), twice the contact's share below."""
    a, b = dance_runs["continuous"].logs["q"], dance_runs["discrete"].logs["q"]
    difference = np.abs(a - b).max()
    assert 1e-4 < difference < 5e-3, difference


def test_discrete_plant_applies_the_decision_of_its_step(dance_runs):
    """With the discrete welded plant, (v_{k+1} − v_k)/h = u_k: the u logged
    at t_k is the one the plant stepped with (a one-step lag would fail)."""
    logs = dance_runs["discrete"].logs
    qdd = np.diff(logs["qdot"], axis=0) / 1e-3
    np.testing.assert_allclose(qdd, logs["u"][:-1], atol=1e-6)
    assert np.abs(qdd - logs["u"][1:]).max() > 1e-3  # the negative control


def test_ground_against_discrete_welded_is_the_contacts_share(dance_runs):
    """Same plant step, the foot on the ground instead of welded: the joints
    within 1e-3 rad over 2 s, the plant's CoP within 2 mm of the ZMP the
    controller predicts for the applied u."""
    welded, ground = dance_runs["discrete"], dance_runs["ground"]
    assert np.abs(welded.logs["q"] - ground.logs["q"]).max() < 1e-3
    foot = FootReading(ground.logs["foot"].T)
    cop = np.column_stack([foot.cop_x, foot.cop_y])
    assert np.linalg.norm(cop - ground.logs["zmp_applied"], axis=1).max() < 0.002
    # Measured 6.2e-5 m, the first step's: the foot starts settled on the
    # plane of penetrations that carries the first decision's ZMP (0.97 mm
    # with the weight shared evenly).
    assert ground.summary["max_cop_error_m"] < 2e-4


def test_the_cop_is_that_of_the_contact_points():
    """FootSensor's CoP (the contact wrench on the floating foot, from the
    generalized contact forces) against Σ p f_z / Σ f_z over ContactResults'
    point pairs, at sampled steps of a tilting run."""
    from pydrake.systems.analysis import Simulator

    from drake_ivc.diagram import build_diagram

    scenario = load_scenario("two_dof_sine", [GROUND, "controller.mode=nominal"])
    balance = build_diagram(scenario)
    simulator = Simulator(balance.diagram)
    context = simulator.get_mutable_context()
    balance.configure(context, scenario)
    sim = balance.sim_plant
    sim_context = sim.GetMyContextFromRoot(context)
    sensor_context = balance.foot_sensor.GetMyContextFromRoot(context)
    checked = 0
    for t in np.arange(0.1, 1.2, 0.1):
        simulator.AdvanceTo(t)
        results = sim.get_contact_results_output_port().Eval(sim_context)
        f_z = np.array(
            [
                abs(results.point_pair_contact_info(i).contact_force()[2])
                for i in range(results.num_point_pair_contacts())
            ]
        )
        points = np.array(
            [
                results.point_pair_contact_info(i).contact_point()[:2]
                for i in range(results.num_point_pair_contacts())
            ]
        )
        reading = FootReading(balance.foot_sensor.GetOutputPort("reading").Eval(sensor_context))
        expected = f_z @ points / f_z.sum()
        # The points lie 0.05 mm below z = 0: friction's moment arm (µm).
        np.testing.assert_allclose([reading.cop_x, reading.cop_y], expected, atol=2e-5)
        assert reading.normal_force_N == pytest.approx(f_z.sum(), rel=1e-6)
        checked += 1
    assert checked == 11


def test_the_foot_starts_settled_not_dropped():
    """Held still at its start, the foot neither bounces nor sinks: its
    resting penetration is set before t = 0."""
    r = simulate(
        load_scenario(
            "two_dof_upright",
            [GROUND, "controller.mode=nominal", "initial_q_deg=[0, 0]", "duration_s=0.3"],
        )
    )
    foot = FootReading(r.logs["foot"].T)
    assert np.max(foot.tilt_deg) < 1e-2
    assert np.max(foot.lift_m) < 1e-6
    weight = 6.0 * 9.81
    np.testing.assert_allclose(foot.normal_force_N, weight, rtol=0.01)


def test_nominal_control_tips_the_foot_and_a_margin_keeps_it_flat():
    """Negative control: from (9°, 9°) the nominal command's ZMP leaves the
    sole and the foot tips past 5°; Algorithm 2 with a 3 mm margin keeps the
    same task flat (it may still fall otherwise: its ZMP is inside)."""
    start = ["initial_q_deg=[9, 9]", GROUND]
    nominal = simulate(load_scenario("two_dof_upright", [*start, "controller.mode=nominal"]))
    assert nominal.summary["zmp_left_sole"]
    assert nominal.summary["fall_reason"] == "foot_tipped"
    held = simulate(load_scenario("two_dof_upright", [*start, "controller.margin_m=0.003"]))
    assert not held.summary["zmp_left_sole"]
    assert held.summary["fall_reason"] != "foot_tipped"
    assert held.summary["max_foot_tilt_deg"] < 0.5


def test_halving_the_plant_step_changes_no_outcome():
    for name in ("two_dof_sine", "two_dof_upright", "seven_dof_strong_push"):
        outcomes = [
            simulate(load_scenario(name, [GROUND, f"robot.time_step_s={h}"])).summary
            for h in (1e-3, 5e-4)
        ]
        assert outcomes[0]["outcome"] == outcomes[1]["outcome"], name
        assert outcomes[0]["fall_reason"] == outcomes[1]["fall_reason"], name


def test_too_little_friction_is_a_slip_not_a_crash():
    r = simulate(load_scenario("seven_dof_strong_push", [GROUND, "robot.friction=0.05"]))
    assert r.summary["fall_reason"] == "foot_slipped"
    # The logs end one step before the one the monitor stopped at.
    assert r.summary["foot_slip_m"] > 0.9 * 0.005
    # With the default friction the same push tips the foot instead.
    grip = simulate(load_scenario("seven_dof_strong_push", [GROUND]))
    assert grip.summary["fall_reason"] == "foot_tipped"


def test_a_plant_step_that_does_not_divide_the_period_is_one_line(capsys):
    assert main(["run", "two_dof_sine", "--set", GROUND, "--set", "robot.time_step_s=0.003"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "must divide controller.period_s" in err[0]


def test_qp_contact_wrench_rows_hold_the_friction_cone_and_agree_with_a_solver(rng):
    """On the 7-DOF robot's own ZMP model at random states: the wrench map's
    CoP is the ZMP map's (an independent product of the same dynamics), and
    the QP with the friction-pyramid and yaw rows (μ = 0.2, so that they
    bind) gives Drake MathematicalProgram's optimum and keeps the rows."""
    from pydrake.solvers import MathematicalProgram, Solve

    from drake_ivc.diagram import build_diagram
    from drake_ivc.systems.qp import contact_wrench_constraints, qp_filter, zmp_constraints

    balance = build_diagram(load_scenario("seven_dof_dance", [GROUND, "controller.mode=qp"]))
    robot = balance.robot
    model = robot.zmp_model("point_mass")
    sole = robot.sole
    centre = sole.area_centroid()
    contact = dict(
        friction=0.2, p_WFo=model.p_WFo, centre=centre,
        yaw_radius_m=float(-np.max(sole.h(centre))),
    )  # fmt: skip
    offset = np.radians([5, 20, -20, 0, 20, -90, -90])
    bound, checked = 0, 0
    for _ in range(30):
        x = np.concatenate([offset + rng.uniform(-0.3, 0.3, 7), rng.uniform(-1, 1, 7)])
        zmp_map = model.calc(x)
        W_u, w_0 = model.calc_wrench(x)
        u_nom = rng.normal(size=7) * 20
        # The wrench's CoP on the ground is the map's ZMP.
        w = W_u @ u_nom + w_0
        n_O = w[:3] + np.cross(model.p_WFo, w[3:])
        np.testing.assert_allclose([-n_O[1] / w[5], n_O[0] / w[5]], zmp_map.zmp(u_nom), atol=1e-9)
        A_w, b_w = contact_wrench_constraints(W_u, w_0, **contact)
        weights = np.ones(7)
        u, _, feasible = qp_filter(zmp_map, sole, u_nom=u_nom, weights=weights, wrench=(A_w, b_w))
        A, b = zmp_constraints(zmp_map, sole, margin_m=0.0, min_normal_force_N=1.0)
        prog = MathematicalProgram()
        v = prog.NewContinuousVariables(7)
        prog.AddQuadraticCost(2 * np.eye(7), -2 * u_nom, v)
        prog.AddLinearConstraint(np.vstack([A, A_w]), np.full(len(b) + len(b_w), -np.inf),
                                 np.concatenate([b, b_w]), v)  # fmt: skip
        result = Solve(prog)
        assert result.is_success() == feasible
        if not feasible:
            continue
        checked += 1
        np.testing.assert_allclose(u, result.GetSolution(v), atol=1e-5)
        assert np.all(A_w @ u <= b_w + 1e-8)
        bound += bool(np.any(A_w @ u_nom > b_w))
    assert checked >= 10 and bound >= 5  # the rows were binding, not idle


def test_g1_as_published_stands_on_its_own_foot_spheres():
    """The published G1 on the ground: its four foot spheres are the contact
    (no spheres added), and the dance keeps the foot flat."""
    r = simulate(load_scenario("g1_one_leg_dance", [GROUND, "duration_s=1.5"]))
    assert r.balance.robot.contact_points_F.shape[1] == 4
    assert r.summary["outcome"] == "balanced" and r.summary["corrective_steps"] > 0
    assert r.summary["max_foot_tilt_deg"] < 0.5 and r.summary["max_cop_error_m"] < 0.002
