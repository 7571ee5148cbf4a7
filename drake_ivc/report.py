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
    verdict: str  # "reproduced" | "differs"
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
    from drake_ivc.figures import two_dof_figures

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


def _upright_limit():
    from drake_ivc.sweeps import bisect_upright_limit, nominal_first_exit

    result = bisect_upright_limit(lo=0.0, hi=30.0, tol=0.01)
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
    from drake_ivc.sweeps import basin_figure, basin_map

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
        f"{sum(c.verdict == v for c in claims)} {v}" for v in ("reproduced", "differs")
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


def reproduce(*, output, full: bool = False, workers=None, log=print) -> list[Claim]:
    """Runs (or resumes) every experiment and writes output/index.html."""
    folder = Path(output)
    (folder / "fig").mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    grid, range_deg = (41, 20.0) if full else (21, 20.0)

    limit = _cached(folder, "upright_limit", _upright_limit, log=log)
    falling = round(limit["smallest_falling_a_deg"] + 0.5, 2)
    options = _cached(folder, "two_dof_figures", lambda: _two_dof_options(folder, falling), log=log)
    basin = _cached(
        folder, f"basin_{grid}", lambda: _basin(folder, grid, range_deg, workers), log=log
    )
    claims = _claims_4_1_1(options) + _claims_4_1_2(limit, options) + _claims_basin(basin)
    meta = {
        "mode": "full" if full else "default (make demo)",
        "report wall time this call (s)": f"{time.perf_counter() - start:.1f}",
    }
    write_text(folder / "index.html", _page(claims, meta))
    write_json(folder / "claims.json", [c.__dict__ for c in claims])
    log(f"wrote {folder / 'index.html'}")
    return claims
