"""What invariance control promises on a real robot (issue 23, item 3): a
Monte-Carlo study on the ground of the uncertainty block (docs/method.md
§14). For each uncertainty level and each sole margin (controller.margin_m),
N seeded runs; per (level, margin) the balanced fraction with its
Clopper–Pearson 95 % interval, the share of runs with the foot flat, the
largest tilt (median, p95), the largest CoP-to-ZMP error and the
corrective-step share. Beside the combined levels, each error alone at
each level's size, so that the error that breaks the guarantee first is
named.

A level is data (``UncertaintyLevel``), turned into a scenario's
``uncertainty:`` block per seed by ``uncertainty_changes``:

- ``mass_error``: every link's mass (its rotational inertia with it) times
  1 + s·e, the sign s = ±1 drawn per link and seed (every link off by the
  level's fraction, in a random direction);
- ``com_shift_fraction``: every link's CoM moved by that fraction of the
  sole's length (its extent along the foot's x axis: 0.247 m for the
  thesis's sole), in a direction drawn uniformly on the sphere per link and
  seed, in the link's frame;
- ``delay_s``: a measurement delay, converted to whole control periods of
  the scenario (round(delay_s / controller.period_s); 2 ms at the 1 ms
  period is ``uncertainty.delay_periods: 2``); the actuation is not
  delayed;
- ``q_noise_deg``: Gaussian noise on every joint angle, per control period
  (q̇ is not noised: differentiated at 1 ms, 0.05° of angle noise would be
  50 °/s);
- ``torque_lag_s``: a first-order lag on every joint's torque
  (``uncertainty.torque_lag_s``), run alone only (``ALONE_ONLY``: the
  issue's combined levels hold none), its time constant the level's delay.

The draws come from numpy's ``default_rng([seed, 23])`` (the signs, then the
directions, whatever the level holds: an error alone gets the draw it has
in a combined level of the same seed); the noise's own
seed is ``uncertainty.seed = seed``. A level with no random entry (L0, a
delay alone) gives every seed the same scenario (seed 0): the batch layer
runs it once, and each seed counts it.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field

import numpy as np

from drake_ivc.batch.runner import run_scenarios
from drake_ivc.errors import DrakeIvcError
from drake_ivc.scenario import Scenario, vary

# "The foot stays flat": its largest tilt below this, deg (as the limit's
# ground-to-rest jobs judge it).
FLAT_TILT_DEG = 0.5
CONFIDENCE = 0.95


@dataclass(frozen=True)
class UncertaintyLevel:
    """One level of the study (module docstring: how each entry is drawn)."""

    name: str
    mass_error: float = 0.0  # fraction: each link's mass × (1 ± this)
    com_shift_fraction: float = 0.0  # of the sole's length, each link's CoM
    delay_s: float = 0.0  # measurement delay, s (whole control periods)
    q_noise_deg: float = 0.0  # σ of the joint-angle noise, deg
    torque_lag_s: float = 0.0  # the actuators' first-order lag, s (alone only)

    @property
    def random(self) -> bool:
        """Whether its seeds differ (a delay alone is deterministic)."""
        return bool(self.mass_error or self.com_shift_fraction or self.q_noise_deg)


# The combined presets of issue 23.
LEVELS = {
    "L0": UncertaintyLevel("L0"),
    "L1": UncertaintyLevel("L1", 0.05, 0.05, 0.002, 0.05),
    "L2": UncertaintyLevel("L2", 0.10, 0.10, 0.005, 0.1),
    "L3": UncertaintyLevel("L3", 0.20, 0.20, 0.010, 0.5),
}
# Each error alone: the level's field, by a short name.
ERRORS = {
    "mass": "mass_error",
    "com": "com_shift_fraction",
    "delay": "delay_s",
    "noise": "q_noise_deg",
    "lag": "torque_lag_s",
}
# How the paragraphs and figures name them.
ERROR_LABELS = {
    "mass": "mass error",
    "com": "CoM shift",
    "delay": "measurement delay",
    "noise": "angle noise",
    "lag": "torque lag",
}
# Errors run alone only, not in the combined levels: their size per level.
ALONE_ONLY = {"lag": {"L1": 0.002, "L2": 0.005, "L3": 0.010}}


def one_error(level: UncertaintyLevel, error: str) -> UncertaintyLevel:
    """``level`` with only ``error`` (an ERRORS key) left, named
    ``"<level>:<error>"`` (an ALONE_ONLY error at its size for the level)."""
    attribute = ERRORS[error]
    size = ALONE_ONLY[error].get(level.name, 0.0) if error in ALONE_ONLY else None
    value = getattr(level, attribute) if size is None else size
    return UncertaintyLevel(f"{level.name}:{error}", **{attribute: value})


# Clopper–Pearson ---------------------------------------------------------------


def binomial_cdf(k: int, n: int, p: float) -> float:
    """P(X ≤ k) for X ~ Binomial(n, p)."""
    if k < 0:
        return 0.0
    if k >= n:
        return 1.0
    return math.fsum(math.comb(n, i) * p**i * (1.0 - p) ** (n - i) for i in range(k + 1))


def _bisect(f, lo: float = 0.0, hi: float = 1.0, iterations: int = 100) -> float:
    """The root of f, increasing on [lo, hi] with f(lo) ≤ 0 ≤ f(hi)."""
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if f(mid) < 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def clopper_pearson(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The exact two-sided interval of a binomial proportion, k successes
    of n, with α = 1 − confidence:

        lower = B(α/2; k, n − k + 1),  upper = B(1 − α/2; k + 1, n − k),

    B(q; a, b) the beta distribution's q-quantile (lower = 0 at k = 0,
    upper = 1 at k = n). Equivalently, with F the binomial CDF, lower solves
    1 − F(k − 1; n, p) = α/2 and upper solves F(k; n, p) = α/2; both are
    found here by bisection on p (scipy is not a dependency). 20 of 20 gives
    [0.8316, 1]: α/2 = 0.025 = p²⁰. (The one-sided 95 % bound, 0.05^(1/20)
    = 0.861, is the "≥ 86 %" of issue 23.)"""
    if not (isinstance(n, int) and n > 0 and isinstance(k, int) and 0 <= k <= n):
        raise DrakeIvcError(f"clopper_pearson: need integers 0 <= k <= n, n > 0; got {k}/{n}")
    half = (1.0 - confidence) / 2.0
    # P(X ≥ k | p) rises with p; F(k; n, p) falls with p.
    lower = 0.0 if k == 0 else _bisect(lambda p: (1.0 - binomial_cdf(k - 1, n, p)) - half)
    upper = 1.0 if k == n else _bisect(lambda p: half - binomial_cdf(k, n, p))
    return lower, upper


# The runs ----------------------------------------------------------------------


@dataclass(frozen=True)
class RobotFacts:
    """What the draws need of the model: its links, the sole's length (m)."""

    links: tuple[str, ...]
    sole_length_m: float


def robot_facts(base: Scenario) -> RobotFacts:
    """The simulated plant's links (every body but the world) and the sole's
    extent along the foot's x axis."""
    from pydrake.multibody.tree import BodyIndex
    from pydrake.systems.framework import DiagramBuilder

    from drake_ivc.robots.builder import add_robot

    robot = add_robot(DiagramBuilder(), robot=base.robot, gravity=base.gravity)
    plant = robot.plant
    links = tuple(plant.get_body(BodyIndex(i)).name() for i in range(1, plant.num_bodies()))
    x = robot.sole.vertices[:, 0]
    return RobotFacts(links=links, sole_length_m=float(x.max() - x.min()))


def delay_periods(delay_s: float, period_s: float) -> int:
    """A delay in whole control periods (rounded)."""
    return int(round(delay_s / period_s))


def uncertainty_changes(
    level: UncertaintyLevel, seed: int, *, facts: RobotFacts, period_s: float
) -> dict:
    """The ``uncertainty.*`` changes of ``level`` for ``seed`` (vary's dotted
    keys); the module docstring says how each is drawn."""
    rng = np.random.default_rng([seed, 23])
    # Drawn in this order whatever the level holds, so that an error alone
    # gets the same draw as in a combined level of the same seed.
    signs = rng.choice([-1.0, 1.0], size=len(facts.links))
    directions = rng.normal(size=(len(facts.links), 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    changes: dict = {"uncertainty.estimated_state": True, "uncertainty.seed": 0}
    if level.random:
        changes["uncertainty.seed"] = seed
    if level.mass_error:
        changes["uncertainty.mass_scale"] = {
            link: float(1.0 + s * level.mass_error)
            for link, s in zip(facts.links, signs, strict=True)
        }
    if level.com_shift_fraction:
        length = level.com_shift_fraction * facts.sole_length_m
        changes["uncertainty.com_shift_m"] = {
            link: [float(v) for v in np.round(length * d, 12)]
            for link, d in zip(facts.links, directions, strict=True)
        }
    if level.delay_s:
        changes["uncertainty.delay_periods"] = delay_periods(level.delay_s, period_s)
    if level.q_noise_deg:
        changes["uncertainty.q_noise_deg"] = float(level.q_noise_deg)
    if level.torque_lag_s:
        changes["uncertainty.torque_lag_s"] = float(level.torque_lag_s)
    return changes


def robustness_scenario(
    base: Scenario, level: UncertaintyLevel, margin_m: float, seed: int, *, facts: RobotFacts
) -> Scenario:
    """One run of the study: ``base`` on the ground at ``margin_m`` with
    ``level``'s draw for ``seed``."""
    changes = uncertainty_changes(level, seed, facts=facts, period_s=base.controller.period_s)
    return vary(base, {"robot.contact": "ground", "controller.margin_m": margin_m, **changes})


# The statistics ----------------------------------------------------------------


@dataclass
class RobustnessRun:
    """One seed's numbers (its summary's)."""

    seed: int
    outcome: str
    fall_reason: str | None
    max_foot_tilt_deg: float | None
    max_cop_error_m: float | None
    corrective_steps: int
    simulated_s: float

    def flat(self) -> bool:
        return (
            self.outcome == "balanced"
            and self.max_foot_tilt_deg is not None
            and self.max_foot_tilt_deg < FLAT_TILT_DEG
        )


@dataclass
class RobustnessCell:
    """One (level, margin): its N seeds and what they show. Fractions with
    their Clopper–Pearson 95 % interval [low, high]; the tilts over the
    seeds' largest tilts (deg); the CoP error the largest of any seed (m);
    the corrective share the mean over seeds of corrective steps per
    control step."""

    level: str
    margin_m: float
    seeds: int
    balanced: int
    balanced_fraction: float
    balanced_interval: list[float]
    flat: int  # balanced with the foot's tilt < FLAT_TILT_DEG throughout
    flat_fraction: float
    flat_interval: list[float]
    max_tilt_median_deg: float | None
    max_tilt_p95_deg: float | None
    max_cop_error_m: float | None
    corrective_share: float
    fall_reasons: dict[str, int]
    runs: list[RobustnessRun]


def _run_of(seed: int, summary: dict) -> RobustnessRun:
    return RobustnessRun(
        seed=seed,
        outcome=summary["outcome"],
        fall_reason=summary["fall_reason"],
        max_foot_tilt_deg=summary["max_foot_tilt_deg"],
        max_cop_error_m=summary["max_cop_error_m"],
        corrective_steps=summary["corrective_steps"],
        simulated_s=summary["simulated_s"],
    )


def cell_of(level: str, margin_m: float, runs: list[RobustnessRun], period_s: float):
    n = len(runs)
    balanced = sum(r.outcome == "balanced" for r in runs)
    flat = sum(r.flat() for r in runs)
    tilts = [r.max_foot_tilt_deg for r in runs if r.max_foot_tilt_deg is not None]
    errors = [r.max_cop_error_m for r in runs if r.max_cop_error_m is not None]
    shares = [r.corrective_steps / max(1.0, r.simulated_s / period_s) for r in runs]
    reasons: dict[str, int] = {}
    for r in runs:
        if r.fall_reason:
            reasons[r.fall_reason] = reasons.get(r.fall_reason, 0) + 1
    return RobustnessCell(
        level=level,
        margin_m=margin_m,
        seeds=n,
        balanced=balanced,
        balanced_fraction=balanced / n,
        balanced_interval=list(clopper_pearson(balanced, n)),
        flat=flat,
        flat_fraction=flat / n,
        flat_interval=list(clopper_pearson(flat, n)),
        max_tilt_median_deg=float(np.median(tilts)) if tilts else None,
        max_tilt_p95_deg=float(np.percentile(tilts, 95)) if tilts else None,
        max_cop_error_m=float(max(errors)) if errors else None,
        corrective_share=float(np.mean(shares)),
        fall_reasons=reasons,
        runs=runs,
    )


@dataclass
class BreaksFirst:
    """Each error alone, at the one-at-a-time margin: the first level at
    which some seed was not flat (None: none up to the largest level), and
    the error named as breaking first (the earliest level; a tie goes to
    the one with fewer flat seeds there; None: none broke)."""

    margin_m: float
    first_level: dict[str, str | None]  # by error
    error: str | None


@dataclass
class RobustnessStudy:
    """robustness_sweep's result, typed (its JSON, the same names)."""

    scenario: str
    period_s: float
    duration_s: float
    sole_length_m: float
    seeds: int
    levels: dict[str, UncertaintyLevel]
    delay_periods: dict[str, int]  # by level: the delay as applied
    margins_m: list[float]
    cells: list[RobustnessCell]  # level slowest, then margin
    one_at_a_time: list[RobustnessCell]  # level slowest, then error (ERRORS' order)
    breaks_first: BreaksFirst | None
    distinct_runs: int
    wall_s: float
    notes: list[str] = field(default_factory=list)

    def cell(self, level: str, margin_m: float) -> RobustnessCell:
        for c in self.cells:
            if c.level == level and c.margin_m == margin_m:
                return c
        raise KeyError((level, margin_m))


def breaks_first(cells: list[RobustnessCell], levels: list[str], margin_m: float) -> BreaksFirst:
    """``cells``: the one-at-a-time cells ("<level>:<error>")."""
    by_name = {c.level: c for c in cells}
    first: dict[str, str | None] = {}
    rank = {}
    for error in ERRORS:
        first[error] = None
        for k, level in enumerate(levels):
            cell = by_name.get(f"{level}:{error}")
            if cell is not None and cell.flat < cell.seeds:
                first[error] = level
                rank[error] = (k, cell.flat_fraction)
                break
    named = min(rank, key=rank.get) if rank else None
    return BreaksFirst(margin_m=margin_m, first_level=first, error=named)


def _checked_levels(levels) -> dict[str, UncertaintyLevel]:
    if not levels:
        raise DrakeIvcError(f"robustness: no levels given; levels: {', '.join(LEVELS)}")
    chosen = {}
    for level in levels:
        if isinstance(level, UncertaintyLevel):
            chosen[level.name] = level
        elif level in LEVELS:
            chosen[level] = LEVELS[level]
        else:
            raise DrakeIvcError(f"robustness: unknown level {level!r}; levels: {', '.join(LEVELS)}")
    return chosen


def check_settings(*, seeds, levels, margins_m) -> dict[str, UncertaintyLevel]:
    """The levels by name; one DrakeIvcError naming the first bad setting."""
    if not (isinstance(seeds, int) and seeds > 0):
        raise DrakeIvcError(f"robustness: the number of seeds must be a positive integer, "
                            f"got {seeds!r}")  # fmt: skip
    chosen = _checked_levels(levels)
    if not margins_m:
        raise DrakeIvcError("robustness: no margins given")
    for m in margins_m:
        if not (isinstance(m, int | float) and math.isfinite(m) and m >= 0):
            raise DrakeIvcError(f"robustness: a margin must be >= 0 m, got {m!r}")
    return chosen


def robustness_sweep(
    base: Scenario,
    *,
    seeds: int = 20,
    levels=tuple(LEVELS),
    margins_m=(0.0, 0.01, 0.02),
    one_at_a_time: bool = True,
    one_at_a_time_margin_m: float | None = None,
    store,
    workers=None,
    scheduler=None,
    progress=True,
) -> dict:
    """The study on ``base`` (any scenario; run on the ground): seeds
    0..seeds−1 per (level, margin), and, with ``one_at_a_time``, each error
    of each level with an error alone at ``one_at_a_time_margin_m``
    (default: the smallest margin). Every run goes through the batch layer
    (pool or Dask, stored in ``store``, resumable). Returns plain data
    (RobustnessStudy's fields)."""
    chosen = check_settings(seeds=seeds, levels=levels, margins_m=margins_m)
    margins = sorted(float(m) for m in margins_m)
    oat_margin = float(margins[0] if one_at_a_time_margin_m is None else one_at_a_time_margin_m)
    base = vary(base, {"robot.contact": "ground"})
    facts = robot_facts(base)
    period_s = base.controller.period_s
    combined = [(level, m) for level in chosen.values() for m in margins]
    single = [
        (one_error(level, error), oat_margin)
        for level in chosen.values()
        if one_at_a_time
        for error, attribute in ERRORS.items()
        if getattr(one_error(level, error), attribute)
    ]
    cases = [(level, m, seed) for level, m in combined + single for seed in range(seeds)]
    scenarios = [robustness_scenario(base, lv, m, s, facts=facts) for lv, m, s in cases]
    # Each distinct scenario once (a level with no random entry gives every
    # seed the same one), so that the progress counts runs.
    from drake_ivc.scenario import scenario_to_data

    texts = [json.dumps(scenario_to_data(s), sort_keys=True) for s in scenarios]
    unique = dict(zip(texts, scenarios, strict=True))
    start = time.perf_counter()
    distinct_summaries = run_scenarios(
        list(unique.values()),
        store=store,
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        description=f"robustness {base.name}",
    )
    wall_s = time.perf_counter() - start
    by_text = dict(zip(unique, distinct_summaries, strict=True))
    summaries = [by_text[t] for t in texts]
    runs: dict[tuple[str, float], list[RobustnessRun]] = {}
    for (level, m, seed), summary in zip(cases, summaries, strict=True):
        runs.setdefault((level.name, m), []).append(_run_of(seed, summary))
    cells = [cell_of(lv.name, m, runs[(lv.name, m)], period_s) for lv, m in combined]
    oat = [cell_of(lv.name, m, runs[(lv.name, m)], period_s) for lv, m in single]
    distinct = len(unique)
    study = RobustnessStudy(
        scenario=base.name,
        period_s=period_s,
        duration_s=base.duration_s,
        sole_length_m=facts.sole_length_m,
        seeds=seeds,
        levels=chosen,
        delay_periods={n: delay_periods(lv.delay_s, period_s) for n, lv in chosen.items()},
        margins_m=margins,
        cells=cells,
        one_at_a_time=oat,
        breaks_first=breaks_first(oat, list(chosen), oat_margin) if oat else None,
        distinct_runs=distinct,
        wall_s=wall_s,
        notes=[
            f"on the ground; delays as measurement delay in control periods of "
            f"{1000 * period_s:g} ms: "
            + ", ".join(f"{n} {delay_periods(lv.delay_s, period_s)}" for n, lv in chosen.items()),
            "torque lag (alone only): "
            + (
                ", ".join(
                    f"{n} {1000 * t:g} ms" for n, t in ALONE_ONLY["lag"].items() if n in chosen
                )
                or "none"
            )
            + "; CoM shift: the level's fraction of the sole's length "
            f"({1000 * facts.sole_length_m:.0f} mm) per link, a random direction per link "
            "and seed; mass: each link × (1 ± the level's fraction), a random sign per link "
            "and seed; noise on q only",
            f"flat: balanced with the foot's largest tilt < {FLAT_TILT_DEG}°; intervals: "
            "Clopper–Pearson 95 %",
        ],
    )
    from drake_ivc.experiments.experiment import to_data

    return to_data(study)


def study_of(data: dict) -> RobustnessStudy:
    """The typed study from its plain data (robustness_sweep's result)."""
    from drake_ivc.experiments.experiment import from_data

    return from_data(RobustnessStudy, data)


def robustness_figure(study: RobustnessStudy, path, *, title: str | None = None) -> None:
    """Left: the balanced fraction (solid, Clopper–Pearson 95 % error bars)
    and the flat fraction (dashed) against the level, one curve per margin.
    Right, when run: each error alone, its flat fraction against the level."""
    from drake_ivc.report.figures import plt, save

    levels = list(study.levels)
    x = np.arange(len(levels))
    panels = 2 if study.one_at_a_time else 1
    fig, axes = plt.subplots(1, panels, figsize=(6.4 * panels, 4.0), squeeze=False)
    ax = axes[0, 0]
    for k, margin in enumerate(study.margins_m):
        cells = [study.cell(level, margin) for level in levels]
        offset = (k - (len(study.margins_m) - 1) / 2) * 0.06
        y = np.array([c.balanced_fraction for c in cells])
        low = y - np.array([c.balanced_interval[0] for c in cells])
        high = np.array([c.balanced_interval[1] for c in cells]) - y
        line = ax.errorbar(
            x + offset, y, yerr=[low, high], marker="o", capsize=3,
            label=f"margin {1000 * margin:g} mm: balanced",
        )  # fmt: skip
        ax.plot(
            x + offset, [c.flat_fraction for c in cells], ls="--", marker="x",
            color=line[0].get_color(), label=f"margin {1000 * margin:g} mm: foot flat",
        )  # fmt: skip
    ax.set_xticks(x, levels)
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("uncertainty level")
    ax.set_ylabel(f"fraction of {study.seeds} seeds")
    ax.set_title(title or f"{study.scenario} on the ground, {study.duration_s:g} s", fontsize=9)
    ax.legend(fontsize=7, loc="lower left")
    if study.one_at_a_time:
        ax = axes[0, 1]
        by_name = {c.level: c for c in study.one_at_a_time}
        styles = dict(zip(ERRORS, (("o", 9), ("s", 7), ("^", 6), ("x", 6), ("v", 5)),
                          strict=True))  # fmt: skip
        for error in ERRORS:
            points = [(k, by_name[f"{lv}:{error}"]) for k, lv in enumerate(levels)
                      if f"{lv}:{error}" in by_name]  # fmt: skip
            if points:
                marker, size = styles[error]
                ax.plot([k for k, _ in points], [c.flat_fraction for _, c in points],
                        marker=marker, markersize=size,
                        label=f"{ERROR_LABELS[error]} alone")  # fmt: skip
        margin = study.breaks_first.margin_m if study.breaks_first else study.margins_m[0]
        ax.set_xticks(x, levels)
        ax.set_ylim(-0.05, 1.05)
        ax.set_xlabel("the error's size at this level")
        ax.set_ylabel("foot flat (fraction of seeds)")
        ax.set_title(f"each error alone, margin {1000 * margin:g} mm", fontsize=9)
        ax.legend(fontsize=7, loc="lower left")
    save(fig, path)
