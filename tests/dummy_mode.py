"""A controller mode registered from outside the package (tests/test_modes.py):
Algorithm 2's filter under a command of a share of u_nom (its option
``scale``, half by default), built upstream of the switch by its own hook."""

from dataclasses import dataclass

import numpy as np
from pydrake.systems.primitives import MatrixGain

from drake_ivc.modes import ControllerMode, options_of


@dataclass
class DummyOptions:
    scale: float = 0.5  # the command is scale · u_nom


def _half_of_nominal(wiring):
    nv = wiring.robot.plant.num_velocities()
    scale = options_of(wiring.scenario.controller).scale
    gain = wiring.builder.AddNamedSystem("dummy_command", MatrixGain(scale * np.eye(nv)))
    wiring.builder.Connect(wiring.u_nom_port, gain.get_input_port())
    return gain.get_output_port()


MODE = ControllerMode(
    name="dummy",
    description="half of u_nom under Algorithm 2 (a test)",
    filter="invariance",
    add_command=_half_of_nominal,
    options=DummyOptions,
)
