"""The runs that several users share, declared once as data: the thesis's
named runs (built-in scenarios with typed changes), the reference tapes, the
bench's uncorrected dance and the report's presets. An experiment's own runs
are declared in its module, a robot's bases in robot_registry.py."""

from __future__ import annotations

from dataclasses import dataclass, field

from drake_ivc.scenario import Scenario, load_scenario, vary


@dataclass(frozen=True)
class Variant:
    """A built-in scenario with typed changes at dotted keys."""

    scenario: str
    changes: dict = field(default_factory=dict)

    def build(self, more: dict | None = None) -> Scenario:
        """The checked Scenario, with ``more`` changes on top."""
        return vary(load_scenario(self.scenario), {**self.changes, **(more or {})})


# Thesis 4.1.1: the sine task under each solution option and weighting.
SINE_OPTIONS = {
    "nominal": Variant("two_dof_sine", {"controller.mode": "nominal"}),
    "least_norm": Variant("two_dof_sine", {"controller.solution": "least_norm"}),
    "least_deviation": Variant("two_dof_sine", {"controller.solution": "least_deviation"}),
    "weighted": Variant("two_dof_sine", {"controller.solution": "weighted"}),
}
SINE_WEIGHTS = {
    "W=diag(1,1)": Variant("two_dof_sine", {"controller.weights": [1.0, 1.0]}),
    "W=diag(1,10)": Variant("two_dof_sine", {"controller.weights": [1.0, 10.0]}),
    "W=diag(10,1)": Variant("two_dof_sine", {"controller.weights": [10.0, 1.0]}),
}
# Thesis 4.1.2: upright from rest at (a, a); the scenario's own start is (8°, 8°).
UPRIGHT = Variant("two_dof_upright")
# Thesis 4.2: the reconstructed 7-DOF robot.
SEVEN_DOF = {
    name: Variant(name)
    for name in ("seven_dof_dance", "seven_dof_two_pushes", "seven_dof_strong_push")
}

# Reference tapes: name -> the run they record.
TAPES = {
    "two_dof_sine_weighted": SINE_OPTIONS["weighted"],
    "seven_dof_two_pushes": SEVEN_DOF["seven_dof_two_pushes"],
}
# What bench times beside each robot's own run (robot_registry): the 7-DOF
# dance, which needs no correction.
BENCH_DANCE = SEVEN_DOF["seven_dof_dance"]

# Basin runs stop once settled this close (deg, deg/s) with the ZMP 10 mm
# inside: the class is decided by then (tests/test_sweeps.py checks it).
BASIN_SETTLED_DEG = 0.5


@dataclass(frozen=True)
class Preset:
    """How fine the report's sweeps are (per robot: its RobotPreset of this
    name in robot_registry)."""

    name: str
    basin_grid: int
    comparison_grid: int
    upright_tolerance_deg: float
    # The limit of balance: the 2-DOF slices' cells per axis.
    limit_grid: int


PRESETS = {
    "full": Preset("full", basin_grid=41, comparison_grid=21, upright_tolerance_deg=0.01,
                   limit_grid=21),
    "default": Preset("default", basin_grid=21, comparison_grid=11, upright_tolerance_deg=0.01,
                      limit_grid=11),
    # For the browser test of the page: every experiment, coarsely.
    "quick": Preset("quick", basin_grid=3, comparison_grid=3, upright_tolerance_deg=1.0,
                    limit_grid=3),
}  # fmt: skip
