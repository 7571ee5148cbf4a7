"""A report experiment as one object: what it runs (``compute``), the typed
result that builds (a dataclass), its figures and its claims. Each lives in
a module of its own under experiments/ that exports ``EXPERIMENT``;
registry.py lists them.

A result is stored as its ``to_data`` (dataclasses.asdict, JSON) and read
back with ``from_data``, which rebuilds the nested dataclasses from the
field types and names any field missing, unknown or of the wrong type."""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass


@dataclass(frozen=True)
class Experiment:
    """One experiment of the report.

    ``compute(**settings)`` (plus ``store`` and ``workers`` when it
    ``sweeps``) returns an instance of ``result``, or ``(result, runs)``
    with the SimulationResults its figures draw (not stored);
    ``settings(preset, needed)`` gives its keyword arguments from a
    declarations.Preset and the results of its ``needs`` (by name);
    ``figures(result, runs, folder)`` draws PNGs into ``folder`` (the
    report's fig/) and replays into its parent; ``claims(result, needed)``
    returns its report.claims.Claim list; ``meta(result)`` lines for the
    page's header. ``scenarios``: the built-in scenarios it varies (their
    resolved contents key its cache)."""

    name: str  # report/data/<name>_<preset>.json; --only names it
    scenarios: tuple[str, ...]
    settings: Callable[..., dict]
    compute: Callable[..., object]
    result: type
    claims: Callable[..., list]
    figures: Callable[..., None] | None = None
    needs: tuple[str, ...] = ()  # experiments whose results settings or claims read
    sweeps: bool = False
    meta: Callable[..., dict] | None = None

    def run(self, **kwargs) -> tuple[object, dict]:
        """``compute``, with its result checked to be a ``result``."""
        output = self.compute(**kwargs)
        result, runs = output if isinstance(output, tuple) else (output, {})
        if not isinstance(result, self.result):
            raise TypeError(
                f"experiment {self.name!r}: compute returned {type(result).__name__}, "
                f"not {self.result.__name__}"
            )
        return result, runs or {}


@dataclass(frozen=True)
class RunSummary:
    """One run's summary (simulation.summarize, the keys of ``drake-ivc run
    --json``), typed. ``of`` takes a summary dict: a key it lacks fails
    there; keys beyond these are left out."""

    schema_version: int
    scenario: str
    robot: str
    simulated_s: float
    outcome: str
    fall_time_s: float | None
    fall_reason: str | None
    settled_s: float | None
    zmp_left_sole: bool
    first_zmp_exit_s: float | None
    max_zmp_violation_m: float | None
    corrective_steps: int
    corrective_episodes: int
    point_steps: int
    qp_infeasible_steps: int
    max_torque_jump_Nm: float
    final_tracking_error_deg: float
    final_max_speed_deg_s: float
    torque_limited_steps: int
    joint_limit_steps: int
    max_foot_tilt_deg: float | None
    max_cop_error_m: float | None
    foot_slip_m: float | None
    wall_s: float
    realtime_factor: float | None

    @classmethod
    def of(cls, summary: dict) -> RunSummary:
        return picked(cls, summary)


def picked(kind: type, summary: dict):
    """A ``kind`` (a dataclass) from the summary's values at its field names;
    a missing one fails, naming it."""
    missing = [f.name for f in dataclasses.fields(kind) if f.name not in summary]
    if missing:
        raise KeyError(f"{kind.__name__}: the summary has no {missing}")
    return kind(**{f.name: summary[f.name] for f in dataclasses.fields(kind)})


def to_data(result) -> dict:
    """The result as JSON-able data (dataclasses.asdict)."""
    return dataclasses.asdict(result)


def from_data(kind, data, where: str = ""):
    """``data`` (JSON: dicts, lists, scalars) as ``kind``: dataclasses
    rebuilt from their field types, recursively; TypeError names the path
    to a field that is missing, unknown or of the wrong type."""
    where = where or getattr(kind, "__name__", str(kind))
    if dataclasses.is_dataclass(kind):
        return _dataclass_from(kind, data, where)
    origin, args = typing.get_origin(kind), typing.get_args(kind)
    if origin is list:
        _expect(isinstance(data, list), kind, data, where)
        return [from_data(args[0], v, f"{where}[{k}]") for k, v in enumerate(data)]
    if origin in (dict, Mapping):
        _expect(isinstance(data, dict), kind, data, where)
        return {k: from_data(args[1], v, f"{where}[{k!r}]") for k, v in data.items()}
    if origin in (types.UnionType, typing.Union):
        if data is None and type(None) in args:
            return None
        errors = []
        for option in (a for a in args if a is not type(None)):
            try:
                return from_data(option, data, where)
            except TypeError as e:
                errors.append(str(e))
        raise TypeError(errors[0] if len(errors) == 1 else f"{where}: {data!r} is not {kind}")
    if kind is typing.Any or kind is object:
        return data
    if kind is float:
        _expect(isinstance(data, int | float) and not isinstance(data, bool), kind, data, where)
    else:
        _expect(isinstance(data, kind), kind, data, where)
    return data


def _dataclass_from(kind, data, where: str):
    _expect(isinstance(data, dict), kind, data, where)
    hints = typing.get_type_hints(kind)
    fields = {f.name: f for f in dataclasses.fields(kind) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise TypeError(f"{where}: {kind.__name__} has no field(s) {unknown}")
    missing = [
        name
        for name, f in fields.items()
        if name not in data
        and f.default is dataclasses.MISSING
        and f.default_factory is dataclasses.MISSING
    ]
    if missing:
        raise TypeError(f"{where}: {kind.__name__} is missing field(s) {missing}")
    return kind(**{n: from_data(hints[n], v, f"{where}.{n}") for n, v in data.items()})


def _expect(ok: bool, kind, data, where: str) -> None:
    if not ok:
        name = getattr(kind, "__name__", str(kind))
        raise TypeError(f"{where}: expected {name}, got {type(data).__name__} {data!r:.60}")


def checked(kind, result):
    """``result`` (a ``kind``) as it reads back from its stored data: what
    the report's figures and claims see, whether computed now or stored."""
    return from_data(kind, to_data(result))
