"""``drake-ivc reproduce``: every experiment of thesis chapter 4, with our
figures, numbers and a verdict per claim, as report/index.html.

Each experiment's numbers are stored in report/data/<name>.json once it has
finished (its figures first), so an interrupted report resumes where it
stopped; the sweeps inside store every finished run too.
"""

from __future__ import annotations

import html
import json
import time
from dataclasses import dataclass
from pathlib import Path

from drake_ivc.io import write_json, write_text


@dataclass
class Claim:
    section: str
    claim: str  # the thesis's claim, one line
    numbers: dict  # ours
    figures: list  # paths relative to the report folder
    verdict: str  # "reproduced" | "differs" | "new" (beyond the thesis)
    how: str = ""  # how it differs, or what supports it


def _cached(folder: Path, name: str, compute, *, log):
    path = folder / "data" / f"{name}.json"
    if path.is_file():
        log(f"[{name}] done earlier, reusing {path}")
        return json.loads(path.read_text())
    log(f"[{name}] running ...")
    start = time.perf_counter()
    data = compute()
    data["_wall_s"] = time.perf_counter() - start
    write_json(path, data)
    log(f"[{name}] finished in {data['_wall_s']:.1f} s")
    return data


def _two_dof_options(folder: Path, falling_start_deg: float):
    from drake_ivc.report.figures import two_dof_figures

    return two_dof_figures(folder / "fig", falling_start_deg=falling_start_deg)


def _claims_4_1_1(n: dict) -> list[Claim]:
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
    ok1 = opt1["max_zmp_violation_m"] <= 1e-6 and opt1["max_torque_jump_Nm"] > 5 * continuous_jump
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
    nominal_jump = nom["max_torque_jump_Nm"]
    ok23 = all(
        o["max_zmp_violation_m"] <= 1e-6 and o["max_torque_jump_Nm"] <= 1.5 * nominal_jump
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


def _upright_limit(tol=0.01):
    from drake_ivc.experiments.sweeps import bisect_upright_limit, nominal_first_exit

    result = bisect_upright_limit(lo=0.0, hi=30.0, tol=tol)
    result["nominal_sine_first_exit"] = nominal_first_exit()
    return result


def _claims_4_1_2(limit: dict, n: dict) -> list[Claim]:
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
            "bisection to 0.01 deg; a fall is a joint beyond 90 deg or the foot unloaded "
            "(D(u) <= 0, the ground would have to pull)",
        )
    ]


def _basin(folder: Path, grid: int, range_deg: float, workers):
    from drake_ivc.experiments.sweeps import basin_figure, basin_map

    basin = basin_map(
        grid=grid, range_deg=range_deg, store=folder / "runs" / "basin", workers=workers
    )
    basin_figure(basin, folder / "fig" / "fig_4_17_basin.png")
    return basin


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


def _page(claims: list[Claim], meta: dict) -> str:
    rows = []
    for c in claims:
        figures = "".join(
            f'<a href="{html.escape(f)}"><img src="{html.escape(f)}" alt="{html.escape(f)}"></a>'
            if f.endswith(".png")
            else f'<p><a class="replay" href="{html.escape(f)}">3D replay: {html.escape(f)}</a></p>'
            for f in c.figures
        )
        numbers = "".join(
            f"<tr><td>{html.escape(str(k))}</td><td>{html.escape(_fmt(v))}</td></tr>"
            for k, v in c.numbers.items()
        )
        rows.append(
            f'<section class="{c.verdict}"><h2>§{c.section}: {html.escape(c.claim)}</h2>'
            f'<p class="verdict">{c.verdict}</p>'
            + (f"<p>{html.escape(c.how)}</p>" if c.how else "")
            + f"<table>{numbers}</table><div class='figs'>{figures}</div></section>"
        )
    summary = ", ".join(
        f"{sum(c.verdict == v for c in claims)} {v}" for v in ("reproduced", "differs", "new")
    )
    meta_rows = "".join(
        f"<li>{html.escape(k)}: {html.escape(str(v))}</li>" for k, v in meta.items()
    )
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>drake-ivc: reproduction of the thesis's experiments</title>
<style>
body {{ font-family: sans-serif; max-width: 1100px; margin: 2em auto; color: #222; }}
section {{ border-left: 6px solid #999; padding: 0.2em 1em; margin: 1.5em 0; }}
section.reproduced {{ border-color: #2a8a2a; }} section.differs {{ border-color: #c0392b; }}
section.new {{ border-color: #2c6fbb; }} .new .verdict {{ color: #2c6fbb; }}
.verdict {{ font-weight: bold; text-transform: uppercase; }}
.reproduced .verdict {{ color: #2a8a2a; }} .differs .verdict {{ color: #c0392b; }}
table {{ border-collapse: collapse; font-size: 0.9em; }}
td {{ border: 1px solid #ddd; padding: 2px 8px; }}
.figs img {{ max-width: 520px; margin: 4px; border: 1px solid #eee; }}
h2 {{ font-size: 1.05em; }}
</style></head><body>
<h1>Invariance control for balance: reproduction report</h1>
<p>Each section states one claim of the thesis (chapter 4), our numbers and figures, and a
verdict. Summary: {summary}.</p><ul>{meta_rows}</ul>
{"".join(rows)}
</body></html>
"""


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    if isinstance(value, dict):
        return ", ".join(f"{k}: {_fmt(v)}" for k, v in value.items())
    return str(value)


SEVEN_DOF_SCENARIOS = ("seven_dof_dance", "seven_dof_two_pushes", "seven_dof_strong_push")
THESIS_RULE = "robot.stop_on_foot_unloaded=false"  # fall only by the thesis's rule


def _seven_dof(folder: Path):
    from drake_ivc.report.figures import seven_dof_figures
    from drake_ivc.report.replay import write_replay
    from drake_ivc.scenario import load_scenario
    from drake_ivc.simulation import simulate

    results = {name: simulate(load_scenario(name)) for name in SEVEN_DOF_SCENARIOS}
    numbers = seven_dof_figures(folder / "fig", results=results)
    for name, result in results.items():
        write_replay(result, folder / f"replay_{name}.html")
    extra = {}
    for name in ("seven_dof_two_pushes", "seven_dof_strong_push"):
        nominal = simulate(load_scenario(name, ["controller.mode=nominal"]))
        thesis = simulate(load_scenario(name, [THESIS_RULE]))
        extra[name] = {
            "nominal": nominal.summary,
            "thesis_rule": {**thesis.summary, "foot_unloaded_s": thesis.details["foot_unloaded_s"]},
            "invariance_foot_unloaded_s": results[name].details["foot_unloaded_s"],
            "corrective_episode_starts_s": _episode_starts(results[name].logs),
        }
    numbers["extra"] = extra
    return numbers


def _episode_starts(logs) -> list:
    import numpy as np

    corrective = logs["mode"] != 0
    starts = np.flatnonzero(corrective & ~np.concatenate([[False], corrective[:-1]]))
    return [float(logs["t"][k]) for k in starts]


def _claims_seven_dof(n: dict) -> list[Claim]:
    dance = n["seven_dof_dance"]
    two, strong = n["seven_dof_two_pushes"], n["seven_dof_strong_push"]
    e2, es = n["extra"]["seven_dof_two_pushes"], n["extra"]["seven_dof_strong_push"]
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


def _envelope(folder: Path, directions: int, workers, tol=0.05):
    from drake_ivc.experiments.sweeps import push_envelope, push_envelope_figure

    env = push_envelope(
        directions=directions, tol=tol, store=folder / "runs" / "push", workers=workers
    )
    push_envelope_figure(env, folder / "fig" / "fig_push_envelope.png")
    return env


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
    import statistics

    ratios = [
        a / b
        for a, b in zip(env["invariance_Ns"], env["lip_bound_Ns"], strict=True)
        if a is not None and b
    ]
    return statistics.median(ratios) if ratios else None


def _comparison(folder: Path, grid: int, workers):
    from drake_ivc.experiments.comparison import compare_controllers

    cases = [
        ("two_dof_sine", "two_dof_sine", []),
        ("upright (8, 8)", "two_dof_upright", ["initial_q_deg=[8, 8]"]),
        ("upright (-7, -3)", "two_dof_upright", ["initial_q_deg=[-7, -3]"]),
        ("upright (5, -8), corner", "two_dof_upright", ["initial_q_deg=[5, -8]"]),
        ("seven_dof_two_pushes", "seven_dof_two_pushes", []),
    ]
    result = compare_controllers(
        cases=cases,
        basin_grid=grid,
        basin_range_deg=20.0,
        store=folder / "runs" / "comparison_basin",
        workers=workers,
    )
    _comparison_figure(result, folder / "fig" / "fig_controllers.png")
    return result


def _comparison_figure(result, path):
    import matplotlib.pyplot as plt
    import numpy as np

    from drake_ivc.experiments.comparison import CONTROLLERS
    from drake_ivc.io import save_figure

    labels = list(result["runs"])
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    x = np.arange(len(labels))
    for k, controller in enumerate(CONTROLLERS):
        rows = [result["runs"][label][controller] for label in labels]
        axes[0].bar(
            x + 0.27 * (k - 1),
            [max(r["max_torque_jump_Nm"], 1e-4) for r in rows],
            0.27,
            label=controller,
        )
        axes[1].bar(
            x + 0.27 * (k - 1),
            [max(r["switches_per_s"], 1e-2) for r in rows],
            0.27,
            label=controller,
        )
    for ax, title in zip(axes, ("max torque jump (N·m)", "mode/edge switches per s"), strict=True):
        ax.set_yscale("log")
        ax.set_xticks(x, labels, rotation=20, fontsize=7)
        ax.set_title(title, fontsize=9)
    axes[0].legend(fontsize=7)
    save_figure(fig, path)
    plt.close(fig)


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


# (basin grid, comparison basin grid, push directions, upright tol deg, push tol N·s)
PRESETS = {
    "full": (41, 21, 16, 0.01, 0.05),
    "default": (21, 11, 8, 0.01, 0.05),
    # For the browser test of the page: every experiment, coarsely.
    "quick": (3, 3, 2, 1.0, 0.5),
}


def reproduce(
    *, output, full: bool = False, preset: str | None = None, workers=None, log=print
) -> list[Claim]:
    """Runs (or resumes) every experiment and writes output/index.html."""
    folder = Path(output)
    (folder / "fig").mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    preset = preset or ("full" if full else "default")
    grid, compare_grid, directions, upright_tol, push_tol = PRESETS[preset]

    limit = _cached(
        folder, f"upright_limit_{upright_tol}", lambda: _upright_limit(upright_tol), log=log
    )
    falling = round(limit["smallest_falling_a_deg"] + 0.5, 2)
    options = _cached(folder, "two_dof_figures", lambda: _two_dof_options(folder, falling), log=log)
    basin = _cached(folder, f"basin_{grid}", lambda: _basin(folder, grid, 20.0, workers), log=log)
    seven = _cached(folder, "seven_dof", lambda: _seven_dof(folder), log=log)
    envelope = _cached(
        folder,
        f"push_envelope_{directions}_{push_tol}",
        lambda: _envelope(folder, directions, workers, push_tol),
        log=log,
    )
    comparison = _cached(
        folder,
        f"controllers_{compare_grid}",
        lambda: _comparison(folder, compare_grid, workers),
        log=log,
    )
    claims = (
        _claims_4_1_1(options)
        + _claims_4_1_2(limit, options)
        + _claims_basin(basin)
        + _claims_seven_dof(seven)
        + _claims_envelope(envelope)
        + _claims_comparison(comparison)
    )
    meta = {
        "preset": preset,
        "report wall time this call (s)": f"{time.perf_counter() - start:.1f}",
        "largest recovering upright start a (deg)": limit["largest_recovering_a_deg"],
    }
    write_text(folder / "index.html", _page(claims, meta))
    write_json(folder / "claims.json", [c.__dict__ for c in claims])
    log(f"wrote {folder / 'index.html'}")
    return claims
