"""``check``: a Scenario's checks that need no robot, each naming its key
(ScenarioError). The per-field ranges are declared in the schema and read
here by one walk; what spans fields (the control period, the plant's step,
pushes, Drake's simulator settings) is a named function each."""

import dataclasses
import math

import numpy as np
from pydrake.systems.analysis import SimulatorConfig

from drake_ivc import modes
from drake_ivc.errors import ScenarioError
from drake_ivc.scenario.schema import DEFAULT_ACCURACY, Scenario, range_error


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


def _check_ranges(node, path: str = "") -> None:
    """Every field's declared range (schema: positive, non_negative, one_of),
    in field order, into nested dataclasses and lists of them."""
    for f in dataclasses.fields(node):
        value = getattr(node, f.name)
        key = f"{path}.{f.name}" if path else f.name
        error = range_error(f, value)
        if error is not None:
            raise ScenarioError(f"{key} {error}")
        if dataclasses.is_dataclass(value):
            _check_ranges(value, key)
        elif isinstance(value, list):
            for i, item in enumerate(value):
                if dataclasses.is_dataclass(item):
                    _check_ranges(item, f"{key}[{i}]")


def _check_period(scenario: Scenario) -> None:
    """A control period the run can take in whole steps."""
    period = scenario.controller.period_s
    if period < 1e-6:
        raise ScenarioError(f"controller.period_s must be >= 1e-6 s, got {period}")
    if scenario.duration_s / period > 1e8:
        raise ScenarioError("duration_s / controller.period_s exceeds 1e8 control steps")


def _check_gravity(gravity) -> None:
    if len(gravity) != 3:
        raise ScenarioError(f"gravity must be [gx, gy, gz], got {gravity}")


def _check_plant_step(scenario: Scenario) -> None:
    """A discrete plant steps at every control instant."""
    h, period = scenario.robot.time_step_s, scenario.controller.period_s
    if h > 0 and abs(period / h - round(period / h)) > 1e-6 * period / h:
        raise ScenarioError(
            f"robot.time_step_s ({h}) must divide controller.period_s ({period}): the "
            "plant steps at every control instant"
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


def _check_sole_normal(normal) -> None:
    if normal and (len(normal) != 3 or not np.linalg.norm(normal) > 0):
        raise ScenarioError(
            f"robot.sole_normal_F must be [] (found) or a non-zero 3-vector, got {normal}"
        )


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


def _check_required(scenario: Scenario) -> None:
    """The robot's own keys: nothing of the thesis's models is inherited."""
    robot = scenario.robot
    if not robot.model_file:
        raise ScenarioError(
            "robot.model_file is required: the robot's URDF or SDF (package://... or a path)"
        )
    if not robot.stance_foot_body:
        raise ScenarioError(
            "robot.stance_foot_body is required: the body (or sole frame) the robot stands on"
        )


# A measurement or actuation delay longer than this many periods is refused
# (its buffer is state in every context).
MAX_DELAY_PERIODS = 1000
# The steepest ground_tilt_deg accepted (each angle), deg.
MAX_GROUND_TILT_DEG = 45.0


def check_uncertainty(scenario: Scenario) -> None:
    """The uncertainty block's shapes and what spans keys (the ranges are
    the schema's); link names are bound to the model later (binding)."""
    u = scenario.uncertainty
    shifts = u.com_shift_m.items() if isinstance(u.com_shift_m, dict) else [("", u.com_shift_m)]
    for link, shift in shifts:
        if len(shift) != 3:
            where = f"uncertainty.com_shift_m.{link}" if link else "uncertainty.com_shift_m"
            raise ScenarioError(f"{where} must be a 3-vector [x, y, z] in m, got {shift}")
    for name, size in (("sole_offset_m", 2), ("ground_tilt_deg", 2)):
        value = getattr(u, name)
        if len(value) != size:
            raise ScenarioError(f"uncertainty.{name} must have {size} entries, got {value}")
    if any(abs(a) >= MAX_GROUND_TILT_DEG for a in u.ground_tilt_deg):
        raise ScenarioError(
            f"uncertainty.ground_tilt_deg must be within ±{MAX_GROUND_TILT_DEG:g} deg, "
            f"got {u.ground_tilt_deg}"
        )
    for name in ("delay_periods", "actuation_delay_periods"):
        if getattr(u, name) > MAX_DELAY_PERIODS:
            raise ScenarioError(
                f"uncertainty.{name} must be <= {MAX_DELAY_PERIODS}, got {getattr(u, name)}"
            )
    for name in ("sole_offset_m", "sole_shrink_m"):
        if any(np.atleast_1d(getattr(u, name))) and scenario.robot.contact == "ground":
            # On the ground the real sole is the contact geometry itself (the
            # model's own spheres, or spheres at the sole's vertices), put in
            # the plant when its diagram is built: moving or shrinking it
            # would be structure of robots/builder.py, not a per-run value.
            raise ScenarioError(
                f"uncertainty.{name} applies to the welded foot (robot.contact: welded); on "
                "the ground the real sole is the contact geometry (the model's collision "
                "spheres, or spheres at robot.sole_polygon's vertices, which the controller "
                "uses too), built into the plant with the diagram"
            )
    if u.friction > 0 and scenario.robot.contact != "ground":
        raise ScenarioError(
            "uncertainty.friction applies on the ground (robot.contact: ground); a welded "
            "foot has no friction"
        )


def check(scenario: Scenario) -> None:
    """The schema's checks, each naming its key (ScenarioError). Finite
    values first and the ranges before what divides by them."""
    _check_finite(scenario)
    _check_required(scenario)
    _check_ranges(scenario)
    modes.options_of(scenario.controller)  # the mode's options, by its dataclass
    _check_period(scenario)
    _check_gravity(scenario.gravity)
    _check_plant_step(scenario)
    _check_pushes(scenario.pushes)
    _check_sole_normal(scenario.robot.sole_normal_F)
    _check_simulator_config(scenario.simulator_config)
    check_uncertainty(scenario)
