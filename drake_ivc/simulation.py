"""Wiring the balance diagram and running it (the library behind ``run``)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import DiagramBuilder, EventStatus
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    LogVectorOutput,
    MatrixGain,
    Multiplexer,
    Sine,
)

from drake_ivc import invariance_switch as sw
from drake_ivc.corrective import SOLUTIONS
from drake_ivc.errors import ScenarioError
from drake_ivc.invariance_switch import ALGORITHMS, InvarianceSwitch
from drake_ivc.models import add_robot, ankle_position, check_fixed_base
from drake_ivc.nominal_controller import NominalController
from drake_ivc.pusher import Pusher
from drake_ivc.scenario import FALL_RULES, Scenario
from drake_ivc.sole import SolePolygon
from drake_ivc.zmp import ZMP_METHODS, ZmpEstimator, ZmpModel, point_masses

# The ZMP of the applied command counts as "left the sole" beyond this, m.
ZMP_EXIT_TOLERANCE_M = 1e-6
# "Settled" (stop_when_settled_deg) also needs the ZMP this far inside, m.
SETTLED_ZMP_MARGIN_M = 0.01


@dataclass
class BalanceDiagram:
    """The built diagram and handles to the parts a caller needs."""

    diagram: object
    plant: object
    sole: SolePolygon
    switch: InvarianceSwitch
    loggers: dict
    q0: np.ndarray
    v0: np.ndarray
    # q_des when the reference is constant (all amplitudes zero), else None.
    q_target: np.ndarray | None = None


def _vector(values, n, name) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.shape != (n,):
        raise ScenarioError(f"{name} must have {n} entries (one per joint), got {list(values)}")
    return array


def validate(scenario: Scenario, nv: int) -> dict:
    """Checks the scenario against the robot; returns the per-joint vectors."""
    c = scenario.controller
    if c.mode not in ALGORITHMS:
        raise ScenarioError(f"controller.mode must be one of {ALGORITHMS}, got {c.mode!r}")
    if c.solution not in SOLUTIONS:
        raise ScenarioError(f"controller.solution must be one of {SOLUTIONS}, got {c.solution!r}")
    if scenario.robot.fall_rule not in FALL_RULES:
        raise ScenarioError(f"robot.fall_rule must be one of {FALL_RULES}")
    for name, value in (
        ("controller.kp", c.kp),
        ("controller.kd", c.kd),
        ("controller.period_s", c.period_s),
        ("duration_s", scenario.duration_s),
    ):
        if not value > 0:
            raise ScenarioError(f"{name} must be > 0, got {value}")
    if c.period_s < 1e-6:
        raise ScenarioError(f"controller.period_s must be >= 1e-6 s, got {c.period_s}")
    if scenario.duration_s / c.period_s > 1e8:
        raise ScenarioError("duration_s / controller.period_s exceeds 1e8 control steps")
    if not c.tolerance_m >= 0:
        raise ScenarioError(f"controller.tolerance_m must be >= 0, got {c.tolerance_m}")
    if not c.margin_m >= 0:
        raise ScenarioError(f"controller.margin_m must be >= 0, got {c.margin_m}")
    if not c.min_normal_force_N > 0:
        raise ScenarioError(
            f"controller.min_normal_force_N must be > 0, got {c.min_normal_force_N}"
        )
    weights = _vector(c.weights, nv, "controller.weights") if c.weights else np.ones(nv)
    if not np.all(weights > 0):
        raise ScenarioError(f"controller.weights must all be > 0, got {list(c.weights)}")
    r = scenario.reference
    qdot = scenario.initial_qdot_deg_s
    params = dict(
        weights=weights,
        amplitude=np.radians(_vector(r.amplitude_deg, nv, "reference.amplitude_deg")),
        frequency_hz=_vector(r.frequency_hz, nv, "reference.frequency_hz"),
        offset=np.radians(_vector(r.offset_deg, nv, "reference.offset_deg")),
        q0=np.radians(_vector(scenario.initial_q_deg, nv, "initial_q_deg")),
        v0=np.radians(_vector(qdot, nv, "initial_qdot_deg_s")) if qdot else np.zeros(nv),
    )
    if scenario.start_on_reference:
        # q_des(0) = c, q̇_des(0) = A ω (sin 0 = 0, cos 0 = 1).
        params["q0"] = params["offset"].copy()
        params["v0"] = params["amplitude"] * 2 * math.pi * params["frequency_hz"]
    return params


def build_diagram(scenario: Scenario) -> BalanceDiagram:
    """Plant + reference + nominal controller + ZMP estimator + invariance
    switch + computed torque, with loggers at the control period."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    robot = scenario.robot
    add_robot(plant, model_file=robot.model_file, stance_foot_body=robot.stance_foot_body)
    gravity = np.asarray(scenario.gravity, dtype=float)
    if gravity.shape != (3,):
        raise ScenarioError(f"gravity must be [gx, gy, gz], got {scenario.gravity}")
    plant.mutable_gravity_field().set_gravity_vector(gravity)
    plant.Finalize()
    check_fixed_base(plant, model_file=robot.model_file, stance_foot_body=robot.stance_foot_body)
    nv = plant.num_velocities()
    params = validate(scenario, nv)
    p_WAnkle = ankle_position(plant, plant.CreateDefaultContext(), robot.stance_foot_body)
    sole = SolePolygon(vertices=robot.sole_polygon, p_WAnkle_xy=p_WAnkle[:2])
    c = scenario.controller

    sine = builder.AddNamedSystem(
        "reference_sine",
        Sine(params["amplitude"], 2 * math.pi * params["frequency_hz"], np.zeros(nv)),
    )
    offset = builder.AddNamedSystem("reference_offset", ConstantVectorSource(params["offset"]))
    q_des = builder.AddNamedSystem("q_des", Adder(2, nv))
    builder.Connect(sine.get_output_port(0), q_des.get_input_port(0))
    builder.Connect(offset.get_output_port(), q_des.get_input_port(1))
    desired_state = builder.AddNamedSystem("desired_state", Multiplexer([nv, nv]))
    builder.Connect(q_des.get_output_port(), desired_state.get_input_port(0))
    builder.Connect(sine.get_output_port(1), desired_state.get_input_port(1))

    nominal = builder.AddNamedSystem(
        "nominal_controller", NominalController(kp=np.full(nv, c.kp), kd=np.full(nv, c.kd))
    )
    builder.Connect(plant.get_state_output_port(), nominal.GetInputPort("estimated_state"))
    builder.Connect(desired_state.get_output_port(), nominal.GetInputPort("desired_state"))
    builder.Connect(sine.get_output_port(2), nominal.GetInputPort("desired_acceleration"))

    if scenario.zmp.method not in ZMP_METHODS:
        raise ScenarioError(f"zmp.method must be one of {ZMP_METHODS}, got {scenario.zmp.method!r}")
    zmp_model = ZmpModel(
        plant=plant,
        model_file=robot.model_file,
        stance_foot_body=robot.stance_foot_body,
        method=scenario.zmp.method,
    )
    zmp_estimator = builder.AddNamedSystem(
        "zmp_estimator", ZmpEstimator(zmp_model=zmp_model, sole=sole, nv=nv)
    )
    builder.Connect(plant.get_state_output_port(), zmp_estimator.GetInputPort("estimated_state"))
    builder.Connect(nominal.GetOutputPort("u_nom"), zmp_estimator.GetInputPort("u"))

    switch = builder.AddNamedSystem(
        "invariance_switch",
        InvarianceSwitch(
            sole=sole,
            nv=nv,
            algorithm=c.mode,
            solution=c.solution,
            weights=params["weights"],
            period_s=c.period_s,
            tolerance_m=c.tolerance_m,
            margin_m=c.margin_m,
            min_normal_force_N=c.min_normal_force_N,
        ),
    )
    builder.Connect(nominal.GetOutputPort("u_nom"), switch.GetInputPort("u_nom"))
    builder.Connect(
        zmp_estimator.GetOutputPort("zmp_affine_map"), switch.GetInputPort("zmp_affine_map")
    )

    # τ = M(q) u + n(q, q̇) for the held u.
    computed_torque = builder.AddNamedSystem("computed_torque", InverseDynamics(plant))
    builder.Connect(plant.get_state_output_port(), computed_torque.get_input_port_estimated_state())
    builder.Connect(
        switch.GetOutputPort("u"), computed_torque.get_input_port_desired_acceleration()
    )
    B = plant.MakeActuationMatrix()
    tau_port = computed_torque.get_output_port_generalized_force()
    if not np.array_equal(B, np.eye(nv)):
        # Actuators listed in another order than the joints: actuation = Bᵀ τ.
        permute = builder.AddNamedSystem("actuator_order", MatrixGain(B.T))
        builder.Connect(tau_port, permute.get_input_port())
        builder.Connect(permute.get_output_port(), plant.get_actuation_input_port())
    else:
        builder.Connect(tau_port, plant.get_actuation_input_port())

    pusher = builder.AddNamedSystem("pusher", Pusher(plant=plant, pushes=scenario.pushes))
    builder.Connect(
        pusher.GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port()
    )

    # Two loggers at the control period, each fed by one C++ Multiplexer:
    # signals of the state at t_k, and the switch's (and pusher's) discrete
    # state, which a sample at t_k shows as set at t_{k−1} (see _aligned_logs).
    groups = {
        "state_side": {
            "x": plant.get_state_output_port(),
            "q_des": q_des.get_output_port(),
            "u_nom": nominal.GetOutputPort("u_nom"),
        },
        "decision_side": {
            "u": switch.GetOutputPort("u"),
            "mode": switch.GetOutputPort("mode"),
            "active_edges": switch.GetOutputPort("active_edges"),
            "diagnostics": switch.GetOutputPort("diagnostics"),
            "tau": tau_port,
            "push_force": pusher.GetOutputPort("force_W"),
        },
    }
    loggers = {}
    for group, ports in groups.items():
        sizes = [port.size() for port in ports.values()]
        mux = builder.AddNamedSystem(f"{group}_signals", Multiplexer(sizes))
        for k, port in enumerate(ports.values()):
            builder.Connect(port, mux.get_input_port(k))
        logger = LogVectorOutput(mux.get_output_port(), builder, publish_period=c.period_s)
        logger.set_name(f"log_{group}")
        bounds = np.cumsum([0, *sizes])
        slices = {name: slice(bounds[k], bounds[k + 1]) for k, name in enumerate(ports)}
        loggers[group] = (logger, slices)
    diagram = builder.Build()
    diagram.set_name("invariance_controlled_balance")
    return BalanceDiagram(
        diagram=diagram,
        plant=plant,
        sole=sole,
        switch=switch,
        loggers=loggers,
        q0=params["q0"],
        v0=params["v0"],
        q_target=params["offset"] if not np.any(params["amplitude"]) else None,
    )


def _aligned_logs(balance: BalanceDiagram, context) -> dict[str, np.ndarray]:
    """Logs on the control-step times t_j: the state at t_j and the decision
    taken at t_j. Drake publishes before the discrete updates due at the same
    time, so a decision-side sample at t_k shows the decision of t_{k−1}: those
    columns are shifted by one. ``tau`` is the torque over the hold interval
    starting at t_j, sampled at its end (it is continuous within the interval)."""
    state_logger, state_slices = balance.loggers["state_side"]
    decision_logger, decision_slices = balance.loggers["decision_side"]
    state_log = state_logger.FindLog(context)
    times = state_log.sample_times()
    K = len(times) - 1  # the last sample has no decision logged after it
    nv = balance.plant.num_velocities()
    a = state_log.data()[:, :K].T
    b = decision_logger.FindLog(context).data()[:, 1 : K + 1].T
    raw = {name: a[:, sl] for name, sl in state_slices.items()}
    raw.update({name: b[:, sl] for name, sl in decision_slices.items()})
    logs = {"t": times[:K]}
    logs["q"] = raw["x"][:, :nv]
    logs["qdot"] = raw["x"][:, nv:]
    for name in ("q_des", "u_nom", "u", "tau", "push_force"):
        logs[name] = raw[name]
    logs["mode"] = raw["mode"][:, 0].astype(int)
    logs["active_edges"] = raw["active_edges"].astype(int)
    d = raw["diagnostics"]
    logs["zmp_applied"] = d[:, [sw.DIAG_ZMP_X, sw.DIAG_ZMP_Y]]
    logs["max_h_applied"] = d[:, sw.DIAG_MAX_H]
    logs["zmp_nominal"] = d[:, [sw.DIAG_NOMINAL_ZMP_X, sw.DIAG_NOMINAL_ZMP_Y]]
    logs["max_h_nominal"] = d[:, sw.DIAG_NOMINAL_MAX_H]
    logs["corner_vertex"] = d[:, sw.DIAG_CORNER_VERTEX].astype(int)
    logs["nonadjacent_corner"] = d[:, sw.DIAG_NONADJACENT].astype(bool)
    logs["singular_fallback"] = d[:, sw.DIAG_SINGULAR].astype(bool)
    logs["foot_unloaded"] = d[:, sw.DIAG_UNLOADED].astype(bool)
    logs["qp_infeasible"] = d[:, sw.DIAG_INFEASIBLE].astype(bool)
    return logs


@dataclass
class SimulationResult:
    logs: dict
    summary: dict
    balance: BalanceDiagram
    scenario: Scenario
    # Facts beyond the fixed summary keys (e.g. when a joint first passed 90°
    # under a fall rule that does not stop on it).
    details: dict


class GroundClearance:
    """The lowest height of any moving link's point mass or joint origin
    (the link_below_ground rule).

    An exact check costs a kinematics call per body, so ``below_ground``
    first asks whether any point can have reached the ground since the last
    exact check at q_ref with clearance z_ref: a rotation Δq_j about joint j
    moves a point by at most r_j |Δq_j|, r_j its distance from the axis, so
    no point has sunk more than D Σ_j |q_j − q_ref,j|, D bounding every r_j
    (_reach_bound). That bound holds whatever moved the robot (pushes
    included), so skipping while it leaves clearance finds every crossing at
    the same step an every-step check would. Models with any non-revolute joint
    are checked exactly at every step.
    """

    def __init__(self, plant, stance_foot_body: str):
        self._plant = plant
        foot = plant.GetBodyByName(stance_foot_body).index()
        points: dict = {}
        for pm in point_masses(plant):
            if pm.p_WBcm_anchored is None:
                points.setdefault(pm.body_index, []).append(pm.p_BoBcm_B)
        for joint_index in plant.GetJointIndices():
            joint = plant.get_joint(joint_index)
            if joint.num_velocities() > 0 and joint.child_body().index() != foot:
                frame = joint.frame_on_child()
                X_BJ = frame.GetFixedPoseInBodyFrame()
                points.setdefault(joint.child_body().index(), []).append(X_BJ.translation())
        frames = [(plant.get_body(b).body_frame(), np.column_stack(p)) for b, p in points.items()]
        # Points that never move (on the ankle's axes) keep their height: drop
        # them after checking it, so they do not pin the clearance near zero.
        context = plant.CreateDefaultContext()
        rng = np.random.default_rng(0)
        samples = [rng.uniform(-3, 3, plant.num_positions()) for _ in range(3)]
        world = plant.world_frame()
        self._frames = []
        for frame, p_BQ in frames:
            seen = []
            for q in samples:
                plant.SetPositions(context, q)
                seen.append(plant.CalcPointsPositions(context, frame, p_BQ, world))
            moving = np.any(np.abs(np.array(seen) - seen[0]).max(axis=0) > 1e-12, axis=0)
            if np.any(~moving & (seen[0][2] < 0.0)):
                raise ValueError("a fixed point of the robot is below the ground")
            if moving.any():
                self._frames.append((frame, p_BQ[:, moving]))
        self._reach = self._reach_bound(plant)
        self._q_ref = None
        self._z_ref = 0.0

    @staticmethod
    def _reach_bound(plant) -> float:
        """D: no point of interest is farther than D from any joint axis
        that moves it. A path from a joint's axis to a point crosses bodies
        (each at most its diameter over its origin, joint frames and mass
        centres, all fixed in the body) and joints (no offset across a
        revolute joint; a weld's own offset, where MJCF puts body offsets).
        Infinite with a prismatic or other joint: every step is then checked
        exactly."""
        context = plant.CreateDefaultContext()
        world = plant.world_frame()
        points: dict = {}  # body index -> world positions of its key points
        total = 0.0
        for pm in point_masses(plant):
            body = plant.get_body(pm.body_index)
            p = plant.CalcPointsPositions(context, body.body_frame(), pm.p_BoBcm_B, world)
            points.setdefault(pm.body_index, []).append(p[:, 0])
        for joint_index in plant.GetJointIndices():
            joint = plant.get_joint(joint_index)
            if joint.num_velocities() > 0 and joint.type_name() != "revolute":
                return math.inf
            ends = []
            for frame in (joint.frame_on_parent(), joint.frame_on_child()):
                p = frame.CalcPoseInWorld(context).translation()
                points.setdefault(frame.body().index(), []).append(p)
                ends.append(p)
            if joint.num_velocities() == 0:
                total += float(np.linalg.norm(ends[1] - ends[0]))
        for body_index, ps in points.items():
            ps.append(plant.get_body(body_index).EvalPoseInWorld(context).translation())
            P = np.array(ps)
            total += float(np.linalg.norm(P[:, None, :] - P[None, :, :], axis=2).max())
        return total

    def lowest_z(self, plant_context) -> float:
        world = self._plant.world_frame()
        return min(
            float(self._plant.CalcPointsPositions(plant_context, frame, p_BQ, world)[2].min())
            for frame, p_BQ in self._frames
        )

    def below_ground(self, plant_context, q) -> bool:
        """True once a point is below z = 0 at positions q (the context's)."""
        if self._q_ref is not None and self._z_ref > self._reach * np.abs(q - self._q_ref).sum():
            return False
        self._z_ref = self.lowest_z(plant_context)
        self._q_ref = q.copy()
        return self._z_ref < 0.0


def _fall_monitor(balance: BalanceDiagram, scenario: Scenario, outcome: dict):
    plant = balance.plant
    nq = plant.num_positions()
    switch = balance.switch
    limit = math.pi / 2
    clearance = (
        GroundClearance(plant, scenario.robot.stance_foot_body)
        if scenario.robot.fall_rule == "link_below_ground"
        else None
    )
    # The 90° rule, noted (not stopping) when the fall rule is another one;
    # joints that start at or beyond 90° (the arms at −90°) do not count.
    q0_beyond = np.abs(balance.q0) >= limit - 1e-9
    limits = np.where(q0_beyond, np.inf, limit)  # |q| beyond these counts
    # Early stop once settled at a constant target with u_nom in charge.
    settle_tol = math.radians(scenario.stop_when_settled_deg)
    settle_after = max((p.time_s + p.duration_s for p in scenario.pushes), default=0.0)
    can_settle = settle_tol > 0 and balance.q_target is not None

    mode_index = switch.mode_state_index
    state_port = plant.get_state_output_port()
    diagnostics_port = switch.GetOutputPort("diagnostics")
    stop_on_unloaded = scenario.robot.stop_on_foot_unloaded
    did_nothing = EventStatus.DidNothing()
    contexts = {}  # the subsystem contexts, looked up once per root context

    def monitor(root_context):
        # Runs after every integrator step. The two ports read here are state
        # copies the loggers have just evaluated (cached), no Python calc.
        key = id(root_context)
        if key not in contexts:
            contexts.clear()
            contexts[key] = (
                plant.GetMyContextFromRoot(root_context),
                switch.GetMyContextFromRoot(root_context),
            )
        plant_context, switch_context = contexts[key]
        x = state_port.Eval(plant_context)
        diagnostics = diagnostics_port.Eval(switch_context)
        q = x[:nq]
        reason = None
        any_beyond = bool((np.abs(q) > limits).any())
        if not math.isfinite(x.sum()) or diagnostics[sw.DIAG_NONFINITE]:
            reason = "numerical_failure"
        elif clearance is None and any_beyond:
            reason = "joint_beyond_90deg"
        elif clearance is not None and clearance.below_ground(plant_context, q):
            reason = "link_below_ground"
        elif diagnostics[sw.DIAG_UNLOADED]:
            # D(u) ≤ 0: the foot would have to pull on the ground; it lifts off.
            if outcome["foot_unloaded_s"] is None:
                outcome["foot_unloaded_s"] = root_context.get_time()
            if stop_on_unloaded:
                reason = "foot_unloaded"
        if any_beyond and outcome["joint_beyond_90deg_s"] is None:
            outcome["joint_beyond_90deg_s"] = root_context.get_time()
        if reason is not None:
            outcome["fall_reason"] = reason
            outcome["fall_time_s"] = root_context.get_time()
            return EventStatus.ReachedTermination(balance.diagram, reason)
        if (
            can_settle
            and diagnostics[sw.DIAG_MAX_H] < -SETTLED_ZMP_MARGIN_M
            and root_context.get_time() > settle_after
            and np.abs(q - balance.q_target).max() < settle_tol
            and np.abs(x[nq:]).max() < settle_tol
            and switch_context.get_discrete_state(mode_index).GetAtIndex(0) == sw.MODE_NOMINAL
        ):
            outcome["settled_s"] = root_context.get_time()
            return EventStatus.ReachedTermination(balance.diagram, "settled")
        return did_nothing

    return monitor


def simulate(scenario: Scenario) -> SimulationResult:
    """Runs the scenario to its duration or to the first fall."""
    balance = build_diagram(scenario)
    simulator = Simulator(balance.diagram)
    try:
        ApplySimulatorConfig(scenario.simulator_config, simulator)
    except RuntimeError as e:
        raise ScenarioError(f"simulator_config: {' '.join(str(e).split())}") from None
    # Steps never straddle a control update (events bound them), so the held u
    # is piecewise constant on every step.
    context = simulator.get_mutable_context()
    plant_context = balance.plant.GetMyMutableContextFromRoot(context)
    balance.plant.SetPositions(plant_context, balance.q0)
    balance.plant.SetVelocities(plant_context, balance.v0)
    outcome = {
        "fall_reason": None,
        "fall_time_s": None,
        "joint_beyond_90deg_s": None,
        "settled_s": None,
        "foot_unloaded_s": None,
    }
    simulator.set_monitor(_fall_monitor(balance, scenario, outcome))
    start = time.perf_counter()
    message = None
    try:
        simulator.Initialize()
        simulator.AdvanceTo(scenario.duration_s)
    except RuntimeError as e:
        # Drake refuses a NaN/inf signal (e.g. torques overflowing at an
        # absurd velocity); the run ends there as a numerical failure.
        message = " ".join(str(e).split())
        outcome["fall_reason"] = "numerical_failure"
        outcome["fall_time_s"] = context.get_time()
    wall_s = time.perf_counter() - start
    logs = _aligned_logs(balance, context)
    summary = summarize(
        scenario=scenario,
        logs=logs,
        simulated_s=context.get_time(),
        wall_s=wall_s,
        outcome=outcome,
    )
    details = {
        "joint_beyond_90deg_s": outcome["joint_beyond_90deg_s"],
        "settled_s": outcome["settled_s"],
        "foot_unloaded_s": outcome["foot_unloaded_s"],
        "message": message,
    }
    return SimulationResult(
        logs=logs, summary=summary, balance=balance, scenario=scenario, details=details
    )


def summarize(*, scenario, logs, simulated_s, wall_s, outcome) -> dict:
    """The run's summary (the keys of ``drake-ivc run --json``)."""
    t = logs["t"]
    # Unloaded steps (D ≤ 0) have no ZMP; they end the run as foot_unloaded.
    max_h = np.where(logs["foot_unloaded"], np.nan, logs["max_h_applied"])
    outside = np.flatnonzero(max_h > ZMP_EXIT_TOLERANCE_M)
    mode = logs["mode"]
    corrective = mode != 0
    entries = int(np.count_nonzero(corrective[1:] & ~corrective[:-1]) + int(corrective[:1].sum()))
    tau = logs["tau"]
    jump = float(np.max(np.abs(np.diff(tau, axis=0)))) if len(tau) > 1 else 0.0
    final_error = (
        float(np.degrees(np.max(np.abs(logs["q_des"][-1] - logs["q"][-1])))) if len(t) else 0.0
    )
    return {
        "scenario": scenario.name,
        "robot": scenario.robot.name,
        "simulated_s": float(simulated_s),
        "outcome": "fell" if outcome["fall_reason"] else "balanced",
        "fall_time_s": outcome["fall_time_s"],
        "fall_reason": outcome["fall_reason"],
        "zmp_left_sole": bool(len(outside) > 0),
        "first_zmp_exit_s": float(t[outside[0]]) if len(outside) else None,
        "max_zmp_violation_m": float(np.nanmax(max_h)) if np.any(np.isfinite(max_h)) else None,
        "corrective_steps": int(np.count_nonzero(corrective)),
        "corrective_episodes": entries,
        "point_steps": int(np.count_nonzero(mode == 2)),
        "max_torque_jump_Nm": jump,
        "final_tracking_error_deg": final_error,
        "wall_s": float(wall_s),
        "realtime_factor": float(simulated_s / wall_s) if wall_s > 0 else None,
    }
