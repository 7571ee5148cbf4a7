"""Running the balance diagram (the library behind ``run``): one scenario to
its duration or its first fall, with the logs and the summary."""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from drake_ivc.diagram import BalanceDiagram, build_diagram
from drake_ivc.errors import PolygonError, ScenarioError
from drake_ivc.scenario import JointVectors, Scenario, q_bias
from drake_ivc.systems.fall_monitor import (
    FallMonitor,
    FootRule,
    Outcome,
    SettleRule,
    UnrecoverableRule,
)
from drake_ivc.systems.foot_sensor import FootReading
from drake_ivc.systems.switch import MODE_NOMINAL, MODE_POINT, Diagnostics

# The ZMP of the applied command counts as "left the sole" beyond this, m.
ZMP_EXIT_TOLERANCE_M = 1e-6
# The summary's schema (``drake-ivc run --json``, stored runs): the version
# goes up with any change to its keys or its outcomes (tests/test_cli.py pins
# the keys and outcomes of every version; the README lists them).
SUMMARY_SCHEMA_VERSION = 2
# balanced; would_tip: welded, the ZMP left the sole (a real foot would have
# tipped there; its time is the first exit); fell: a fall rule ended the run.
OUTCOMES = ("balanced", "would_tip", "fell")
# A torque counts as cut by its limit beyond this relative excess.
TORQUE_LIMIT_RTOL = 1e-9


def _aligned_logs(balance: BalanceDiagram, context) -> dict[str, np.ndarray]:
    """Logs on the control-step times t_j: the state at t_j and the decision
    taken at t_j. Drake publishes before the discrete updates due at the same
    time, so with a continuous plant a decision-side sample at t_k shows the
    decision of t_{k−1}: those columns are shifted by one. ``tau`` is the
    torque over the hold interval starting at t_j, sampled at its end (it is
    continuous within the interval). With a discrete plant the switch's
    outputs are the decision of t_k (InvarianceSwitch discrete_plant): no
    shift; ``foot`` (on the ground) holds the foot's pose at t_j and the
    contact forces over [t_j, t_{j+1}] (the plant's contact results are
    computed for the step about to be taken, robots/builder.py)."""
    state_logger, state_slices = balance.loggers["state_side"]
    decision_logger, decision_slices = balance.loggers["decision_side"]
    state_log = state_logger.FindLog(context)
    times = state_log.sample_times()
    K = len(times) - 1  # the last sample has no decision logged after it
    nv = balance.plant.num_velocities()
    lag = 0 if balance.decides_at_instant else 1
    a = state_log.data()[:, :K].T
    b = decision_logger.FindLog(context).data()[:, lag : K + lag].T
    raw = {name: a[:, sl] for name, sl in state_slices.items()}
    raw.update({name: b[:, sl] for name, sl in decision_slices.items()})
    if "plant_side" in balance.loggers:
        # A continuous plant's reaction at t_{k+1} is under the torque held
        # over [t_k, t_{k+1}): the end of step k's hold.
        plant_logger, plant_slices = balance.loggers["plant_side"]
        shift = 0 if balance.sim_plant.time_step() > 0 else 1
        c = plant_logger.FindLog(context).data()[:, shift : K + shift].T
        raw.update({name: c[:, sl] for name, sl in plant_slices.items()})
    logs = {"t": times[:K]}
    if "foot" in state_slices:
        logs["foot"] = raw["foot"]
        logs["q_sim"] = raw["x_sim"][:, : balance.sim_plant.num_positions()]
    logs["q"] = raw["x"][:, :nv]
    logs["qdot"] = raw["x"][:, nv:]
    logs["q_des"] = raw["reference"][:, :nv]
    for name in ("u_nom", "u", "tau", "tau_applied", "push_force"):
        logs[name] = raw[name]
    logs["mode"] = raw["mode"][:, 0].astype(int)
    logs["active_edges"] = raw["active_edges"].astype(int)
    d = Diagnostics(raw["diagnostics"].T)  # each field a row over time
    logs["zmp_applied"] = np.column_stack([d.zmp_x, d.zmp_y])
    logs["max_h_applied"] = np.array(d.max_h)
    logs["zmp_nominal"] = np.column_stack([d.nominal_zmp_x, d.nominal_zmp_y])
    logs["max_h_nominal"] = np.array(d.nominal_max_h)
    logs["corner_vertex"] = d.corner_vertex.astype(int)
    logs["nonadjacent_corner"] = d.nonadjacent.astype(bool)
    logs["singular_fallback"] = d.singular.astype(bool)
    logs["foot_unloaded"] = d.unloaded.astype(bool)
    logs["qp_infeasible"] = d.infeasible.astype(bool)
    if "x_estimated" in raw:
        logs["q_estimated"] = raw["x_estimated"][:, :nv]
        logs["qdot_estimated"] = raw["x_estimated"][:, nv:]
        logs["tau_plant"] = raw["tau_plant"]
    if "p_WCop_true" in raw:
        logs["zmp_true"] = raw["p_WCop_true"][:, :2]
    for name in balance.mode_signals:
        logs[name] = raw[name]
    return logs


def real_sole(balance: BalanceDiagram, scenario: Scenario) -> tuple:
    """(sole, offset): the real sole against the controller's, its polygon (a
    SolePolygon) inset by uncertainty.sole_shrink_m, and the offset
    uncertainty.sole_offset_m from the foot's frame into the world (the
    foot level), (2,). A shrink that leaves nothing is refused
    (ScenarioError)."""
    u = scenario.uncertainty
    try:
        sole = balance.sole.inset(u.sole_shrink_m)
    except PolygonError:
        raise ScenarioError(
            f"uncertainty.sole_shrink_m={u.sole_shrink_m:g} leaves no sole (the sole polygon "
            "inset by it is empty)"
        ) from None
    X_WF = balance.plant.GetBodyByName(balance.robot.stance_foot_body).EvalPoseInWorld(
        balance.plant.CreateDefaultContext()
    )
    return sole, X_WF.rotation().matrix()[:2, :2] @ np.asarray(u.sole_offset_m, dtype=float)


def _true_zmp(balance: BalanceDiagram, scenario: Scenario, logs) -> None:
    """Under uncertainty, the ZMP the controller reports is its belief: the
    true one is the plant's own CoP (welded: at the weld, logged; on the
    ground: the contact CoP over the steps in contact), judged against the
    real sole (real_sole: shrunk by uncertainty.sole_shrink_m and moved by
    uncertainty.sole_offset_m). Adds zmp_true and max_h_true (NaN where
    there is none) to the logs."""
    if "foot" in logs:
        foot = FootReading(logs["foot"].T)
        cop = np.column_stack([foot.cop_x, foot.cop_y])
        contact = np.asarray(foot.normal_force_N) > CONTACT_FORCE_MIN_N
        logs["zmp_true"] = np.where(contact[:, None], cop, np.nan)
    p = logs["zmp_true"]
    sole, offset_W = real_sole(balance, scenario)
    finite = np.all(np.isfinite(p), axis=1)
    h = np.full(len(p), np.nan)
    if finite.any():
        h[finite] = np.max(sole.h(p[finite] - offset_W), axis=1)
    logs["max_h_true"] = h


def _apply_torque_limits(balance: BalanceDiagram, scenario: Scenario, logs) -> int:
    """Where the torque limits cut the command, the ZMP the plant gets is that
    of the applied torque: at each control step t_k, τ_cmd = M u + n at the
    state of t_k, τ = clip(τ_cmd, ±τ_max), u_applied = u + M⁻¹(τ − τ_cmd).
    Rewrites the logs' applied ZMP there; returns how many steps were cut."""
    tau_max = balance.tau_max
    if tau_max is None or not len(logs["t"]):
        return 0
    plant = balance.plant
    context = plant.CreateDefaultContext()
    zmp_model = balance.robot.zmp_model(scenario.zmp.method)
    sole = balance.sole
    limited = 0
    # The state the controller computed τ from (its estimate, if any).
    q, qdot = logs.get("q_estimated", logs["q"]), logs.get("qdot_estimated", logs["qdot"])
    for k in range(len(logs["t"])):
        plant.SetPositionsAndVelocities(context, np.concatenate([q[k], qdot[k]]))
        M = plant.CalcMassMatrix(context)
        n = plant.CalcBiasTerm(context) - plant.CalcGravityGeneralizedForces(context)
        tau_cmd = M @ logs["u"][k] + n
        # A QP command on its torque bound is there up to rounding: not a cut.
        if np.all(np.abs(tau_cmd) <= tau_max * (1 + TORQUE_LIMIT_RTOL)):
            continue
        tau = np.clip(tau_cmd, -tau_max, tau_max)
        limited += 1
        u_applied = logs["u"][k] + np.linalg.solve(M, tau - tau_cmd)
        zmp_map = zmp_model.calc(np.concatenate([q[k], qdot[k]]))
        p = zmp_map.zmp(u_applied)
        logs["zmp_applied"][k] = p
        logs["max_h_applied"][k] = float(np.max(sole.h(p)))
    return limited


# Beyond a joint limit by more than rounding (rad, m, rad/s, m/s): a posture
# held at its bound drifts 1e-17 across it.
JOINT_LIMIT_TOLERANCE = 1e-9


def _joint_limit_steps(plant, logs) -> int:
    """Control steps with a joint beyond the model's position or velocity
    limits (a continuous plant does not enforce them)."""
    q, v, tol = logs["q"], logs["qdot"], JOINT_LIMIT_TOLERANCE
    beyond = (q < plant.GetPositionLowerLimits() - tol) | (q > plant.GetPositionUpperLimits() + tol)
    beyond |= (v < plant.GetVelocityLowerLimits() - tol) | (
        v > plant.GetVelocityUpperLimits() + tol
    )
    return int(np.count_nonzero(beyond.any(axis=1)))


@dataclass
class SimulationResult:
    logs: dict
    summary: dict
    balance: BalanceDiagram
    scenario: Scenario
    # Facts beyond the fixed summary keys (e.g. when a joint first passed 90°
    # under a fall rule that does not stop on it).
    details: dict
    joints: JointVectors  # the scenario's per-joint values (q0, v0, …)


def _fall_monitor(balance: BalanceDiagram, scenario: Scenario, joints) -> FallMonitor:
    settle_tol = math.radians(scenario.stop_when_settled_deg)
    settle = None
    if settle_tol > 0 and joints.q_target is not None:
        # Every push over first: the classification cannot change after.
        after = max((p.time_s + p.duration_s for p in scenario.pushes), default=0.0)
        settle = SettleRule(q_target=joints.q_target, tolerance_rad=settle_tol, after_s=after)
    below_ground = scenario.robot.fall_rule == "link_below_ground"
    r = scenario.robot
    foot = None
    if balance.foot_sensor is not None:
        foot = FootRule(
            reading_port=balance.foot_sensor.GetOutputPort("reading"),
            tilt_deg=r.foot_tilt_limit_deg,
            slip_m=r.foot_slip_limit_m,
            lift_m=r.foot_lift_limit_m,
        )
    unrecoverable = None
    if scenario.stop_when_unrecoverable:
        plant = balance.plant
        # The ZMP as the summary judges it: welded, the controller's own
        # (under uncertainty the truth counts, which the switch does not see).
        watch_zmp = scenario.robot.contact == "welded" and balance.sensing is None
        unrecoverable = UnrecoverableRule(
            period_s=scenario.controller.period_s,
            zmp_tolerance_m=ZMP_EXIT_TOLERANCE_M if watch_zmp else None,
            q_lower=plant.GetPositionLowerLimits(),
            q_upper=plant.GetPositionUpperLimits(),
            v_lower=plant.GetVelocityLowerLimits(),
            v_upper=plant.GetVelocityUpperLimits(),
            tolerance=JOINT_LIMIT_TOLERANCE,
        )
    return FallMonitor(
        diagram=balance.diagram,
        plant=balance.plant,
        state_port=balance.state_port,
        switch=balance.switch,
        foot=foot,
        clearance=balance.robot.ground_clearance() if below_ground else None,
        q0=joints.q0,
        settle=settle,
        stop_on_unloaded=scenario.robot.stop_on_foot_unloaded,
        unrecoverable=unrecoverable,
    )


def simulate(scenario: Scenario, *, balance: BalanceDiagram | None = None) -> SimulationResult:
    """Runs the scenario to its duration or to the first fall, on a fresh
    context of ``balance`` (a diagram built for the same structure_key: sweeps
    reuse one) or of a diagram built here."""
    balance = balance if balance is not None else build_diagram(scenario)
    simulator = Simulator(balance.diagram)
    try:
        ApplySimulatorConfig(scenario.simulator_config, simulator)
    except RuntimeError as e:
        raise ScenarioError(f"simulator_config: {' '.join(str(e).split())}") from None
    # Steps never straddle a control update (events bound them), so the held u
    # is piecewise constant on every step.
    context = simulator.get_mutable_context()
    joints = balance.configure(context, scenario)
    if balance.sensing is not None:
        real_sole(balance, scenario)  # a shrink that leaves no sole, before the run
    monitor = _fall_monitor(balance, scenario, joints)
    outcome = monitor.outcome
    simulator.set_monitor(monitor)
    start, cpu_start = time.perf_counter(), time.process_time()
    message = None
    try:
        simulator.Initialize()
        simulator.AdvanceTo(scenario.duration_s)
    except RuntimeError as e:
        # Drake refuses a NaN/inf signal (e.g. torques overflowing at an
        # absurd velocity); the run ends there as a numerical failure.
        message = " ".join(str(e).split())
        outcome.fall_reason = "numerical_failure"
        outcome.fall_time_s = context.get_time()
    wall_s = time.perf_counter() - start
    cpu_s = time.process_time() - cpu_start
    logs = _aligned_logs(balance, context)
    # The applied ZMP where the torque limits cut the command, before the summary.
    torque_limited_steps = _apply_torque_limits(balance, scenario, logs)
    if balance.sensing is not None:
        _true_zmp(balance, scenario, logs)
    summary = summarize(
        scenario=scenario,
        logs=logs,
        simulated_s=context.get_time(),
        wall_s=wall_s,
        outcome=outcome,
        torque_limited_steps=torque_limited_steps,
        joint_limit_steps=_joint_limit_steps(balance.plant, logs),
    )
    names = joint_names(balance.plant)
    details = {
        "joint_beyond_90deg_s": outcome.joint_beyond_90deg_s,
        "settled_s": outcome.settled_s,
        "foot_unloaded_s": outcome.foot_unloaded_s,
        # When stop_when_unrecoverable ended the run, and why.
        "unrecoverable_s": outcome.unrecoverable_s,
        "unrecoverable_reason": outcome.unrecoverable_reason,
        "message": message,
        # CPU time of Initialize and AdvanceTo alone (the sweeps' overhead ratio).
        "advance_cpu_s": cpu_s,
        # The joints in the logs' column order (q, qdot, u, tau, ...: the
        # plant's velocity order), every list of joints below in that order.
        "joint_names": names,
        # The sole used, in the stance foot's frame, and the joints the model
        # had no actuator on (given one here).
        "sole_polygon_F": balance.robot.sole_F,
        "actuated_joints": [n for n in names if n in set(balance.robot.actuated_joints)],
        # Joints made fixed (robot.locked_joints, mimic joints): value and why;
        # and how the stance foot stands (its sole frame, found or given).
        "locked_joints": balance.robot.locked_joints,
        "stance_foot": balance.robot.sole_frame,
    }
    if balance.sensing is not None:
        details["uncertainty"] = uncertainty_details(balance, scenario, context, logs)
    if balance.mode_details is not None:
        details.update(balance.mode_details(logs))
    return SimulationResult(
        logs=logs,
        summary=summary,
        balance=balance,
        scenario=scenario,
        details=details,
        joints=joints,
    )


def uncertainty_details(balance: BalanceDiagram, scenario: Scenario, root_context, logs) -> dict:
    """What the estimated-state path applied (read back from the run's
    Context where it lives there: each link's mass, CoM and inertia), and
    the controller's belief beside the truth."""
    from pydrake.multibody.tree import BodyIndex

    u = scenario.uncertainty
    sim = balance.sim_plant
    sim_context = sim.GetMyContextFromRoot(root_context)
    nominal = sim.CreateDefaultContext()
    links = []
    for i in range(1, sim.num_bodies()):
        body = sim.get_body(BodyIndex(i))
        M0, M = (body.CalcSpatialInertiaInBodyFrame(c) for c in (nominal, sim_context))
        if not M0.get_mass() > 0 and not M.get_mass() > 0:
            continue
        links.append(
            {
                "link": body.name(),
                "mass_kg": M.get_mass(),
                "nominal_mass_kg": M0.get_mass(),
                "p_BoBcm_B": M.get_com().tolist(),
                "nominal_p_BoBcm_B": M0.get_com().tolist(),
                "I_BBo_B": M.CalcRotationalInertia().CopyToFullMatrix3().tolist(),
                "nominal_I_BBo_B": M0.CalcRotationalInertia().CopyToFullMatrix3().tolist(),
            }
        )
    max_h = np.where(logs["foot_unloaded"], np.nan, logs["max_h_applied"])
    outside = np.flatnonzero(max_h > ZMP_EXIT_TOLERANCE_M)
    gap = np.linalg.norm(logs["zmp_true"] - logs["zmp_applied"], axis=1)
    sole, offset_W = real_sole(balance, scenario)
    return {
        "errors": u.errors_given(),
        "block": asdict(u),  # as given (maps by name), the delays in control periods
        "links": links,
        "q_bias_rad": q_bias(scenario, balance.plant).tolist(),
        "gravity_sim": sim.gravity_field().gravity_vector().tolist(),
        "gravity_controller": balance.plant.gravity_field().gravity_vector().tolist(),
        "friction_sim": u.friction or scenario.robot.friction,
        "sole_offset_m": list(u.sole_offset_m),
        "sole_shrink_m": u.sole_shrink_m,
        # The real sole the truth is judged against, in the world (the foot level).
        "real_sole_polygon_W": (sole.vertices + offset_W).tolist(),
        "seed": u.seed,
        # The controller's belief: its ZMP of the applied u against its sole.
        "belief_zmp_left_sole": bool(len(outside)),
        "belief_max_zmp_violation_m": float(np.nanmax(max_h)) if np.isfinite(max_h).any() else None,
        # The truth against the belief, over the steps with both.
        "max_true_zmp_error_m": float(np.nanmax(gap)) if np.isfinite(gap).any() else None,
    }


def joint_names(plant) -> list[str]:
    """The joints in the plant's velocity order: the logs' joint columns."""
    names = [""] * plant.num_velocities()
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        for k in range(joint.num_velocities()):
            names[joint.velocity_start() + k] = joint.name()
    return names


def corrective_episode_starts(logs) -> np.ndarray:
    """Indices of the steps where a corrective episode begins."""
    corrective = logs["mode"] != MODE_NOMINAL
    return np.flatnonzero(corrective & ~np.concatenate([[False], corrective[:-1]]))


# A step counts as "in contact" above this normal force, N.
CONTACT_FORCE_MIN_N = 1.0


def _foot_summary(logs) -> dict:
    if "foot" not in logs or not len(logs["t"]):
        return {"max_foot_tilt_deg": None, "max_cop_error_m": None, "foot_slip_m": None}
    foot = FootReading(logs["foot"].T)
    contact = np.asarray(foot.normal_force_N) > CONTACT_FORCE_MIN_N
    cop = np.column_stack([foot.cop_x, foot.cop_y])
    error = np.linalg.norm(cop - logs["zmp_applied"], axis=1)[contact]
    return {
        "max_foot_tilt_deg": float(np.max(foot.tilt_deg)),
        "max_cop_error_m": float(np.nanmax(error)) if np.isfinite(error).any() else None,
        "foot_slip_m": float(np.max(foot.slip_m)),
    }


def summarize(
    *, scenario, logs, simulated_s, wall_s, outcome: Outcome, torque_limited_steps=0,
    joint_limit_steps=0,
) -> dict:  # fmt: skip
    """The run's summary (the keys of ``drake-ivc run --json``)."""
    t = logs["t"]
    # Unloaded steps (D ≤ 0) have no ZMP; they end the run as foot_unloaded.
    # Under uncertainty the truth counts, not the controller's belief.
    max_h = np.where(logs["foot_unloaded"], np.nan, logs.get("max_h_true", logs["max_h_applied"]))
    outside = np.flatnonzero(max_h > ZMP_EXIT_TOLERANCE_M)
    mode = logs["mode"]
    tau = logs["tau"]
    jump = float(np.max(np.abs(np.diff(tau, axis=0)))) if len(tau) > 1 else 0.0
    final_error = (
        float(np.degrees(np.max(np.abs(logs["q_des"][-1] - logs["q"][-1])))) if len(t) else 0.0
    )
    fall = asdict(outcome)
    welded = scenario.robot.contact == "welded"
    if not fall["fall_reason"] and welded and len(outside):
        # A welded foot supplies any moment: the run goes on, but it has not
        # balanced (docs/method.md §8).
        fall.update(fall_reason="zmp_left_sole", fall_time_s=float(t[outside[0]]))
        result = "would_tip"
    else:
        result = "fell" if fall["fall_reason"] else "balanced"
    return {
        "schema_version": SUMMARY_SCHEMA_VERSION,
        "scenario": scenario.name,
        # The scenario's robot.name, else the model file's name.
        "robot": scenario.robot.name or Path(scenario.robot.model_file).stem,
        "simulated_s": float(simulated_s),
        "outcome": result,
        "fall_time_s": fall["fall_time_s"],
        "fall_reason": fall["fall_reason"],
        # When the run stopped as settled (stop_when_settled_deg), else null.
        "settled_s": fall["settled_s"],
        "zmp_left_sole": bool(len(outside) > 0),
        "first_zmp_exit_s": float(t[outside[0]]) if len(outside) else None,
        "max_zmp_violation_m": float(np.nanmax(max_h)) if np.any(np.isfinite(max_h)) else None,
        "corrective_steps": int(np.count_nonzero(mode != MODE_NOMINAL)),
        "corrective_episodes": len(corrective_episode_starts(logs)),
        "point_steps": int(np.count_nonzero(mode == MODE_POINT)),
        # qp mode: steps whose constraints had no solution (flagged, not hidden).
        "qp_infeasible_steps": int(np.count_nonzero(logs["qp_infeasible"])),
        "max_torque_jump_Nm": jump,
        "final_tracking_error_deg": final_error,
        # The fastest joint at the end, deg/s (with final_tracking_error_deg:
        # "at rest" for the limit of balance).
        "final_max_speed_deg_s": float(np.degrees(np.max(np.abs(logs["qdot"][-1]))))
        if len(t)
        else 0.0,
        # Steps where the torque limits cut the command (0 without limits),
        # and steps with a joint beyond the model's limits.
        "torque_limited_steps": int(torque_limited_steps),
        "joint_limit_steps": int(joint_limit_steps),
        # On the ground (null when welded): the foot's largest tilt and
        # horizontal slide, and the largest distance between the plant's
        # centre of pressure and the predicted ZMP of the applied u over the
        # steps in contact.
        **_foot_summary(logs),
        "wall_s": float(wall_s),
        "realtime_factor": float(simulated_s / wall_s) if wall_s > 0 else None,
    }
