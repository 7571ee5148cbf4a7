"""From YAML to a checked Scenario: built-in scenarios and files loaded with
``yaml_load_typed``, ``--set KEY=VALUE`` overrides, and ``vary`` (typed
values in code, never YAML text). The raw YAML's keys and leaf types are
checked here first, so that errors name the key (Drake's loader does not)."""

import copy
import dataclasses
import typing
from importlib import resources
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump, yaml_load_data, yaml_load_file, yaml_load_typed
from pydrake.systems.analysis import SimulatorConfig

from drake_ivc.errors import ScenarioError
from drake_ivc.scenario.checks import check
from drake_ivc.scenario.schema import (
    LINK_PATHS,
    NUMBER_OR_JOINT_PATHS,
    PER_JOINT_DEFAULTS,
    Gains,
    PerJoint,
    PerLink,
    PerLinkVector,
    Scenario,
)


def builtin_scenarios() -> dict[str, Path]:
    """Built-in scenario names and their YAML files."""
    folder = resources.files("drake_ivc") / "scenarios"
    return {Path(p.name).stem: Path(str(p)) for p in folder.iterdir() if p.name.endswith(".yaml")}


def _is_number(x) -> bool:
    if isinstance(x, str):
        # YAML 1.1 reads 1e300 (no dot) as a string; Drake's loader converts it.
        try:
            float(x)
        except ValueError:
            return False
        return True
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _describe(kind) -> str:
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(
        kind, getattr(kind, "__name__", str(kind))
    )


def _check_tree(data, schema, path: str) -> None:
    """Checks raw YAML data against a dataclass schema: unknown keys and the
    type of every leaf, so that errors name the key (Drake's loader reports
    'could not convert string to float' without saying where)."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{path or 'scenario'}: expected a mapping of keys, got {data!r}")
    fields = {f.name: f.type for f in dataclasses.fields(schema)}
    for key, value in data.items():
        where = f"{path}.{key}" if path else str(key)
        if key not in fields:
            raise ScenarioError(
                f"unknown scenario key {where!r}; keys here: {', '.join(sorted(fields))}"
            )
        _check_value(value, fields[key], where)


# The keys that take one value for every joint (link) or a map by its name
# (schema.Gains, PerJoint, PerLink, PerLinkVector): what the names name and
# each value's type. The one value is a list of numbers, but for PerLink a
# number and for Gains either.
_ONE_OR_MAP = {
    Gains: ("joint", float),
    PerJoint: ("joint", float),
    PerLink: ("link", float),
    PerLinkVector: ("link", list[float]),
}


def _one_kind(value, kind):
    """The type the one value (not a map) of an _ONE_OR_MAP key must have."""
    if kind is PerLink or (kind is Gains and not isinstance(value, (list, tuple, np.ndarray))):
        return float
    return list[float]


def _check_one_or_map(value, kind, where: str) -> None:
    names, each = _ONE_OR_MAP[kind]
    if isinstance(value, dict):
        for name, x in value.items():
            if not isinstance(name, str):
                raise ScenarioError(f"{where}: {names} names must be strings, got {name!r}")
            _check_value(x, each, f"{where}.{name}")
        return
    one = _one_kind(value, kind)
    if one is float and not _is_number(value):
        expected = (
            "a number, a list (one per joint) or a map by joint name"
            if kind is Gains
            else "a number (every link) or a map by link name"
        )
        raise ScenarioError(f"{where}: expected {expected}, got {value!r}")
    _check_value(value, one, where)


def _check_value(value, kind, where: str) -> None:
    origin = typing.get_origin(kind)
    if kind in _ONE_OR_MAP:
        _check_one_or_map(value, kind, where)
    elif dataclasses.is_dataclass(kind):
        _check_tree(value, kind, where)
    elif origin is dict:
        if not isinstance(value, dict):
            raise ScenarioError(f"{where}: expected a mapping, got {value!r}")
        for name, x in value.items():
            _check_value(x, typing.get_args(kind)[1], f"{where}.{name}")
    elif origin is list:
        (item,) = typing.get_args(kind)
        if not isinstance(value, list):
            raise ScenarioError(f"{where}: expected a list, got {value!r}")
        for i, x in enumerate(value):
            _check_value(x, item, f"{where}[{i}]")
    elif kind is float:
        if not _is_number(value):
            raise ScenarioError(f"{where}: expected a number, got {value!r}")
    elif kind in (int, bool, str):
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            raise ScenarioError(f"{where}: expected {_describe(kind)}, got {value!r}")
    # Drake's own config structs (SimulatorConfig) are checked by its loader.


def _load(*, defaults=None, data=None, filename=None):
    try:
        if filename is not None:
            return yaml_load_typed(schema=Scenario, filename=str(filename), defaults=defaults)
        return yaml_load_typed(schema=Scenario, data=data, defaults=defaults)
    except (RuntimeError, ValueError, TypeError, KeyError, AssertionError) as e:
        message = " ".join(str(e).split())
        where = f"in {filename}: " if filename is not None else ""
        raise ScenarioError(f"bad scenario {where}{message}") from None


def _named_pre_pass(data: dict) -> dict:
    """Takes the per-joint maps out of raw YAML data (yaml_load_typed would
    read an untagged map as the Union's first member, a list): returns them
    by key path, to set after the typed load."""
    maps = {}
    for path in (*PER_JOINT_DEFAULTS, *NUMBER_OR_JOINT_PATHS, *LINK_PATHS):
        node = data
        for part in path[:-1]:
            node = node.get(part) if isinstance(node, dict) else None
        value = node.get(path[-1]) if isinstance(node, dict) else None
        if isinstance(value, dict) and LINK_PATHS.get(path) is PerLinkVector:
            maps[path] = {k: [float(x) for x in v] for k, v in node.pop(path[-1]).items()}
        elif isinstance(value, dict):
            maps[path] = {k: float(v) for k, v in node.pop(path[-1]).items()}
        elif path in NUMBER_OR_JOINT_PATHS and isinstance(value, list):
            # A gain's list: the Union's first member is the number.
            maps[path] = [float(v) for v in node.pop(path[-1])]
    return maps


def _set_maps(scenario: Scenario, maps: dict) -> Scenario:
    for path, value in maps.items():
        node = scenario
        for part in path[:-1]:
            node = getattr(node, part)
        setattr(node, path[-1], value)
    return scenario


def _untagged(data):
    """The data without the ``!dict`` tags Drake's typed dump writes on a
    Union's map member (a gain or a scale by name), which its loader reads
    back as a ``_tag`` key: a resolved scenario.yaml loads again."""
    if isinstance(data, dict):
        return {k: _untagged(v) for k, v in data.items() if not (k == "_tag" and v == "!dict")}
    if isinstance(data, list):
        return [_untagged(x) for x in data]
    return data


def _load_file(path) -> Scenario:
    try:
        data = yaml_load_file(str(path))
    except Exception as e:  # noqa: BLE001 - any YAML parse error
        message = " ".join(str(e).split())
        raise ScenarioError(f"scenario file {path} is not valid YAML ({message})") from None
    data = _untagged(data)
    try:
        _check_tree(data, Scenario, "")
    except ScenarioError as e:
        raise ScenarioError(f"in {path}: {e}") from None
    maps = _named_pre_pass(data)
    if not maps:
        return _load(defaults=Scenario(), filename=path)
    try:
        scenario = _load(defaults=Scenario(), data=yaml_dump(data))
    except ScenarioError as e:
        raise ScenarioError(f"in {path}: {e}") from None
    return _set_maps(scenario, maps)


def load_scenario(name_or_path: str, overrides: list[str] | tuple[str, ...] = ()) -> Scenario:
    """A built-in scenario by name, or a YAML file, with KEY=VALUE overrides
    (VALUE is YAML, KEY dotted: ``controller.mode=basic``), checked."""
    builtins = builtin_scenarios()
    path = Path(name_or_path)
    if name_or_path in builtins:
        scenario = _load_file(builtins[name_or_path])
    elif path.suffix in (".yaml", ".yml"):
        if not path.is_file():
            raise ScenarioError(f"scenario file not found: {name_or_path}")
        scenario = _load_file(path)
        # A relative model path in a scenario file means: next to that file.
        model = Path(scenario.robot.model_file)
        if "://" not in scenario.robot.model_file and not model.is_absolute():
            beside = path.resolve().parent / model
            if beside.is_file():
                scenario.robot.model_file = str(beside)
    else:
        raise ScenarioError(
            f"unknown scenario {name_or_path!r}; built-in: {', '.join(sorted(builtins))} "
            "(or give a .yaml file)"
        )
    for item in overrides:
        scenario = apply_override(scenario, item)
    check(scenario)
    return scenario


def apply_override(scenario: Scenario, item: str) -> Scenario:
    """One ``--set KEY=VALUE`` (VALUE is YAML text from the user)."""
    key, sep, value_text = item.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ScenarioError(f"--set expects KEY=VALUE, got {item!r}")
    try:
        value = yaml_load_data(value_text) if value_text.strip() else None
    except Exception as e:  # noqa: BLE001 - any YAML parse error
        raise ScenarioError(f"--set {key}: value is not valid YAML ({e})") from None
    tree = value
    for part in reversed(key.split(".")):
        tree = {part: tree}
    _check_tree(tree, Scenario, "")
    maps = _named_pre_pass(tree)
    if maps:
        return _set_maps(copy.deepcopy(scenario), maps)
    try:
        new = _load(defaults=scenario, data=yaml_dump(tree))
    except ScenarioError as e:
        raise ScenarioError(f"--set {key}={value_text}: {e}") from None
    return new


def _typed(value, kind, where: str):
    """``value`` as the schema's type ``kind`` (numbers as float, arrays as
    lists), or ScenarioError naming the key."""
    if kind in _ONE_OR_MAP:
        each = _ONE_OR_MAP[kind][1]
        if isinstance(value, dict):
            return {str(k): _typed(v, each, f"{where}.{k}") for k, v in value.items()}
        return _typed(value, _one_kind(value, kind), where)
    if dataclasses.is_dataclass(kind) or kind is SimulatorConfig:
        if not isinstance(value, kind):
            raise ScenarioError(f"{where}: expected a {kind.__name__}, got {value!r}")
        return copy.deepcopy(value)
    if typing.get_origin(kind) is dict:
        if not isinstance(value, dict):
            raise ScenarioError(f"{where}: expected a mapping, got {value!r}")
        (_, item) = typing.get_args(kind)
        return {str(k): _typed(v, item, f"{where}.{k}") for k, v in value.items()}
    if typing.get_origin(kind) is list:
        (item,) = typing.get_args(kind)
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if not isinstance(value, (list, tuple)):
            raise ScenarioError(f"{where}: expected a list, got {value!r}")
        return [_typed(x, item, f"{where}[{i}]") for i, x in enumerate(value)]
    if kind is float:
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
            raise ScenarioError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise ScenarioError(f"{where}: expected {_describe(kind)}, got {value!r}")
    return value


def vary(scenario: Scenario, changes: dict) -> Scenario:
    """A checked copy of ``scenario`` with typed values at dotted keys, e.g.
    ``vary(s, {"controller.mode": "nominal", "initial_q_deg": [8.0, 8.0]})``:
    how experiments build their variants (no YAML text)."""
    result = copy.deepcopy(scenario)
    for key, value in changes.items():
        *parents, leaf = key.split(".")
        node = result
        for part in parents:
            node = getattr(node, part, None)
            if not dataclasses.is_dataclass(node):
                raise ScenarioError(f"unknown scenario key {key!r}")
        fields = {f.name: f.type for f in dataclasses.fields(node)}
        if leaf not in fields:
            raise ScenarioError(f"unknown scenario key {key!r}")
        setattr(node, leaf, _typed(value, fields[leaf], key))
    check(result)
    return result
