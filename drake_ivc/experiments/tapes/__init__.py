"""Reference tapes: a scenario's logs kept as .npz (this package's data) to
catch regressions."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drake_ivc.experiments.registry import TAPES
from drake_ivc.io import write_npz
from drake_ivc.simulation import simulate

# The committed tapes (package data, so that bench finds them when installed).
TAPE_DIR = Path(__file__).resolve().parent
# Logged channels kept on a tape.
CHANNELS = ("t", "q", "qdot", "u", "u_nom", "tau", "zmp_applied", "max_h_applied", "mode")
# Absolute tolerances: a run is bit-identical on one machine; these allow for
# another CPU's floating-point rounding over 5 s of integration. t and mode
# must match exactly.
TOLERANCES = {
    "q": 1e-8,  # rad
    "qdot": 1e-7,  # rad/s
    "u": 1e-6,  # rad/s²
    "u_nom": 1e-6,  # rad/s²
    "tau": 1e-6,  # N·m
    "zmp_applied": 1e-8,  # m
    "max_h_applied": 1e-8,  # m
}


def record_tape(name: str, folder) -> Path:
    logs = simulate(TAPES[name].build()).logs
    return write_npz(Path(folder) / f"{name}.npz", {k: logs[k] for k in CHANNELS})


def load_tape(path) -> dict:
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def tape_differences(logs: dict, tape: dict) -> list[str]:
    """The channels where logs differ from a tape beyond TOLERANCES (empty
    when they match)."""
    problems = []
    for channel in ("t", "mode"):
        if logs[channel].shape != tape[channel].shape or not np.array_equal(
            logs[channel], tape[channel]
        ):
            problems.append(f"{channel} differs")
    if problems:
        return problems
    for channel, atol in TOLERANCES.items():
        error = float(np.max(np.abs(logs[channel] - tape[channel]), initial=0.0))
        if not error <= atol:
            problems.append(f"{channel} differs by {error:.3g} (tolerance {atol:g})")
    return problems
