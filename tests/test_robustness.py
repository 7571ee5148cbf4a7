"""sweep robustness (issue 23, item 3): the Clopper–Pearson bounds against
known values, a tiny sweep's runs against single simulate runs of the same
scenarios, a rerun that reads the store and recomputes nothing, and bad
input refused with one error (exit 2 through the command line)."""

import json
import math

import pytest

from drake_ivc.batch import runner
from drake_ivc.cli import main
from drake_ivc.errors import DrakeIvcError
from drake_ivc.experiments import robustness as R
from drake_ivc.scenario import load_scenario, vary
from drake_ivc.simulation import simulate


@pytest.mark.parametrize(
    ("k", "n", "lower", "upper"),
    [
        (20, 20, 0.025 ** (1 / 20), 1.0),  # 0.8316: the brief's value
        (0, 20, 0.0, 1 - 0.025 ** (1 / 20)),
        (10, 20, 0.2720, 0.7280),  # tables of the exact interval
        (5, 10, 0.1871, 0.8129),
        (1, 10, 1 - 0.975 ** (1 / 10), 0.4450),
    ],
)
def test_clopper_pearson_against_known_values(k, n, lower, upper):
    low, high = R.clopper_pearson(k, n)
    assert low == pytest.approx(lower, abs=1e-4)
    assert high == pytest.approx(upper, abs=1e-4)
    # The bounds are where the binomial tails are α/2 = 0.025.
    if k > 0:
        assert 1 - R.binomial_cdf(k - 1, n, low) == pytest.approx(0.025, abs=1e-9)
    if k < n:
        assert R.binomial_cdf(k, n, high) == pytest.approx(0.025, abs=1e-9)


def test_clopper_pearson_is_symmetric_and_20_of_20_is_0_8316():
    assert round(R.clopper_pearson(20, 20)[0], 4) == 0.8316
    for k in range(0, 13):
        low, high = R.clopper_pearson(k, 12)
        mirror_low, mirror_high = R.clopper_pearson(12 - k, 12)
        assert low == pytest.approx(1 - mirror_high, abs=1e-12)
        assert high == pytest.approx(1 - mirror_low, abs=1e-12)


def test_levels_turn_into_the_uncertainty_block():
    base = vary(load_scenario("seven_dof_dance"), {"robot.contact": "ground"})
    facts = R.robot_facts(base)
    assert facts.sole_length_m == pytest.approx(0.247)
    changes = R.uncertainty_changes(R.LEVELS["L2"], 3, facts=facts, period_s=0.001)
    assert changes["uncertainty.delay_periods"] == 5  # 5 ms at 1 ms
    assert changes["uncertainty.q_noise_deg"] == 0.1
    assert changes["uncertainty.seed"] == 3
    assert sorted({round(abs(v - 1), 12) for v in changes["uncertainty.mass_scale"].values()}) == [
        0.1
    ]
    for shift in changes["uncertainty.com_shift_m"].values():
        assert math.hypot(*shift) == pytest.approx(0.1 * 0.247)
    # Another seed draws otherwise; the same seed alike.
    assert R.uncertainty_changes(R.LEVELS["L2"], 3, facts=facts, period_s=0.001) == changes
    other = R.uncertainty_changes(R.LEVELS["L2"], 4, facts=facts, period_s=0.001)
    assert other["uncertainty.com_shift_m"] != changes["uncertainty.com_shift_m"]
    # An error alone gets the draw it has in the combined level.
    alone = R.uncertainty_changes(R.one_error(R.LEVELS["L2"], "com"), 3, facts=facts,
                                  period_s=0.001)  # fmt: skip
    assert alone["uncertainty.com_shift_m"] == changes["uncertainty.com_shift_m"]
    assert "uncertainty.mass_scale" not in alone and "uncertainty.delay_periods" not in alone
    # L0 and a delay alone are deterministic: every seed the same scenario.
    assert R.uncertainty_changes(R.LEVELS["L0"], 5, facts=facts, period_s=0.001) == {
        "uncertainty.estimated_state": True,
        "uncertainty.seed": 0,
    }
    # The torque lag: alone only (no combined level holds it), deterministic.
    assert all(not level.torque_lag_s for level in R.LEVELS.values())
    assert "uncertainty.torque_lag_s" not in changes
    lag = R.one_error(R.LEVELS["L2"], "lag")
    assert R.uncertainty_changes(lag, 5, facts=facts, period_s=0.001) == {
        "uncertainty.estimated_state": True,
        "uncertainty.seed": 0,
        "uncertainty.torque_lag_s": 0.005,
    }
    assert R.one_error(R.LEVELS["L0"], "lag").torque_lag_s == 0.0
    delay = R.one_error(R.LEVELS["L3"], "delay")
    assert R.uncertainty_changes(delay, 5, facts=facts, period_s=0.002) == {
        "uncertainty.estimated_state": True,
        "uncertainty.seed": 0,
        "uncertainty.delay_periods": 5,  # 10 ms at a 2 ms period
    }


TINY = dict(seeds=2, levels=["L0", "L2"], margins_m=[0.0], workers=1, progress=False)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    store = tmp_path_factory.mktemp("robustness") / "runs"
    base = load_scenario("seven_dof_dance", ["duration_s=0.25"])
    return base, store, R.robustness_sweep(base, store=store, **TINY)


def test_a_tiny_sweeps_runs_are_single_simulate_runs(tiny):
    base, _, data = tiny
    study = R.study_of(data)
    assert [(c.level, c.margin_m) for c in study.cells] == [("L0", 0.0), ("L2", 0.0)]
    assert [c.level for c in study.one_at_a_time] == [
        "L2:mass", "L2:com", "L2:delay", "L2:noise", "L2:lag"
    ]  # fmt: skip
    # L0 once, L2 twice, each error alone twice but the delay and the lag once.
    assert study.distinct_runs == 1 + 2 + 2 + 2 + 1 + 2 + 1
    facts = R.robot_facts(vary(base, {"robot.contact": "ground"}))
    for cell in study.cells + study.one_at_a_time[:1]:
        level = R.LEVELS.get(cell.level) or R.one_error(
            R.LEVELS[cell.level.split(":")[0]], cell.level.split(":")[1]
        )
        for run in cell.runs:
            scenario = R.robustness_scenario(base, level, cell.margin_m, run.seed, facts=facts)
            assert scenario.robot.contact == "ground"
            single = simulate(scenario).summary
            assert run.outcome == single["outcome"]
            assert run.max_foot_tilt_deg == single["max_foot_tilt_deg"]
            assert run.max_cop_error_m == single["max_cop_error_m"]
            assert run.corrective_steps == single["corrective_steps"]
        assert cell.seeds == 2
        assert cell.balanced == sum(r.outcome == "balanced" for r in cell.runs)
        assert cell.balanced_interval == list(R.clopper_pearson(cell.balanced, 2))
        tilts = sorted(r.max_foot_tilt_deg for r in cell.runs)
        assert cell.max_tilt_median_deg == pytest.approx(sum(tilts) / 2)
    # The two L2 seeds are different draws, L0's the same run.
    l0, l2 = study.cells
    assert l0.runs[0].max_foot_tilt_deg == l0.runs[1].max_foot_tilt_deg
    assert l2.runs[0].max_cop_error_m != l2.runs[1].max_cop_error_m


def test_a_rerun_reads_the_store_and_recomputes_nothing(tiny, monkeypatch):
    base, store, data = tiny

    def refuse(*args, **kwargs):
        raise AssertionError("a stored run was recomputed")

    monkeypatch.setattr(runner, "run_task_measured", refuse)
    again = R.robustness_sweep(base, store=store, **TINY)
    assert {k: v for k, v in again.items() if k != "wall_s"} == {
        k: v for k, v in data.items() if k != "wall_s"
    }


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"levels": ["L0", "L9"]}, "unknown level 'L9'"),
        ({"seeds": 0}, "seeds must be a positive integer"),
        ({"seeds": -3}, "seeds must be a positive integer"),
        ({"margins_m": [-0.001]}, "margin must be >= 0"),
        ({"levels": []}, "no levels"),
    ],
)
def test_bad_settings_are_one_error(settings, message, tmp_path):
    with pytest.raises(DrakeIvcError, match=message):
        R.robustness_sweep(load_scenario("seven_dof_dance"), store=tmp_path, **{**TINY, **settings})
    assert not any(tmp_path.iterdir())  # refused before any run


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--levels", "L1,Lx"], "unknown level 'Lx'"),
        (["--seeds", "0"], "seeds must be a positive integer"),
        (["--margins-mm", "0,five"], "--margins-mm: not numbers"),
    ],
)
def test_the_cli_refuses_bad_input_with_exit_2(args, message, tmp_path, capsys):
    code = main(["sweep", "robustness", "seven_dof_dance", "--output", str(tmp_path), *args])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_the_cli_writes_json_and_a_figure(tiny, tmp_path, capsys):
    _, store, data = tiny
    out = tmp_path / "out"
    out.mkdir()
    (out / "runs").symlink_to(store, target_is_directory=True)
    code = main(
        ["sweep", "robustness", "seven_dof_dance", "--set", "duration_s=0.25", "--seeds", "2",
         "--levels", "L0,L2", "--margins-mm", "0", "--workers", "1", "--output", str(out),
         "--json"]
    )  # fmt: skip
    assert code == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["cells"] == data["cells"]
    assert (out / "robustness.png").stat().st_size > 0
    assert json.loads((out / "robustness.json").read_text())["cells"] == data["cells"]


def test_the_guarantee_paragraph_is_built_from_the_study(tiny):
    """The report's paragraph carries each cell's counts, and names as
    breaking first whichever error the study's cells say: made to leave its
    seeds not flat, the angle noise alone is named."""
    import dataclasses

    from drake_ivc.experiments.real_robot import RobotStudy, guarantee_paragraph

    _, _, data = tiny
    study = R.study_of(data)
    text = guarantee_paragraph(RobotStudy("seven_dof", study, None))
    for cell in study.one_at_a_time:
        error = cell.level.split(":")[1]
        assert f"the {R.ERROR_LABELS[error]} alone" in text
    assert f"{study.cells[0].flat}/{study.cells[0].seeds} flat" in text
    assert "torque lag alone 5 ms" in text
    broken = [
        dataclasses.replace(c, flat=0, flat_fraction=0.0) if c.level == "L2:noise" else c
        for c in study.one_at_a_time
    ]
    study = dataclasses.replace(
        study, one_at_a_time=broken, breaks_first=R.breaks_first(broken, ["L0", "L2"], 0.0)
    )
    text = guarantee_paragraph(RobotStudy("seven_dof", study, None))
    assert "The angle noise breaks it first (at L2, σ 0.1°: 0/2 flat" in text
