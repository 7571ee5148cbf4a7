"""The report's experiments, in the report's order, each after those it
needs. Each is one module of experiments/ that exports ``EXPERIMENT``
(experiment.Experiment: its runs, typed result, figures and claims).

Adding an experiment: its module, its name in the import below and its
EXPERIMENT in the list."""

from __future__ import annotations

from drake_ivc.errors import DrakeIvcError
from drake_ivc.experiments import (
    basin,
    controllers,
    envelope,
    how_close,
    humanoid,
    on_real_ground,
    real_robot,
    recovery,
    robots,
    seven_dof_runs,
    two_dof_runs,
    upright_limit,
)
from drake_ivc.experiments.declarations import TAPES  # noqa: F401 (experiments/tapes reads it here)
from drake_ivc.experiments.experiment import Experiment

EXPERIMENTS: tuple[Experiment, ...] = (
    upright_limit.EXPERIMENT,
    two_dof_runs.EXPERIMENT,
    basin.EXPERIMENT,
    seven_dof_runs.EXPERIMENT,
    envelope.EXPERIMENT,
    controllers.EXPERIMENT,
    humanoid.EXPERIMENT,
    robots.EXPERIMENT,
    on_real_ground.EXPERIMENT,
    how_close.EXPERIMENT,
    real_robot.EXPERIMENT,
    recovery.EXPERIMENT,
)


def get(name: str) -> Experiment:
    for experiment in EXPERIMENTS:
        if experiment.name == name:
            return experiment
    raise DrakeIvcError(
        f"unknown experiment {name!r}; experiments: {', '.join(e.name for e in EXPERIMENTS)}"
    )
