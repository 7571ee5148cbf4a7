"""Reference tapes: a scenario's logs kept as .npz to catch regressions."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drake_ivc.io import write_npz
from drake_ivc.scenario import load_scenario
from drake_ivc.simulation import simulate

# Tape name -> (scenario, overrides).
TAPES = {
    "two_dof_sine_weighted": ("two_dof_sine", ["controller.solution=weighted"]),
    "seven_dof_two_pushes": ("seven_dof_two_pushes", []),
}
# Logged channels kept on a tape.
CHANNELS = ("t", "q", "qdot", "u", "u_nom", "tau", "zmp_applied", "max_h_applied", "mode")


def record_tape(name: str, folder) -> Path:
    scenario, overrides = TAPES[name]
    logs = simulate(load_scenario(scenario, overrides)).logs
    return write_npz(Path(folder) / f"{name}.npz", {k: logs[k] for k in CHANNELS})


def load_tape(path) -> dict:
    with np.load(path) as data:
        return {k: data[k] for k in data.files}
