"""The limit of balance: the trajectory optimizer against independent
calculations (the LIP's m·ω·d, finite differences, the Drake plant), its
certificate, and the outer bounds against a simulated LIP plus flywheel."""

import math
from pathlib import Path

import numpy as np
import pytest

from drake_ivc.experiments import robot_registry
from drake_ivc.limit import jobs
from drake_ivc.limit.bounds import flywheel_growth, lip_bound
from drake_ivc.limit.certificate import check_fine, replay
from drake_ivc.limit.kernel import limit_basin, limit_push
from drake_ivc.limit.transcription import Trajectory, solve_recovery
from drake_ivc.robots.sole import SolePolygon
from drake_ivc.scenario import load_scenario, vary

SDF = Path(__file__).resolve().parents[1] / "sdf" / "two_dof_pendulum.sdf"
G = 9.80665
M, H_ANKLE, L = 5.0, 0.025, 0.4  # the pendulum's point mass, ankle height, leg
D = 0.01  # the small sole's half width: the LIP's d


@pytest.fixture(scope="module")
def lip_scenario(tmp_path_factory):
    """A point mass on a massless leg (the 2-DOF pendulum with a massless
    foot) on a 2 cm square sole, pushed at the mass at 0.05 s."""
    folder = tmp_path_factory.mktemp("lip")
    text = SDF.read_text().replace("<mass>1.0</mass>", "<mass>0.0</mass>", 1)
    (folder / "lip.sdf").write_text(text)
    # The report's 2-DOF push (at the mass, 0.05 s, from rest upright).
    variant, _ = robot_registry.having("limit_push")["two_dof"]
    return variant.build(
        {
            "name": "lip",
            "robot.model_file": str(folder / "lip.sdf"),
            "robot.sole_polygon": [[-D, -D], [D, -D], [D, D], [-D, D]],
            "limit.horizon_s": 4.0,
            "limit.margin_m": 0.0001,
        }
    )


def test_lip_push_limit_matches_m_omega_d(lip_scenario, tmp_path):
    omega = math.sqrt(G / (H_ANKLE + L))
    expected = M * omega * D  # 0.240 N·s
    table = limit_push(
        lip_scenario, directions=1, modes=(), tol=0.002, store=tmp_path, workers=1,
        progress=False,
    )  # fmt: skip
    row = table["directions"][0]
    assert row["reduced_model_bounds"]["lip_bound_Ns"] == pytest.approx(expected, rel=1e-6)
    assert row["kernel_Ns"] == pytest.approx(expected, rel=0.05)
    assert row["kernel_finder"] == "optimizer"
    assert row["kernel_optimizer_Ns"] == row["kernel_Ns"]
    assert not row["kernel_capped"]
    # The smallest certified out: above the kernel, within 5 % of m ω d.
    assert row["outer_Ns"] == pytest.approx(expected, rel=0.05)
    assert row["kernel_Ns"] < row["outer_Ns"]
    assert row["unknown_Ns"] == [row["kernel_Ns"], row["outer_Ns"]]
    assert row["outer_certificate"]["kind"] in ("energy", "beyond")


def test_far_beyond_the_bound_the_optimizer_finds_nothing(lip_scenario):
    omega = math.sqrt(G / (H_ANKLE + L))
    answer = jobs.run_job(
        lip_scenario,
        {"kind": "push", "push": 0, "angle_deg": 90.0, "impulse_Ns": 4 * M * omega * D},
    )
    # Not found is unknown, never out (out is limit/outer.py's).
    assert answer["recoverable"] is False and answer["verdict"] == "unknown"
    assert answer["found"] is False


@pytest.fixture(scope="module")
def solved():
    """A fast forward start of the 2-DOF pendulum, recovered."""
    scenario = load_scenario("two_dof_upright")
    robot, zmp_model, problem, rows, _, _ = jobs.models(scenario, margin_m=0.001)
    x0 = np.radians([0.0, 10.0, 0.0, 60.0])
    result = solve_recovery(problem, rows, x0)
    assert result.found
    return scenario, robot, zmp_model, problem, rows, result.trajectory


def test_rows_and_gradient_against_the_float_model(solved):
    scenario, robot, zmp_model, problem, rows, _ = solved
    rng = np.random.default_rng(7)
    sole = robot.sole
    for _ in range(5):
        q, v, u = rng.uniform(-0.4, 0.4, 2), rng.uniform(-2, 2, 2), rng.uniform(-20, 20, 2)
        c, J = rows.eval(q, v, u)
        # The edges' rows are D (h_i + margin) / (weight · 1 cm), h from the float map.
        zmp_map = zmp_model.calc(np.concatenate([q, v]))
        ND = zmp_map.ND_u @ u + zmp_map.ND_0
        h = sole.h(ND[:2] / ND[2]) + problem.margin_m
        np.testing.assert_allclose(
            c[: sole.num_edges], ND[2] * h / (problem.weight_N * 0.01), rtol=1e-9, atol=1e-12
        )
        assert c[sole.num_edges] == pytest.approx(
            (problem.min_normal_force_N - ND[2]) / problem.weight_N
        )
        # The Jacobian against central differences.
        z = np.concatenate([q, v, u])
        step = 1e-6
        for i in range(6):
            dz = np.zeros(6)
            dz[i] = step
            hi = rows.eval(*np.split(z + dz, 3))[0]
            lo = rows.eval(*np.split(z - dz, 3))[0]
            np.testing.assert_allclose(J[:, i], (hi - lo) / (2 * step), rtol=1e-5, atol=1e-7)


def test_certificate_passes_and_the_trajectory_is_exact(solved):
    scenario, robot, zmp_model, problem, _, trajectory = solved
    fine = check_fine(
        trajectory, problem=problem, zmp_model=zmp_model, sole=robot.sole, clearance=None,
        plant=robot.plant,
    )  # fmt: skip
    assert fine.passed, fine.reason
    assert fine.worst_zmp_h_m <= 0.0
    played = replay(trajectory, scenario=scenario, problem=problem, zmp_model=zmp_model)
    assert played.passed, played.reason
    n = 2
    q, v = played.final_state[:n], played.final_state[n:]
    assert np.max(np.abs(q - problem.q_mean)) <= problem.rest_q_rad
    assert np.max(np.abs(v)) <= problem.rest_v_rad_s


def test_open_loop_replay_of_u_keeps_the_zmp_on_the_sole(solved):
    """The first 0.4 s through the Drake plant with u(t) alone (one control
    period held, no feedback): the ZMP stays on the sole and the plant follows
    the knots' exact double-integrator states."""
    scenario, robot, zmp_model, problem, _, trajectory = solved
    k = int(np.searchsorted(trajectory.t, 0.4))
    short = Trajectory(
        t=trajectory.t[: k + 1], q=trajectory.q[: k + 1], v=trajectory.v[: k + 1],
        u=trajectory.u[:k],
    )  # fmt: skip
    played = replay(short, scenario=scenario, problem=problem, zmp_model=zmp_model, kp=0.0, kd=0.0)
    assert played.worst_zmp_h_m <= 1e-6
    assert played.reason in ("", "not at rest at the horizon")
    np.testing.assert_allclose(played.final_state[:2], short.q[-1], atol=2e-3)


def test_fine_check_catches_a_zmp_between_knots(solved):
    scenario, robot, zmp_model, problem, _, trajectory = solved
    bad = Trajectory(t=trajectory.t, q=trajectory.q, v=trajectory.v, u=trajectory.u.copy())
    bad.u[3] += [0.0, -80.0]  # a hard backward swing: the ZMP leaves by the toe
    bad = bad.rolled_out()
    fine = check_fine(
        bad, problem=problem, zmp_model=zmp_model, sole=robot.sole, clearance=None,
        plant=robot.plant,
    )  # fmt: skip
    assert not fine.passed
    assert "ZMP off the sole" in fine.reason or "unloaded" in fine.reason
    jump = trajectory.q.copy()
    jump[5:] += 1e-3  # a jump between knots 4 and 5
    defect = Trajectory(t=trajectory.t, q=jump, v=trajectory.v, u=trajectory.u)
    assert "dynamics defect" in check_fine(
        defect, problem=problem, zmp_model=zmp_model, sole=robot.sole, clearance=None,
        plant=robot.plant,
    ).reason  # fmt: skip


def test_flywheel_growth_against_a_simulated_lip_with_a_flywheel():
    """ξ̇ = ω (ξ − p − τ/(m g)) with the ZMP p on the edge and the hip torque
    bang-bang (+τ_max over T₁, −τ_max over T₁: the wheel turns θ_max and
    stops): from Δ (1 − 1%) beyond the edge ξ comes back, from Δ (1 + 1%)
    it does not."""
    m, g, z, J, theta_max, tau_max = 30.0, G, 0.7, 1.1, 0.5, 139.0
    omega = math.sqrt(g / z)
    delta = flywheel_growth(
        inertia=J, theta_max=theta_max, tau_max=tau_max, mass_kg=m, g=g, omega=omega
    )
    T1 = math.sqrt(J * theta_max / tau_max)

    def final_xi(xi0):
        xi, dt, t, angle, rate = xi0, 1e-5, 0.0, 0.0, 0.0
        while t < 4.0:
            tau = tau_max if t < T1 else (-tau_max if t < 2 * T1 else 0.0)
            xi += dt * omega * (xi - 0.0 - tau / (m * g))  # edge at p = 0
            if t < 2 * T1:  # the wheel stopped after (up to one step's rounding)
                rate += dt * tau / J
                angle += dt * rate
            t += dt
        assert abs(angle - theta_max) < 1e-3 * theta_max
        return xi

    assert final_xi(delta * 0.99) < 0.0  # comes back over the sole
    assert final_xi(delta * 1.01) > 0.0  # runs away
    # Unlimited torque: an impulsive turn, Δ = J θ_max / (m z).
    assert flywheel_growth(
        inertia=J, theta_max=theta_max, tau_max=math.inf, mass_kg=m, g=g, omega=omega
    ) == pytest.approx(J * theta_max / (m * z))


def test_lip_state_weighs_the_welded_foot_by_hand():
    """The 2-DOF pendulum at q = 0 with q̇2 = 1 rad/s: the moving mass (5 kg
    at 0.425 m) has ξ₁ = (0.4/ω, 0); the welded foot (1 kg at x₀ =
    0.069696 m) weighs on the ZMP: ξ = (m₀ x₀ + m₁ ξ₁)/m, and the bound along
    +x is m ω d(ξ) with ω the moving mass's."""
    from pydrake.systems.framework import DiagramBuilder

    from drake_ivc.limit.bounds import lip_state
    from drake_ivc.robots.builder import add_robot

    scenario = load_scenario("two_dof_upright")
    robot = add_robot(DiagramBuilder(), robot=scenario.robot, gravity=scenario.gravity)
    plant = robot.plant
    context = plant.CreateDefaultContext()
    plant.SetVelocities(context, [0.0, 1.0])
    state = lip_state(plant, context, stance_foot_body="foot")
    omega = math.sqrt(G / (H_ANKLE + L))
    assert state.omega == pytest.approx(omega)
    assert state.moving_mass_kg == pytest.approx(M) and state.mass_kg == pytest.approx(M + 1)
    np.testing.assert_allclose(state.xi_xy, [(0.069696 + M * L / omega) / (M + 1), 0.0], atol=1e-12)
    square = SolePolygon(vertices=[[-0.05, -0.05], [0.2, -0.05], [0.2, 0.05], [-0.05, 0.05]])
    assert lip_bound(square, state, 0.0) == pytest.approx((M + 1) * omega * (0.2 - state.xi_xy[0]))


def test_basin_verdicts_finders_and_the_store(tmp_path):
    result = limit_basin(
        load_scenario("two_dof_upright"), grid=3, slices=("q2_q2dot", "q1_q2"), store=tmp_path,
        workers=1, progress=False,
    )  # fmt: skip
    for name, entry in result["slices"].items():
        verdict = np.array(entry["verdict"])
        finder = np.array(entry["finder"], dtype=object)
        assert set(verdict.ravel()) <= {"in", "out", "unknown"}
        assert [entry[k] for k in ("in", "out", "unknown")] == [
            int((verdict == k).sum()) for k in ("in", "out", "unknown")
        ]
        # Every out cell has its certificate; no other cell has one.
        certified = np.array([[c is not None for c in row] for row in entry["outer_certificates"]])
        assert np.array_equal(certified, verdict == "out"), name
        # The optimizer's own cells are in, found by it; no controller
        # recovers an out cell; a finder exactly where the verdict is in.
        in_opt = np.array(entry["in_optimizer"])
        assert np.all(verdict[in_opt] == "in") and np.all(finder[in_opt] == "optimizer")
        assert np.array_equal(finder != None, verdict == "in")  # noqa: E711
        for mode, grid in entry["recovered"].items():
            assert not np.any(np.array(grid) & (verdict == "out")), (name, mode)
            share = result["fraction_of_kernel"][name][mode]
            assert share == pytest.approx((np.array(grid) & in_opt).sum() / in_opt.sum())
            assert result["beyond_optimizer"][name][mode] == int((np.array(grid) & ~in_opt).sum())
    # At rest, Algorithm 2 recovers exactly the static-ZMP set; the corners
    # (±20°, ±20°) are certified out, upright at rest is in.
    rest = result["slices"]["q1_q2"]
    assert rest["recovered"]["invariance"] == rest["static_zmp_inside"]
    assert [rest["verdict"][i][j] for i in (0, 2) for j in (0, 2)] == ["out"] * 4
    assert rest["verdict"][1][1] == "in"
    assert all(grid[1][1] for grid in rest["recovered"].values())
    # A rerun reads every run and solve from the store: nothing recomputed.
    stored = sorted(p.name for p in tmp_path.iterdir())
    again = limit_basin(
        load_scenario("two_dof_upright"), grid=3, slices=("q2_q2dot", "q1_q2"), store=tmp_path,
        workers=1, progress=False,
    )  # fmt: skip
    assert sorted(p.name for p in tmp_path.iterdir()) == stored
    for name in result["slices"]:
        for key in ("verdict", "finder", "recovered", "in_optimizer", "outer_certificates"):
            assert again["slices"][name][key] == result["slices"][name][key]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["limit", "push", "two_dof_upright"], "has no push"),
        (["limit", "basin", "--slices", "q1_q2,bogus"], "unknown ['bogus']"),
        (["limit", "basin", "--grid", "1"], "--grid must be >= 2"),
        (["limit", "basin", "--modes", "invariance,bogus"], "--modes: unknown ['bogus']"),
        (["limit", "push", "seven_dof_two_pushes", "--push", "5"], "has 2 push(es)"),
        (["limit", "basin", "--set", "robot.contact=ground"], "welded foot"),
        (["limit", "basin", "--set", "limit.horizon_s=-1"], "limit.horizon_s"),
    ],
)
def test_limit_cli_refuses_bad_input(argv, message, capsys, tmp_path):
    from drake_ivc.cli import main

    assert main([*argv, "--output", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_a_non_finite_start_is_refused_before_the_plant_sees_it():
    answer = jobs.recover(load_scenario("two_dof_upright"), [np.nan, 0.0, 0.0, 0.0])
    assert answer["recoverable"] is False and answer["verdict"] == "unknown"
    assert answer["reason"] == "start state not finite"


def test_limit_basin_json_counts_agree_with_its_grids(tmp_path):
    import json

    result = limit_basin(
        load_scenario("two_dof_upright"), grid=2, slices=("q2_q2dot",), range_deg=4.0,
        range_deg_s=20.0, store=tmp_path, workers=1, progress=False,
    )  # fmt: skip
    result = json.loads(json.dumps(result))  # plain JSON data
    entry = result["slices"]["q2_q2dot"]
    assert [a["values"] for a in entry["axes"]] == [[-4.0, 4.0], [-20.0, 20.0]]
    assert entry["in"] + entry["out"] + entry["unknown"] == 4
    assert entry["in_optimizer_cells"] == sum(map(sum, entry["in_optimizer"])) > 0


def test_the_worker_cache_keys_every_scenario_value():
    """Two scenarios that differ only in the reference's offsets (the mean
    posture the kernel rests at) get their own problem from a worker."""
    scenario = load_scenario("two_dof_upright")
    moved = vary(scenario, {"reference.offset_deg": [0.0, 5.0]})
    rest = jobs.models(scenario, margin_m=0.001)[2].q_mean
    rest_moved = jobs.models(moved, margin_m=0.001)[2].q_mean
    np.testing.assert_allclose(np.degrees(rest), [0.0, 0.0])
    np.testing.assert_allclose(np.degrees(rest_moved), [0.0, 5.0])


def test_ground_to_rest_needs_a_flat_foot_and_the_cop_on_the_sole():
    """The same controller run on real ground: a small push is brought to
    rest with the foot flat and the contact's centre of pressure on the sole;
    one far beyond the welded kernel's outer bound is not."""
    variant, push = robot_registry.having("limit_push")["two_dof"]
    scenario = variant.build()
    job = {"kind": "push", "push": push, "angle_deg": 90.0, "mode": "capture", "ground": True}
    small = jobs.run_job(scenario, {**job, "impulse_Ns": 0.3})
    assert small["recoverable"] and small["flat"] and small["cop_inside"] and small["at_rest"]
    assert small["max_foot_tilt_deg"] < jobs.GROUND_TILT_DEG
    large = jobs.run_job(scenario, {**job, "impulse_Ns": 3.0})
    assert not large["recoverable"]


def test_limit_basin_scores_the_modes_asked_and_recover_contains_algorithm_2(tmp_path):
    """`limit basin --modes invariance,recover` on a 3x3 (q2, q̇2) slice:
    recover's recovered set contains Algorithm 2's (issue 24), both are
    scored against the optimizer's own in-cells, and neither claims a cell
    the optimizer did not find there."""
    import json

    from drake_ivc.cli import main

    argv = ["limit", "basin", "--slices", "q2_q2dot", "--grid", "3", "--modes",
            "invariance,recover", "--workers", "1", "--output", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    basin = json.loads((tmp_path / "limit_basin.json").read_text())
    entry = basin["slices"]["q2_q2dot"]
    assert set(entry["recovered"]) == {"invariance", "recover"}
    invariance = np.array(entry["recovered"]["invariance"], bool)
    recover = np.array(entry["recovered"]["recover"], bool)
    in_optimizer = np.array(entry["in_optimizer"], bool)
    assert np.all(recover[invariance]) and recover.sum() > invariance.sum()
    assert not np.any(recover & ~in_optimizer)
    fraction = basin["fraction_of_kernel"]["q2_q2dot"]
    assert fraction["recover"] == pytest.approx((recover & in_optimizer).sum() / in_optimizer.sum())
