"""A Scenario as text (Drake's typed YAML dump) and as plain data (nested
dicts and lists, floats exact): how a run's scenario is stored, carried to
a worker and keyed."""

import dataclasses
import typing

from pydrake.common.yaml import yaml_dump_typed
from pydrake.systems.analysis import SimulatorConfig

from drake_ivc.scenario.schema import Gains, PerJoint, PerLink, PerLinkVector, Scenario


def dump_scenario(scenario: Scenario) -> str:
    return yaml_dump_typed(scenario)


def scenario_to_data(scenario) -> dict:
    """The scenario as plain JSON-able data (floats kept exactly): how a
    task carries it to a worker and keys its stored result (Drake's config
    structs do not pickle, and a YAML dump costs milliseconds)."""
    if dataclasses.is_dataclass(scenario):
        return {
            f.name: scenario_to_data(getattr(scenario, f.name))
            for f in dataclasses.fields(scenario)
        }
    if isinstance(scenario, SimulatorConfig):
        return {f.name: getattr(scenario, f.name) for f in SimulatorConfig.__fields__}
    if isinstance(scenario, list):
        return [scenario_to_data(x) for x in scenario]
    if isinstance(scenario, dict):
        return dict(scenario)
    return scenario


def _from_data(kind, data):
    if kind is Gains:
        return data if isinstance(data, float) else _from_data(PerJoint, data)
    if kind is PerJoint:
        return dict(data) if isinstance(data, dict) else list(data)
    if kind is PerLink:
        return dict(data) if isinstance(data, dict) else data
    if kind is PerLinkVector:
        if isinstance(data, dict):
            return {name: list(v) for name, v in data.items()}
        return list(data)
    if dataclasses.is_dataclass(kind):
        fields = {f.name: f.type for f in dataclasses.fields(kind)}
        return kind(**{name: _from_data(fields[name], value) for name, value in data.items()})
    if kind is SimulatorConfig:
        return SimulatorConfig(**data)
    if typing.get_origin(kind) is list:
        (item,) = typing.get_args(kind)
        return [_from_data(item, x) for x in data]
    return data


def scenario_from_data(data: dict) -> Scenario:
    """The inverse of scenario_to_data."""
    return _from_data(Scenario, data)
