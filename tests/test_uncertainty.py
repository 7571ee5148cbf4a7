"""The uncertainty block (issue 23, docs/method.md §14): neutral is today's
path bit for bit; the noise is seeded and lives in the Context; the delays
are exactly k control periods; the model error reaches the simulated plant
and not the controller; bad input gets one clear error."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, ZeroOrderHold

from drake_ivc.diagram import _add_sensing, build_diagram, structure_key
from drake_ivc.errors import ScenarioError
from drake_ivc.scenario import load_scenario
from drake_ivc.simulation import simulate

SHORT = ["duration_s=0.3"]
# Every key of the block at its neutral value, given explicitly.
NEUTRAL = [
    "uncertainty.estimated_state=false",
    "uncertainty.mass_scale=1",
    "uncertainty.inertia_scale={pendulum: 1}",
    "uncertainty.com_shift_m=[0, 0, 0]",
    "uncertainty.sole_offset_m=[0, 0]",
    "uncertainty.q_noise_deg=0",
    "uncertainty.qdot_noise_deg_s=0",
    "uncertainty.q_bias_deg=0",
    "uncertainty.seed=7",
    "uncertainty.delay_periods=0",
    "uncertainty.actuation_delay_periods=0",
    "uncertainty.torque_lag_s=0",
    "uncertainty.torque_noise_Nm=0",
    "uncertainty.friction=0",
    "uncertainty.ground_tilt_deg=[0, 0]",
]


def _assert_same_logs(a, b):
    assert a.keys() == b.keys()
    for name in a:
        assert np.array_equal(a[name], b[name], equal_nan=True), name


def test_a_neutral_block_is_todays_path_bit_for_bit():
    plain = load_scenario("two_dof_sine", SHORT)
    neutral = load_scenario("two_dof_sine", SHORT + NEUTRAL)
    assert not neutral.uncertainty.active
    assert structure_key(neutral) == structure_key(plain)
    a, b = simulate(plain), simulate(neutral)
    _assert_same_logs(a.logs, b.logs)
    assert "uncertainty" not in b.details and "q_estimated" not in b.logs
    # Negative control: any one entry off neutral takes the other path.
    moved = simulate(load_scenario("two_dof_sine", SHORT + ["uncertainty.estimated_state=true"]))
    assert "q_estimated" in moved.logs
    assert not np.array_equal(moved.logs["tau"], a.logs["tau"])


NOISY = SHORT + ["uncertainty.q_noise_deg=0.05", "uncertainty.qdot_noise_deg_s=0.5"]


def test_the_noise_is_seeded_and_lives_in_the_context():
    one = load_scenario("two_dof_sine", NOISY + ["uncertainty.seed=1"])
    two = load_scenario("two_dof_sine", NOISY + ["uncertainty.seed=2"])
    assert structure_key(one) == structure_key(two)
    first, again, other = simulate(one), simulate(one), simulate(two)
    _assert_same_logs(first.logs, again.logs)
    assert not np.array_equal(first.logs["q_estimated"], other.logs["q_estimated"])
    # The noise is what it says: x̂ − x has the asked standard deviation.
    noise_deg = np.degrees(first.logs["q_estimated"] - first.logs["q"])
    assert 0.04 < noise_deg.std() < 0.06
    # One diagram serves both seeds (the seed is a parameter of its Context).
    reused = simulate(two, balance=first.balance)
    _assert_same_logs(reused.logs, other.logs)


@pytest.mark.parametrize("periods", [1, 3])
def test_a_step_reaches_the_controllers_input_exactly_k_periods_later(periods):
    """A step in q between t_10 and t_11 is first read by a system updating
    at t_{11+k}: the sensing chain alone, read as the switch reads it."""
    period, n = 0.001, 2
    builder = DiagramBuilder()
    step = builder.AddSystem(ConstantVectorSource(np.zeros(2 * n)))
    hold, _ = _add_sensing(
        builder, step.get_output_port(), size=2 * n, period_s=period, delay_periods=periods
    )
    reader = builder.AddSystem(ZeroOrderHold(period, 2 * n))  # what an update at t_k reads
    builder.Connect(hold.GetOutputPort("y"), reader.get_input_port())
    logger = LogVectorOutput(reader.get_output_port(), builder, publish_period=period)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    source_context = step.GetMyMutableContextFromRoot(context)
    simulator.AdvanceTo(0.0105)
    step.get_mutable_source_value(source_context).SetFromVector(np.full(2 * n, 1.0))
    simulator.AdvanceTo(0.030)
    data = logger.FindLog(context).data()[0]
    # The reader's sample at t_j shows what it read at t_{j−1}.
    first_read = int(np.flatnonzero(data > 0.5)[0]) - 1
    assert first_read == 11 + periods


@pytest.mark.parametrize("periods", [1, 4])
def test_the_delays_in_a_run_are_exactly_k_periods(periods):
    run = simulate(
        load_scenario(
            "two_dof_sine",
            SHORT + [f"uncertainty.delay_periods={periods}", "initial_qdot_deg_s=[20, -30]"],
        )
    )
    logs = run.logs
    np.testing.assert_array_equal(logs["q_estimated"][periods:], logs["q"][:-periods])
    np.testing.assert_array_equal(logs["qdot_estimated"][periods:], logs["qdot"][:-periods])
    # Before the first samples arrive the buffer holds the start.
    np.testing.assert_array_equal(
        logs["q_estimated"][:periods], np.tile(logs["q"][0], (periods, 1))
    )
    run = simulate(
        load_scenario("two_dof_sine", SHORT + [f"uncertainty.actuation_delay_periods={periods}"])
    )
    logs = run.logs
    np.testing.assert_array_equal(logs["tau_plant"][periods:], logs["tau_applied"][:-periods])
    # Negative control: no delay, the estimate is the state itself.
    logs = simulate(
        load_scenario("two_dof_sine", SHORT + ["uncertainty.estimated_state=true"])
    ).logs
    np.testing.assert_array_equal(logs["q_estimated"], logs["q"])
    np.testing.assert_array_equal(logs["tau_plant"], logs["tau_applied"])


def test_the_model_error_changes_the_plant_and_not_the_controller():
    scenario = load_scenario("seven_dof_dance", ["duration_s=0.05", "uncertainty.mass_scale=1.2"])
    run = simulate(scenario)
    balance = run.balance
    controller, sim = balance.plant, balance.sim_plant
    assert controller is not sim
    nominal = build_diagram(load_scenario("seven_dof_dance", ["duration_s=0.05"])).plant
    q = run.logs["q"][-1]
    root = balance.diagram.CreateDefaultContext()
    balance.configure(root, scenario)
    sim_context = sim.GetMyMutableContextFromRoot(root)
    sim.SetPositions(sim_context, q)
    controller_context, nominal_context = (
        controller.CreateDefaultContext(),
        nominal.CreateDefaultContext(),
    )
    controller.SetPositions(controller_context, q)
    nominal.SetPositions(nominal_context, q)
    M_nominal = nominal.CalcMassMatrix(nominal_context)
    np.testing.assert_array_equal(controller.CalcMassMatrix(controller_context), M_nominal)
    np.testing.assert_allclose(sim.CalcMassMatrix(sim_context), 1.2 * M_nominal, rtol=1e-12)
    # The computed torque the run applied is the nominal model's, at x̂.
    logs = run.logs
    for k in (0, len(logs["t"]) // 2):
        nominal.SetPositionsAndVelocities(
            nominal_context, np.concatenate([logs["q_estimated"][k], logs["qdot_estimated"][k]])
        )
        M = nominal.CalcMassMatrix(nominal_context)
        n = nominal.CalcBiasTerm(nominal_context) - nominal.CalcGravityGeneralizedForces(
            nominal_context
        )
        np.testing.assert_allclose(logs["tau"][k], M @ logs["u"][k] + n, rtol=1e-9, atol=1e-9)
    # details.json: each link as applied, read back from the run's Context.
    links = {link["link"]: link for link in run.details["uncertainty"]["links"]}
    torso = links["torso"]
    assert torso["mass_kg"] == pytest.approx(1.2 * torso["nominal_mass_kg"], rel=1e-12)


def test_a_com_shift_moves_the_true_zmp_and_not_the_belief():
    """Welded, at L0 the true ZMP (the weld's reaction) is the belief up to
    the hold's own effect; with every CoM moved 1 cm forward the belief of
    the first step is the same (the controller is not told) and the truth
    is not: the held torques fix the ankle's moment, so only the foot's own
    weight moves it at once (by about m_foot / m · 1 cm)."""
    base = ["duration_s=0.2", "reference.amplitude_deg=[0, 0]", "initial_q_deg=[3, -3]"]
    l0 = simulate(load_scenario("two_dof_upright", base + ["uncertainty.estimated_state=true"]))
    gap = np.linalg.norm(l0.logs["zmp_true"] - l0.logs["zmp_applied"], axis=1)
    assert np.nanmax(gap) < 1e-4
    shifted = simulate(
        load_scenario("two_dof_upright", base + ["uncertainty.com_shift_m=[0.01, 0, 0]"])
    )
    np.testing.assert_array_equal(shifted.logs["zmp_applied"][0], l0.logs["zmp_applied"][0])
    dx = shifted.logs["zmp_true"][0, 0] - l0.logs["zmp_true"][0, 0]
    assert 5e-4 < dx < 0.01


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("uncertainty.mass_scale=0", r"uncertainty.mass_scale must be > 0"),
        ("uncertainty.com_shift_m=[0.01, 0]", r"com_shift_m must be a 3-vector"),
        ("uncertainty.delay_periods=-1", r"uncertainty.delay_periods must be >= 0"),
        ("uncertainty.q_noise_deg=-0.1", r"uncertainty.q_noise_deg must be >= 0"),
        ("uncertainty.ground_tilt_deg=[60, 0]", r"ground_tilt_deg must be within"),
        ("uncertainty.friction=0.5", r"uncertainty.friction applies on the ground"),
        ("uncertainty.wind=1", r"unknown scenario key 'uncertainty.wind'"),
        ("uncertainty.seed=1.5", r"uncertainty.seed: expected an integer"),
    ],
)
def test_bad_uncertainty_is_refused_naming_the_key(override, message):
    with pytest.raises(ScenarioError, match=message):
        load_scenario("two_dof_sine", [override])


def test_an_unknown_link_gets_a_did_you_mean():
    scenario = load_scenario("two_dof_sine", ["uncertainty.mass_scale={pendlum: 1.1}"])
    with pytest.raises(ScenarioError, match=r"no link 'pendlum' \(did you mean 'pendulum'"):
        build_diagram(scenario)


def test_a_resolved_scenario_with_maps_by_name_loads_again(tmp_path):
    """The typed dump tags a Union's map (!dict): scenario.yaml of a run
    with scales, shifts and gains by name reads back the same."""
    from drake_ivc.scenario import dump_scenario, scenario_to_data

    scenario = load_scenario(
        "two_dof_sine",
        [
            "controller.kp={q2: 50}",
            "uncertainty.mass_scale={pendulum: 1.1}",
            "uncertainty.com_shift_m={foot: [0, 0.01, 0]}",
            "uncertainty.q_bias_deg={q1: 0.2}",
        ],
    )
    path = tmp_path / "scenario.yaml"
    path.write_text(dump_scenario(scenario))
    assert scenario_to_data(load_scenario(str(path))) == scenario_to_data(scenario)


def test_a_shrunk_real_sole_judges_the_truth_against_the_inset_polygon():
    """two_dof_sine holds its ZMP on the sole's edge: against a real sole
    5 mm smaller the truth is outside by 5 mm more (the inset's
    half-planes n_i·r ≤ d_i − s, none of the thesis sole's edges vanishing
    at 5 mm), and the run would tip; the belief is unchanged."""
    shrink = 0.005
    base = ["duration_s=1.0", "uncertainty.estimated_state=true"]
    plain = simulate(load_scenario("two_dof_sine", base))
    shrunk = simulate(load_scenario("two_dof_sine", [*base, f"uncertainty.sole_shrink_m={shrink}"]))
    np.testing.assert_array_equal(shrunk.logs["zmp_applied"], plain.logs["zmp_applied"])
    sole = plain.balance.sole
    assert len(sole.inset(shrink).vertices) == len(sole.vertices)
    loaded = ~shrunk.logs["foot_unloaded"]
    h = np.max(sole.h(shrunk.logs["zmp_true"][loaded]), axis=1) + shrink
    assert shrunk.summary["max_zmp_violation_m"] == pytest.approx(float(np.max(h)), abs=1e-12)
    # L0 leaves the sole by the hold's few µm alone (method.md §14), the
    # shrunk sole by 5 mm more.
    assert plain.summary["max_zmp_violation_m"] < 1e-5
    assert shrunk.summary["outcome"] == "would_tip"
    assert shrunk.summary["max_zmp_violation_m"] == pytest.approx(
        plain.summary["max_zmp_violation_m"] + shrink, abs=1e-9
    )
    real = np.array(shrunk.details["uncertainty"]["real_sole_polygon_W"])
    assert np.max(sole.h(real)) == pytest.approx(-shrink, abs=1e-12)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["robot.contact=ground", "uncertainty.sole_shrink_m=0.005"],
         r"uncertainty.sole_shrink_m applies to the welded foot"),
        (["robot.contact=ground", "uncertainty.sole_offset_m=[0.01, 0]"],
         r"uncertainty.sole_offset_m applies to the welded foot"),
        (["uncertainty.sole_shrink_m=-0.001"], r"uncertainty.sole_shrink_m must be >= 0"),
    ],
)  # fmt: skip
def test_the_real_sole_is_refused_where_it_cannot_apply(overrides, message):
    with pytest.raises(ScenarioError, match=message):
        load_scenario("two_dof_sine", overrides)


def test_a_shrink_that_leaves_no_sole_exits_2(capsys):
    from drake_ivc.cli import main

    assert main(["run", "two_dof_sine", "--set", "uncertainty.sole_shrink_m=0.2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sole_shrink_m=0.2 leaves no sole" in err[0]
