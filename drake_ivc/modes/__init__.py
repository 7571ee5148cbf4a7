"""Controller modes, registered once (``controller.mode``).

A mode is data (``ControllerMode``): its name, which of the invariance
switch's filters runs underneath it (systems/switch.FILTERS: Algorithm 1 or
2, the QP, the QP with capture rows, or none), what it adds upstream of the
switch (a command the filter keeps close to, in place of u_nom), the
options it reads from ``controller.options``, and what other layers read of
it (whether its runs warm-start the limit of balance, its figure style).

Every mode lives in a module of its own that defines ``MODE`` and is
registered by import path: the built-in ones below, others with
``register("my_package.my_mode")`` or the environment variable
``DRAKE_IVC_MODES`` (comma-separated paths). Batch tasks carry the paths
of the registered modes (``external_modules``), so that spawned pool and Dask
workers register them too, and the modules' source keys stored results.
Adding a mode: one file with ``MODE``, plus its path in BUILTIN (or a
``register`` call)."""

from __future__ import annotations

import dataclasses
import importlib
import os
from collections.abc import Callable
from dataclasses import dataclass

from drake_ivc.errors import ScenarioError

# The built-in modes, in the order the CLI lists them.
BUILTIN = (
    "drake_ivc.modes.nominal",
    "drake_ivc.modes.basic",
    "drake_ivc.modes.invariance",
    "drake_ivc.modes.qp",
    "drake_ivc.modes.capture",
    "drake_ivc.modes.recover",
)
# More modes by import path, for every process (spawned workers inherit it).
ENVIRONMENT_VARIABLE = "DRAKE_IVC_MODES"


@dataclass(frozen=True)
class ModeStyle:
    """How figures draw a mode."""

    colour: str = "k"
    label: str = ""


@dataclass(frozen=True)
class CommandWiring:
    """What a mode's ``add_command`` hook may use to build the command the
    filter keeps close to: the builder, the robot (robots.builder.Robot),
    the scenario, its joint vectors, the controller's state input (the
    joints' estimated state), the nominal command's port and the ZMP
    estimator (its outputs: the affine map, torque map, CoM state, ...);
    the reference (q_des, q̇_des and q̈_des), the torque limits applied (or
    None). ``logged``: the hook may add named output ports there, which the
    run logs beside the state (logs[name], one column per element)."""

    builder: object
    robot: object
    scenario: object
    joints: object
    state_port: object
    u_nom_port: object
    zmp_estimator: object
    desired_state_port: object = None
    desired_acceleration_port: object = None
    tau_max: object = None
    logged: dict = dataclasses.field(default_factory=dict)


@dataclass(frozen=True)
class ControllerMode:
    """One controller mode (see the module's docstring)."""

    name: str
    description: str  # one line, for the CLI and the docs
    # The switch's filter underneath (systems/switch.FILTERS).
    filter: str
    # Builds systems upstream of the switch and returns the output port the
    # switch takes as its command to keep close to (default: u_nom).
    add_command: Callable[[CommandWiring], object] | None = None
    # The dataclass of the mode's own options (controller.options), or None.
    options: type | None = None
    # The limit of balance: whether its runs are compared with the kernel,
    # and its rank as a warm start for the optimizer (lower first; None: not).
    compared_with_kernel: bool = False
    warm_start_rank: int | None = None
    style: ModeStyle = ModeStyle()
    # Facts of a run for details.json, from its logs (the mode's own logged
    # signals among them), or None.
    details: Callable[[dict], dict] | None = None
    # What the mode's own systems fix when built, beyond diagram.structure_key
    # (a reused diagram must not keep values a run changes): JSON-able.
    structure: Callable[[object], object] | None = None
    module: str = ""  # set by register(): the import path it came from


_REGISTRY: dict[str, ControllerMode] = {}


def register(module: str) -> ControllerMode:
    """Imports ``module`` and registers its ``MODE`` (again: a no-op)."""
    from drake_ivc.systems.switch import FILTERS

    try:
        mode = importlib.import_module(module).MODE
    except (ImportError, AttributeError) as e:
        raise ScenarioError(f"controller mode module {module!r}: {e}") from None
    if mode.filter not in FILTERS:
        raise ScenarioError(
            f"controller mode {mode.name!r}: filter must be one of {FILTERS}, got {mode.filter!r}"
        )
    known = _REGISTRY.get(mode.name)
    if known is not None and known.module != module:
        raise ScenarioError(f"controller mode {mode.name!r} is registered by {known.module!r}")
    mode = dataclasses.replace(mode, module=module)
    _REGISTRY[mode.name] = mode
    return mode


def _ensure() -> dict[str, ControllerMode]:
    if not _REGISTRY:
        extra = [m for m in os.environ.get(ENVIRONMENT_VARIABLE, "").split(",") if m.strip()]
        for module in (*BUILTIN, *(m.strip() for m in extra)):
            register(module)
    return _REGISTRY


def names() -> tuple[str, ...]:
    """Every registered mode's name, built-in ones first."""
    return tuple(_ensure())


def get(name: str) -> ControllerMode:
    modes = _ensure()
    if name not in modes:
        raise ScenarioError(f"controller.mode must be one of {tuple(modes)}, got {name!r}")
    return modes[name]


def kernel_comparison_modes() -> tuple[str, ...]:
    """The modes the limit of balance compares with its kernel."""
    return tuple(m.name for m in _ensure().values() if m.compared_with_kernel)


def warm_start_modes() -> tuple[str, ...]:
    """The modes whose runs warm-start the limit's optimizer, in rank order."""
    ranked = [m for m in _ensure().values() if m.warm_start_rank is not None]
    return tuple(m.name for m in sorted(ranked, key=lambda m: m.warm_start_rank))


def external_modules() -> tuple[str, ...]:
    """The import paths of the registered modes that are not built in: what
    a worker must register before it runs a task (batch.runner.Task)."""
    return tuple(m.module for m in _ensure().values() if m.module not in BUILTIN)


def options_of(controller) -> object | None:
    """The mode's options dataclass from ``controller.options`` (a map), or
    ScenarioError naming the key; None for a mode without options."""
    mode = get(controller.mode)
    given = dict(controller.options)
    if mode.options is None:
        if given:
            raise ScenarioError(
                f"controller.options: mode {mode.name!r} takes no options, got {sorted(given)}"
            )
        return None
    fields = {f.name for f in dataclasses.fields(mode.options)}
    unknown = sorted(set(given) - fields)
    if unknown:
        raise ScenarioError(
            f"controller.options: unknown {unknown} for mode {mode.name!r}; options: "
            f"{', '.join(sorted(fields))}"
        )
    return mode.options(**given)


def wrench_feedback(controller) -> int:
    """The contact-wrench feedback the mode's options ask for
    (``controller.options.wrench_feedback``, the QP filters' and recover's):
    0 none, 1 measured minus predicted, 2 from the momentum (ground)."""
    kind = getattr(options_of(controller), "wrench_feedback", 0)
    if kind not in (0, 1, 2):
        raise ScenarioError(f"controller.options.wrench_feedback must be 0, 1 or 2, got {kind}")
    return int(kind)
