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
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    Demultiplexer,
    LogVectorOutput,
    MatrixGain,
    Multiplexer,
    Saturation,
)

from drake_ivc import modes
from drake_ivc.robots.builder import Robot, add_robot
from drake_ivc.robots.ground import actuation_selector, joint_selector, settled_pose
from drake_ivc.robots.sole import SolePolygon
from drake_ivc.scenario import JointVectors, Scenario, bind, torque_limits
from drake_ivc.systems.foot_sensor import FootSensor
from drake_ivc.systems.nominal import NominalController
from drake_ivc.systems.pusher import Pusher
from drake_ivc.systems.reference import SineReference
from drake_ivc.systems.switch import QP_FILTERS, Diagnostics, InvarianceSwitch, SwitchConfig
from drake_ivc.systems.zmp import ZmpEstimator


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
    state_port: object = None  # the joints' (q, v) in the diagram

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
        )
        self.nominal.set_gains(mine(self.nominal), kp=joints.kp, kd=joints.kd)
        self.switch.set_config(mine(self.switch), _switch_config(c, joints))
        self.pusher.set_pushes(mine(self.pusher), scenario.pushes)
        sim, sim_context = self.sim_plant, mine(self.sim_plant)
        if sim is self.plant:
            sim.SetPositions(sim_context, joints.q0)
            sim.SetVelocities(sim_context, joints.v0)
            return joints
        # On the ground: the joints as asked, the foot settled under them
        # (sunk and turned as its contact springs carry the weight with the
        # centre of pressure at the ZMP of the first decision: not dropped).
        robot = self.robot
        S = joint_selector(sim, self.plant)
        x = sim.GetPositionsAndVelocities(sim_context)
        x = x + S.T @ (np.concatenate([joints.q0, joints.v0]) - S @ x)
        sim.SetPositionsAndVelocities(sim_context, x)
        foot = sim.GetBodyByName(robot.stance_foot_body)
        if robot.foot_inertia is not None:
            foot.SetSpatialInertiaInBodyFrame(sim_context, robot.foot_inertia)
        first = Diagnostics(self.switch.GetOutputPort("diagnostics").Eval(mine(self.switch)))
        p_WCop = np.array([first.zmp_x, first.zmp_y])
        if not np.all(np.isfinite(p_WCop)):
            p_WCop = sim.CalcCenterOfMassPositionInWorld(sim_context)[:2]
        weight = sim.CalcTotalMass(sim_context) * float(np.linalg.norm(scenario.gravity))
        X_WF = settled_pose(
            robot.X_WF_flat, robot.contact_points_F, p_WCop, weight=weight,
            stiffness=robot.contact_stiffness,
        )  # fmt: skip
        sim.SetFreeBodyPose(sim_context, foot, X_WF)
        return joints


def structure_key(scenario: Scenario) -> str:
    """What a built diagram fixes: the model, its locked joints and its sole, gravity, the
    controller's mode, solution and period, the ZMP method, and each push's
    body and pulse times (events). Everything else is set per run."""
    r, c = scenario.robot, scenario.controller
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
        ]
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
        ),
    )
    split = builder.AddNamedSystem("desired_state_and_acceleration", Demultiplexer([2 * n, n]))
    builder.Connect(reference.GetOutputPort("reference"), split.get_input_port())
    return reference, split


def _add_computed_torque(builder, robot: Robot, state_port, u_port, tau_max):
    """τ = M(q) u + n(q, q̇) for the held u, on the controller's joint-space
    plant, saturated at ±τ_max where limits apply (Drake's continuous plant
    would clamp at an actuator's limit, but the ones built here are
    unlimited); returns the commanded and the applied τ ports."""
    plant = robot.plant
    computed_torque = builder.AddNamedSystem("computed_torque", InverseDynamics(plant))
    builder.Connect(state_port, computed_torque.get_input_port_estimated_state())
    builder.Connect(u_port, computed_torque.get_input_port_desired_acceleration())
    commanded = tau_port = computed_torque.get_output_port_generalized_force()
    if tau_max is not None:
        saturation = builder.AddNamedSystem("torque_limits", Saturation(-tau_max, tau_max))
        builder.Connect(tau_port, saturation.get_input_port())
        tau_port = saturation.get_output_port()
    connect_actuation(builder, robot.sim_plant, tau_port, joint_plant=plant)
    return commanded, tau_port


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
            wrench_map=contact is not None or capture,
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
            discrete_plant=robot.sim_plant.time_step() > 0,
            contact=contact,
            gravity=zmp_model.gravity if capture else None,
        ),
    )
    if capture:
        builder.Connect(zmp_estimator.GetOutputPort("com_state"), switch.GetInputPort("com_state"))
    if contact is not None or capture:
        builder.Connect(
            zmp_estimator.GetOutputPort("contact_wrench_map"),
            switch.GetInputPort("contact_wrench_map"),
        )
    if tau_max is not None:
        builder.Connect(
            zmp_estimator.GetOutputPort("torque_map"), switch.GetInputPort("torque_map")
        )
    command = nominal.GetOutputPort("u_nom")
    if mode.add_command is not None:
        # The mode's own command upstream; the filter keeps the ZMP on the
        # sole underneath it, as close to that command as W allows.
        command = mode.add_command(
            modes.CommandWiring(
                builder=builder, robot=robot, scenario=scenario, joints=joints,
                state_port=state_port, u_nom_port=command, zmp_estimator=zmp_estimator,
            )
        )  # fmt: skip
    builder.Connect(command, switch.GetInputPort("u_nom"))
    builder.Connect(
        zmp_estimator.GetOutputPort("zmp_affine_map"), switch.GetInputPort("zmp_affine_map")
    )
    return nominal, switch


def build_diagram(scenario: Scenario) -> BalanceDiagram:
    """Plant + reference + nominal controller + ZMP estimator + invariance
    switch + computed torque + pusher, with loggers at the control period."""
    builder = DiagramBuilder()
    robot = add_robot(builder, robot=scenario.robot, gravity=scenario.gravity)
    plant, sim = robot.plant, robot.sim_plant
    joints = bind(scenario, plant)
    state_port = _joint_state_port(builder, robot)
    reference, split = _add_reference(builder, joints)
    tau_max = torque_limits(scenario, plant, robot.effort_limits)
    nominal, switch = _add_controller(
        builder, robot, state_port, joints, scenario, split, tau_max=tau_max
    )
    tau_port, tau_applied_port = _add_computed_torque(
        builder, robot, state_port, switch.GetOutputPort("u"), tau_max
    )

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
    )


def _joint_state_port(builder, robot: Robot):
    """The joints' (q, v) for the controller: the plant's state when welded;
    on the ground, selected out of the floating plant's (a C++ MatrixGain)."""
    if robot.sim_plant is robot.plant:
        return robot.plant.get_state_output_port()
    select = builder.AddNamedSystem(
        "joint_state", MatrixGain(joint_selector(robot.sim_plant, robot.plant))
    )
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
