"""The rendered diagram names every system of the thesis's block diagram."""

from pathlib import Path

from drake_ivc.cli import main

EXPECTED = (
    "plant",
    "reference",
    "desired_state_and_acceleration",
    "pusher",
    "nominal_controller",
    "zmp_estimator",
    "invariance_switch",
    "computed_torque",
    "log_decision_side",
    "(split)",  # plant/split: the plant's inputs and outputs drawn apart
)
COMMITTED = Path(__file__).resolve().parent.parent / "diagrams"


def test_fresh_render_names_the_systems(tmp_path, capsys):
    out = tmp_path / "d.svg"
    assert main(["diagram", "two_dof_sine", "--output", str(out)]) == 0
    svg = out.read_text()
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg
    for name in EXPECTED:
        assert name in svg, name


def test_committed_svgs_are_current_in_names():
    # G1 (torque limits from its URDF, actuators listed in another order than
    # its re-rooted joints) has two systems more.
    extra = {"g1_one_leg_dance.svg": ("torque_limits", "actuator_order")}
    for path in ("two_dof_sine.svg", "seven_dof_two_pushes.svg", "g1_one_leg_dance.svg"):
        svg = (COMMITTED / path).read_text()
        for name in (*EXPECTED, *extra.get(path, ())):
            assert name in svg, f"{name} missing from {path}: run 'make diagrams'"
    assert "torque_limits" not in (COMMITTED / "two_dof_sine.svg").read_text()
