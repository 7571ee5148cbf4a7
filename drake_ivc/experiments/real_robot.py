"""Beyond the thesis (issue 23): what invariance control promises on a real
robot. Each robot with a robustness base (robot_registry) and a study in
the preset runs experiments/robustness.py's Monte-Carlo study on the
ground: per uncertainty level (L0–L3: model error, measurement delay,
angle noise) and sole margin, N seeds; the balanced and flat fractions with
their Clopper–Pearson 95 % intervals, the smallest margin with the foot
flat in every seed at L2, and each error alone, so that the one that breaks
the guarantee first is named. The report's section "On a real robot"."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from drake_ivc.experiments import robot_registry
from drake_ivc.experiments.experiment import Experiment
from drake_ivc.experiments.robustness import (
    ERRORS,
    FLAT_TILT_DEG,
    RobustnessStudy,
    robustness_figure,
    robustness_sweep,
    study_of,
)
from drake_ivc.report.claims import Claim, share

SECTION = "On a real robot"
# The level the smallest flat margin is asked at (issue 23: 10 % mass and
# CoM error, 5 ms delay, 0.1° noise).
FLAT_LEVEL = "L2"


@dataclass
class RobotStudy:
    """One robot's study, and the smallest of its margins with the foot
    flat in every seed at FLAT_LEVEL (None: none of them, or the level not
    run)."""

    robot: str
    study: RobustnessStudy
    smallest_flat_margin_m: float | None


@dataclass
class OnARealRobot:
    studies: dict[str, RobotStudy]  # by robot


def smallest_flat_margin(study: RobustnessStudy, level: str = FLAT_LEVEL) -> float | None:
    """The smallest margin whose cell at ``level`` has every seed flat."""
    if level not in study.levels:
        return None
    flat = [m for m in study.margins_m if study.cell(level, m).flat == study.seeds]
    return min(flat) if flat else None


def settings(preset, needed) -> dict:
    """Per robot with a study in ``preset``: its RobustnessPreset as data."""
    robots = {}
    for name in robot_registry.ROBUSTNESS:
        robot = robot_registry.get(name)
        chosen = robot.presets.get(preset.name)
        if chosen is None or chosen.robustness is None:
            continue
        r = chosen.robustness
        robots[name] = {
            "seeds": r.seeds,
            "duration_s": r.duration_s,
            "levels": list(r.levels),
            "margins_m": list(r.margins_m),
        }
    return {"robots": robots}


def compute(*, robots: dict, store, workers=None) -> OnARealRobot:
    studies = {}
    for name, s in robots.items():
        base = robot_registry.get(name).robustness.build({"duration_s": s["duration_s"]})
        data = robustness_sweep(
            base, seeds=s["seeds"], levels=s["levels"], margins_m=s["margins_m"],
            store=Path(store) / name, workers=workers,
        )  # fmt: skip
        study = study_of(data)
        studies[name] = RobotStudy(name, study, smallest_flat_margin(study))
    return OnARealRobot(studies=studies)


def _mm(m: float) -> str:
    return f"{1000 * m:g} mm"


def _cell_line(c) -> str:
    tilt = (
        "n/a"
        if c.max_tilt_median_deg is None
        else f"{c.max_tilt_median_deg:.3f}° / {c.max_tilt_p95_deg:.3f}°"
    )
    cop = "n/a" if c.max_cop_error_m is None else f"{1000 * c.max_cop_error_m:.1f} mm"
    falls = ", ".join(f"{k} {v}" for k, v in sorted(c.fall_reasons.items())) or "none"
    return (
        f"balanced {c.balanced}/{c.seeds} [{c.balanced_interval[0]:.2f}, "
        f"{c.balanced_interval[1]:.2f}], flat {c.flat}/{c.seeds}; max tilt median / p95 "
        f"{tilt}; CoP-to-ZMP error ≤ {cop}; corrective share {share(c.corrective_share)}; "
        f"falls: {falls}"
    )


def _levels_line(study: RobustnessStudy) -> str:
    return "; ".join(
        f"{n}: mass ±{100 * lv.mass_error:g} %, CoM {100 * lv.com_shift_fraction:g} % of the "
        f"sole ({1000 * lv.com_shift_fraction * study.sole_length_m:.1f} mm), delay "
        f"{study.delay_periods[n]} periods, noise {lv.q_noise_deg:g}°"
        for n, lv in study.levels.items()
    )


def _fraction_claim(r: RobotStudy) -> Claim:
    s = r.study
    numbers = {f"{c.level} @ {_mm(c.margin_m)}": _cell_line(c) for c in s.cells}
    numbers["levels"] = _levels_line(s)
    numbers["distinct runs"] = s.distinct_runs
    numbers["sweep wall time (s)"] = s.wall_s
    l0 = [c for c in s.cells if c.level == "L0"]
    return Claim(
        SECTION,
        f"{s.scenario} on the ground, {s.seeds} seeds × {s.duration_s:g} s per level and "
        "margin: the balanced fraction against the uncertainty level, one curve per margin.",
        numbers,
        [f"fig/fig_real_robot_{r.robot}.png"],
        "new",
        "L0 (sample and hold alone) is "
        + (
            "balanced and flat at every margin"
            if all(c.flat == c.seeds for c in l0)
            else "not flat at every margin"
        )  # fmt: skip
        + "; "
        + "; ".join(s.notes),
    )


def _margin_claim(r: RobotStudy) -> Claim:
    s = r.study
    if FLAT_LEVEL not in s.levels:
        numbers = {"level not run in this preset": FLAT_LEVEL}
        how = "the preset does not run L2"
    else:
        numbers = {
            f"{FLAT_LEVEL} @ {_mm(m)}": f"flat {s.cell(FLAT_LEVEL, m).flat}/{s.seeds}"
            for m in s.margins_m
        }
        found = r.smallest_flat_margin_m
        numbers["smallest margin flat in every seed"] = "none" if found is None else _mm(found)
        how = (
            f"none of the margins tried ({', '.join(_mm(m) for m in s.margins_m)}) keeps the "
            f"foot flat in all {s.seeds} seeds at {FLAT_LEVEL}"
            if found is None
            else f"{_mm(found)} is the smallest of the margins tried that keeps it flat in "
            f"all {s.seeds} seeds (which, with {s.seeds} of {s.seeds}, shows a flat rate of at "
            f"least {s.cell(FLAT_LEVEL, found).flat_interval[0]:.2f} at 95 %)"
        )
    return Claim(
        SECTION,
        f"{s.scenario}: the smallest sole margin that keeps the foot flat (tilt < "
        f"{FLAT_TILT_DEG}°, balanced) in every seed at {FLAT_LEVEL} (10 % mass and CoM error, "
        "5 ms delay, 0.1° noise).",
        numbers,
        [f"fig/fig_real_robot_{r.robot}.png"],
        "new",
        how,
    )


def _breaks_first_claim(r: RobotStudy) -> Claim | None:
    s = r.study
    if s.breaks_first is None:
        return None
    b = s.breaks_first
    numbers = {
        f"{c.level} @ {_mm(c.margin_m)}": f"flat {c.flat}/{c.seeds}, balanced "
        f"{c.balanced}/{c.seeds}"
        for c in s.one_at_a_time
    }
    for error in ERRORS:
        numbers[f"{error}: first level with a seed not flat"] = b.first_level[error] or "none"
    unbroken = [e for e in ERRORS if b.first_level[e] is None]
    how = (
        f"alone, {b.error} is the first error to leave a seed not flat (at "
        f"{b.first_level[b.error]})"
        if b.error is not None
        else "no error alone left a seed not flat"
    ) + (f"; {', '.join(unbroken)} alone kept every seed flat up to "
         f"{list(s.levels)[-1]}" if unbroken and b.error is not None else "")  # fmt: skip
    return Claim(
        SECTION,
        f"{s.scenario}: each error alone at each level's size (margin {_mm(b.margin_m)}), and "
        "the one that breaks the guarantee (the foot flat) first.",
        numbers,
        [f"fig/fig_real_robot_{r.robot}.png"],
        "new",
        how,
    )


def claims(g: OnARealRobot, needed) -> list[Claim]:
    out = []
    for r in g.studies.values():
        out += [_fraction_claim(r), _margin_claim(r)]
        first = _breaks_first_claim(r)
        if first is not None:
            out.append(first)
    return out


def figures(g: OnARealRobot, runs, folder) -> None:
    for name, r in g.studies.items():
        robustness_figure(r.study, Path(folder) / f"fig_real_robot_{name}.png")


EXPERIMENT = Experiment(
    name="real_robot",
    scenarios=("seven_dof_dance", "g1_one_leg_dance"),
    settings=settings,
    compute=compute,
    result=OnARealRobot,
    claims=claims,
    figures=figures,
    sweeps=True,
)
