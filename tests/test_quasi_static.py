"""The quasi-static CoM-shift property (issue 23's Tests, docs/method.md
§14): the 2-DOF pendulum welded, the reference held still at the lean whose
CoM lies on the margin line of one edge (distance m inside it), every link's
CoM moved by d along that edge's outward normal.

- Held there (the nominal controller, which holds any posture), the robot
  comes to rest with the true ZMP on the true CoM's projection, d further
  out: inside the sole for d < m, outside for d > m (an independent CoM
  sum over the links).
- Under the QP with margin m the controller's ZMP is that of the torque it
  applies, which at rest already carries the torque the shift asks for: it
  keeps that belief on the margin line, the truth with it, and so refuses
  the posture instead: the pendulum falls at d < m too.
"""

import numpy as np
import pytest

from drake_ivc.diagram import build_diagram
from drake_ivc.scenario import load_scenario, vary
from drake_ivc.simulation import simulate

MARGIN_M = 0.01
EDGE = 12  # the thesis sole's edge the lean about x drives the CoM at
SETTINGS = [
    f"controller.margin_m={MARGIN_M}",
    # Stiff: the posture sags by K_P⁻¹ M⁻¹ Δg, 0.02° here (0.1 mm at the CoM).
    "controller.bandwidth_rad_s=50",
    "duration_s=1.5",
    "uncertainty.estimated_state=true",
]


def _base(mode: str):
    return load_scenario("two_dof_upright", [f"controller.mode={mode}", *SETTINGS])


def _true_com(plant, q, shifts_B: dict) -> np.ndarray:
    """The CoM of the links at q with each link's CoM moved by its shift
    (link frame): Σ m_B (p_WBcm + R_WB s_B) / Σ m_B, from the nominal plant."""
    from pydrake.multibody.tree import BodyIndex

    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    total, moment = 0.0, np.zeros(3)
    for i in range(1, plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        mass = body.default_mass()
        if not mass > 0:
            continue
        X_WB = body.EvalPoseInWorld(context)
        p = X_WB @ (body.default_com() + np.asarray(shifts_B.get(body.name(), np.zeros(3))))
        total, moment = total + mass, moment + mass * p
    return moment / total


@pytest.fixture(scope="module")
def posture():
    """(lean in deg, edge normal n, offset, the shift's direction per link
    in its frame): the lean (about x) whose CoM is on the margin line."""
    balance = build_diagram(_base("nominal"))
    plant, sole = balance.plant, balance.sole
    n, offset = sole.normals[EDGE], sole.offsets[EDGE]

    def h(lean_deg):
        return n @ _true_com(plant, np.radians([lean_deg, 0.0]), {})[:2] - offset

    lo, hi = 0.0, -10.0  # h(0) < −m < h(−10)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if h(mid) < -MARGIN_M else (lo, mid)
    lean = lo
    assert h(lean) == pytest.approx(-MARGIN_M, abs=1e-12)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, np.radians([lean, 0.0]))
    n_W = np.array([n[0], n[1], 0.0])
    directions = {
        name: plant.GetBodyByName(name).EvalPoseInWorld(context).rotation().matrix().T @ n_W
        for name in ("foot", "pendulum")
    }
    return lean, n, offset, directions, plant


def _run(mode, posture, d):
    lean, n, offset, directions, _ = posture
    shifts = {name: [float(x) for x in d * u] for name, u in directions.items()}
    scenario = vary(
        _base(mode),
        {"initial_q_deg": [lean, 0.0], "reference.offset_deg": [lean, 0.0],
         "uncertainty.com_shift_m": shifts},
    )  # fmt: skip
    return simulate(scenario), shifts


@pytest.mark.parametrize("fraction", [0.5, 1.5])
def test_a_held_posture_moves_the_true_zmp_by_the_shift(posture, fraction):
    lean, n, offset, _, plant = posture
    d = fraction * MARGIN_M
    run, shifts = _run("nominal", posture, d)
    logs, summary = run.logs, run.summary
    # At rest again: the quasi-static regime.
    assert np.max(np.abs(logs["qdot"][-1])) < 1e-9
    # The plant's own CoP at the weld is the true CoM's projection (the
    # links' CoMs summed independently, each moved as the block says) ...
    c = _true_com(plant, logs["q"][-1], {k: np.asarray(v) for k, v in shifts.items()})
    assert logs["zmp_true"][-1] == pytest.approx(c[:2], abs=1e-9)
    # ... which is d beyond the margin line, less the posture's sag.
    h_true = n @ logs["zmp_true"][-1] - offset
    assert h_true == pytest.approx(-MARGIN_M + d, abs=2e-4)
    # Inside the sole for d < m, the breach for d > m (judged on the truth).
    if d < MARGIN_M:
        assert summary["outcome"] == "balanced" and not summary["zmp_left_sole"]
    else:
        assert summary["outcome"] == "would_tip" and summary["zmp_left_sole"]
        assert summary["max_zmp_violation_m"] == pytest.approx(d - MARGIN_M, abs=3e-3)


def test_the_qp_sees_the_shift_in_its_own_torque_and_cannot_hold_the_posture(posture):
    """At d = m/2 the posture is balanceable (the true CoM inside the sole),
    but the torque holding it puts the QP's ZMP beyond its margin line."""
    lean, n, offset, _, plant = posture
    d = 0.5 * MARGIN_M
    held, _ = _run("nominal", posture, d)
    run, _ = _run("qp", posture, d)
    assert held.summary["outcome"] == "balanced"
    assert run.summary["outcome"] == "fell" and run.summary["corrective_steps"] > 0
    logs = run.logs
    early = logs["t"] < 0.2  # before the fall gathers speed
    h_belief = logs["zmp_applied"][early] @ n - offset
    h_true = logs["zmp_true"][early] @ n - offset
    # The QP holds its ZMP on the margin line ...
    corrective = logs["mode"][early] != 0
    assert corrective.mean() > 0.9
    assert np.allclose(h_belief[corrective], -MARGIN_M, atol=1e-9)
    # ... and the truth stays within a millimetre of it, well inside the
    # sole: the shift shows as a posture refused, not as a ZMP off the sole.
    assert np.all(np.abs(h_true - h_belief) < 1e-3) and np.all(h_true < -0.5 * MARGIN_M)


def test_an_inward_shift_rests_with_the_belief_beside_the_truth(posture):
    """Shifted inward, the QP never acts; at rest the truth is the true
    CoM's projection and the belief, the ZMP of the u holding it, within a
    millimetre of it (the same ankle moment, the same weight)."""
    lean, n, offset, _, plant = posture
    d = -0.5 * MARGIN_M
    run, shifts = _run("qp", posture, d)
    logs = run.logs
    assert run.summary["outcome"] == "balanced" and run.summary["corrective_steps"] == 0
    c = _true_com(plant, logs["q"][-1], {k: np.asarray(v) for k, v in shifts.items()})
    assert logs["zmp_true"][-1] == pytest.approx(c[:2], abs=1e-9)
    assert n @ c[:2] - offset == pytest.approx(-MARGIN_M + d, abs=2e-4)
    gap = np.linalg.norm(logs["zmp_true"][-1] - logs["zmp_applied"][-1])
    assert 0 < gap < 1e-3
