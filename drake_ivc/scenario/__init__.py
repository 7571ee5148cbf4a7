"""Scenarios: one dataclass tree per experiment, loaded from YAML with
``yaml_load_typed`` and overridden by ``--set KEY=VALUE`` pairs or, in code,
by ``vary`` (typed values, never YAML text).

One path from YAML to a validated Scenario, in two stages: the schema at
load (keys and types of the raw YAML, then ``check``: option lists and
ranges; ``vary`` checks its typed values and calls ``check`` too) and
``bind`` (what needs the built robot: one value per joint, push bodies).

By job: ``schema`` (the dataclasses and each field's range), ``checks``,
``loading`` (YAML, ``--set``, ``vary``), ``binding`` (the plant) and
``data`` (text and plain-data forms). Imports are absolute so that
provenance's import closure follows them.
"""

from drake_ivc.scenario.binding import (
    JointVectors,
    LinkError,
    bind,
    check_push_bodies,
    link_errors,
    q_bias,
    torque_limits,
)
from drake_ivc.scenario.checks import check
from drake_ivc.scenario.data import dump_scenario, scenario_from_data, scenario_to_data
from drake_ivc.scenario.loading import apply_override, builtin_scenarios, load_scenario, vary
from drake_ivc.scenario.schema import (
    DEFAULT_ACCURACY,
    PER_JOINT_DEFAULTS,
    THESIS_SOLE_POLYGON,
    TORQUE_LIMITS,
    ControllerConfig,
    LimitConfig,
    PerJoint,
    PushConfig,
    ReferenceConfig,
    RobotConfig,
    Scenario,
    UncertaintyConfig,
    ZmpConfig,
)

__all__ = [
    "DEFAULT_ACCURACY",
    "PER_JOINT_DEFAULTS",
    "THESIS_SOLE_POLYGON",
    "TORQUE_LIMITS",
    "ControllerConfig",
    "JointVectors",
    "LinkError",
    "LimitConfig",
    "PerJoint",
    "PushConfig",
    "ReferenceConfig",
    "RobotConfig",
    "Scenario",
    "UncertaintyConfig",
    "ZmpConfig",
    "apply_override",
    "bind",
    "builtin_scenarios",
    "check",
    "check_push_bodies",
    "link_errors",
    "q_bias",
    "dump_scenario",
    "load_scenario",
    "scenario_from_data",
    "scenario_to_data",
    "torque_limits",
    "vary",
]
