"""Scenarios: one dataclass tree per experiment, loaded from YAML with
``yaml_load_typed`` and overridden by ``--set KEY=VALUE`` pairs or, in code,
by ``vary`` (typed values, never YAML text).

One path from YAML to a validated Scenario, in two stages: the schema at
load (keys and types of the raw YAML, then ``check``: option lists and
ranges; ``vary`` checks its typed values and calls ``check`` too) and
``bind`` (what needs the built robot: one value per joint, push bodies).
"""

import copy
import dataclasses
import math
import typing
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
from pydrake.common.yaml import (
    yaml_dump,
    yaml_dump_typed,
    yaml_load_data,
    yaml_load_file,
    yaml_load_typed,
)
from pydrake.systems.analysis import SimulatorConfig

from drake_ivc.errors import ScenarioError
from drake_ivc.robots.ground import CONTACTS
from drake_ivc.robots.zmp_model import ZMP_METHODS
from drake_ivc.systems.corrective import SOLUTIONS
from drake_ivc.systems.fall_monitor import FALL_RULES
from drake_ivc.systems.switch import MODES

# Table A.1 of the thesis, in its order (the SolePolygon builds the hull);
# in the stance foot's frame, m.
THESIS_SOLE_POLYGON = [
    [-0.050, 0.012],
    [-0.025, 0.035],
    [0.000, 0.045],
    [0.050, 0.050],
    [0.100, 0.050],
    [0.150, 0.040],
    [0.175, 0.028],
    [0.197, 0.000],
    [0.175, -0.028],
    [0.150, -0.040],
    [0.100, -0.050],
    [0.050, -0.050],
    [0.000, -0.045],
    [-0.025, -0.035],
    [-0.050, -0.012],
]

# simulator_config.accuracy when error control is turned on (the
# error-controlled RK3 that was the default before fixed steps).
DEFAULT_ACCURACY = 1e-8


# One value per joint: a list in the plant's joint (velocity) order, or a map
# by joint name (for models with tens of joints). YAML's untagged map goes
# through _named_pre_pass (yaml_load_typed would take the first Union member).
PerJoint = typing.Union[list[float], dict[str, float]]  # noqa: UP007 - Drake's yaml wants typing.Union
# Where a joint not named in a map takes its value from.
PER_JOINT_DEFAULTS = {
    ("robot", "torque_limits_Nm"): math.inf,
    ("reference", "amplitude_deg"): 0.0,
    ("reference", "frequency_hz"): 1.0,
    ("reference", "offset_deg"): 0.0,
    ("controller", "weights"): 1.0,
    ("initial_q_deg",): 0.0,
    ("initial_qdot_deg_s",): 0.0,
}


@dataclass
class RobotConfig:
    # Reported as "robot" in the summary.
    name: str = "two_dof"
    # package://drake_ivc/<file> (the sdf/ folder), an absolute path, or a path
    # relative to the working directory or to the scenario file.
    model_file: str = "package://drake_ivc/two_dof_pendulum.sdf"
    # The body welded to the world whose sole carries the ZMP.
    stance_foot_body: str = "foot"
    # Sole vertices in the stance foot's frame (x, y), m, in order around the
    # boundary; the foot's sole lies on the ground (z = 0).
    sole_polygon: list[list[float]] = field(default_factory=lambda: THESIS_SOLE_POLYGON)
    # One of FALL_RULES.
    fall_rule: str = "joint_beyond_90deg"
    # End the run as foot_unloaded when the applied u needs D(u) ≤ 0 (the
    # ground would have to pull: a real foot lifts off). False: only note it
    # and go on to the fall rule, as the thesis's welded-foot simulation did.
    stop_on_foot_unloaded: bool = True
    # One of TORQUE_LIMITS: none | model (the file's effort limits, N·m);
    # torque_limits_Nm (a list or a map by joint name) sets them explicitly.
    # Where limits apply, the computed torque is saturated in the diagram.
    torque_limits: str = "none"
    torque_limits_Nm: PerJoint = field(default_factory=list)
    # One of CONTACTS: welded (the thesis: the stance foot welded to the
    # world) | ground (a floating base, the stance foot resting on a ground
    # half-space with point contacts, docs/method.md §11).
    contact: str = "welded"
    # The plant's time step, s: 0 = the contact's default (continuous when
    # welded; DEFAULT_GROUND_TIME_STEP_S on the ground); > 0 = a discrete
    # (SAP) plant, welded or on the ground.
    time_step_s: float = 0.0
    # Coulomb friction between the sole and the ground (static = dynamic).
    friction: float = 1.0
    # On the ground, the run ends as foot_tipped beyond this tilt of the
    # foot, deg; as foot_slipped beyond this horizontal slide, m; as
    # foot_lifted when its lowest contact point rises this far, m.
    foot_tilt_limit_deg: float = 5.0
    foot_slip_limit_m: float = 0.005
    foot_lift_limit_m: float = 0.002


@dataclass
class ReferenceConfig:
    """q_des,i(t) = A_i sin(2π f_i t) + c_i."""

    # A_i, degrees (a list, one per joint, or a map by joint name: unnamed 0).
    amplitude_deg: PerJoint = field(default_factory=lambda: [0.0, 0.0])
    # f_i, Hz (list or map; unnamed 1).
    frequency_hz: PerJoint = field(default_factory=lambda: [1.0, 1.0])
    # c_i, degrees (list or map; unnamed 0).
    offset_deg: PerJoint = field(default_factory=lambda: [0.0, 0.0])


@dataclass
class ControllerConfig:
    # One of MODES: nominal | basic (Algorithm 1) | invariance (Algorithm 2) |
    # qp (every edge at once) | capture (qp plus soft capture-point barrier
    # rows, docs/method.md §12).
    mode: str = "invariance"
    # One of SOLUTIONS: least_norm | least_deviation | weighted.
    solution: str = "weighted"
    # Diagonal of W (weighted option), list or map by joint name (unnamed 1);
    # empty = identity.
    weights: PerJoint = field(default_factory=list)
    # K_P = kp I, 1/s².
    kp: float = 5.0
    # K_D = kd I, 1/s.
    kd: float = 2.5
    # Control period (zero-order hold on u), s.
    period_s: float = 0.001
    # "Inside" means max_i h_i ≤ tolerance_m, m.
    tolerance_m: float = 1e-9
    # Distance kept inside every edge, m (Algorithms 1 and 2 switch at the
    # sole inset by it and hold the ZMP on the inset edges; the qp mode
    # keeps it in its edge rows).
    margin_m: float = 0.0
    # qp and capture: lower bound on the foot's normal force D(u), N.
    min_normal_force_N: float = 1.0
    # capture only: the barrier's rate γ, 1/s (0 = ω = √(g / z_CoM) at the state).
    capture_rate: float = 0.0


@dataclass
class ZmpConfig:
    # One of ZMP_METHODS: point_mass (the thesis's formula: every body a
    # point mass at its CoM) | wrench (centre of pressure of the full rigid-body reaction wrench).
    method: str = "point_mass"


@dataclass
class PushConfig:
    """An impulse J delivered as the constant force J / duration_s."""

    # Start of the pulse, s.
    time_s: float = 1.0
    # J in the world frame, N·s.
    impulse_Ns: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Pulse length, s.
    duration_s: float = 0.01
    # The body pushed.
    body: str = "torso"
    # Where on the body, in its frame, m.
    p_BoBq_B: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class LimitConfig:
    """The limit of balance (docs/method.md §13): what "recoverable" means
    and how the trajectory optimization looks for it."""

    # Horizon T: a state is recoverable when some admissible command history
    # brings it to rest within T, s.
    horizon_s: float = 3.0
    # "At rest": every joint within this of the mean posture (the
    # reference's offsets), deg, and slower than this, deg/s.
    rest_tolerance_deg: float = 0.5
    rest_tolerance_deg_s: float = 0.5
    # Knots: u held over knot_s (whole control periods) for the first
    # fine_s, then over coarse_knot_s.
    knot_s: float = 0.02
    fine_s: float = 1.0
    coarse_knot_s: float = 0.1
    # The ZMP kept this far inside every edge in the optimization (it moves
    # between knots; the certificate checks the sole itself), m.
    margin_m: float = 0.001
    # SNOPT's major iterations per solve.
    solver_iterations: int = 300
    # The flywheel bound's upper body where the model has no limits
    # (0 = the model's own): its rotation θ_max, deg, and torque τ_max, N·m.
    flywheel_theta_max_deg: float = 0.0
    flywheel_tau_max_Nm: float = 0.0


@dataclass
class Scenario:
    # Reported as "scenario" in the summary.
    name: str = "custom"
    robot: RobotConfig = field(default_factory=RobotConfig)
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    zmp: ZmpConfig = field(default_factory=ZmpConfig)
    # q(0), degrees (list, or map by joint name: unnamed 0).
    initial_q_deg: PerJoint = field(default_factory=lambda: [0.0, 0.0])
    # q̇(0), degrees/s (list or map); empty = at rest.
    initial_qdot_deg_s: PerJoint = field(default_factory=list)
    # Start on the reference: q(0) = q_des(0), q̇(0) = q̇_des(0) (overrides the two above).
    start_on_reference: bool = False
    # Pushes on the robot.
    pushes: list[PushConfig] = field(default_factory=list)
    # The limit of balance (drake-ivc limit).
    limit: LimitConfig = field(default_factory=LimitConfig)
    # Simulated time, s.
    duration_s: float = 5.0
    # Stop early (outcome balanced) once |q − q_des| and |q̇| are below this,
    # deg and deg/s, with u_nom in charge, the reference constant and every
    # push over; 0 = never. Sweeps use it: the classification cannot change.
    stop_when_settled_deg: float = 0.0
    # Gravity in the ground frame, m/s² (tilt it for an inclined ground).
    gravity: list[float] = field(default_factory=lambda: [0.0, 0.0, -9.80665])
    # Drake's integrator settings. Steps never straddle a control update or
    # a push edge (events bound them), and τ = M u + n makes q̈ = u with u
    # held: q(t) is quadratic on every step, which any Runge–Kutta method of
    # order ≥ 2 integrates exactly, so a fixed step loses nothing there; only
    # a push (q̈ = u + M⁻¹Jᵀf) has a truncation error (docs/performance.md).
    simulator_config: SimulatorConfig = field(
        default_factory=lambda: SimulatorConfig(
            integration_scheme="runge_kutta3",
            max_step_size=0.001,
            use_error_control=False,
            accuracy=DEFAULT_ACCURACY,  # used only if use_error_control is set
        )
    )


# Keys whose value must be one of a list (each list kept where it is implemented).
CHOICES = {
    ("controller", "mode"): MODES,
    ("controller", "solution"): SOLUTIONS,
    ("zmp", "method"): ZMP_METHODS,
    ("robot", "fall_rule"): FALL_RULES,
    ("robot", "torque_limits"): ("none", "model"),
    ("robot", "contact"): CONTACTS,
}
# Keys that must be > 0 (and, for the second set, >= 0).
POSITIVE = (
    ("robot", "friction"),
    ("robot", "foot_tilt_limit_deg"),
    ("robot", "foot_slip_limit_m"),
    ("robot", "foot_lift_limit_m"),
    ("controller", "kp"),
    ("controller", "kd"),
    ("controller", "period_s"),
    ("controller", "min_normal_force_N"),
    ("duration_s",),
    ("limit", "horizon_s"),
    ("limit", "rest_tolerance_deg"),
    ("limit", "rest_tolerance_deg_s"),
    ("limit", "knot_s"),
    ("limit", "coarse_knot_s"),
    ("limit", "solver_iterations"),
)
NON_NEGATIVE = (
    ("controller", "tolerance_m"),
    ("controller", "margin_m"),
    ("controller", "capture_rate"),
    ("robot", "time_step_s"),
    ("limit", "fine_s"),
    ("limit", "margin_m"),
    ("limit", "flywheel_theta_max_deg"),
    ("limit", "flywheel_tau_max_Nm"),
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


def _check_value(value, kind, where: str) -> None:
    origin = typing.get_origin(kind)
    if kind is PerJoint:
        if isinstance(value, dict):
            for name, x in value.items():
                if not isinstance(name, str):
                    raise ScenarioError(f"{where}: joint names must be strings, got {name!r}")
                _check_value(x, float, f"{where}.{name}")
        else:
            _check_value(value, list[float], where)
    elif dataclasses.is_dataclass(kind):
        _check_tree(value, kind, where)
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
    for path in PER_JOINT_DEFAULTS:
        node = data
        for part in path[:-1]:
            node = node.get(part) if isinstance(node, dict) else None
        if isinstance(node, dict) and isinstance(node.get(path[-1]), dict):
            maps[path] = {k: float(v) for k, v in node.pop(path[-1]).items()}
    return maps


def _set_maps(scenario: Scenario, maps: dict) -> Scenario:
    for path, value in maps.items():
        node = scenario
        for part in path[:-1]:
            node = getattr(node, part)
        setattr(node, path[-1], value)
    return scenario


def _load_file(path) -> Scenario:
    try:
        data = yaml_load_file(str(path))
    except Exception as e:  # noqa: BLE001 - any YAML parse error
        message = " ".join(str(e).split())
        raise ScenarioError(f"scenario file {path} is not valid YAML ({message})") from None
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
    if kind is PerJoint:
        if isinstance(value, dict):
            return {str(k): _typed(v, float, f"{where}.{k}") for k, v in value.items()}
        return _typed(value, list[float], where)
    if dataclasses.is_dataclass(kind) or kind is SimulatorConfig:
        if not isinstance(value, kind):
            raise ScenarioError(f"{where}: expected a {kind.__name__}, got {value!r}")
        return copy.deepcopy(value)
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


def _get(scenario, path):
    for part in path:
        scenario = getattr(scenario, part)
    return scenario


def _check_finite(scenario: Scenario) -> None:
    def walk(obj, path):
        if isinstance(obj, float):
            if not math.isfinite(obj):
                raise ScenarioError(f"scenario value {path} is not finite ({obj})")
        elif isinstance(obj, list):
            for i, x in enumerate(obj):
                walk(x, f"{path}[{i}]")
        elif isinstance(obj, dict):
            for name, x in obj.items():
                walk(x, f"{path}.{name}")
        elif dataclasses.is_dataclass(obj):
            for f in dataclasses.fields(obj):
                walk(getattr(obj, f.name), f"{path}.{f.name}" if path else f.name)

    walk(scenario, "")


def _check_simulator_config(config: SimulatorConfig) -> None:
    for name in ("max_step_size", "accuracy"):
        value = getattr(config, name)
        if not math.isfinite(value) or value <= 0:
            raise ScenarioError(f"scenario value simulator_config.{name} must be > 0")
    if config.publish_every_time_step:
        # The loggers sample at the control period; forced publishes would
        # add samples between them and break the logs' alignment.
        raise ScenarioError(
            "simulator_config.publish_every_time_step must be false (the logs are sampled "
            "at controller.period_s)"
        )
    # accuracy only steers an error-controlled integrator.
    if not config.use_error_control and config.accuracy != DEFAULT_ACCURACY:
        raise ScenarioError(
            f"simulator_config.accuracy={config.accuracy:g} has no effect with fixed steps "
            "(use_error_control: false, the default); set simulator_config.use_error_control="
            "true as well"
        )


def _check_pushes(pushes) -> None:
    for k, push in enumerate(pushes):
        if len(push.impulse_Ns) != 3 or len(push.p_BoBq_B) != 3:
            raise ScenarioError(f"pushes[{k}]: impulse_Ns and p_BoBq_B must be 3-vectors")
        if not push.duration_s > 0:
            raise ScenarioError(f"pushes[{k}]: duration_s must be > 0")
        if not push.time_s >= 0:
            raise ScenarioError(f"pushes[{k}]: time_s must be >= 0")
        with np.errstate(over="ignore"):
            F_W = np.asarray(push.impulse_Ns, dtype=float) / push.duration_s
        if not np.all(np.isfinite(F_W)):
            raise ScenarioError(f"pushes[{k}]: impulse_Ns / duration_s overflows")


def check(scenario: Scenario) -> None:
    """The schema's checks, each naming its key (ScenarioError)."""
    _check_finite(scenario)
    for path, options in CHOICES.items():
        if _get(scenario, path) not in options:
            raise ScenarioError(
                f"{'.'.join(path)} must be one of {options}, got {_get(scenario, path)!r}"
            )
    for path in POSITIVE:
        if not _get(scenario, path) > 0:
            raise ScenarioError(f"{'.'.join(path)} must be > 0, got {_get(scenario, path)}")
    for path in NON_NEGATIVE:
        if not _get(scenario, path) >= 0:
            raise ScenarioError(f"{'.'.join(path)} must be >= 0, got {_get(scenario, path)}")
    c = scenario.controller
    if c.period_s < 1e-6:
        raise ScenarioError(f"controller.period_s must be >= 1e-6 s, got {c.period_s}")
    if scenario.duration_s / c.period_s > 1e8:
        raise ScenarioError("duration_s / controller.period_s exceeds 1e8 control steps")
    if len(scenario.gravity) != 3:
        raise ScenarioError(f"gravity must be [gx, gy, gz], got {scenario.gravity}")
    h = scenario.robot.time_step_s
    if h > 0 and abs(c.period_s / h - round(c.period_s / h)) > 1e-6 * c.period_s / h:
        raise ScenarioError(
            f"robot.time_step_s ({h}) must divide controller.period_s ({c.period_s}): the "
            "plant steps at every control instant"
        )
    _check_pushes(scenario.pushes)
    _check_simulator_config(scenario.simulator_config)


@dataclass(frozen=True)
class JointVectors:
    """The scenario's per-joint values for a robot with nv joints (SI units)."""

    weights: np.ndarray  # diagonal of W
    amplitude: np.ndarray  # A, rad
    frequency_hz: np.ndarray  # f, Hz
    offset: np.ndarray  # c, rad
    q0: np.ndarray  # rad
    v0: np.ndarray  # rad/s

    @property
    def q_target(self) -> np.ndarray | None:
        """q_des when the reference is constant (all amplitudes zero)."""
        return None if np.any(self.amplitude) else self.offset


def _vector(values, n, name, plant=None, default=0.0) -> np.ndarray:
    """One value per joint, from a list (the plant's velocity order) or a map
    by joint name (unnamed joints take ``default``)."""
    if isinstance(values, dict):
        array = np.full(n, default)
        for joint_name, value in values.items():
            if not plant.HasJointNamed(joint_name):
                joints = [plant.get_joint(j).name() for j in plant.GetJointIndices()]
                names = ", ".join(j for j in joints if plant.GetJointByName(j).num_velocities())
                raise ScenarioError(
                    f"{name}: the model has no joint {joint_name!r}; joints: {names}"
                )
            joint = plant.GetJointByName(joint_name)
            if joint.num_velocities() != 1:
                raise ScenarioError(f"{name}: joint {joint_name!r} has no single degree of freedom")
            array[joint.velocity_start()] = value
        return array
    array = np.asarray(values, dtype=float)
    if array.shape != (n,):
        raise ScenarioError(f"{name} must have {n} entries (one per joint), got {list(values)}")
    return array


def bind(scenario: Scenario, plant) -> JointVectors:
    """The robot-bound checks, once the (finalized) plant is built: one value
    per joint, pushed bodies that exist and move. Returns the joint vectors."""
    nv = plant.num_velocities()
    c = scenario.controller

    def per_joint(path, name):
        value = scenario
        for part in path:
            value = getattr(value, part)
        return _vector(value, nv, name, plant, PER_JOINT_DEFAULTS[path])

    weights = (
        per_joint(("controller", "weights"), "controller.weights") if c.weights else np.ones(nv)
    )
    if not np.all(weights > 0):
        raise ScenarioError(f"controller.weights must all be > 0, got {c.weights}")
    qdot = scenario.initial_qdot_deg_s
    vectors = dict(
        weights=weights,
        amplitude=np.radians(per_joint(("reference", "amplitude_deg"), "reference.amplitude_deg")),
        frequency_hz=per_joint(("reference", "frequency_hz"), "reference.frequency_hz"),
        offset=np.radians(per_joint(("reference", "offset_deg"), "reference.offset_deg")),
        q0=np.radians(per_joint(("initial_q_deg",), "initial_q_deg")),
        v0=np.radians(per_joint(("initial_qdot_deg_s",), "initial_qdot_deg_s"))
        if qdot
        else np.zeros(nv),
    )
    if scenario.start_on_reference:
        # q_des(0) = c, q̇_des(0) = A ω (sin 0 = 0, cos 0 = 1).
        vectors["q0"] = vectors["offset"].copy()
        vectors["v0"] = vectors["amplitude"] * 2 * math.pi * vectors["frequency_hz"]
    check_push_bodies(scenario.pushes, plant)
    return JointVectors(**vectors)


def torque_limits(scenario: Scenario, plant, effort_limits: dict) -> np.ndarray | None:
    """τ_max per joint (velocity order, N·m, inf = none), or None where no
    limit applies: robot.torque_limits_Nm if given, else the model file's
    effort limits with robot.torque_limits = model."""
    r = scenario.robot
    nv = plant.num_velocities()
    if r.torque_limits_Nm:
        limits = _vector(r.torque_limits_Nm, nv, "robot.torque_limits_Nm", plant, math.inf)
    elif r.torque_limits == "model":
        named = {name: value for name, value in effort_limits.items() if plant.HasJointNamed(name)}
        limits = _vector(named, nv, "robot.torque_limits", plant, math.inf)
    else:
        return None
    if not np.all(limits > 0):
        raise ScenarioError(f"robot.torque_limits_Nm must all be > 0, got {limits.tolist()}")
    return limits if np.any(np.isfinite(limits)) else None


def check_push_bodies(pushes, plant) -> None:
    """Every pushed body exists and is not welded to the world."""
    for k, push in enumerate(pushes):
        if not plant.HasBodyNamed(push.body):
            raise ScenarioError(f"pushes[{k}]: the model has no body named {push.body!r}")
        if plant.IsAnchored(plant.GetBodyByName(push.body)):
            raise ScenarioError(
                f"pushes[{k}]: body {push.body!r} is welded to the world; a push there "
                "would do nothing"
            )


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
    if kind is PerJoint:
        return dict(data) if isinstance(data, dict) else list(data)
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
