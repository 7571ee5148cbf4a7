"""The command line through main(argv)."""

import json

import numpy as np
import pytest

from drake_ivc.cli import main
from drake_ivc.simulation import OUTCOMES, SUMMARY_SCHEMA_VERSION

SUMMARY_TYPES = {
    "schema_version": int,
    "scenario": str,
    "robot": str,
    "simulated_s": float,
    "outcome": str,
    "fall_time_s": (float, type(None)),
    "fall_reason": (str, type(None)),
    "settled_s": (float, type(None)),
    "zmp_left_sole": bool,
    "first_zmp_exit_s": (float, type(None)),
    "max_zmp_violation_m": float,
    "corrective_steps": int,
    "corrective_episodes": int,
    "point_steps": int,
    "qp_infeasible_steps": int,
    "max_torque_jump_Nm": float,
    "final_tracking_error_deg": float,
    "final_max_speed_deg_s": float,
    "torque_limited_steps": int,
    "joint_limit_steps": int,
    "max_foot_tilt_deg": (float, type(None)),
    "max_cop_error_m": (float, type(None)),
    "foot_slip_m": (float, type(None)),
    "wall_s": float,
    "realtime_factor": float,
}


# Every summary schema's keys and outcomes, by version: a change to either
# without a new version (simulation.SUMMARY_SCHEMA_VERSION) fails here.
SCHEMAS = {
    1: (frozenset(SUMMARY_TYPES), ("balanced", "fell")),
    # would_tip: a welded run whose ZMP left the sole.
    2: (frozenset(SUMMARY_TYPES), ("balanced", "would_tip", "fell")),
}


def run_json(capsys, *args):
    assert main(["run", *args, "--json"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1
    return json.loads(out[0])


def test_run_json_keys_and_types(capsys):
    summary = run_json(capsys, "two_dof_sine", "--set", "duration_s=1.5")
    assert set(summary) == set(SUMMARY_TYPES)
    assert SCHEMAS[summary["schema_version"]] == (frozenset(summary), OUTCOMES)
    assert summary["schema_version"] == SUMMARY_SCHEMA_VERSION
    for key, kind in SUMMARY_TYPES.items():
        assert isinstance(summary[key], kind), key
    assert summary["simulated_s"] == pytest.approx(1.5)
    assert summary["scenario"] == "two_dof_sine" and summary["robot"] == "two_dof"
    assert summary["outcome"] == "balanced" and summary["fall_reason"] is None


def test_set_overrides_reach_the_simulation(capsys):
    nominal = run_json(capsys, "two_dof_sine", "--set", "controller.mode=nominal")
    assert nominal["corrective_steps"] == 0 and nominal["zmp_left_sole"]
    fell = run_json(capsys, "two_dof_upright", "--set", "initial_q_deg=[20, 20]")
    assert fell["outcome"] == "fell" and fell["fall_time_s"] < 5.0


def test_run_from_a_yaml_file_with_a_relative_model(tmp_path, capsys):
    from drake_ivc.robots.loading import SDF_DIR

    (tmp_path / "robot.sdf").write_text((SDF_DIR / "two_dof_pendulum.sdf").read_text())
    (tmp_path / "mine.yaml").write_text(
        "name: mine\nrobot: {model_file: robot.sdf, stance_foot_body: foot,\n"
        "  sole_polygon: [[-0.05, 0.05], [0.2, 0.05], [0.2, -0.05], [-0.05, -0.05]]}\n"
        "duration_s: 0.5\ninitial_q_deg: [3, 3]\n"
    )
    summary = run_json(capsys, str(tmp_path / "mine.yaml"))
    assert summary["scenario"] == "mine" and summary["simulated_s"] == pytest.approx(0.5)


def test_output_writes_logs_summary_and_figures(tmp_path, capsys):
    assert main(["run", "two_dof_upright", "--set", "duration_s=1", "--output", str(tmp_path)]) == 0
    with np.load(tmp_path / "logs.npz") as logs:
        assert logs["q"].shape == (1000, 2)
        # The logged start is the scenario's initial state (8°, 8°).
        np.testing.assert_allclose(np.degrees(logs["q"][0]), [8.0, 8.0])
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["simulated_s"] == pytest.approx(1.0)
    for png in ("zmp_path.png", "zmp_time.png", "joints_torques.png"):
        assert (tmp_path / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_list_names_the_builtins(capsys):
    assert main(["list"]) == 0
    names = {line.split()[0] for line in capsys.readouterr().out.splitlines()}
    assert {"two_dof_sine", "two_dof_upright"} <= names


@pytest.mark.parametrize(
    "args, message",
    [
        (["run", "no_such_scenario"], "unknown scenario 'no_such_scenario'"),
        (["run", "two_dof_sine", "--set", "controller.nope=1"], "unknown scenario key"),
        (["run", "two_dof_sine", "--set", "initial_q_deg=[1, 2, 3]"], "initial_q_deg must have 2"),
        (["run", "two_dof_sine", "--set", "controller.mode=magic"], "controller.mode must be"),
        (["run", "two_dof_sine", "--set", "controller.kp=-1"], "controller.kp must be > 0"),
        (["run", "two_dof_sine", "--set", "duration_s=.nan"], "not finite"),
        (["run", "two_dof_sine", "--set", "controller.weights=[1, 0]"], "weights must all be > 0"),
        (["run", "two_dof_sine", "--set", "robot.model_file=/nonexistent.sdf"], "not found"),
        (["run", "two_dof_sine", "--set", "robot.stance_foot_body=toe"], "no stance-foot body"),
        (
            ["run", "two_dof_sine", "--set", "simulator_config.accuracy=1e-10"],
            "accuracy=1e-10 has no effect with fixed steps",
        ),
        (
            [
                "run",
                "two_dof_sine",
                "--set",
                "robot.sole_polygon=[[0.1, 0.1], [0.2, 0.1], [0.2, 0.2]]",
            ],
            "does not contain the ankle",
        ),
    ],
)
def test_bad_input_gives_one_line_and_exit_2(capsys, args, message):
    assert main(args) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], captured.err
    assert "Traceback" not in captured.err


def test_output_path_that_is_a_file(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    args = ["run", "two_dof_sine", "--set", "duration_s=0.01", "--output", str(blocker)]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot write" in err[0]


def test_malformed_model_file(tmp_path, capsys):
    bad = tmp_path / "bad.sdf"
    bad.write_text("<sdf version='1.9'><model name='x'><link name='foot'>")
    assert main(["run", "two_dof_sine", "--set", f"robot.model_file={bad}"]) == 2
    err = capsys.readouterr().err
    assert "cannot load model" in err and len(err.strip().splitlines()) == 1


def test_readme_lists_the_summary_schema():
    from pathlib import Path

    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    keys, outcomes = SCHEMAS[SUMMARY_SCHEMA_VERSION]
    missing = [k for k in (*keys, *outcomes) if f"`{k}`" not in readme]
    assert not missing, f"README's run --json paragraph does not list {missing}"
    assert f"schema_version` ({SUMMARY_SCHEMA_VERSION}" in readme
