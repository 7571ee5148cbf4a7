"""two_dof_sine/weighted against its committed tape.

Regenerate with ``make tapes`` (scripts/make_reference_tapes.py) only after a
deliberate change, and say why in the commit.
"""

import numpy as np
import pytest

from drake_ivc.experiments.tapes import CHANNELS, TAPE_DIR, TAPES, load_tape, tape_differences
from drake_ivc.scenario import load_scenario
from drake_ivc.simulation import simulate

DATA = TAPE_DIR


@pytest.mark.parametrize("name", list(TAPES))
def test_matches_reference_tape(name):
    logs = simulate(TAPES[name].build()).logs
    tape = load_tape(DATA / f"{name}.npz")
    assert set(tape) == set(CHANNELS)
    assert tape_differences(logs, tape) == []


def test_a_perturbed_run_is_caught():
    logs = simulate(TAPES["two_dof_sine_weighted"].build({"initial_q_deg": [0.0, 1e-5]})).logs
    tape = load_tape(DATA / "two_dof_sine_weighted.npz")
    assert any(p.startswith("q ") for p in tape_differences(logs, tape))


def test_same_scenario_twice_is_bit_identical():
    a = simulate(load_scenario("two_dof_sine", ["duration_s=1.0"])).logs
    b = simulate(load_scenario("two_dof_sine", ["duration_s=1.0"])).logs
    for channel in CHANNELS:
        np.testing.assert_array_equal(a[channel], b[channel], err_msg=channel)
