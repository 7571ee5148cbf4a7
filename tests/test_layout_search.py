"""scripts/search_seven_dof_layout.py regenerates the committed 7-DOF model
(sdf/seven_dof_humanoid.sdf) from its committed layout; the search itself is
slow and not run here."""

import dataclasses
import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "scripts" / "search_seven_dof_layout.py"
COMMITTED_SDF = ROOT / "sdf" / "seven_dof_humanoid.sdf"


@pytest.fixture(scope="module")
def script():
    spec = importlib.util.spec_from_file_location("search_seven_dof_layout", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up here
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        del sys.modules[spec.name]


def test_the_committed_layout_generates_the_committed_model(script):
    text = script.sdf_text(script.CHOSEN_LAYOUT)
    assert text.encode("utf-8") == COMMITTED_SDF.read_bytes()


def test_write_writes_the_committed_model(script, tmp_path):
    out = tmp_path / "model.sdf"
    assert script.main(["--write", str(out)]) == 0
    assert out.read_bytes() == COMMITTED_SDF.read_bytes()


def test_a_perturbed_layout_changes_the_model(script):
    chosen = script.CHOSEN_LAYOUT
    offsets = list(chosen.offsets_deg)
    offsets[2] += 0.01  # the knee's zero-posture offset, -29.8 -> -29.79 deg
    knee = dataclasses.replace(chosen, offsets_deg=tuple(offsets))
    text = script.sdf_text(knee)
    assert text != COMMITTED_SDF.read_text(encoding="utf-8")
    assert '<pose relative_to="shank" degrees="true">0 0 0.4 0 -29.79 0</pose>' in text
    assert "zero-posture offset -29.79 deg" in text

    arms = dataclasses.replace(chosen, com_fractions=(*chosen.com_fractions[:3], 0.5))
    text = script.sdf_text(arms)
    # Both arms' mass (inertial and sphere) now sits at the arm's middle, like its segment.
    assert text.count("<pose>0 0 -0.1 0 0 0</pose>") == 6
    assert "at 50 % of the arm h4 = 0.2 m" in text
    script.build_plant(text)  # still a valid model with joints q1..q7 in order
