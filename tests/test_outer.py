"""The three verdicts of the limit of balance (docs/method.md §13): the
outer certificates against calculations written out here, their
re-verification, "not found" never counted as "out", and the controllers
scored against what the optimizer found alone."""

import math
from pathlib import Path

import numpy as np
import pytest

from drake_ivc.experiments import robot_registry
from drake_ivc.limit import jobs
from drake_ivc.limit.kernel import certified_out, limit_basin, outer_bound
from drake_ivc.limit.verify import Verifier
from drake_ivc.scenario import load_scenario, vary

SDF = Path(__file__).resolve().parents[1] / "sdf" / "two_dof_pendulum.sdf"
G = 9.80665
M, M0, X0 = 5.0, 1.0, 0.069696  # the pendulum's mass, its foot's and where that sits
H_ANKLE, L = 0.025, 0.4
TOE, HEEL = 0.197, -0.05  # the sole's reach along x at y = 0 (table A.1)


def planar_in(q, qd) -> bool:
    """With q1 held (the mass in the x-z plane), is (q2, q̇2) recoverable?
    The braking argument: about the toe (heel) edge point E the mass's
    angular momentum K = m L q̇ (L + h cos q − p sin q) changes at
    K̇ = W (x̄ − p) + D (p − p_zmp), so the ZMP held at the edge brakes most,
    and ½K² + ∫ W (p − x̄) J dq is constant along that braking (J = K/q̇).
    Recoverable (infinite horizon) iff the braking stops the mass before x̄
    reaches the edge, or, beyond it, the mass moves back with enough
    momentum to come over."""
    W = (M + M0) * G

    def xbar(s):
        return (M * L * math.sin(s) + M0 * X0) / (M + M0)

    def J(s, p):
        return M * L * (L + H_ANKLE * math.cos(s) - p * math.sin(s))

    def work(p, a, b):
        s = np.linspace(a, b, 4001)
        return abs(np.trapezoid([W * (xbar(x) - p) * J(x, p) for x in s], s))

    for p, side in ((TOE, 1.0), (HEEL, -1.0)):
        hill = math.asin(((M + M0) * p - M0 * X0) / (M * L))  # x̄ over the edge
        K = J(q, p) * qd
        if side * (q - hill) > 0:  # beyond this edge's balance point
            if side * qd >= 0 or 0.5 * K * K <= work(p, hill, q):
                return False
        elif side * qd > 0 and 0.5 * K * K > work(p, q, hill):
            return False
    return True


def planar_margin(q, qd) -> float:
    """How far (q2, q̇2) is from the planar boundary, as the factor on q̇ it
    takes to cross it: > 1 inside, < 1 outside (scanned)."""
    inside = planar_in(q, qd)
    for f in np.linspace(1.0, 1.5, 51)[1:]:
        for scaled in (qd * f, qd / f):
            if planar_in(q, scaled) != inside:
                return f if inside else 1.0 / f
    return 1.5 if inside else 1 / 1.5


def test_q2_slice_agrees_with_the_braking_calculation(tmp_path):
    """The (q2, q̇2) slice at q1 = q̇1 = 0: the braking answer with q1 held
    is an inner bound (no out inside it); the height that moving q1 could
    add is worth far less than 5 % in q̇ (docs/method.md §13), so no in cell
    lies 5 % outside it; and every cell is decided."""
    result = limit_basin(
        load_scenario("two_dof_upright"), grid=5, slices=("q2_q2dot",), modes=(),
        store=tmp_path, workers=1, progress=False,
    )  # fmt: skip
    entry = result["slices"]["q2_q2dot"]
    q_axis, v_axis = (np.radians(a["values"]) for a in entry["axes"])
    checked = 0
    for i, q in enumerate(q_axis):
        for j, qd in enumerate(v_axis):
            verdict = entry["verdict"][i][j]
            if planar_in(q, qd):
                assert verdict != "out", (q, qd)
            elif planar_margin(q, qd) < 1 / 1.05:
                assert verdict != "in", (q, qd)
                checked += 1
    assert checked >= 5
    assert entry["unknown"] == 0
    assert entry["in"] > 0 and entry["out"] > 0
    # The certificates re-verify (kernel.limit_basin only keeps those).
    assert entry["outer_rejected"] == []


@pytest.fixture(scope="module")
def lip_scenario(tmp_path_factory):
    """The LIP test model (tests/test_limit.py's): the 2-DOF pendulum with a
    massless foot on a 2 cm square sole, pushed at the mass at 0.05 s."""
    folder = tmp_path_factory.mktemp("lip")
    text = SDF.read_text().replace("<mass>1.0</mass>", "<mass>0.0</mass>", 1)
    (folder / "lip.sdf").write_text(text)
    variant, _ = robot_registry.having("limit_push")["two_dof"]
    half = 0.01
    return variant.build(
        {
            "name": "lip",
            "robot.model_file": str(folder / "lip.sdf"),
            "robot.sole_polygon": [[-half, -half], [half, -half], [half, half], [-half, half]],
            "limit.horizon_s": 4.0,
        }
    )


def test_an_out_certificate_checked_by_hand(lip_scenario):
    """4 × m ω d sideways: the mass (at z = 0.425 m over the ankle, the sole
    1 cm wide on each side, the foot massless) gets ẏ = ι/m. About the
    certificate's line (n, d) its momentum is K0 = m z (n·ċ); the most the
    sole can brake it before the mass is over the line is the work of the
    moment W h(c̄) with the mass as far from the line as the sphere lets
    it, ρ ≤ ρ_max = |pivot − line| + L: U ≤ g m² ρ_max³ (1 − cos φ0). Far
    beyond the LIP bound, ½K0² exceeds it several times."""
    omega = math.sqrt(G / (H_ANKLE + L))
    half = 0.01
    lip = M * omega * half
    impulse = 4 * lip
    x, fell = jobs.post_push_state(lip_scenario, push=0, angle_deg=90.0, impulse_Ns=impulse)
    assert not fell
    q, v = x[:2], x[2:]
    (bound, verifier), why = outer_bound(lip_scenario)
    assert not why
    certificate, rejected = certified_out(bound, verifier, q, v)
    assert certificate is not None and not rejected
    assert certificate["kind"] == "energy"
    n, d = np.array(certificate["n"]), certificate["d_m"]
    # The line holds the sole on its side.
    corners = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    assert np.all(corners @ n <= d + 1e-12)
    # The mass's state after the push, by hand.
    c = np.array([0.0, 0.0, H_ANKLE + L])
    cdot = np.array([0.0, impulse / M, 0.0])
    alpha = n @ c[:2] - d
    K0 = M * (c[2] * (n @ cdot[:2]) - alpha * cdot[2])
    phi0 = math.atan2(alpha, c[2])
    assert certificate["K0"] == pytest.approx(K0, rel=1e-6)
    assert certificate["phi0_rad"] == pytest.approx(phi0, abs=1e-9)
    # The braking work, bounded by hand: several times short of ½K0². The
    # certificate's own bound (cells of 0.05°, each at its most braking
    # end) is the same integral within its cells' width.
    rho_max = math.hypot(n @ np.zeros(2) - d, H_ANKLE) + L
    U_hand = G * M**2 * rho_max**3 * (1 - math.cos(phi0))
    assert 0.5 * K0**2 > 4 * U_hand
    assert certificate["bound"] == pytest.approx(U_hand, rel=0.05)
    assert certificate["margin"] == pytest.approx(
        (0.5 * K0**2 - 0.5 * certificate["K_tol"] ** 2 - certificate["bound"]) / (0.5 * K0**2)
    )
    # Separate code re-verifies it, and rejects it tampered with.
    assert verifier.verify(certificate, bound.records) == (True, "")
    assert not verifier.verify({**certificate, "K0": 0.5 * K0}, bound.records)[0]
    slow = {**certificate, "v": [0.2 * a for a in certificate["v"]]}
    slow["K0"] = 0.2 * K0
    ok, reason = verifier.verify(slow, bound.records)
    assert not ok and "energy" in reason
    # The optimizer finds nothing there either.
    answer = jobs.recover(lip_scenario, x, warm=False)
    assert answer["verdict"] == "unknown"


def test_an_iteration_limit_stop_is_unknown_never_out(tmp_path, monkeypatch):
    """With one SNOPT iteration the optimizer stops on its limit: the
    recoverable starts are unknown, not out; out only where certified (no
    controller's run to warm-start from here)."""
    from drake_ivc.limit import kernel

    monkeypatch.setattr(kernel.modes_registry, "warm_start_modes", lambda: ())
    scenario = vary(load_scenario("two_dof_upright"), {"limit.solver_iterations": 1})
    answer = jobs.recover(scenario, np.radians([0.0, 10.0, 0.0, 60.0]), warm=False)
    assert answer["verdict"] == "unknown"
    assert "Iteration" in answer["status"] or "info 3" in answer["status"]
    result = limit_basin(
        scenario, grid=3, slices=("q2_q2dot",), modes=(), store=tmp_path, workers=1,
        progress=False,
    )  # fmt: skip
    entry = result["slices"]["q2_q2dot"]
    (bound, verifier), _ = outer_bound(scenario)
    q_axis, v_axis = (np.radians(a["values"]) for a in entry["axes"])
    for i, q in enumerate(q_axis):
        for j, qd in enumerate(v_axis):
            start = (np.array([0.0, q]), np.array([0.0, qd]))
            expected_out = certified_out(bound, verifier, *start)[0] is not None
            assert (entry["verdict"][i][j] == "out") == expected_out
            if planar_in(q, qd):
                assert entry["verdict"][i][j] != "out"
    assert entry["unknown"] > 0
    assert any("Iteration" in (r or "") for row in entry["unknown_reason"] for r in row)


def test_fraction_of_kernel_has_the_optimizer_only_denominator(tmp_path):
    """The optimizer with one iteration finds only the rest state itself;
    Algorithm 2 recovers the small starts around it. Those count in
    beyond_optimizer, not in the fraction's denominator."""
    scenario = vary(load_scenario("two_dof_upright"), {"limit.solver_iterations": 1})
    result = limit_basin(
        scenario, grid=3, slices=("q2_q2dot",), range_deg=2.0, range_deg_s=6.0,
        modes=("invariance",), store=tmp_path, workers=1, progress=False,
    )  # fmt: skip
    entry = result["slices"]["q2_q2dot"]
    in_opt = np.array(entry["in_optimizer"])
    recovered = np.array(entry["recovered"]["invariance"])
    assert in_opt.sum() >= 1 and recovered.all()
    missed = int((recovered & ~in_opt).sum())
    assert missed > 0
    assert result["beyond_optimizer"]["q2_q2dot"]["invariance"] == missed
    # The share of what the optimizer found alone: all of it, not diluted
    # by the cells only the controller recovers.
    assert result["fraction_of_kernel"]["q2_q2dot"]["invariance"] == 1.0
    certified = result["beyond_optimizer_certified"]["q2_q2dot"]["invariance"]
    assert 0 <= certified <= missed
    finder = np.array(entry["finder"], dtype=object)
    assert set(finder[recovered & ~in_opt]) <= {"optimizer+invariance", "invariance", None}


def test_the_seven_dof_gets_the_momentum_budget_not_the_sphere():
    from drake_ivc.limit.kernel import outer_kind

    scenario = load_scenario("seven_dof_two_pushes")
    outer, why = outer_bound(scenario)
    assert outer is not None and not why
    assert outer_kind(outer) == "momentum"
    assert outer_kind(outer_bound(load_scenario("two_dof_upright"))[0]) == "braking"


def test_the_verifier_rejects_a_line_that_cuts_the_sole():
    scenario = load_scenario("two_dof_upright")
    (bound, _), _ = outer_bound(scenario)
    lines = bound.lines.copy()
    lines[0, 2] -= 0.01  # the toe's line 1 cm inside the toe
    with pytest.raises(ValueError, match="sole"):
        Verifier(scenario, lines)
