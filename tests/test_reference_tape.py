"""two_dof_sine/weighted against its committed tape.

Regenerate with ``make tapes`` (scripts/make_reference_tapes.py) only after a
deliberate change, and say why in the commit.
"""

from pathlib import Path

import numpy as np
import pytest

from drake_ivc.scenario import load_scenario
from drake_ivc.simulation import simulate
from drake_ivc.tapes import CHANNELS, TAPES, load_tape

DATA = Path(__file__).parent / "data"

# Tolerances: the run is deterministic on one machine (bit-identical); these
# allow for another CPU's floating-point rounding over 5 s of integration.
TOLERANCES = {
    "q": 1e-8,  # rad
    "qdot": 1e-7,  # rad/s
    "u": 1e-6,  # rad/s²
    "u_nom": 1e-6,  # rad/s²
    "tau": 1e-6,  # N·m
    "zmp_applied": 1e-8,  # m
    "max_h_applied": 1e-8,  # m
}


@pytest.mark.parametrize("name", list(TAPES))
def test_matches_reference_tape(name):
    scenario, overrides = TAPES[name]
    logs = simulate(load_scenario(scenario, overrides)).logs
    tape = load_tape(DATA / f"{name}.npz")
    assert set(tape) == set(CHANNELS)
    np.testing.assert_array_equal(logs["t"], tape["t"])
    np.testing.assert_array_equal(logs["mode"], tape["mode"])
    for channel, atol in TOLERANCES.items():
        np.testing.assert_allclose(logs[channel], tape[channel], rtol=0, atol=atol, err_msg=channel)


def test_same_scenario_twice_is_bit_identical():
    a = simulate(load_scenario("two_dof_sine", ["duration_s=1.0"])).logs
    b = simulate(load_scenario("two_dof_sine", ["duration_s=1.0"])).logs
    for channel in CHANNELS:
        np.testing.assert_array_equal(a[channel], b[channel], err_msg=channel)
