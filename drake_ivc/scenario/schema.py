"""The scenario's schema: one dataclass per section, each field with its unit
and, in its metadata, its range (``positive``, ``non_negative``, ``one_of``),
so that a field and its check are read and edited together. The checks that
span fields are in ``checks``."""

import dataclasses
import math
import typing
from dataclasses import dataclass, field

from pydrake.systems.analysis import SimulatorConfig

from drake_ivc import modes
from drake_ivc.robots.ground import CONTACTS
from drake_ivc.robots.zmp_model import ZMP_METHODS
from drake_ivc.systems.corrective import SOLUTIONS
from drake_ivc.systems.fall_monitor import FALL_RULES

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

# robot.torque_limits: none, or the model file's effort limits.
TORQUE_LIMITS = ("none", "model")


# One value per joint: a list in the plant's joint (velocity) order, or a map
# by joint name (for models with tens of joints). YAML's untagged map goes
# through loading._named_pre_pass (yaml_load_typed would take the first Union member).
PerJoint = typing.Union[list[float], dict[str, float]]  # noqa: UP007 - Drake's yaml wants typing.Union
# A gain: a number for every joint, a list (one per joint) or a map by joint
# name; lists and maps go through loading._named_pre_pass as PerJoint's do.
Gains = typing.Union[float, list[float], dict[str, float]]  # noqa: UP007 - as PerJoint
GAIN_PATHS = (("controller", "kp"), ("controller", "kd"))
# Keys that take a number for every joint, a list or a map by joint name (as
# the gains do), and keys by link name (robots' bodies): a number, or a
# 3-vector, for every link, or a map by link name.
NUMBER_OR_JOINT_PATHS = (*GAIN_PATHS, ("uncertainty", "q_bias_deg"))
PerLink = typing.Union[float, dict[str, float]]  # noqa: UP007 - as PerJoint
PerLinkVector = typing.Union[list[float], dict[str, list[float]]]  # noqa: UP007 - as PerJoint
LINK_PATHS = {
    ("uncertainty", "mass_scale"): PerLink,
    ("uncertainty", "inertia_scale"): PerLink,
    ("uncertainty", "com_shift_m"): PerLinkVector,
}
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


def positive(default):
    """A field that must be > 0 (checks.check reads the metadata)."""
    return field(default=default, metadata={"check": "> 0"})


def non_negative(default):
    """A field that must be >= 0."""
    return field(default=default, metadata={"check": ">= 0"})


def one_of(default, options):
    """A field whose value must be one of ``options`` (each list kept where
    it is implemented; a function for a list that grows, as the registered
    controller modes)."""
    return field(default=default, metadata={"check": "one of", "options": options})


# The ranges' tests, by their text in the metadata. `x > 0` rather than
# `not x <= 0`: a NaN fails.
_HOLDS = {"> 0": lambda x: x > 0, ">= 0": lambda x: x >= 0}


def range_error(f: dataclasses.Field, value) -> str | None:
    """What the field's declared range says of ``value`` ("must be > 0, got
    -1.0"), or None if it holds or the field declares none."""
    rule = f.metadata.get("check")
    if rule is None:
        return None
    if isinstance(value, (list, dict)):  # a gain per joint: each value
        values = value.values() if isinstance(value, dict) else value
        bad = [x for x in values if not _HOLDS[rule](x)]
        return f"must be {rule}, got {value}" if bad else None
    if rule == "one of":
        options = f.metadata["options"]
        options = options() if callable(options) else options
        return None if value in options else f"must be one of {options}, got {value!r}"
    return None if _HOLDS[rule](value) else f"must be {rule}, got {value}"


@dataclass
class RobotConfig:
    # Reported as "robot" in the summary ("" = the model file's name).
    name: str = ""
    # Required: package://drake_ivc/<file> (the sdf/ folder), package://<a
    # package>/..., an absolute path, or a path relative to the working
    # directory or to the scenario file.
    model_file: str = ""
    # Required: the body (or a sole frame fixed to it) welded to the world,
    # or resting on the ground, whose sole carries the ZMP.
    stance_foot_body: str = ""
    # Sole vertices in the stance foot's frame (x, y), m, in order around the
    # boundary; the foot's sole lies on the ground (z = 0). [] = from the
    # foot's collision geometry (the thesis's models have none: their
    # scenarios give table A.1's polygon).
    sole_polygon: list[list[float]] = field(default_factory=list)
    # One of FALL_RULES (the thesis's 2-DOF uses joint_beyond_90deg).
    fall_rule: str = one_of("link_below_ground", FALL_RULES)
    # End the run as foot_unloaded when the applied u needs D(u) ≤ 0 (the
    # ground would have to pull: a real foot lifts off). False: only note it
    # and go on to the fall rule, as the thesis's welded-foot simulation did.
    stop_on_foot_unloaded: bool = True
    # One of TORQUE_LIMITS: none | model (the file's effort limits, N·m);
    # torque_limits_Nm (a list or a map by joint name) sets them explicitly.
    # Where limits apply, the computed torque is saturated in the diagram.
    torque_limits: str = one_of("none", TORQUE_LIMITS)
    torque_limits_Nm: PerJoint = field(default_factory=list)
    # One of CONTACTS: welded (the thesis: the stance foot welded to the
    # world) | ground (a floating base, the stance foot resting on a ground
    # half-space with point contacts, docs/method.md §11).
    contact: str = one_of("welded", CONTACTS)
    # The plant's time step, s: 0 = the contact's default (continuous when
    # welded; DEFAULT_GROUND_TIME_STEP_S on the ground); > 0 = a discrete
    # (SAP) plant, welded or on the ground.
    time_step_s: float = non_negative(0.0)
    # Coulomb friction between the sole and the ground (static = dynamic).
    friction: float = positive(1.0)
    # On the ground, the run ends as foot_tipped beyond this tilt of the
    # foot, deg; as foot_slipped beyond this horizontal slide, m; as
    # foot_lifted when its lowest contact point rises this far, m.
    foot_tilt_limit_deg: float = positive(5.0)
    foot_slip_limit_m: float = positive(0.005)
    foot_lift_limit_m: float = positive(0.002)
    # Joints welded at these values in every plant: deg by joint name (m for a
    # prismatic joint). Every mimic joint is locked as well, at multiplier ·
    # q_leader + offset (docs/method.md §11.1). In a URDF model.
    locked_joints: dict[str, float] = field(default_factory=dict)
    # The stance foot's sole normal, pointing up into the foot, in its frame
    # (3 numbers, any length > 0); [] = found from the foot's geometry.
    sole_normal_F: list[float] = field(default_factory=list)


@dataclass
class ReferenceConfig:
    """q_des,i(t) = A_i sin(2π f_i t) + c_i."""

    # A_i, degrees (a list, one per joint, or a map by joint name: unnamed 0).
    amplitude_deg: PerJoint = field(default_factory=dict)
    # f_i, Hz (list or map; unnamed 1).
    frequency_hz: PerJoint = field(default_factory=dict)
    # c_i, degrees (list or map; unnamed 0); [] = not given: the start
    # posture, held.
    offset_deg: PerJoint = field(default_factory=list)
    # From this time on, s, q_des = c held (q̇_des = q̈_des = 0): the dance
    # up to it, the mean posture after (the limit's ground to-rest runs hold
    # from the push's time, docs/method.md §13); 0 = never.
    hold_from_s: float = non_negative(0.0)


@dataclass
class ControllerConfig:
    # A registered mode (drake_ivc.modes): nominal | basic (Algorithm 1) |
    # invariance (Algorithm 2) | qp (every edge at once) | capture (qp plus
    # soft capture-point barrier rows, docs/method.md §12) | one registered
    # by import path.
    mode: str = one_of("invariance", modes.names)
    # The mode's own options (its ControllerMode.options dataclass), by name.
    options: dict[str, float] = field(default_factory=dict)
    # One of SOLUTIONS: least_norm | least_deviation | weighted.
    solution: str = one_of("weighted", SOLUTIONS)
    # Diagonal of W (weighted option), list or map by joint name (unnamed 1);
    # empty = identity.
    weights: PerJoint = field(default_factory=list)
    # K_P's diagonal, 1/s², and K_D's, 1/s: a number (every joint), a list
    # (one per joint) or a map by joint name (unnamed joints: the base gain,
    # the bandwidth's if set, else 5 and 2.5, the thesis's).
    kp: Gains = positive(5.0)
    kd: Gains = positive(2.5)
    # A joint servo's bandwidth ω, rad/s, and damping ratio ζ: when ω > 0 the
    # base gains of every joint are kp = ω², kd = 2ζω, in place of numbers in
    # kp and kd (their lists and maps still set the joints they name). The
    # thesis's 5 and 2.5 are ω = 2.2 rad/s; humanoids' servos run at 10–30.
    bandwidth_rad_s: float = non_negative(0.0)
    damping_ratio: float = positive(1.0)
    # Control period (zero-order hold on u), s.
    period_s: float = positive(0.001)
    # "Inside" means max_i h_i ≤ tolerance_m, m.
    tolerance_m: float = non_negative(1e-9)
    # Distance kept inside every edge, m (Algorithms 1 and 2 switch at the
    # sole inset by it and hold the ZMP on the inset edges; the qp mode
    # keeps it in its edge rows).
    margin_m: float = non_negative(0.0)
    # qp and capture: lower bound on the foot's normal force D(u), N.
    min_normal_force_N: float = positive(1.0)
    # capture only: the barrier's rate γ, 1/s (0 = ω = √(g / z_CoM) at the state).
    capture_rate: float = non_negative(0.0)


@dataclass
class ZmpConfig:
    # One of ZMP_METHODS: point_mass (the thesis's formula: every body a
    # point mass at its CoM) | wrench (centre of pressure of the full rigid-body reaction wrench).
    method: str = one_of("point_mass", ZMP_METHODS)


@dataclass
class PushConfig:
    """An impulse J delivered as the constant force J / duration_s. Its
    ranges are checked per push by checks._check_pushes (their messages
    read "pushes[k]: duration_s must be > 0")."""

    # Start of the pulse, s (>= 0).
    time_s: float = 1.0
    # J in the world frame, N·s.
    impulse_Ns: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Pulse length, s (> 0).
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
    horizon_s: float = positive(3.0)
    # "At rest": every joint within this of the mean posture (the
    # reference's offsets), deg, and slower than this, deg/s.
    rest_tolerance_deg: float = positive(0.5)
    rest_tolerance_deg_s: float = positive(0.5)
    # Knots: u held over knot_s (whole control periods) for the first
    # fine_s, then over coarse_knot_s.
    knot_s: float = positive(0.02)
    fine_s: float = non_negative(1.0)
    coarse_knot_s: float = positive(0.1)
    # The ZMP kept this far inside every edge in the optimization (it moves
    # between knots; the certificate checks the sole itself), m.
    margin_m: float = non_negative(0.001)
    # SNOPT's major iterations per solve.
    solver_iterations: int = positive(300)
    # The flywheel bound's upper body where the model has no limits
    # (0 = the model's own): its rotation θ_max, deg, and torque τ_max, N·m.
    flywheel_theta_max_deg: float = non_negative(0.0)
    flywheel_tau_max_Nm: float = non_negative(0.0)


@dataclass
class UncertaintyConfig:
    """What the controller is not told (docs/method.md §14): errors of the
    simulated plant against the controller's model, and the sensing and
    actuation between them. Every entry at its neutral value (the default)
    is today's exact path, bit for bit; any other value, or
    ``estimated_state: true``, switches to the estimated-state path, where
    every controller block reads the state sampled once per control period
    and τ is held over the period (checks.check_uncertainty holds what
    spans entries)."""

    # true: the estimated-state path with no error (level L0: the sample and
    # hold alone); any error below implies it.
    estimated_state: bool = False
    # Model error, in the simulated plant only (the controller keeps its
    # nominal model). Each link's mass times this (its rotational inertia
    # with it: the same shape, denser): a number for every link, or a map by
    # link name (unnamed: 1).
    mass_scale: PerLink = positive(1.0)
    # Each link's rotational inertia about its CoM, times this (further).
    inertia_scale: PerLink = positive(1.0)
    # Each link's CoM moved by this, in the link's frame, m: a 3-vector for
    # every link, or a map by link name (unnamed: not moved).
    com_shift_m: PerLinkVector = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # The real sole moved by (x, y), m, in the foot's frame, against the
    # sole the controller holds the ZMP on (welded: the true ZMP is judged
    # against it).
    sole_offset_m: list[float] = field(default_factory=lambda: [0.0, 0.0])
    # The real sole smaller than the controller's: its polygon inset by this
    # on every edge, m (then moved by sole_offset_m). Welded: the true ZMP
    # is judged against it.
    sole_shrink_m: float = non_negative(0.0)
    # State estimation: zero-mean Gaussian noise on every joint's q and q̇
    # (standard deviations, deg and deg/s), drawn per control period, and a
    # constant bias on q, deg (a number for every joint, a list, or a map by
    # joint name).
    q_noise_deg: float = non_negative(0.0)
    qdot_noise_deg_s: float = non_negative(0.0)
    q_bias_deg: Gains = 0.0
    # The noise's seed: the same seed gives the same run.
    seed: int = non_negative(0)
    # Measurement delay: the controller at t_k reads the state of t_{k−d},
    # in control periods.
    delay_periods: int = non_negative(0)
    # Actuation delay: τ computed at t_k acts over [t_{k+a}, t_{k+a+1}).
    actuation_delay_periods: int = non_negative(0)
    # The actuators: a first-order lag on τ (its time constant, s; 0 =
    # none) and Gaussian noise on τ, drawn per control period (N·m).
    torque_lag_s: float = non_negative(0.0)
    torque_noise_Nm: float = non_negative(0.0)
    # On the ground: the sole's real Coulomb friction (0 = robot.friction,
    # which the controller's QP rows keep assuming).
    friction: float = non_negative(0.0)
    # The ground under the foot tilted by (about x, about y), deg: gravity
    # in the simulated plant turned against the controller's.
    ground_tilt_deg: list[float] = field(default_factory=lambda: [0.0, 0.0])

    def errors_given(self) -> list[str]:
        """The keys off their neutral value (1 for the scales, 0 else), in
        field order; the seed and estimated_state are not errors."""

        def values(x):
            if isinstance(x, dict):
                return [v for item in x.values() for v in values(item)]
            return [v for item in x for v in values(item)] if isinstance(x, list) else [x]

        given = []
        for f in dataclasses.fields(self):
            if f.name in ("estimated_state", "seed"):
                continue
            neutral = 1.0 if f.name.endswith("_scale") else 0.0
            if any(v != neutral for v in values(getattr(self, f.name))):
                given.append(f.name)
        return given

    @property
    def active(self) -> bool:
        """The estimated-state path: asked for, or implied by an error."""
        return self.estimated_state or bool(self.errors_given())


@dataclass
class Scenario:
    # Reported as "scenario" in the summary.
    name: str = "custom"
    robot: RobotConfig = field(default_factory=RobotConfig)
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    zmp: ZmpConfig = field(default_factory=ZmpConfig)
    # q(0), degrees (list, or map by joint name: unnamed 0); [] = not given:
    # the reference at t = 0, q(0) = q_des(0) and q̇(0) = q̇_des(0).
    initial_q_deg: PerJoint = field(default_factory=list)
    # q̇(0), degrees/s (list or map); empty = at rest.
    initial_qdot_deg_s: PerJoint = field(default_factory=list)
    # Start on the reference: q(0) = q_des(0), q̇(0) = q̇_des(0) (overrides the two above).
    start_on_reference: bool = False
    # Pushes on the robot.
    pushes: list[PushConfig] = field(default_factory=list)
    # The limit of balance (drake-ivc limit).
    limit: LimitConfig = field(default_factory=LimitConfig)
    # Model error, sensing and actuation the controller is not told of.
    uncertainty: UncertaintyConfig = field(default_factory=UncertaintyConfig)
    # Simulated time, s.
    duration_s: float = positive(5.0)
    # Stop early (outcome balanced) once |q − q_des| and |q̇| are below this,
    # deg and deg/s, with u_nom in charge, the reference constant and every
    # push over; 0 = never. Sweeps use it: the classification cannot change.
    stop_when_settled_deg: float = 0.0
    # Stop early at the first control step after which the run can no longer
    # count as recovered by the limit of balance (limit/kernel.recovered):
    # welded, the applied ZMP off the sole (outcome would_tip, as without the
    # stop), or a joint beyond the model's limits. The limit's slices use it;
    # the logs end there, so a run wanted whole (a warm start) leaves it off.
    stop_when_unrecoverable: bool = False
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
