"""Beyond the thesis: a real humanoid, Unitree G1 as published (29 DOF, real
inertias, the URDF's torque limits), under the same controllers. Each
function returns its numbers (JSON-able) and, where the report draws
figures, the simulation results. Nothing here draws."""

from __future__ import annotations

import numpy as np

from drake_ivc.batch.runner import pick, run_scenarios
from drake_ivc.experiments import registry, robot_registry
from drake_ivc.experiments.sweeps import push_envelope
from drake_ivc.robots.zmp_model import ZmpModel
from drake_ivc.simulation import simulate

# The published humanoid this section shows.
ROBOT = robot_registry.get("g1")
# The summary keys the report shows per run.
KEYS = (
    "outcome",
    "fall_reason",
    "fall_time_s",
    "zmp_left_sole",
    "first_zmp_exit_s",
    "max_zmp_violation_m",
    "corrective_steps",
    "torque_limited_steps",
    "qp_infeasible_steps",
    "joint_limit_steps",
    "realtime_factor",
)


def _point_mass_error_m(result, every: int = 10) -> float:
    """Largest distance between the point-mass and the wrench ZMP of the
    applied command over a run (every ``every``-th step): how far the
    thesis's formula is off on a robot with real link inertias."""
    plant, robot = result.balance.plant, result.scenario.robot
    models = [
        ZmpModel(plant=plant, stance_foot_body=robot.stance_foot_body, method=m)
        for m in ("point_mass", "wrench")
    ]
    logs = result.logs
    worst = 0.0
    for k in range(0, len(logs["t"]), every):
        x = np.concatenate([logs["q"][k], logs["qdot"][k]])
        point_mass, wrench = (m.calc(x).zmp(logs["u"][k]) for m in models)
        worst = max(worst, float(np.linalg.norm(point_mass - wrench)))
    return worst


def g1_humanoid(*, directions: int, tolerance_Ns: float, store, workers=None) -> tuple:
    """The G1 dance under each controller, what its torque limits change
    after the forward push, and its push envelope against the LIP bound."""
    results = {
        mode: simulate(registry.G1_DANCE.build({"controller.mode": mode}))
        for mode in registry.G1_MODES
    }
    numbers = {"dance": {mode: pick(r.summary, KEYS) for mode, r in results.items()}}
    numbers["dance_point_mass_zmp_error_m"] = _point_mass_error_m(results["invariance"])
    results["push_forward"] = simulate(registry.G1_PUSH_FORWARD.build())
    labels = list(registry.G1_TORQUE_LIMIT_CASES)
    summaries = run_scenarios(
        [registry.G1_TORQUE_LIMIT_CASES[label].build() for label in labels],
        store=store / "torque_limits",
        workers=workers,
        description="G1 torque limits",
    )
    numbers["torque_limits"] = {
        label: pick(s, KEYS) for label, s in zip(labels, summaries, strict=True)
    }
    numbers["envelope"] = push_envelope(
        robot=ROBOT.name, directions=directions, tol=tolerance_Ns, store=store / "envelope",
        workers=workers,
    )  # fmt: skip
    return numbers, results
