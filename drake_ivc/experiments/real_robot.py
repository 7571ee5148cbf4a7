"""Beyond the thesis (issue 23): what invariance control promises on a real
robot. Each robot with a robustness base (robot_registry) and a study in
the preset runs experiments/robustness.py's Monte-Carlo study on the
ground: per uncertainty level (L0–L3: model error, measurement delay,
angle noise) and sole margin, N seeds; the balanced and flat fractions with
their Clopper–Pearson 95 % intervals, the smallest margin with the foot
flat in every seed at L2, and each error alone, so that the one that breaks
the guarantee first is named; and, for the 7-DOF welded, the gains maps
(experiments/gains.py: the dance's tracking error and corrective share,
the lateral push's threshold to rest, the 2-DOF upright limit, over
kp × kd). The report's section "On a real robot"."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from drake_ivc.experiments import robot_registry
from drake_ivc.experiments.experiment import Experiment, from_data, to_data
from drake_ivc.experiments.gains import GainsMap, ToRestSpec, gains_figure, gains_map
from drake_ivc.experiments.robustness import (
    ERROR_LABELS,
    ERRORS,
    FLAT_TILT_DEG,
    RobustnessCell,
    RobustnessStudy,
    one_error,
    robustness_figure,
    robustness_sweep,
    study_of,
)
from drake_ivc.report.claims import Claim, share
from drake_ivc.scenario import load_scenario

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


@dataclass(frozen=True)
class GainsPreset:
    """The gains maps in one report preset: the grid (1/s², 1/s, every
    joint), the dance's duration (s) and the bisections' tolerances."""

    kp: tuple[float, ...]
    kd: tuple[float, ...]
    duration_s: float
    to_rest_tolerance_Ns: float
    upright_tolerance_deg: float


# The tracking map's dance, and the scenario whose last push (the thesis's
# 2.3 N·s lateral one) is measured to rest; both welded, W the thesis's.
GAINS_DANCE, GAINS_PUSHED = "seven_dof_dance", "seven_dof_two_pushes"
GAINS_PRESETS = {
    "full": GainsPreset((5.0, 25.0, 100.0, 400.0), (2.5, 10.0, 20.0, 40.0), 5.0, 0.1, 0.1),
    "default": GainsPreset((5.0, 25.0, 100.0), (2.5, 10.0, 20.0), 5.0, 0.25, 0.5),
    # One cell: the page's browser test stays quick.
    "quick": GainsPreset((100.0,), (20.0,), 0.2, 4.0, 8.0),
}


@dataclass
class OnARealRobot:
    studies: dict[str, RobotStudy]  # by robot
    gains: GainsMap | None = None  # the 7-DOF's (None: not in this preset)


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
    g = GAINS_PRESETS.get(preset.name)
    gains = None
    if g is not None:
        gains = {"kp": list(g.kp), "kd": list(g.kd), "duration_s": g.duration_s,
                 "to_rest_tolerance_Ns": g.to_rest_tolerance_Ns,
                 "upright_tolerance_deg": g.upright_tolerance_deg}  # fmt: skip
    return {"robots": robots, "gains": gains}


def compute(*, robots: dict, gains: dict | None = None, store, workers=None) -> OnARealRobot:
    studies = {}
    for name, s in robots.items():
        base = robot_registry.get(name).robustness.build({"duration_s": s["duration_s"]})
        data = robustness_sweep(
            base, seeds=s["seeds"], levels=s["levels"], margins_m=s["margins_m"],
            store=Path(store) / name, workers=workers,
        )  # fmt: skip
        study = study_of(data)
        studies[name] = RobotStudy(name, study, smallest_flat_margin(study))
    gains_data = None
    if gains is not None:
        gains_data = gains_map(
            load_scenario(GAINS_DANCE, [f"duration_s={gains['duration_s']}"]),
            kp=gains["kp"], kd=gains["kd"],
            to_rest=ToRestSpec(scenario=load_scenario(GAINS_PUSHED),
                               tolerance_Ns=gains["to_rest_tolerance_Ns"]),
            upright_tolerance_deg=gains["upright_tolerance_deg"],
            store=Path(store) / "gains", workers=workers, progress=False,
        )  # fmt: skip
    return OnARealRobot(
        studies=studies, gains=None if gains_data is None else from_data(GainsMap, gains_data)
    )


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


def _size(study: RobustnessStudy, error: str, level: str) -> str:
    """The size of ``error`` alone at ``level``, in its units."""
    lv = one_error(study.levels[level], error)
    if error == "mass":
        return f"±{100 * lv.mass_error:g} %"
    if error == "com":
        return f"{1000 * lv.com_shift_fraction * study.sole_length_m:.1f} mm"
    if error == "delay":
        return f"{study.delay_periods[level]} periods ({1000 * lv.delay_s:g} ms)"
    if error == "noise":
        return f"σ {lv.q_noise_deg:g}°"
    return f"{1000 * lv.torque_lag_s:g} ms"


def _seeds(c: RobustnessCell) -> str:
    tilt = "" if c.max_tilt_p95_deg is None else f", tilt p95 {c.max_tilt_p95_deg:.3f}°"
    return f"{c.flat}/{c.seeds} flat ({c.balanced} balanced{tilt})"


def guarantee_paragraph(r: RobotStudy) -> str:
    """One paragraph, every number from the study: L0, each error alone per
    level, which breaks the guarantee first, and the combined levels."""
    s = r.study
    first_margin = s.margins_m[0]
    l0 = [c for c in s.cells if c.level == "L0"]
    parts = [
        f"On {s.scenario} on the ground ({s.seeds} seeds × {s.duration_s:g} s), without error "
        "the ZMP of the applied command stays on the sole as a theorem; with the sample and "
        "hold alone (L0) "
        + ("; ".join(f"{_seeds(c)} at margin {_mm(c.margin_m)}" for c in l0) if l0 else "(not run)")
        + "."
    ]
    by_name = {c.level: c for c in s.one_at_a_time}
    alone = []
    for error in ERRORS:
        steps = [
            f"{_size(s, error, level)}: {_seeds(by_name[f'{level}:{error}'])}"
            for level in s.levels
            if f"{level}:{error}" in by_name
        ]
        if steps:
            alone.append(f"the {ERROR_LABELS[error]} alone " + ", ".join(steps))
    if alone:
        margin = s.breaks_first.margin_m if s.breaks_first else first_margin
        parts.append(
            f"Under each error alone (margin {_mm(margin)}) it becomes a measured rate: "
            + "; ".join(alone)
            + "."
        )
    b = s.breaks_first
    if b is not None and b.error is not None:
        level = b.first_level[b.error]
        parts.append(
            f"The {ERROR_LABELS[b.error]} breaks it first (at {level}, "
            f"{_size(s, b.error, level)}: "
            f"{_seeds(by_name[f'{level}:{b.error}'])})."
        )
    elif b is not None:
        parts.append(f"No error alone breaks it up to {list(s.levels)[-1]}.")
    combined = [c for c in s.cells if c.level != "L0"]
    if combined:
        parts.append(
            "Together: "
            + "; ".join(f"{c.level} at {_mm(c.margin_m)} {_seeds(c)}" for c in combined)
            + "."
        )
    return " ".join(parts)


def _guarantee_claim(r: RobotStudy) -> Claim:
    s = r.study
    numbers = {f"{c.level} @ {_mm(c.margin_m)}": _seeds(c) for c in [*s.cells, *s.one_at_a_time]}
    return Claim(
        SECTION,
        f"{s.scenario}: what the invariance guarantee (the ZMP on the sole, the foot flat) "
        "becomes under each error, and which breaks it first.",
        numbers,
        [f"fig/fig_real_robot_{r.robot}.png"],
        "new",
        guarantee_paragraph(r),
    )


def _span(values, unit: str, digits: int = 3) -> str:
    known = [v for v in values if v is not None]
    if not known:
        return "none"
    low, high = min(known), max(known)
    unit = unit if unit == "°" else f" {unit}"
    if low == high:
        return f"{low:.{digits}g}{unit}"
    return f"{low:.{digits}g}–{high:.{digits}g}{unit}"


def _gains_claim(g: GainsMap) -> Claim:
    rest, upright = g.to_rest, g.upright
    numbers = {}
    for c in g.cells:
        key = f"kp {c.kp:g}, kd {c.kd:g}"
        numbers[key] = (
            f"{c.outcome}; RMS tracking error {_span([c.rms_tracking_error_deg], '°')}; corrective "
            f"share {share(c.corrective_share)}"
        )
    mode = rest.modes[0] if rest else None
    for c in rest.cells if rest else ():
        J = c.by_mode[mode][0]
        numbers[f"kp {c.kp:g}, kd {c.kd:g}"] += (
            f"; {mode} to rest {'none' if J is None else f'{J:.2f} N·s'}"
        )
    for c in upright.cells if upright else ():
        a = c.largest_recovering_a_deg
        numbers[f"kp {c.kp:g}, kd {c.kd:g}"] += (
            f"; 2-DOF upright limit {'none' if a is None else f'{a:.2f}°'}"
        )
    if rest:
        numbers["to-rest criterion"] = rest.rest_criterion + (
            "; none: not even the unpushed state (0 N·s) comes to rest within the horizon"
        )
        numbers["to-rest bisection (N·s)"] = f"[0, {rest.upper_Ns:g}] to {rest.tolerance_Ns:g}"
    if upright:
        numbers["upright bisection (deg)"] = (
            f"[0, {upright.upper_deg:g}] to {upright.tolerance_deg:g}"
        )
    numbers["wall time (s)"] = g.wall_s
    rms = [c.rms_tracking_error_deg for c in g.cells]
    how = f"over kp {', '.join(f'{v:g}' for v in g.kp)} × kd {', '.join(f'{v:g}' for v in g.kd)}: "
    how += f"RMS tracking error {_span(rms, '°')}"
    if rest:
        how += (
            f"; {mode}'s threshold to rest of {rest.scenario}'s push at "
            f"{rest.angles_deg[0]:g}° {_span([c.by_mode[mode][0] for c in rest.cells], 'N·s')}"
        )
    if upright:
        how += (
            f"; the 2-DOF upright limit "
            f"{_span([c.largest_recovering_a_deg for c in upright.cells], '°')}"
        )
    return Claim(
        SECTION,
        f"{g.scenario} welded: how K_P and K_D change the tracking error, the corrective share, "
        "the push threshold to rest and the 2-DOF upright limit (the thesis's future work).",
        numbers,
        ["fig/fig_real_robot_gains.png"],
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
        out.append(_guarantee_claim(r))
    if g.gains is not None:
        out.append(_gains_claim(g.gains))
    return out


def figures(g: OnARealRobot, runs, folder) -> None:
    for name, r in g.studies.items():
        robustness_figure(r.study, Path(folder) / f"fig_real_robot_{name}.png")
    if g.gains is not None:
        gains_figure(to_data(g.gains), Path(folder) / "fig_real_robot_gains.png")


EXPERIMENT = Experiment(
    name="real_robot",
    scenarios=("seven_dof_dance", "g1_one_leg_dance", GAINS_PUSHED, "two_dof_upright"),
    settings=settings,
    compute=compute,
    result=OnARealRobot,
    claims=claims,
    figures=figures,
    sweeps=True,
)
