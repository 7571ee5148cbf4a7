"""The report's claims: for each claim of the thesis (and each finding
beyond it), which experiments' numbers it reads, the numbers it shows, and
the rule that gives its verdict."""

from __future__ import annotations

import statistics
from dataclasses import dataclass

from drake_ivc.simulation import ZMP_EXIT_TOLERANCE_M


@dataclass
class Claim:
    section: str
    claim: str  # the thesis's claim, one line
    numbers: dict  # ours
    figures: list  # paths relative to the report folder
    verdict: str  # "reproduced" | "differs" | "new" (beyond the thesis)
    how: str = ""  # how it differs, or what supports it


def _claims_4_1_1_options(n: dict) -> list[Claim]:
    fig = "fig/"
    nom, opt1 = n["sine_nominal"], n["sine_least_norm"]
    opt2, opt3 = n["sine_least_deviation"], n["sine_weighted"]
    claims = [
        Claim(
            "4.1.1",
            "Nominal control alone: the ZMP leaves the sole within the first second.",
            {
                "first_zmp_exit_s": nom["first_zmp_exit_s"],
                "max_zmp_violation_m": nom["max_zmp_violation_m"],
            },
            [fig + "fig_4_1_zmp_paths.png", fig + "fig_4_1_zmp_time.png"],
            "reproduced" if nom["zmp_left_sole"] and nom["first_zmp_exit_s"] < 1.0 else "differs",
        )
    ]
    continuous_jump = max(opt2["max_torque_jump_Nm"], opt3["max_torque_jump_Nm"])
    ok1 = (
        opt1["max_zmp_violation_m"] <= ZMP_EXIT_TOLERANCE_M
        and opt1["max_torque_jump_Nm"] > 5 * continuous_jump
    )
    claims.append(
        Claim(
            "4.1.1",
            "Option 1 (least norm) holds the ZMP on the boundary, but the ZMP and the torques "
            "jump.",
            {
                "max_zmp_violation_m": opt1["max_zmp_violation_m"],
                "max_torque_jump_Nm": opt1["max_torque_jump_Nm"],
                "max_zmp_step_m": opt1["max_zmp_step_m"],
                "continuous_options_max_torque_jump_Nm": continuous_jump,
            },
            [fig + "fig_4_1_torques_options.png"],
            "reproduced" if ok1 else "differs",
            "torque jump compared with options 2/3, whose largest step change is the 1 ms "
            "sampling of a continuous torque",
        )
    )
    return claims


def _claims_4_1_1_continuous(n: dict) -> list[Claim]:
    fig = "fig/"
    nom, opt2, opt3 = n["sine_nominal"], n["sine_least_deviation"], n["sine_weighted"]
    claims = []
    nominal_jump = nom["max_torque_jump_Nm"]
    ok23 = all(
        o["max_zmp_violation_m"] <= ZMP_EXIT_TOLERANCE_M
        and o["max_torque_jump_Nm"] <= 1.5 * nominal_jump
        for o in (opt2, opt3)
    )
    claims.append(
        Claim(
            "4.1.1",
            "Options 2 and 3 keep the ZMP on the sole with a continuous ZMP path and torques.",
            {
                "least_deviation_max_torque_jump_Nm": opt2["max_torque_jump_Nm"],
                "weighted_max_torque_jump_Nm": opt3["max_torque_jump_Nm"],
                "nominal_max_torque_jump_Nm": nominal_jump,
                "least_deviation_max_zmp_step_m": opt2["max_zmp_step_m"],
                "weighted_max_zmp_step_m": opt3["max_zmp_step_m"],
            },
            [fig + "fig_4_1_torques_options.png", fig + "fig_4_1_zmp_paths.png"],
            "reproduced" if ok23 else "differs",
            "a torque step no larger than 1.5x the nominal run's 1 ms sampling step counts "
            "as continuous",
        )
    )
    w11 = n["weights_W=diag(1,1)"]["max_abs_u_minus_u_nom"]
    w110 = n["weights_W=diag(1,10)"]["max_abs_u_minus_u_nom"]
    ratio_equal, ratio_raised = w11[1] / w11[0], w110[1] / w110[0]
    claims.append(
        Claim(
            "4.1.1",
            "Option 3: raising w22 against w11 shifts the corrective effort from joint 1 to "
            "joint 2 (equal weights = option 2).",
            {
                "W=diag(1,1) max|u-u_nom| per joint": w11,
                "W=diag(1,10) max|u-u_nom| per joint": w110,
                "joint2/joint1 ratio, equal weights": ratio_equal,
                "joint2/joint1 ratio, w22=10": ratio_raised,
                "weighted equals least_deviation (torque jump)": opt3["max_torque_jump_Nm"]
                == opt2["max_torque_jump_Nm"],
            },
            [fig + "fig_4_1_torques_weights.png"],
            "reproduced" if ratio_raised > 10 * ratio_equal else "differs",
        )
    )
    return claims


def _claims_4_1_2(limit: dict) -> list[Claim]:
    rec, fall = limit["recovering"], limit["falling"]
    ok = (
        rec["corrective_steps"] > 0
        and rec["outcome"] == "balanced"
        and fall["outcome"] == "fell"
        and not fall["zmp_left_sole"]
    )
    return [
        Claim(
            "4.1.2",
            "Upright from rest at (a, a), W = I: a small a recovers with the corrective "
            "controller used; a slightly larger a falls although the ZMP never leaves the sole.",
            {
                "largest_recovering_a_deg": limit["largest_recovering_a_deg"],
                "smallest_falling_a_deg": limit["smallest_falling_a_deg"],
                "recovering_corrective_steps": rec["corrective_steps"],
                "falling_fall_reason": fall["fall_reason"],
                "falling_fall_time_s": fall["fall_time_s"],
                "falling_max_zmp_violation_m": fall["max_zmp_violation_m"],
            },
            ["fig/fig_4_1_upright_joints.png", "fig/fig_4_1_upright_falling_zmp.png"],
            "reproduced" if ok else "differs",
            f"bisection to {limit['tolerance_deg']:g} deg; a fall is a joint beyond 90 deg or "
            "the foot unloaded "
            "(D(u) <= 0, the ground would have to pull)",
        )
    ]


def _claims_basin(basin: dict) -> list[Claim]:
    classes = basin["class"]
    g = len(classes)
    q1_mismatch = sum(classes[i][j] != classes[g - 1 - i][j] for i in range(g) for j in range(g))
    q2_mismatch = sum(classes[i][j] != classes[i][g - 1 - j] for i in range(g) for j in range(g))
    ok = q1_mismatch == 0 and q2_mismatch > 0 and basin["counts"]["corrected_ok"] > 0
    return [
        Claim(
            "4.1.2",
            "Basin map (fig. 4.17): blue/green/red starts; symmetric under q1 -> -q1, "
            "asymmetric under q2 -> -q2; invariance control enlarges the balanced region.",
            {
                "grid": f"{g}x{g}, q in [{basin['q1_deg'][0]}, {basin['q1_deg'][-1]}] deg",
                "counts": basin["counts"],
                "cells differing from their q1 mirror": q1_mismatch,
                "cells differing from their q2 mirror": q2_mismatch,
                "sweep wall time (s)": basin["wall_s"],
            },
            ["fig/fig_4_17_basin.png"],
            "reproduced" if ok else "differs",
        )
    ]


def _claims_seven_dof_dance_and_pushes(n: dict) -> list[Claim]:
    dance, two = n["seven_dof_dance"], n["seven_dof_two_pushes"]
    e2 = n["extra"]["seven_dof_two_pushes"]
    margin = n["dance_min_margin_m"]
    claims = [
        Claim(
            "4.2",
            "Dance on one foot: the nominal ZMP stays inside the sole, along an arc.",
            {"smallest margin (mm)": 1000 * margin, "corrective_steps": dance["corrective_steps"]},
            ["fig/fig_4_19_dance_zmp.png", "replay_seven_dof_dance.html"],
            "reproduced" if margin > 0 else "differs",
            "the reconstructed model was chosen for this (sdf/README.md): not independent",
        )
    ]
    survived = (
        two["outcome"] == "balanced"
        and len(e2["corrective_episode_starts_s"]) >= 2
        and two["final_tracking_error_deg"] < 1.0
    )
    claims.append(
        Claim(
            "4.2",
            "Two pushes (2.6 N·s along x at 1 s, 2.3 N·s along y at 3 s) under invariance "
            "control: the ZMP reaches the boundary twice, is held there, and the tracking "
            "errors die out.",
            {
                "outcome": two["outcome"],
                "fall_reason": two["fall_reason"],
                "fall_time_s": two["fall_time_s"],
                "corrective episodes start at (s)": e2["corrective_episode_starts_s"],
                "final_tracking_error_deg": two["final_tracking_error_deg"],
                "max_zmp_violation_m": two["max_zmp_violation_m"],
                "thesis fall rule only: outcome": e2["thesis_rule"]["outcome"],
                "thesis fall rule only: fall_reason": e2["thesis_rule"]["fall_reason"],
                "thesis fall rule only: fall_time_s": e2["thesis_rule"]["fall_time_s"],
                "foot would unload at (s)": e2["thesis_rule"]["foot_unloaded_s"],
            },
            [
                "fig/fig_4_2x_two_pushes_zmp.png",
                "fig/fig_4_2x_two_pushes_errors.png",
                "replay_seven_dof_two_pushes.html",
            ],
            "reproduced" if survived else "differs",
            "outcomes were a secondary criterion of the model choice (sdf/README.md)",
        )
    )
    return claims


def _claims_seven_dof_nominal_and_collapse(n: dict) -> list[Claim]:
    strong = n["seven_dof_strong_push"]
    e2, es = n["extra"]["seven_dof_two_pushes"], n["extra"]["seven_dof_strong_push"]
    claims = []
    claims.append(
        Claim(
            "4.2",
            "Under the same pushes the nominal controller alone lets the ZMP leave the sole.",
            {
                "nominal zmp_left_sole": e2["nominal"]["zmp_left_sole"],
                "nominal first_zmp_exit_s": e2["nominal"]["first_zmp_exit_s"],
                "nominal max_zmp_violation_m": e2["nominal"]["max_zmp_violation_m"],
            },
            [],
            "reproduced" if e2["nominal"]["zmp_left_sole"] else "differs",
        )
    )
    thesis_strong = es["thesis_rule"]
    collapse = (
        strong["outcome"] == "fell"
        and not strong["zmp_left_sole"]
        and thesis_strong["fall_reason"] == "link_below_ground"
    )
    claims.append(
        Claim(
            "4.2",
            "One 3.0 N·s push along x at 1 s: the robot collapses (a link reaches the ground, "
            "about 1.7 s after the push) although the ZMP never leaves the sole.",
            {
                "outcome": strong["outcome"],
                "fall_reason": strong["fall_reason"],
                "fall_time_s": strong["fall_time_s"],
                "zmp_left_sole": strong["zmp_left_sole"],
                "thesis fall rule only: fall_reason": thesis_strong["fall_reason"],
                "thesis fall rule only: fall_time_s": thesis_strong["fall_time_s"],
                "foot would unload at (s)": thesis_strong["foot_unloaded_s"],
            },
            [
                "fig/fig_4_2x_collapse_3d.png",
                "fig/fig_4_2x_strong_push_zmp.png",
                "fig/fig_4_2x_strong_push_errors.png",
                "replay_seven_dof_strong_push.html",
            ],
            "reproduced" if collapse else "differs",
        )
    )
    return claims


def _claims_envelope(env: dict) -> list[Claim]:
    theta = env["theta_deg"]

    def along(key, angle):
        return env[key][theta.index(angle)] if angle in theta else None

    jx = along("invariance_Ns", 0.0)
    consistent = jx is not None and 2.6 <= jx < 3.0
    return [
        Claim(
            "4.2",
            "Implied by the thesis: the largest x-push survived with invariance control lies "
            "in [2.6, 3.0) N·s (2.6 survived, 3.0 collapses).",
            {
                "x: survived, invariance (N·s)": jx,
                "x: ZMP inside, nominal (N·s)": along("nominal_zmp_inside_Ns", 0.0),
                "y: survived, invariance (N·s)": along("invariance_Ns", 90.0),
                "y: ZMP inside, nominal (N·s)": along("nominal_zmp_inside_Ns", 90.0),
                "-x: survived, invariance (N·s)": along("invariance_Ns", 180.0),
                "bisection tolerance (N·s)": env["tolerance_Ns"],
            },
            ["fig/fig_push_envelope.png"],
            "reproduced" if consistent else "differs",
            "push at the torso point at t = 1 s, 10 ms pulse; bisection over [0, "
            f"{env['upper_limit_Ns']}] N·s per direction",
        ),
        Claim(
            "beyond",
            "Push envelope: impulse survived per direction against the linear-inverted-"
            "pendulum ankle bound m·ω·d(θ).",
            {
                "directions": len(theta),
                "invariance / LIP bound, median": _median_ratio(env),
                "sweep wall time (s)": env["wall_s"],
            },
            ["fig/fig_push_envelope.png"],
            "new",
        ),
    ]


def _median_ratio(env) -> float | None:
    ratios = [
        a / b
        for a, b in zip(env["invariance_Ns"], env["lip_bound_Ns"], strict=True)
        if a is not None and b
    ]
    return statistics.median(ratios) if ratios else None


def _claims_comparison(c: dict) -> list[Claim]:
    numbers = {}
    for label, rows in c["runs"].items():
        for controller, r in rows.items():
            numbers[f"{label} / {controller}"] = (
                f"{r['outcome']}, violation {r['max_zmp_violation_m']:.2g} m, "
                f"jump {r['max_torque_jump_Nm']:.3g} N·m, {r['switches_per_s']:.3g} switches/s, "
                f"corrective {r['corrective_time_s']:.3g} s"
            )
    for controller, counts in c["basin_counts"].items():
        numbers[f"2-DOF basin {c['basin_grid']}x{c['basin_grid']} / {controller}"] = counts
    return [
        Claim(
            "beyond",
            "Algorithm 1, Algorithm 2 and the QP filter over all edges: where the QP helps "
            "(corners: no chattering, smooth torques) and where it cannot (the ZMP inside is "
            "not sufficient to stay upright).",
            numbers,
            ["fig/fig_controllers.png"],
            "new",
        )
    ]


def _mm(metres) -> float | None:
    return None if metres is None else 1000.0 * metres


def _claims_g1(g: dict) -> list[Claim]:
    section = "A real humanoid"
    dance, limits, env = g["dance"], g["torque_limits"], g["envelope"]
    nominal, invariance, qp = dance["nominal"], dance["invariance"], dance["qp"]
    held = all(
        d["outcome"] == "balanced" and not d["zmp_left_sole"] and d["torque_limited_steps"] == 0
        for d in (invariance, qp)
    )
    left = nominal["zmp_left_sole"] and nominal["max_zmp_violation_m"] >= 0.005
    claims = [
        Claim(
            section,
            "Unitree G1 as published (29 DOF, URDF unedited, the file's torque limits): "
            "invariance control and the QP keep the ZMP of the applied torque on the sole "
            "through the one-leg dance; nominal control's leaves it by at least 5 mm.",
            {
                "nominal: ZMP beyond the sole (mm)": _mm(nominal["max_zmp_violation_m"]),
                "nominal: first exit (s)": nominal["first_zmp_exit_s"],
                "invariance: max ZMP violation (mm)": _mm(invariance["max_zmp_violation_m"]),
                "invariance: corrective steps": invariance["corrective_steps"],
                "qp: max ZMP violation (mm)": _mm(qp["max_zmp_violation_m"]),
                "torque-limited steps (invariance, qp)": [
                    invariance["torque_limited_steps"],
                    qp["torque_limited_steps"],
                ],
                "point-mass ZMP off the exact (wrench) one by, max (mm)": _mm(
                    g["dance_point_mass_zmp_error_m"]
                ),
                "realtime factor (invariance)": invariance["realtime_factor"],
            },
            ["fig/fig_g1_dance_zmp.png", "replay_g1_push_forward.html"],
            "new" if held and left else "differs",
            "the method's guarantee carried to a published robot with real inertias (wrench "
            "ZMP); 'differs' would mean it does not hold there. Arms 20° at 1 Hz, waist yaw 20° "
            "at 0.5 Hz, waist roll 2° at 1 Hz about a posture from drake-ivc pose (CoM 1 mm "
            "from the sole's centroid). The replay is the forward push.",
        )
    ]
    qp_within = all(
        r["torque_limited_steps"] <= r["qp_infeasible_steps"]
        for label, r in limits.items()
        if "qp, limits model" in label
    )
    claims.append(
        Claim(
            section,
            "What G1's torque limits change after a forward push: Algorithm 2 cannot see them "
            "and is cut; the QP's rows |M u + n| <= τ_max keep every step within them.",
            {
                label: f"{r['outcome']}"
                + (f" ({r['fall_reason']} at {r['fall_time_s']:.2f} s)" if r["fall_reason"] else "")
                + f", torque-limited {r['torque_limited_steps']}, ZMP violation "
                f"{_mm(r['max_zmp_violation_m']):.3g} mm, joint-limit steps "
                f"{r['joint_limit_steps']}"
                for label, r in limits.items()
            },
            ["fig/fig_g1_torque_limits.png"],
            "new" if qp_within else "differs",
            "g1_push_forward (the dance, pushed forward at the chest at 1 s); the figure is the "
            "6 N·s push under invariance control with the limits. Joint position limits are "
            "counted, not enforced (a continuous plant ignores them).",
        )
    )
    theta = env["theta_deg"]

    def along(key, angle):
        return env[key][theta.index(angle)] if angle in theta else None

    claims.append(
        Claim(
            section,
            "G1's push envelope at the chest, standing still on one foot: impulse survived per "
            "direction against the LIP ankle bound m·ω·d(θ).",
            {
                "directions": len(theta),
                "+x: invariance / nominal ZMP inside / LIP (N·s)": [
                    along(k, 0.0)
                    for k in ("invariance_Ns", "nominal_zmp_inside_Ns", "lip_bound_Ns")
                ],
                "+y: invariance / nominal ZMP inside / LIP (N·s)": [
                    along(k, 90.0)
                    for k in ("invariance_Ns", "nominal_zmp_inside_Ns", "lip_bound_Ns")
                ],
                "invariance / LIP bound, median": _median_ratio(env),
                "bisection tolerance (N·s)": env["tolerance_Ns"],
                "sweep wall time (s)": env["wall_s"],
            },
            ["fig/fig_g1_push_envelope.png"],
            "new",
            "in the dance's mean posture with the dance stopped (under the dance nominal "
            "control's ZMP leaves the sole with no push); push at 0.3 s, 10 ms, runs to 4.3 s; "
            "the bracket per direction is [0, 2 × LIP bound].",
        )
    )
    return claims


def _outcome(r: dict) -> str:
    if r["fall_reason"]:
        return f"fell ({r['fall_reason']} at {r['fall_time_s']:.2f} s)"
    return "balanced"


def _claims_ground(g: dict) -> list[Claim]:
    section = "On real ground"
    table, agreement = g["side_by_side"], g["basin_agreement"]
    numbers, same, changed = {}, 0, []
    for name, modes in table.items():
        for mode, pair in modes.items():
            welded, ground = pair["welded"], pair["ground"]
            numbers[f"{name} / {mode}"] = (
                f"welded: {_outcome(welded)} | ground: {_outcome(ground)}, tilt "
                f"{ground['max_foot_tilt_deg']:.2f}°, CoP error "
                f"{_mm(ground['max_cop_error_m']):.2f} mm"
            )
            if welded["outcome"] == ground["outcome"]:
                same += 1
            else:
                changed.append(f"{name} / {mode}")
    shares = g["dance_shares"]
    numbers["seven_dof_dance 2 s: integrator's share (continuous vs discrete welded), rad"] = (
        shares["integrator_rad"]
    )
    numbers["seven_dof_dance 2 s: contact's share (discrete welded vs ground), rad"] = shares[
        "contact_rad"
    ]
    claims = [
        Claim(
            section,
            "The thesis's scenarios with the stance foot on the ground (SAP, point contacts at "
            "the sole's vertices, friction 1) instead of welded, under each controller.",
            numbers,
            ["fig/fig_ground_tilt_cop.png"],
            "new",
            f"{same} of {same + len(changed)} runs end alike (balanced, or fell, both ways); "
            f"{', '.join(changed) or 'none'} end otherwise: a welded foot supplies any "
            "moment, so where it 'falls' only by a rule (a link on the ground, D(u) ≤ 0) or "
            "survives with the ZMP on the edge, a real foot tips first. Where the ZMP stays "
            "inside the sole, the welded-foot conclusions hold: the plant's CoP follows the "
            "predicted ZMP and the foot stays flat.",
        )
    ]
    margins = g["sine_tilt_by_margin"]
    tilts = [r["max_foot_tilt_deg"] for r in margins.values()]
    claims.append(
        Claim(
            section,
            "Holding the ZMP exactly on the sole's edge is the tipping boundary on real ground: "
            "Algorithm 2's foot rocks, less with a sole margin (controller.margin_m).",
            {
                f"two_dof_sine, margin {label}": f"tilt {r['max_foot_tilt_deg']:.3f}°, CoP "
                f"error {_mm(r['max_cop_error_m']):.2f} mm, {_outcome(r)}"
                for label, r in margins.items()
            },
            ["fig/fig_ground_tilt_cop.png"],
            "new" if all(a > b for a, b in zip(tilts[:-1], tilts[1:], strict=True)) else "differs",
            "'differs' would mean a margin did not reduce the tilt",
        )
    )
    tipping = g["tipping"]
    claims.append(
        Claim(
            section,
            "The method's premise, tested physically: a nominal run whose ZMP leaves the sole "
            "tips the foot.",
            {
                "two_dof_upright from (9°, 9°), nominal": _outcome(tipping),
                "ZMP beyond the sole (mm)": _mm(tipping["max_zmp_violation_m"]),
                "largest tilt (deg)": tipping["max_foot_tilt_deg"],
            },
            ["replay_ground_tipping.html"],
            "new" if tipping["fall_reason"] == "foot_tipped" else "differs",
        )
    )
    claims.append(
        Claim(
            section,
            "The 2-DOF upright basin on the ground against the welded one.",
            {
                "cells classed alike (%)": agreement["agreement_percent"],
                "cells": agreement["cells"],
                "welded counts": g["basin"]["welded"]["counts"],
                "ground counts": g["basin"]["ground"]["counts"],
                "cells that differ": [
                    f"({c['q1_deg']:g}, {c['q2_deg']:g}): {c['welded']} -> {c['ground']}"
                    for c in agreement["differing_cells"]
                ],
            },
            ["fig/fig_ground_basin.png", "fig/fig_4_17_basin.png"],
            "new",
        )
    )
    return claims


# Each claim builder with the experiments (report/data/<name>_<preset>.json) it reads,
# in the report's order.
def _share(value) -> str:
    return "n/a" if value is None else f"{100 * value:.1f} %"


def _claims_limit(n: dict) -> list[Claim]:
    section = "How close to the limit"
    basin = n["basin"]
    claims = []
    numbers = {
        "recoverable": f"at rest within {basin['rest_tolerance_deg']}° and "
        f"{basin['rest_tolerance_deg_s']}°/s of the mean posture within {basin['horizon_s']} s, "
        "every step admissible (ZMP on the sole, D ≥ D_min, joint rule)",
    }
    velocity_ok = True
    for name, entry in basin["slices"].items():
        fractions = basin["fraction_of_kernel"][name]
        numbers[f"{name}: kernel cells (inner approx.)"] = (
            f"{basin['kernel_cells'][name]} of {len(entry['kernel']) ** 2}; the optimizer alone "
            f"finds {entry['trajopt_cells']} ({entry['solves']} solves, {entry['solve_s']:.0f} s)"
        )
        numbers[f"{name}: share of the kernel recovered"] = ", ".join(
            f"{mode} {_share(v)}" for mode, v in fractions.items()
        )
        if name != "q1_q2" and (fractions.get("capture") or 0.0) < 0.99:
            velocity_ok = False
        lost = [
            f"({entry['axes'][0]['values'][i]:g}, {entry['axes'][1]['values'][j]:g})"
            for i, row in enumerate(entry["recovered"].get("invariance", []))
            for j, cell in enumerate(row)
            if cell and not entry["recovered"].get("capture", [[True] * len(row)] * len(row))[i][j]
        ]
        numbers[f"{name}: cells Algorithm 2 recovers and capture does not"] = (
            ", ".join(lost) or "none"
        )
    rest = basin["slices"].get("q1_q2")
    if rest is not None and "static_zmp_inside" in rest:
        numbers["q1_q2: Algorithm 2's set at rest = the static-ZMP set"] = (
            rest["recovered"].get("invariance") == rest["static_zmp_inside"]
        )
    claims.append(
        Claim(
            section,
            "The 2-DOF pendulum's viability kernel on three slices, computed without any "
            "controller (SNOPT trajectory optimization, each found history certified on a 10x "
            "finer grid and replayed through the Drake plant), against nominal control, "
            "Algorithm 2 and the capture mode. Target: capture recovers at least 99 % of the "
            "kernel on the velocity slices.",
            numbers,
            ["fig/fig_limit_slices.png"],
            "new",
            ("target met" if velocity_ok else "target NOT met on a velocity slice")
            + "; the kernel is an inner approximation (a cell where no admissible history was "
            "found is not proven unrecoverable)",
        )
    )
    for model, table in n["pushes"].items():
        rows = {}
        ratios, rest_ratios, beyond_lip = [], [], []
        for r in table["directions"]:
            kernel, capture = r["kernel_Ns"], r.get("capture_Ns")
            to_rest = r.get("capture_to_rest_Ns")
            fly = r["flywheel_bound_Ns"]
            rows[f"{r['angle_deg']:g}°"] = (
                f"LIP {r['lip_bound_Ns']:.2f} | LIP+flywheel "
                f"{'unbounded' if fly is None else f'{fly:.2f}'} | kernel "
                f"{'n/a' if kernel is None else f'{kernel:.2f}'}"
                f"{' (at least: capped)' if r['kernel_capped'] else ''} | survived "
                f"(to rest): Algorithm 2 {_fmt_ns(r.get('invariance_Ns'))} "
                f"({_fmt_ns(r.get('invariance_to_rest_Ns'))}), capture {_fmt_ns(capture)} "
                f"({_fmt_ns(to_rest)})"
            )
            if kernel and capture is not None:
                ratios.append(capture / kernel)
            if kernel and to_rest is not None:
                rest_ratios.append(to_rest / kernel)
            if kernel and kernel > r["lip_bound_Ns"]:
                beyond_lip.append(capture is not None and capture > r["lip_bound_Ns"])
        rows["rest criterion"] = table["rest_criterion"]
        rows["flywheel assumed"] = table["flywheel"] or "none (no hip joint above the ankle)"
        worst = min(ratios) if ratios else None
        rows["capture survived / kernel, worst direction"] = _share(worst)
        rows["capture to rest / kernel, worst direction"] = _share(
            min(rest_ratios) if rest_ratios else None
        )
        met = worst is not None and worst >= 0.9 and all(beyond_lip)
        claims.append(
            Claim(
                section,
                f"{model}: the largest push per direction ({table['scenario']}, at "
                f"{table['push']['time_s']} s on {table['push']['body']}): bounds, kernel, "
                "controllers. Target: capture survives at least 90 % of the kernel's limit, "
                "and beyond the LIP bound where the kernel is.",
                rows,
                [f"fig/fig_limit_push_{model}.png"],
                "new",
                ("target met" if met else "target NOT met")
                + f"; bisection tolerance {table['tolerance_Ns']} N·s",
            )
        )
    t = n["thesis_push"]
    kernel = t["kernel"]
    table = n["pushes"].get(t["model"])
    bound = None
    if table is not None:
        bound = next(
            (
                r["flywheel_bound_Ns"]
                for r in table["directions"]
                if r["angle_deg"] == t["angle_deg"]
            ),
            None,
        )
    if kernel["recoverable"]:
        verdict_text = (
            "the physics allows it: the kernel recovers it (certified), so the reconstructed "
            "robot could survive the thesis's push; falling there is the controller's weakness"
        )
    elif bound is not None and bound < t["impulse_Ns"]:
        verdict_text = "the physics rules it out: the LIP-plus-flywheel bound is below the push"
    else:
        verdict_text = "undecided: no recovery found, and no outer bound rules it out"
    claims.append(
        Claim(
            section,
            f"The 'differs' verdict of §4.2 revisited: can the reconstructed 7-DOF robot recover "
            f"from the thesis's {t['impulse_Ns']} N·s lateral push at all?",
            {
                "kernel (post-push state recoverable)": kernel["recoverable"],
                "kernel: how": kernel.get("reason") or "found and certified",
                **{f"{m}, the scenario as it is": _outcome(r) for m, r in t["controllers"].items()},
            },
            [],
            "new",
            verdict_text,
        )
    )
    return claims


def _fmt_ns(value) -> str:
    return "n/a" if value is None else f"{value:.2f}"


CLAIMS = (
    (_claims_4_1_1_options, ("two_dof_runs",)),
    (_claims_4_1_1_continuous, ("two_dof_runs",)),
    (_claims_4_1_2, ("upright_limit",)),
    (_claims_basin, ("basin",)),
    (_claims_seven_dof_dance_and_pushes, ("seven_dof_runs",)),
    (_claims_seven_dof_nominal_and_collapse, ("seven_dof_runs",)),
    (_claims_envelope, ("envelope",)),
    (_claims_comparison, ("controllers",)),
    (_claims_g1, ("g1",)),
    (_claims_ground, ("ground",)),
    (_claims_limit, ("limit",)),
)


def all_claims(numbers: dict) -> list[Claim]:
    """Every claim whose experiments' numbers are given (by experiment name)."""
    claims = []
    for build, names in CLAIMS:
        if all(name in numbers for name in names):
            claims += build(*(numbers[name] for name in names))
    return claims
