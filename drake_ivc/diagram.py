"""Wiring the balance diagram (the thesis's block diagram, docs/method.md §2):

    plant → nominal controller → ZMP estimator → invariance switch
          → computed torque (τ = M u + n) → plant,   pusher → plant,

with loggers at the control period. ``build_diagram`` only wires: the
scenario is checked when loaded and bound to the robot here (scenario.bind).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RollPitchYaw
from pydrake.multibody.tree import RotationalInertia, SpatialInertia
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    Demultiplexer,
    DiscreteTimeDelay,
    FirstOrderLowPassFilter,
    LogVectorOutput,
    MatrixGain,
    Multiplexer,
    Saturation,
    ZeroOrderHold,
)

from drake_ivc import modes
from drake_ivc.errors import ScenarioError
from drake_ivc.robots.builder import Robot, add_robot
from drake_ivc.robots.ground import actuation_selector, joint_selector, settled_pose
from drake_ivc.robots.sole import SolePolygon
from drake_ivc.scenario import (
    JointVectors,
    LinkError,
    Scenario,
    bind,
    link_errors,
    q_bias,
    torque_limits,
)
from drake_ivc.systems.cop_feedback import (
    ContactWrenchFeedback,
    GroundFootWrench,
    MomentumWrenchObserver,
    WeldFootWrench,
)
from drake_ivc.systems.foot_sensor import FootSensor
from drake_ivc.systems.nominal import NominalController
from drake_ivc.systems.pusher import Pusher
from drake_ivc.systems.reference import SineReference
from drake_ivc.systems.switch import QP_FILTERS, Diagnostics, InvarianceSwitch, SwitchConfig
from drake_ivc.systems.uncertainty import SampleHold, WeldReactionCop, weld_to_world
from drake_ivc.systems.zmp import ZmpEstimator

# SampleHold streams: the state's noise and the torque's, apart for one seed.
_STATE_STREAM, _TORQUE_STREAM = 0, 1


@dataclass
class Sensing:
    """The estimated-state path's systems (docs/method.md §14), None where a
    level does not use them."""

    state_hold: SampleHold  # x̂_k = x(t_{k−d}) + b + noise
    torque_hold: SampleHold  # τ held over the period, + noise
    measurement_delay: object = None  # DiscreteTimeDelay: d periods as read at t_k
    actuation_delay: object = None  # DiscreteTimeDelay: a periods
    torque_lag: object = None  # FirstOrderLowPassFilter
    tau_commanded_port: object = None  # the held torque's input (τ_k, limited)


@dataclass
class BalanceDiagram:
    """The built diagram and handles to the parts a caller needs. One
    BalanceDiagram serves every scenario of its structure_key(): configure()
    writes a scenario's values into a fresh context."""

    diagram: object
    robot: Robot
    reference: SineReference
    nominal: NominalController
    switch: InvarianceSwitch
    pusher: Pusher
    # Logger name -> (logger, {signal name: slice of its input}).
    loggers: dict
    structure: str  # structure_key() of the scenarios it serves
    tau_max: np.ndarray | None = None  # the torque limits applied (velocity order), N·m
    foot_sensor: object = None  # on the ground: the FootSensor
    state_port: object = None  # the joints' true (q, v) in the diagram
    # The estimated-state path (scenario.uncertainty active), else None.
    sensing: Sensing | None = None
    # The names of the mode's own logged signals (CommandWiring.logged), and
    # its facts for details.json (ControllerMode.details).
    mode_signals: tuple = ()
    mode_details: object = None

    @property
    def decides_at_instant(self) -> bool:
        """The switch's outputs are the decision of t_k itself (a discrete
        plant, or the held τ of the estimated path), not of t_{k−1}."""
        return self.sim_plant.time_step() > 0 or self.sensing is not None

    @property
    def plant(self):
        """The controller's joint-space plant (the simulated one when welded)."""
        return self.robot.plant

    @property
    def sim_plant(self):
        """The plant in the diagram."""
        return self.robot.sim_plant

    @property
    def sole(self) -> SolePolygon:
        return self.robot.sole

    def configure(self, root_context, scenario: Scenario) -> JointVectors:
        """Writes the scenario's initial state and parameters (gains,
        reference, switch settings, push forces) into a context of this
        diagram; returns the scenario's joint vectors."""
        if structure_key(scenario) != self.structure:
            raise ValueError("configure: the scenario's structure differs from the diagram's")
        joints = bind(scenario, self.plant)
        c = scenario.controller

        def mine(system):
            return system.GetMyMutableContextFromRoot(root_context)

        self.reference.set_reference(
            mine(self.reference),
            amplitude=joints.amplitude,
            angular_frequency=2 * math.pi * joints.frequency_hz,
            offset=joints.offset,
            hold_from_s=joints.hold_from_s,
        )
        self.nominal.set_gains(mine(self.nominal), kp=joints.kp, kd=joints.kd)
        self.switch.set_config(mine(self.switch), _switch_config(c, joints))
        self.pusher.set_pushes(mine(self.pusher), scenario.pushes)
        sim, sim_context = self.sim_plant, mine(self.sim_plant)
        if sim is self.plant:
            sim.SetPositions(sim_context, joints.q0)
            sim.SetVelocities(sim_context, joints.v0)
            return joints
        S = joint_selector(sim, self.plant)
        x = sim.GetPositionsAndVelocities(sim_context)
        x = x + S.T @ (np.concatenate([joints.q0, joints.v0]) - S @ x)
        sim.SetPositionsAndVelocities(sim_context, x)
        robot = self.robot
        if robot.foot_inertia is not None:
            foot = sim.GetBodyByName(robot.stance_foot_body)
            foot.SetSpatialInertiaInBodyFrame(sim_context, robot.foot_inertia)
        if self.sensing is not None:
            apply_link_errors(sim, sim_context, link_errors(scenario, sim))
            self._configure_sensing(root_context, scenario, joints)
        if robot.on_ground:
            self._settle_foot(root_context, scenario)
        if self.sensing is not None:
            self._configure_actuation(root_context)
        return joints

    def _configure_sensing(self, root_context, scenario: Scenario, joints: JointVectors):
        """The state's noise and bias, and the measurement delay's buffer
        full of the initial state (the robot was there before t = 0)."""
        sensing, u = self.sensing, scenario.uncertainty
        nv = self.plant.num_velocities()
        bias = np.concatenate([q_bias(scenario, self.plant), np.zeros(nv)])
        sigma = np.repeat(np.radians([u.q_noise_deg, u.qdot_noise_deg_s]), nv)
        hold = sensing.state_hold
        hold.set_noise(hold.GetMyMutableContextFromRoot(root_context), bias=bias, sigma=sigma,
                       seed=u.seed)  # fmt: skip
        _fill_delay(sensing.measurement_delay, root_context, np.concatenate([joints.q0, joints.v0]))
        sensing.torque_hold.set_noise(
            sensing.torque_hold.GetMyMutableContextFromRoot(root_context),
            bias=0.0, sigma=u.torque_noise_Nm, seed=u.seed,
        )  # fmt: skip

    def _configure_actuation(self, root_context):
        """The actuation delay's buffer, the held τ and the lag's output at
        the first decision's torque (as if the robot had been holding it)."""
        sensing = self.sensing
        tau_0 = sensing.tau_commanded_port.Eval(
            sensing.tau_commanded_port.get_system().GetMyContextFromRoot(root_context)
        ).copy()
        _fill_delay(sensing.actuation_delay, root_context, tau_0)
        hold = sensing.torque_hold
        hold.set_held(hold.GetMyMutableContextFromRoot(root_context), tau_0)
        if sensing.torque_lag is not None:
            lag = sensing.torque_lag
            lag.set_initial_output_value(lag.GetMyMutableContextFromRoot(root_context), tau_0)

    def _settle_foot(self, root_context, scenario: Scenario):
        """On the ground: the joints as asked, the foot settled under them
        (sunk and turned as its contact springs carry the weight with the
        centre of pressure at the ZMP of the first decision: not dropped)."""
        robot, sim = self.robot, self.sim_plant
        sim_context = sim.GetMyMutableContextFromRoot(root_context)
        foot = sim.GetBodyByName(robot.stance_foot_body)
        switch_context = self.switch.GetMyContextFromRoot(root_context)
        first = Diagnostics(self.switch.GetOutputPort("diagnostics").Eval(switch_context))
        p_WCop = np.array([first.zmp_x, first.zmp_y])
        if not np.all(np.isfinite(p_WCop)):
            p_WCop = sim.CalcCenterOfMassPositionInWorld(sim_context)[:2]
        weight = sim.CalcTotalMass(sim_context) * float(np.linalg.norm(scenario.gravity))
        X_WF = settled_pose(
            robot.X_WF_flat, robot.contact_points_F, p_WCop, weight=weight,
            stiffness=robot.contact_stiffness,
        )  # fmt: skip
        sim.SetFreeBodyPose(sim_context, foot, X_WF)


def structure_key(scenario: Scenario) -> str:
    """What a built diagram fixes: the model, its locked joints and its sole, gravity, the
    controller's mode, solution and period, the ZMP method, and each push's
    body and pulse times (events). Everything else is set per run."""
    r, c = scenario.robot, scenario.controller
    mode = modes.get(c.mode)
    return json.dumps(
        [
            r.model_file,
            r.stance_foot_body,
            r.sole_polygon,
            r.locked_joints,
            r.sole_normal_F,
            scenario.gravity,
            c.mode,
            c.options,
            c.solution,
            c.period_s,
            scenario.zmp.method,
            r.torque_limits,
            r.torque_limits_Nm,
            r.contact,
            r.time_step_s,
            r.friction,
            [(p.body, p.time_s, p.duration_s) for p in scenario.pushes],
            # Only when active, so that every other key stays as it was.
            *([_uncertainty_structure(scenario)] if scenario.uncertainty.active else []),
            *([mode.structure(scenario)] if mode.structure is not None else []),
        ]
    )


def _uncertainty_structure(scenario: Scenario) -> list:
    """The estimated-state path's structure: its delays (buffers of state),
    the lag's time constant, the real ground's tilt and friction (the plant's
    gravity and contact geometry). Masses, noise, bias and seeds are set per
    run."""
    u = scenario.uncertainty
    return [
        "uncertainty",
        u.delay_periods,
        u.actuation_delay_periods,
        u.torque_lag_s,
        u.ground_tilt_deg,
        u.friction,
    ]


def true_gravity(scenario: Scenario) -> np.ndarray:
    """The simulated plant's gravity: the scenario's, in the frame of a ground
    tilted by uncertainty.ground_tilt_deg (about x, then y)."""
    roll, pitch = np.radians(scenario.uncertainty.ground_tilt_deg)
    R_WG = RollPitchYaw(roll, pitch, 0.0).ToRotationMatrix().matrix()
    return R_WG.T @ np.asarray(scenario.gravity, dtype=float)


def apply_link_errors(plant, context, errors: list[LinkError]) -> None:
    """Each link's mass, rotational inertia about its CoM and CoM, as the
    errors say, in ``context`` (the simulated plant's: one diagram serves
    every draw), from the values the context holds."""
    for error in errors:
        if error.neutral:
            continue
        body = plant.GetBodyByName(error.link)
        M_BBo_B = body.CalcSpatialInertiaInBodyFrame(context)
        mass = M_BBo_B.get_mass()
        if not mass > 0:
            continue
        p_BoBcm_B = M_BBo_B.get_com()
        I_BBcm_B = (
            mass * M_BBo_B.get_unit_inertia().ShiftToCenterOfMass(p_BoBcm_B).CopyToFullMatrix3()
        )
        I_scaled = error.mass_scale * error.inertia_scale * I_BBcm_B
        body.SetSpatialInertiaInBodyFrame(
            context,
            SpatialInertia.MakeFromCentralInertia(
                error.mass_scale * mass,
                p_BoBcm_B + np.asarray(error.com_shift_m),
                RotationalInertia(*np.diag(I_scaled), *I_scaled[[0, 0, 1], [1, 2, 2]]),
            ),
        )


def _switch_config(c, joints: JointVectors) -> SwitchConfig:
    return SwitchConfig(
        mode=modes.get(c.mode).filter,
        solution=c.solution,
        weights=joints.weights,
        tolerance_m=c.tolerance_m,
        margin_m=c.margin_m,
        min_normal_force_N=c.min_normal_force_N,
        capture_rate=c.capture_rate,
    )


def _add_reference(builder, joints: JointVectors):
    """q_des = A sin(ωt) + c, with q̇_des and q̈_des, and a C++ split of it
    into (q_des, q̇_des) and q̈_des."""
    n = len(joints.offset)
    reference = builder.AddNamedSystem(
        "reference",
        SineReference(
            amplitude=joints.amplitude,
            angular_frequency=2 * math.pi * joints.frequency_hz,
            offset=joints.offset,
            hold_from_s=joints.hold_from_s,
        ),
    )
    split = builder.AddNamedSystem("desired_state_and_acceleration", Demultiplexer([2 * n, n]))
    builder.Connect(reference.GetOutputPort("reference"), split.get_input_port())
    return reference, split


def _add_computed_torque(builder, robot: Robot, state_port, u_port, tau_max, sensing=None):
    """τ = M(q) u + n(q, q̇) for the held u, on the controller's joint-space
    plant, saturated at ±τ_max where limits apply (Drake's continuous plant
    would clamp at an actuator's limit, but the ones built here are
    unlimited); returns the commanded and the applied τ ports. With
    ``sensing`` (a dict of _add_actuation's keywords) τ goes through the
    actuators of the estimated-state path; returns their Sensing too."""
    plant = robot.plant
    computed_torque = builder.AddNamedSystem("computed_torque", InverseDynamics(plant))
    builder.Connect(state_port, computed_torque.get_input_port_estimated_state())
    builder.Connect(u_port, computed_torque.get_input_port_desired_acceleration())
    commanded = tau_port = computed_torque.get_output_port_generalized_force()
    if tau_max is not None:
        saturation = builder.AddNamedSystem("torque_limits", Saturation(-tau_max, tau_max))
        builder.Connect(tau_port, saturation.get_input_port())
        tau_port = saturation.get_output_port()
    if sensing is None:
        connect_actuation(builder, robot.sim_plant, tau_port, joint_plant=plant)
        return commanded, tau_port
    actuators = _add_actuation(builder, robot, tau_port, **sensing)
    return commanded, tau_port, actuators


def _add_delayed_hold(
    builder, source, *, name, delay_name, size, period_s, delay_periods, stream, transparent
):  # fmt: skip
    """``source`` delayed by ``delay_periods`` control periods as a reader
    updating at t_k sees it (a DiscreteTimeDelay of d − 1 updates: its
    output after the update at t_{k−1} is the input of t_{k−d}; none for
    d = 0), then a SampleHold (noise from ``stream``; ``transparent``: its
    output at t_k is the sample of t_k). Returns (hold, delay or None)."""
    delay = None
    if delay_periods > 0:
        delay = builder.AddNamedSystem(
            delay_name, DiscreteTimeDelay(period_s, delay_periods - 1, size)
        )
        builder.Connect(source, delay.get_input_port())
        source = delay.get_output_port()
    hold = builder.AddNamedSystem(
        name,
        SampleHold(size=size, period_s=period_s, stream=stream, transparent=transparent),
    )
    builder.Connect(source, hold.GetInputPort("u"))
    return hold, delay


def _fill_delay(delay, root_context, value) -> None:
    """A DiscreteTimeDelay's buffer (if any) full of ``value``, as if its
    input had held it before t = 0."""
    if delay is None:
        return
    delay_context = delay.GetMyMutableContextFromRoot(root_context)
    size = delay_context.get_discrete_state_vector().size()
    delay_context.SetDiscreteState(np.tile(value, size // len(value)))


def _add_sensing(builder, state_port, *, size, period_s, delay_periods):
    """x̂_k = x(t_{k−d}) + b + noise, sampled at t_k and held: a
    DiscreteTimeDelay (of d − 1 updates: its output after the update at
    t_{k−1}, which a reader updating at t_k sees, is x(t_{k−d})) and a
    transparent SampleHold (noise and bias per run)."""
    return _add_delayed_hold(
        builder, state_port, name="state_estimate", delay_name="measurement_delay", size=size,
        period_s=period_s, delay_periods=delay_periods, stream=_STATE_STREAM, transparent=True,
    )  # fmt: skip


def _add_actuation(
    builder, robot: Robot, tau_port, *, state_hold, measurement_delay, period_s,
    actuation_delay_periods, torque_lag_s,
) -> Sensing:  # fmt: skip
    """τ_k held over [t_k, t_{k+1}) (a SampleHold with the torque's noise),
    delayed by a periods (a DiscreteTimeDelay of a − 1 updates, as in
    _add_sensing) and lagged (Drake's
    FirstOrderLowPassFilter), to the simulated plant. The hold is
    transparent for a plant that steps at t_k itself (it reads τ_k there);
    a continuous plant, or the lag's continuous state, reads it after the
    update at t_k, so it is the stored sample alone."""
    nv = robot.plant.num_velocities()
    sim = robot.sim_plant
    lag = None
    hold, delay = _add_delayed_hold(
        builder, tau_port, name="torque_hold", delay_name="actuation_delay", size=nv,
        period_s=period_s, delay_periods=actuation_delay_periods, stream=_TORQUE_STREAM,
        transparent=sim.time_step() > 0 and not torque_lag_s > 0,
    )  # fmt: skip
    applied = hold.GetOutputPort("y")
    if torque_lag_s > 0:
        lag = builder.AddNamedSystem("torque_lag", FirstOrderLowPassFilter(torque_lag_s, nv))
        builder.Connect(applied, lag.get_input_port())
        applied = lag.get_output_port()
    connect_actuation(builder, sim, applied, joint_plant=robot.plant)
    return Sensing(
        state_hold=state_hold,
        torque_hold=hold,
        measurement_delay=measurement_delay,
        actuation_delay=delay,
        torque_lag=lag,
        tau_commanded_port=tau_port,
    )


def connect_actuation(builder, plant, tau_port, *, joint_plant=None) -> None:
    """Generalized forces τ (in ``joint_plant``'s velocity order, default
    ``plant``'s) to ``plant``'s actuation input: through a selection when
    the actuators are listed in another order than the joints (a re-rooted
    published model, a floating plant), directly otherwise."""
    if joint_plant is not None and joint_plant is not plant:
        P = actuation_selector(plant, joint_plant)
    else:
        P = plant.MakeActuationMatrix().T
    if not np.array_equal(P, np.eye(*P.shape)) or P.shape[0] != P.shape[1]:
        permute = builder.AddNamedSystem("actuator_order", MatrixGain(P))
        builder.Connect(tau_port, permute.get_input_port())
        builder.Connect(permute.get_output_port(), plant.get_actuation_input_port())
    else:
        builder.Connect(tau_port, plant.get_actuation_input_port())


def _add_loggers(builder, groups: dict, period_s: float) -> dict:
    """One LogVectorOutput per group of named ports, fed by one C++ Multiplexer."""
    loggers = {}
    for group, ports in groups.items():
        sizes = [port.size() for port in ports.values()]
        mux = builder.AddNamedSystem(f"{group}_signals", Multiplexer(sizes))
        for k, port in enumerate(ports.values()):
            builder.Connect(port, mux.get_input_port(k))
        logger = LogVectorOutput(mux.get_output_port(), builder, publish_period=period_s)
        logger.set_name(f"log_{group}")
        bounds = np.cumsum([0, *sizes])
        slices = {name: slice(bounds[k], bounds[k + 1]) for k, name in enumerate(ports)}
        loggers[group] = (logger, slices)
    return loggers


def _add_controller(
    builder, robot: Robot, state_port, joints: JointVectors, scenario, split, *, tau_max
):
    """The nominal controller, the ZMP estimator and the invariance switch,
    fed with the joints' state; ``tau_max``: the torque limits (or None)."""
    nv, c = robot.plant.num_velocities(), scenario.controller
    nominal = builder.AddNamedSystem(
        "nominal_controller", NominalController(kp=joints.kp, kd=joints.kd)
    )
    builder.Connect(state_port, nominal.GetInputPort("estimated_state"))
    builder.Connect(split.get_output_port(0), nominal.GetInputPort("desired_state"))
    builder.Connect(split.get_output_port(1), nominal.GetInputPort("desired_acceleration"))

    # The QP's torque rows need M and n: only with torque limits, in the QP
    # modes; the capture mode's barrier rows need the CoM state and the
    # ground's wrench map (for c̈(u)), on the weld too.
    mode = modes.get(c.mode)
    qp_mode = mode.filter in QP_FILTERS
    capture = mode.filter == "capture"
    feedback = modes.wrench_feedback(c) if qp_mode else 0
    tau_max = tau_max if qp_mode else None
    zmp_model = robot.zmp_model(scenario.zmp.method)
    contact = None
    if qp_mode and robot.on_ground:
        # The QP's contact-wrench rows: friction and the sole's yaw disc.
        centre = robot.sole.area_centroid()
        contact = dict(
            friction=scenario.robot.friction,
            p_WFo=zmp_model.p_WFo,
            centre=centre,
            yaw_radius_m=float(-np.max(robot.sole.h(centre))),
        )
    zmp_estimator = builder.AddNamedSystem(
        "zmp_estimator",
        ZmpEstimator(
            zmp_model=zmp_model,
            nv=nv,
            torque_map=tau_max is not None,
            wrench_map=contact is not None or capture or feedback,
            com_state=capture,
        ),
    )
    builder.Connect(state_port, zmp_estimator.GetInputPort("estimated_state"))

    config = _switch_config(c, joints)
    switch = builder.AddNamedSystem(
        "invariance_switch",
        InvarianceSwitch(
            sole=robot.sole,
            nv=nv,
            config=config,
            period_s=c.period_s,
            tau_max=tau_max,
            # The estimated path holds τ of t_k: the decision of t_k itself.
            discrete_plant=robot.sim_plant.time_step() > 0 or scenario.uncertainty.active,
            contact=contact,
            gravity=zmp_model.gravity if capture else None,
        ),
    )
    if capture:
        builder.Connect(zmp_estimator.GetOutputPort("com_state"), switch.GetInputPort("com_state"))
    # The maps the switch reads: the model's, or with the measured wrench's
    # difference from it added (the contact-wrench feedback).
    maps = zmp_estimator
    if feedback:
        maps = _add_wrench_feedback(
            builder, robot, zmp_estimator, switch, zmp_model, c.period_s, kind=feedback,
            joint_state_port=state_port,
            # A continuous plant under the held τ of the estimated path reads,
            # at t_k, the torque of the decision of t_{k−1}.
            u_of_last_decision=robot.sim_plant.time_step() == 0 and scenario.uncertainty.active,
        )  # fmt: skip
    if contact is not None or capture:
        builder.Connect(
            maps.GetOutputPort("contact_wrench_map"), switch.GetInputPort("contact_wrench_map")
        )
    if tau_max is not None:
        builder.Connect(
            zmp_estimator.GetOutputPort("torque_map"), switch.GetInputPort("torque_map")
        )
    command = nominal.GetOutputPort("u_nom")
    logged = {}
    if mode.add_command is not None:
        # The mode's own command upstream; the filter keeps the ZMP on the
        # sole underneath it, as close to that command as W allows.
        wiring = modes.CommandWiring(
            builder=builder, robot=robot, scenario=scenario, joints=joints,
            state_port=state_port, u_nom_port=command, zmp_estimator=zmp_estimator,
            desired_state_port=split.get_output_port(0),
            desired_acceleration_port=split.get_output_port(1), tau_max=tau_max,
        )  # fmt: skip
        command = mode.add_command(wiring)
        logged = wiring.logged
    builder.Connect(command, switch.GetInputPort("u_nom"))
    builder.Connect(maps.GetOutputPort("zmp_affine_map"), switch.GetInputPort("zmp_affine_map"))
    if feedback:
        logged["external_wrench"] = maps.GetOutputPort("external_wrench")
    return nominal, switch, logged


def _add_wrench_feedback(
    builder, robot: Robot, zmp_estimator, switch, zmp_model, period_s, *, kind,
    joint_state_port, u_of_last_decision,
):  # fmt: skip
    """The foot's measured contact wrench (on the ground: its floating
    joint's share of the contact forces; welded: the weld's reaction) and
    the feedback that adds its difference from the model's prediction for
    the applied u to the maps (systems/cop_feedback.py); returns the
    feedback system, whose outputs the switch reads in place of the
    estimator's. ``u_of_last_decision``: the plant's wrench at t_k is
    under the decision of t_{k−1} while the switch's output is that of t_k
    (a continuous plant under the estimated path's held τ): u through a
    zero-order hold. ``kind`` 1: measured minus predicted
    (ContactWrenchFeedback); 2 (on the ground): from the momentum
    (MomentumWrenchObserver)."""
    sim = robot.sim_plant
    nv = robot.plant.num_velocities()
    if robot.on_ground:
        foot = sim.GetBodyByName(robot.stance_foot_body)
        sensor = builder.AddNamedSystem(
            "foot_wrench",
            GroundFootWrench(
                plant=sim,
                floating_joint=sim.GetJointByName(f"{robot.stance_foot_body}_floating"),
                p_WFo_model=zmp_model.p_WFo,
            ),
        )
        builder.Connect(sim.get_state_output_port(), sensor.GetInputPort("state"))
        builder.Connect(
            sim.get_generalized_contact_forces_output_port(foot.model_instance()),
            sensor.GetInputPort("generalized_contact_forces"),
        )
    else:
        sensor = builder.AddNamedSystem(
            "foot_wrench",
            WeldFootWrench(
                plant=sim, weld=weld_to_world(sim, robot.stance_foot_body),
                p_WFo_model=zmp_model.p_WFo,
            ),
        )  # fmt: skip
        builder.Connect(
            sim.get_reaction_forces_output_port(), sensor.GetInputPort("reaction_forces")
        )
    if kind == 2:
        floating = sim.GetJointByName(f"{robot.stance_foot_body}_floating")
        if not robot.on_ground:
            raise ScenarioError(
                "controller.options.wrench_feedback: 2 (the momentum observer) is for "
                "robot.contact: ground"
            )
        feedback = builder.AddNamedSystem(
            "wrench_feedback",
            MomentumWrenchObserver(
                nv=nv, wrench_to_zmp=zmp_model.wrench_to_zmp, p_WFo=zmp_model.p_WFo, plant=sim,
                period_s=period_s, joint_velocities=_joint_velocities(sim, robot.plant),
                base=np.arange(6) + floating.velocity_start(),
            ),
        )  # fmt: skip
        builder.Connect(joint_state_port, feedback.GetInputPort("joint_state"))
        builder.Connect(sim.get_state_output_port(), feedback.GetInputPort("floating_state"))
    else:
        feedback = builder.AddNamedSystem(
            "wrench_feedback",
            ContactWrenchFeedback(nv=nv, wrench_to_zmp=zmp_model.wrench_to_zmp, period_s=period_s),
        )
    for name in ("zmp_affine_map", "contact_wrench_map"):
        builder.Connect(zmp_estimator.GetOutputPort(name), feedback.GetInputPort(name))
    u_port = switch.GetOutputPort("u")
    if u_of_last_decision:
        hold = builder.AddNamedSystem("wrench_feedback_u_hold", ZeroOrderHold(period_s, nv))
        builder.Connect(u_port, hold.get_input_port())
        u_port = hold.get_output_port()
    builder.Connect(u_port, feedback.GetInputPort("u_applied"))
    builder.Connect(sensor.GetOutputPort("wrench"), feedback.GetInputPort("measured_wrench"))
    return feedback


def build_diagram(scenario: Scenario) -> BalanceDiagram:
    """Plant + reference + nominal controller + ZMP estimator + invariance
    switch + computed torque + pusher, with loggers at the control period."""
    builder = DiagramBuilder()
    u = scenario.uncertainty
    estimated = u.active
    if not estimated:
        robot = add_robot(builder, robot=scenario.robot, gravity=scenario.gravity)
    else:
        robot = add_robot(
            builder, robot=scenario.robot, gravity=scenario.gravity,
            sim_gravity=true_gravity(scenario), sim_friction=u.friction or None,
            controller_copy=True,
        )  # fmt: skip
    plant, sim = robot.plant, robot.sim_plant
    joints = bind(scenario, plant)
    state_port = _joint_state_port(builder, robot)
    controller_state_port = state_port
    period_s = scenario.controller.period_s
    if estimated:
        link_errors(scenario, sim)  # its link names, before anything runs
        state_hold, measurement_delay = _add_sensing(
            builder, state_port, size=2 * plant.num_velocities(), period_s=period_s,
            delay_periods=u.delay_periods,
        )  # fmt: skip
        controller_state_port = state_hold.GetOutputPort("y")
    reference, split = _add_reference(builder, joints)
    tau_max = torque_limits(scenario, plant, robot.effort_limits)
    nominal, switch, mode_signals = _add_controller(
        builder, robot, controller_state_port, joints, scenario, split, tau_max=tau_max
    )
    sensing = None
    if not estimated:
        tau_port, tau_applied_port = _add_computed_torque(
            builder, robot, state_port, switch.GetOutputPort("u"), tau_max
        )
    else:
        tau_port, tau_applied_port, sensing = _add_computed_torque(
            builder, robot, controller_state_port, switch.GetOutputPort("u"), tau_max,
            sensing=dict(
                state_hold=state_hold, measurement_delay=measurement_delay, period_s=period_s,
                actuation_delay_periods=u.actuation_delay_periods, torque_lag_s=u.torque_lag_s,
            ),
        )  # fmt: skip

    pusher = builder.AddNamedSystem("pusher", Pusher(plant=sim, pushes=scenario.pushes))
    builder.Connect(
        pusher.GetOutputPort("spatial_forces"), sim.get_applied_spatial_force_input_port()
    )

    # Signals of the state at t_k, and the switch's (and pusher's) discrete
    # state, which a sample at t_k shows as set at t_{k−1} (simulation.py).
    groups = {
        "state_side": {
            "x": state_port,
            "reference": reference.GetOutputPort("reference"),
            "u_nom": nominal.GetOutputPort("u_nom"),
        },
        "decision_side": {
            "u": switch.GetOutputPort("u"),
            "mode": switch.GetOutputPort("mode"),
            "active_edges": switch.GetOutputPort("active_edges"),
            "diagnostics": switch.GetOutputPort("diagnostics"),
            "tau": tau_port,
            "tau_applied": tau_applied_port,
            "push_force": pusher.GetOutputPort("force_W"),
        },
    }
    foot_sensor = None
    if robot.on_ground:
        foot_sensor = _add_foot_sensor(builder, robot)
        groups["state_side"]["foot"] = foot_sensor.GetOutputPort("reading")
        # The floating plant's whole state (the foot's pose too), for replays.
        groups["state_side"]["x_sim"] = sim.get_state_output_port()
    if sensing is not None:
        _log_sensing(builder, robot, sensing, groups)
    # A mode's own signals (CommandWiring.logged), read at t_k like u_nom.
    groups["state_side"].update(mode_signals)
    loggers = _add_loggers(builder, groups, scenario.controller.period_s)
    diagram = builder.Build()
    diagram.set_name("invariance_controlled_balance")
    return BalanceDiagram(
        diagram=diagram,
        robot=robot,
        reference=reference,
        nominal=nominal,
        switch=switch,
        pusher=pusher,
        loggers=loggers,
        structure=structure_key(scenario),
        tau_max=tau_max,
        foot_sensor=foot_sensor,
        state_port=state_port,
        sensing=sensing,
        mode_signals=tuple(mode_signals),
        mode_details=modes.get(scenario.controller.mode).details,
    )


def _log_sensing(builder, robot: Robot, sensing: Sensing, groups: dict) -> None:
    """The estimated path's signals: x̂_k (as the controller read it at t_k),
    the torque reaching the plant at t_k (the lag's output, or the held
    sample), and, welded, the plant's own CoP at the weld; a continuous
    plant's at t_k is under the torque held over [t_{k−1}, t_k), so it is
    logged apart ("plant_side", shifted by one step in simulation.py)."""
    state_side = groups["state_side"]
    state_side["x_estimated"] = sensing.state_hold.GetOutputPort("y")
    if sensing.torque_lag is not None:
        state_side["tau_plant"] = sensing.torque_lag.get_output_port()
    else:
        state_side["tau_plant"] = sensing.torque_hold.GetOutputPort("sample")
    if robot.on_ground:
        return
    sim = robot.sim_plant
    cop = builder.AddNamedSystem(
        "weld_reaction_cop",
        WeldReactionCop(plant=sim, weld=weld_to_world(sim, robot.stance_foot_body)),
    )
    builder.Connect(sim.get_reaction_forces_output_port(), cop.GetInputPort("reaction_forces"))
    groups["plant_side"] = {"p_WCop_true": cop.GetOutputPort("p_WCop")}


def _joint_velocities(sim, plant) -> np.ndarray:
    """The joints' velocity indices in ``sim``, in ``plant``'s velocity order
    (matched by joint name)."""
    index = np.empty(plant.num_velocities(), dtype=int)
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        if joint.num_velocities() == 0:
            continue
        twin = sim.GetJointByName(joint.name())
        for k in range(joint.num_velocities()):
            index[joint.velocity_start() + k] = twin.velocity_start() + k
    return index


def _joint_state_port(builder, robot: Robot):
    """The joints' (q, v) for the controller: the plant's state when welded;
    on the ground, selected out of the floating plant's (a C++ MatrixGain)."""
    if robot.sim_plant is robot.plant:
        return robot.plant.get_state_output_port()
    S = joint_selector(robot.sim_plant, robot.plant)
    if S.shape[0] == S.shape[1] and np.array_equal(S, np.eye(len(S))):
        return robot.sim_plant.get_state_output_port()  # a welded copy, same order
    select = builder.AddNamedSystem("joint_state", MatrixGain(S))
    builder.Connect(robot.sim_plant.get_state_output_port(), select.get_input_port())
    return select.get_output_port()


def _add_foot_sensor(builder, robot: Robot):
    sim = robot.sim_plant
    foot = sim.GetBodyByName(robot.stance_foot_body)
    joint = sim.GetJointByName(f"{robot.stance_foot_body}_floating")
    sensor = builder.AddNamedSystem(
        "foot_sensor",
        FootSensor(
            plant=sim,
            floating_joint=joint,
            contact_points_F=robot.contact_points_F,
            X_WF_rest=foot.EvalPoseInWorld(sim.CreateDefaultContext()),
        ),
    )
    builder.Connect(sim.get_state_output_port(), sensor.GetInputPort("state"))
    builder.Connect(
        sim.get_generalized_contact_forces_output_port(foot.model_instance()),
        sensor.GetInputPort("generalized_contact_forces"),
    )
    builder.Connect(sim.get_contact_results_output_port(), sensor.GetInputPort("contact_results"))
    return sensor
