"""Binding a Scenario to the built robot: the checks and conversions that
need its plant (one value per joint from a list or a map by joint name,
torque limits, pushed bodies), kept apart from the schema's checks because
they run only once the diagram's plant exists."""

import math
from dataclasses import dataclass

import numpy as np

from drake_ivc.errors import ScenarioError
from drake_ivc.robots.published import did_you_mean
from drake_ivc.scenario.schema import PER_JOINT_DEFAULTS, ControllerConfig, Scenario

# The thesis's gains, where neither a number nor the bandwidth gives one.
KP_DEFAULT = ControllerConfig.__dataclass_fields__["kp"].default
KD_DEFAULT = ControllerConfig.__dataclass_fields__["kd"].default


@dataclass(frozen=True)
class JointVectors:
    """The scenario's per-joint values for a robot with nv joints (SI units)."""

    weights: np.ndarray  # diagonal of W
    kp: np.ndarray  # diagonal of K_P, 1/s²
    kd: np.ndarray  # diagonal of K_D, 1/s
    amplitude: np.ndarray  # A, rad
    frequency_hz: np.ndarray  # f, Hz
    offset: np.ndarray  # c, rad
    q0: np.ndarray  # rad
    v0: np.ndarray  # rad/s
    # reference.hold_from_s (0: never), s.
    hold_from_s: float = 0.0
    # The reference is held (c) from no later than the last push's end, when
    # the settle rule starts looking (simulation._fall_monitor).
    held_before_settle: bool = False

    @property
    def q_target(self) -> np.ndarray | None:
        """q_des when the reference is constant (all amplitudes zero, or held
        from before the settle rule starts)."""
        return None if np.any(self.amplitude) and not self.held_before_settle else self.offset


def _vector(values, n, name, plant=None, default=0.0) -> np.ndarray:
    """One value per joint, from a list (the plant's velocity order) or a map
    by joint name (unnamed joints take ``default``)."""
    if isinstance(values, dict):
        array = np.full(n, default)
        for joint_name, value in values.items():
            if not plant.HasJointNamed(joint_name):
                joints = [plant.get_joint(j).name() for j in plant.GetJointIndices()]
                moving = [j for j in joints if plant.GetJointByName(j).num_velocities()]
                raise ScenarioError(
                    f"{name}: the model has no joint {joint_name!r}"
                    f"{did_you_mean(joint_name, moving)}; joints: {', '.join(moving)}"
                )
            joint = plant.GetJointByName(joint_name)
            if joint.num_velocities() == 0:
                raise ScenarioError(
                    f"{name}: joint {joint_name!r} is fixed (in the model file, or locked: "
                    "robot.locked_joints, a mimic joint)"
                )
            if joint.num_velocities() != 1:
                raise ScenarioError(f"{name}: joint {joint_name!r} has no single degree of freedom")
            array[joint.velocity_start()] = value
        return array
    array = np.asarray(values, dtype=float)
    if array.shape != (n,):
        raise ScenarioError(f"{name} must have {n} entries (one per joint), got {list(values)}")
    return array


def gains(controller, plant) -> tuple[np.ndarray, np.ndarray]:
    """K_P's and K_D's diagonals: the base gains (from the bandwidth when set,
    else kp and kd where they are numbers, else the schema's defaults), then
    the joints that kp and kd set by list or map."""
    nv = plant.num_velocities()
    c = controller
    if c.bandwidth_rad_s > 0:
        w = c.bandwidth_rad_s
        base = (w * w, 2.0 * c.damping_ratio * w)
    else:
        base = tuple(
            value if isinstance(value, float) else default
            for value, default in ((c.kp, KP_DEFAULT), (c.kd, KD_DEFAULT))
        )
    out = []
    for value, default, name in (
        (c.kp, base[0], "controller.kp"),
        (c.kd, base[1], "controller.kd"),
    ):
        if isinstance(value, (list, dict)):
            out.append(_vector(value, nv, name, plant, default))
        else:
            out.append(np.full(nv, default))
    return out[0], out[1]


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
    kp, kd = gains(c, plant)
    vectors = dict(
        weights=weights,
        kp=kp,
        kd=kd,
        amplitude=np.radians(per_joint(("reference", "amplitude_deg"), "reference.amplitude_deg")),
        frequency_hz=per_joint(("reference", "frequency_hz"), "reference.frequency_hz"),
        v0=np.radians(per_joint(("initial_qdot_deg_s",), "initial_qdot_deg_s"))
        if qdot
        else np.zeros(nv),
    )
    # Not given (empty): no reference holds the start posture; no start
    # starts on the reference (nothing of another model is inherited).
    q0 = per_joint(("initial_q_deg",), "initial_q_deg") if scenario.initial_q_deg else None
    c_deg = scenario.reference.offset_deg
    offset = per_joint(("reference", "offset_deg"), "reference.offset_deg") if c_deg else None
    offset = offset if offset is not None else q0 if q0 is not None else np.zeros(nv)
    vectors.update(offset=np.radians(offset), q0=np.radians(q0 if q0 is not None else offset))
    if scenario.start_on_reference or q0 is None:
        # q_des(0) = c, q̇_des(0) = A ω (sin 0 = 0, cos 0 = 1); a q̇(0) given
        # without q(0) is kept.
        vectors["q0"] = vectors["offset"].copy()
        if scenario.start_on_reference or not qdot:
            vectors["v0"] = vectors["amplitude"] * 2 * math.pi * vectors["frequency_hz"]
    hold = scenario.reference.hold_from_s
    if hold > 0:
        last_push_end = max((p.time_s + p.duration_s for p in scenario.pushes), default=0.0)
        vectors.update(hold_from_s=hold, held_before_settle=hold <= last_push_end)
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


def _robot(plant):
    """The robot's model instance (the plant's last: world and default first)."""
    from pydrake.multibody.tree import ModelInstanceIndex

    return ModelInstanceIndex(plant.num_model_instances() - 1)


def check_push_bodies(pushes, plant) -> None:
    """Every pushed body exists and is not welded to the world."""
    for k, push in enumerate(pushes):
        if not plant.HasBodyNamed(push.body):
            bodies = [plant.get_body(b).name() for b in plant.GetBodyIndices(_robot(plant))]
            raise ScenarioError(
                f"pushes[{k}]: the model has no body named {push.body!r}"
                + did_you_mean(push.body, bodies)
            )
        if plant.IsAnchored(plant.GetBodyByName(push.body)):
            raise ScenarioError(
                f"pushes[{k}]: body {push.body!r} is welded to the world; a push there "
                "would do nothing"
            )


@dataclass(frozen=True)
class LinkError:
    """uncertainty's model error of one link of the simulated plant."""

    link: str
    mass_scale: float
    inertia_scale: float
    com_shift_m: tuple[float, float, float]  # in the link's frame

    @property
    def neutral(self) -> bool:
        return self.mass_scale == 1.0 and self.inertia_scale == 1.0 and not any(self.com_shift_m)


def link_errors(scenario: Scenario, plant) -> list[LinkError]:
    """The uncertainty block's mass_scale, inertia_scale and com_shift_m for
    every body of ``plant`` (the simulated one) but the world, in body
    order: a number (vector) for every link, or a map by link name (a name
    the model lacks is refused with a did-you-mean)."""
    from pydrake.multibody.tree import BodyIndex

    u = scenario.uncertainty
    names = [plant.get_body(BodyIndex(i)).name() for i in range(1, plant.num_bodies())]
    for key in ("mass_scale", "inertia_scale", "com_shift_m"):
        value = getattr(u, key)
        for link in value if isinstance(value, dict) else ():
            if link not in names:
                raise ScenarioError(
                    f"uncertainty.{key}: the model has no link {link!r}"
                    f"{did_you_mean(link, names)}; links: {', '.join(names)}"
                )

    def of(value, link, neutral):
        return value.get(link, neutral) if isinstance(value, dict) else value

    return [
        LinkError(
            link=name,
            mass_scale=float(of(u.mass_scale, name, 1.0)),
            inertia_scale=float(of(u.inertia_scale, name, 1.0)),
            com_shift_m=tuple(float(x) for x in of(u.com_shift_m, name, [0.0, 0.0, 0.0])),
        )
        for name in names
    ]


def q_bias(scenario: Scenario, plant) -> np.ndarray:
    """uncertainty.q_bias_deg per joint, rad (a number, a list or a map)."""
    value = scenario.uncertainty.q_bias_deg
    nv = plant.num_velocities()
    if isinstance(value, (list, dict)):
        return np.radians(_vector(value, nv, "uncertainty.q_bias_deg", plant, 0.0))
    return np.full(nv, np.radians(value))
