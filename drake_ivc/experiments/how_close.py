"""Beyond the thesis: how close the controllers come to the limit of balance
(docs/method.md §13). The 2-DOF kernel on three slices against nominal
control, Algorithm 2 and the capture mode; per robot a push table (certified
in and out, each controller to rest welded and on the ground, the LIP and
LIP-plus-flywheel bounds of reduced models); and the
thesis's 2.3 N·s lateral push on the 7-DOF robot revisited. The report's
section "How close to the limit"; its figures serve ``drake-ivc limit`` too.

The kernel's tables (limit.kernel) are plain data; ``LimitBasin.of`` and
``PushTable.of`` type them, failing on a key renamed there."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_ivc import modes
from drake_ivc.batch.runner import run_scenarios, run_tasks
from drake_ivc.errors import ScenarioError
from drake_ivc.experiments import robot_registry
from drake_ivc.experiments.experiment import Experiment
from drake_ivc.limit.jobs import job_task
from drake_ivc.limit.kernel import limit_basin, limit_push
from drake_ivc.report.claims import Claim, fmt_ns, outcome, share
from drake_ivc.report.figures import plt, save
from drake_ivc.scenario import scenario_to_data

# The slices' robot, and the robots with a push table (robot_registry).
SLICES_ROBOT = robot_registry.get("two_dof")
# The thesis's 2.3 N·s lateral push (its second): the verdict revisited.
THESIS_PUSH = {"model": "seven_dof", "angle_deg": 90.0, "impulse_Ns": 2.3}
MODES = ("invariance", "capture")


@dataclass
class Axis:
    name: str
    unit: str
    values: list[float]


@dataclass
class Slice:
    """One slice (row: the first axis): each cell's verdict ("in", "out",
    "unknown"), who found an in-cell's history, what the optimizer found
    alone, each mode's recovered set, the out-cells' certificates and why a
    cell stayed unknown."""

    axes: list[Axis]
    verdict: list[list[str]]
    finder: list[list[str | None]]
    in_cells: int
    out_cells: int
    unknown_cells: int
    in_optimizer: list[list[bool]]
    in_optimizer_cells: int
    recovered: dict[str, list[list[bool]]]  # by mode
    unknown_reason: list[list[str | None]]
    outer_certificates: list[list[dict | None]]
    outer_rejected: list[dict]
    contradictions: list[int]
    solve_s: float
    solves: int
    outer_s: float
    wall_s: float
    static_zmp_inside: list[list[bool]] | None = None  # on a (q, q) slice

    @classmethod
    def of(cls, entry: dict) -> Slice:
        # "in", "out" and "unknown" are the JSON's counts (in: a keyword).
        counts = {f"{k}_cells": entry[k] for k in ("in", "out", "unknown")}
        rest = {k: v for k, v in entry.items() if k not in ("in", "out", "unknown")}
        return cls(**{**rest, **counts, "axes": [Axis(**a) for a in entry["axes"]]})

    def cells(self) -> int:
        return self.in_cells + self.out_cells + self.unknown_cells


@dataclass
class LimitBasin:
    scenario: str
    horizon_s: float
    rest_tolerance_deg: float
    rest_tolerance_deg_s: float
    # slice -> mode -> |recovered ∩ in_optimizer| / |in_optimizer|
    fraction_of_kernel: dict[str, dict[str, float | None]]
    beyond_optimizer: dict[str, dict[str, int]]  # slice -> mode -> cells
    beyond_optimizer_certified: dict[str, dict[str, int]]
    slices: dict[str, Slice]
    outer: dict | None  # the outer bound's model, lines and regions
    outer_missing: str | None  # why there is none
    wall_s: float
    outer_kind: str | None = None  # "braking", "momentum" or None (kernel.outer_kind)

    @classmethod
    def of(cls, basin: dict) -> LimitBasin:
        slices = {name: Slice.of(entry) for name, entry in basin["slices"].items()}
        return cls(**{**basin, "slices": slices})


_ROW_KEYS = ("angle_deg", "kernel_Ns", "kernel_finder", "kernel_optimizer_Ns", "kernel_capped",
             "outer_Ns", "outer_certificate", "unknown_Ns", "upper_limit_Ns",
             "survived_upper_limit_Ns", "reduced_model_bounds", "kernel_flat_foot_Ns")  # fmt: skip
_BY_MODE = ("_to_rest_ground_Ns", "_to_rest_Ns", "_survived_Ns")


@dataclass
class PushRow:
    """One direction: the largest impulse certified in (and by the optimizer
    alone), the smallest certified out (None: no outer bound), the bracket
    left open, the reduced models' bounds (flywheel None: unbounded) and per
    mode the largest brought to rest, welded and on the ground, and
    (labelled, never compared) the largest survived running the scenario."""

    angle_deg: float
    kernel_Ns: float | None
    kernel_finder: str | None
    kernel_optimizer_Ns: float | None
    kernel_capped: bool
    outer_Ns: float | None
    outer_certificate: dict | None
    unknown_Ns: list[float | None]
    upper_limit_Ns: float
    survived_upper_limit_Ns: float
    lip_bound_Ns: float
    flywheel_bound_Ns: float | None
    to_rest_Ns: dict[str, float | None]
    to_rest_ground_Ns: dict[str, float | None]
    survived_Ns: dict[str, float | None]
    # The kernel for a real foot (the pulse inside the transcription, the
    # foot flat through it); None: not computed (welded only) or not found.
    kernel_flat_foot_Ns: float | None = None

    @classmethod
    def of(cls, row: dict) -> PushRow:
        by_mode: dict[str, dict] = {suffix: {} for suffix in _BY_MODE}
        for key, value in row.items():
            if key in _ROW_KEYS:
                continue
            suffix = next((s for s in _BY_MODE if key.endswith(s)), None)
            if suffix is None:
                raise KeyError(f"PushRow: unknown key {key!r}")
            by_mode[suffix][key.removesuffix(suffix)] = value
        bounds = row["reduced_model_bounds"]
        return cls(
            **{k: row.get(k) for k in _ROW_KEYS if k != "reduced_model_bounds"},
            lip_bound_Ns=bounds["lip_bound_Ns"],
            flywheel_bound_Ns=bounds["flywheel_bound_Ns"],
            to_rest_Ns=by_mode["_to_rest_Ns"],
            to_rest_ground_Ns=by_mode["_to_rest_ground_Ns"],
            survived_Ns=by_mode["_survived_Ns"],
        )

    def gap(self) -> float | None:
        """(outer − kernel) / kernel: how open the bracket is."""
        if self.kernel_Ns and self.outer_Ns is not None:
            return (self.outer_Ns - self.kernel_Ns) / self.kernel_Ns
        return None


@dataclass
class PushSpec:
    time_s: float
    body: str
    p_BoBq_B: list[float]
    duration_s: float


@dataclass
class Flywheel:
    inertia_kg_m2: float
    theta_max_deg: float
    tau_max_Nm: float


@dataclass
class PushTable:
    scenario: str
    push: PushSpec
    rest_criterion: str
    outer_missing: str | None
    flywheel: dict[str, Flywheel]  # by hip joint assumed a flywheel
    tolerance_Ns: float
    directions: list[PushRow]
    wall_s: float
    outer_kind: str | None = None  # "braking", "momentum" or None (kernel.outer_kind)

    @classmethod
    def of(cls, table: dict) -> PushTable:
        return cls(**{
            **table,
            "push": PushSpec(**table["push"]),
            "flywheel": {name: Flywheel(**w) for name, w in table["flywheel"].items()},
            "directions": [PushRow.of(r) for r in table["directions"]],
        })  # fmt: skip


@dataclass
class ControllerOutcome:
    outcome: str
    fall_reason: str | None
    fall_time_s: float | None


@dataclass
class ThesisPush:
    model: str
    angle_deg: float
    impulse_Ns: float
    scenario: str
    # The limit job's answer (limit/jobs.py): "recoverable", and how
    # ("found", "certified_by", "reason", ...; its keys vary with the answer).
    kernel: dict
    controllers: dict[str, ControllerOutcome]  # by mode (MODES), the scenario as it is


@dataclass
class HowClose:
    basin: LimitBasin
    pushes: dict[str, PushTable]  # by robot, those with directions in the preset
    thesis_push: ThesisPush


def _thesis_push(store, workers) -> ThesisPush:
    """The kernel's answer at the thesis's push, and each controller on the
    scenario as it is."""
    spec = THESIS_PUSH
    variant, push = robot_registry.get(spec["model"]).limit_push
    scenario = variant.build()
    job = {"kind": "push", "push": push, "angle_deg": spec["angle_deg"],
           "impulse_Ns": spec["impulse_Ns"]}  # fmt: skip
    (kernel,) = run_tasks(
        [job_task(scenario_to_data(scenario), job)], store=store, workers=1,
        description="kernel at the thesis's push",
    )  # fmt: skip
    runs = run_scenarios(
        [variant.build({"controller.mode": m}) for m in MODES],
        store=store, workers=workers, description="controllers at the thesis's push",
    )  # fmt: skip
    controllers = {
        m: ControllerOutcome(s["outcome"], s["fall_reason"], s["fall_time_s"])
        for m, s in zip(MODES, runs, strict=True)
    }
    return ThesisPush(**spec, scenario=scenario.name, kernel=kernel, controllers=controllers)


def compute(*, grid: int, angles_deg: dict, tolerance_Ns: dict, store, workers=None) -> HowClose:
    basin = limit_basin(
        SLICES_ROBOT.limit_basin.build(), grid=grid, store=store / "basin", workers=workers
    )
    pushes = {}
    for model, (variant, push) in robot_registry.having("limit_push").items():
        angles = angles_deg.get(model) or ()
        if not angles:
            continue
        pushes[model] = PushTable.of(limit_push(
            variant.build(), angles_deg=angles, push=push, modes=MODES,
            tol=tolerance_Ns[model], ground=True, store=store / model, workers=workers,
        ))  # fmt: skip
    return HowClose(
        basin=LimitBasin.of(basin),
        pushes=pushes,
        thesis_push=_thesis_push(store / "thesis_push", workers),
    )


SECTION = "How close to the limit"
# What unknown may leave of a slice, and the inner-outer gap per direction
# (the 2-DOF's outer bound is meant to be tight).
UNKNOWN_TARGET = 0.05
GAP_TARGET = {"two_dof": 0.05}
GAP_TARGET_OTHER = 0.30
# The outer certificates' arguments (docs/method.md §13).
OUTER_KINDS = {
    "braking": "the braking bound: the point mass on a sphere (limit/outer.py), tight",
    "momentum": "the momentum budget: K0 > K_tol + W T d_max about a sole line "
    "(limit/outer.py), sound for the multibody model but loose: it grows with the horizon, "
    "as nothing bounds the momentum the joints can hold",
}


def _count(values) -> dict[str, int]:
    counts: dict[str, int] = {}
    for value in values:
        counts[value] = counts.get(value, 0) + 1
    return counts


def _slice_numbers(name: str, entry: Slice, basin: LimitBasin) -> dict:
    cells = entry.cells()
    finders = _count(f for row in entry.finder for f in row if f is not None)
    beyond = basin.beyond_optimizer[name]
    certified = basin.beyond_optimizer_certified[name]
    return {
        f"{name}: verdicts": (
            f"{entry.in_cells} in, {entry.out_cells} out, {entry.unknown_cells} unknown of "
            f"{cells} ({share(entry.unknown_cells / cells)} unknown)"
        ),
        f"{name}: in, by who found the history": finders or "none",
        f"{name}: share of the {entry.in_optimizer_cells} cells the optimizer found alone, "
        "recovered": ", ".join(
            f"{mode} {share(v)}" for mode, v in basin.fraction_of_kernel[name].items()
        ),
        f"{name}: recovered where the optimizer alone found nothing (then certified from "
        "the run)": ", ".join(f"{m} {k} ({certified.get(m, 0)})" for m, k in beyond.items()),
        f"{name}: contradictions (certified out, yet in or recovered)": len(entry.contradictions),
        f"{name}: out certificates the verifier rejected": len(entry.outer_rejected),
        f"{name}: time": f"{entry.solves} solves, {entry.solve_s:.0f} s of solving, "
        f"{entry.wall_s:.0f} s wall",
    }


def _slices_claim(basin: LimitBasin) -> Claim:
    numbers = {
        "recoverable": f"at rest within {basin.rest_tolerance_deg}° and "
        f"{basin.rest_tolerance_deg_s}°/s of the mean posture within {basin.horizon_s} s, "
        "every step admissible (ZMP on the sole, D ≥ D_min, joint rule)",
        "outer bound": "none: " + (basin.outer_missing or "")
        if basin.outer is None
        else OUTER_KINDS.get(basin.outer_kind or "braking", basin.outer_kind),
    }
    met = True
    for name, entry in basin.slices.items():
        numbers.update(_slice_numbers(name, entry, basin))
        if entry.unknown_cells > UNKNOWN_TARGET * entry.cells() or entry.contradictions:
            met = False
    rest = basin.slices.get("q1_q2")
    if rest is not None and rest.static_zmp_inside is not None:
        numbers["q1_q2: Algorithm 2's set at rest = the static-ZMP set"] = (
            rest.recovered.get("invariance") == rest.static_zmp_inside
        )
    return Claim(
        SECTION,
        "The 2-DOF pendulum's viability kernel on three slices, every cell certified in "
        "(a history, whoever found it, checked on a 10x finer grid and replayed through the "
        "Drake plant), certified out (an outer certificate re-verified by separate code) or "
        "unknown; nominal control, Algorithm 2 and the capture mode scored by the same "
        "criterion against what the optimizer found alone. Target: at most "
        f"{UNKNOWN_TARGET:.0%} unknown per slice, and no cell both out and recovered.",
        numbers,
        ["fig/fig_limit_slices.png"],
        "new",
        "target met" if met else "target NOT met",
    )


def _push_row(r: PushRow) -> str:
    fly = r.flywheel_bound_Ns
    finder = f" ({r.kernel_finder})" if r.kernel_finder else ""
    capped = " (at least: capped)" if r.kernel_capped else ""
    gap = r.gap()
    by_mode = "; ".join(
        f"{_style(m, 'k')[1]} {fmt_ns(v)} welded, {fmt_ns(r.to_rest_ground_Ns.get(m))} ground"
        for m, v in r.to_rest_Ns.items()
    )
    flat = (
        f"; for a real foot (the pulse modelled, the foot flat) {fmt_ns(r.kernel_flat_foot_Ns)}"
        if r.kernel_flat_foot_Ns is not None or r.to_rest_ground_Ns
        else ""
    )
    return (
        f"in up to {fmt_ns(r.kernel_Ns)}{finder}{capped} (optimizer alone "
        f"{fmt_ns(r.kernel_optimizer_Ns)}{flat}) | out from {fmt_ns(r.outer_Ns)} | gap "
        f"{share(gap)} | to rest: {by_mode} | reduced models: LIP {r.lip_bound_Ns:.2f}, "
        f"LIP+flywheel {'unbounded' if fly is None else f'{fly:.2f}'}"
    )


def _worst_share(table: PushTable, field: str, kernel: str = "kernel_optimizer_Ns") -> dict:
    """Per mode, the smallest threshold / the optimizer's own kernel (the
    row's ``kernel`` key)."""
    worst = {}
    for r in table.directions:
        for mode, value in getattr(r, field).items():
            reference = getattr(r, kernel)
            if reference and value is not None:
                ratio = value / reference
                worst[mode] = min(worst.get(mode, ratio), ratio)
    return {mode: share(v) for mode, v in worst.items()}


def _push_claim(model: str, table: PushTable) -> Claim:
    rows = {f"{r.angle_deg:g}°": _push_row(r) for r in table.directions}
    rows["rest criterion"] = table.rest_criterion
    flywheel = {name: dataclasses.asdict(w) for name, w in table.flywheel.items()}
    rows["flywheel assumed (reduced model)"] = flywheel or "none (no hip joint above the ankle)"
    rows["to rest, welded / the optimizer's kernel, worst direction"] = _worst_share(
        table, "to_rest_Ns"
    )
    rows["to rest, on the ground / the optimizer's kernel, worst direction"] = _worst_share(
        table, "to_rest_ground_Ns"
    )
    if any(r.kernel_flat_foot_Ns for r in table.directions):
        rows["to rest, on the ground / the kernel for a real foot, worst direction"] = _worst_share(
            table, "to_rest_ground_Ns", kernel="kernel_flat_foot_Ns"
        )
    rows["survived, the scenario as it is (another criterion, not compared)"] = {
        f"{r.angle_deg:g}°": {m: fmt_ns(v) for m, v in r.survived_Ns.items()}
        for r in table.directions
    }
    target = GAP_TARGET.get(model, GAP_TARGET_OTHER)
    gaps = [r.gap() for r in table.directions]
    if table.outer_missing:
        rows["outer bound"] = f"none: {table.outer_missing}"
    elif table.outer_kind:
        rows["outer bound"] = OUTER_KINDS.get(table.outer_kind, table.outer_kind)
    # The kernel's limit lies in [kernel_Ns, kernel_Ns + tolerance]: a gap
    # the bisection's tolerance could close is not decided.
    closable = [
        (r.outer_Ns - r.kernel_Ns - table.tolerance_Ns) / r.kernel_Ns
        for r, g in zip(table.directions, gaps, strict=True) if g is not None
    ]  # fmt: skip
    if any(g is None for g in gaps):
        verdict = "target NOT met: no outer bound in some direction"
    elif all(g <= target for g in gaps):
        verdict = f"target met: largest gap {share(max(gaps))}"
    elif all(c <= target for c in closable):
        verdict = (
            f"not decided: largest gap {share(max(gaps))}, within what the bisection's "
            "tolerance leaves open"
        )
    else:
        verdict = f"target NOT met: largest gap {share(max(gaps))}"
    return Claim(
        SECTION,
        f"{model}: the largest push per direction ({table.scenario}, at "
        f"{table.push.time_s} s on {table.push.body}) certified in and the smallest certified "
        "out, and each controller's largest brought to rest, welded and on the ground. "
        f"Target: the inner-outer gap at most {target:.0%}.",
        rows,
        [f"fig/fig_limit_push_{model}.png"],
        "new",
        verdict + f"; bisection tolerance {table.tolerance_Ns} N·s",
    )


def _thesis_push_claim(t: ThesisPush) -> Claim:
    kernel = t.kernel
    if kernel["recoverable"]:
        verdict_text = (
            "the physics allows it: the post-push state is certified in, so the reconstructed "
            "robot could come to rest after the thesis's push; falling there is the "
            "controller's weakness"
        )
    else:
        verdict_text = "unknown: no history was certified, and nothing certifies it out"
    return Claim(
        SECTION,
        f"The 'differs' verdict of §4.2 revisited: can the reconstructed 7-DOF robot recover "
        f"from the thesis's {t.impulse_Ns} N·s lateral push at all?",
        {
            "post-push state": "in" if kernel["recoverable"] else "unknown",
            "in: who found the history": kernel.get("finder") or "n/a",
            **(
                {}
                if kernel["recoverable"]
                else {"unknown: why": kernel.get("reason") or kernel.get("status") or "n/a"}
            ),
            **{f"{m}, the scenario as it is": outcome(r) for m, r in t.controllers.items()},
        },
        [],
        "new",
        verdict_text,
    )


def claims(n: HowClose, needed) -> list[Claim]:
    return [
        _slices_claim(n.basin),
        *(_push_claim(model, table) for model, table in n.pushes.items()),
        _thesis_push_claim(n.thesis_push),
    ]


def figures(n: HowClose, runs, folder) -> None:
    """The slices, and a push table per robot."""
    draw_slices(n.basin, Path(folder) / "fig_limit_slices.png")
    for model, table in n.pushes.items():
        draw_push_table(table, Path(folder) / f"fig_limit_push_{model}.png")


def _style(mode: str, colour: str) -> tuple[str, str]:
    """A mode's colour and label (modes.get(mode).style; ``colour`` and its
    name for one not registered)."""
    try:
        style = modes.get(mode).style
    except ScenarioError:
        return colour, mode
    return style.colour, style.label or mode


VERDICT_COLOURS = {"in": "#a6dba0", "out": "#f4a582", "unknown": "#d9d9d9"}


def draw_slices(basin: LimitBasin, path) -> None:
    """Each slice: the verdicts in three colours, and the cells each
    controller recovers (markers, one colour per mode)."""
    from matplotlib.patches import Patch

    names = list(basin.slices)
    fig, axes = plt.subplots(1, len(names), figsize=(6.0 * len(names), 5.8), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        entry = basin.slices[name]
        _draw_slice(ax, entry)
        ax.set_title(
            f"{name}: {entry.in_cells} in, {entry.out_cells} out, "
            f"{entry.unknown_cells} unknown", fontsize=10,
        )  # fmt: skip
    handles = [Patch(facecolor=c, edgecolor="0.4", label=v) for v, c in VERDICT_COLOURS.items()]
    handles += axes[0][0].get_legend_handles_labels()[0]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    save(fig, path)


def _edges(values: np.ndarray) -> np.ndarray:
    """Cell edges around centres (one value: ±0.5)."""
    if len(values) == 1:
        return np.array([values[0] - 0.5, values[0] + 0.5])
    mid = (values[1:] + values[:-1]) / 2
    return np.concatenate([[2 * values[0] - mid[0]], mid, [2 * values[-1] - mid[-1]]])


def _draw_slice(ax, entry: Slice) -> None:
    from matplotlib.colors import ListedColormap

    a, b = (np.array(axis.values) for axis in entry.axes)
    A, B = np.meshgrid(a, b, indexing="ij")
    order = list(VERDICT_COLOURS)
    codes = np.array([[order.index(v) for v in row] for row in entry.verdict], dtype=float)
    ax.pcolormesh(
        _edges(a), _edges(b), codes.T, cmap=ListedColormap(list(VERDICT_COLOURS.values())),
        vmin=-0.5, vmax=len(order) - 0.5, edgecolors="white", linewidth=0.3,
    )  # fmt: skip
    sizes = {"nominal": 70, "capture": 42, "invariance": 18, "qp": 10}
    # Largest markers first, so every set shows.
    for mode in sorted(entry.recovered, key=lambda m: -sizes.get(m, 20)):
        mask = np.array(entry.recovered[mode], dtype=bool)
        colour, label = _style(mode, "k")
        ax.scatter(A[mask], B[mask], s=sizes.get(mode, 20), c=colour, label=label, alpha=0.85)
    helped = (np.array(entry.verdict) == "in") & ~np.array(entry.in_optimizer, dtype=bool)
    ax.scatter(A[helped], B[helped], s=40, marker="x", c="k",
               label="in, found from a controller's run")  # fmt: skip
    (xa, ya) = entry.axes
    ax.set_xlabel(f"{xa.name}(0) ({xa.unit})")
    ax.set_ylabel(f"{ya.name}(0) ({ya.unit})")


def _push_series(rows: list[PushRow]) -> list[tuple]:
    """(label, values, colour, hatch) per bar of a direction: the reduced
    models' bounds, in and out, then per mode to rest welded and on the
    ground (no "survived": another criterion)."""
    series = [
        ("LIP bound (reduced model)", [r.lip_bound_Ns for r in rows], "0.9", ".."),
        ("LIP + flywheel (reduced model)", [r.flywheel_bound_Ns for r in rows], "0.75", ".."),
        ("certified in (kernel)", [r.kernel_Ns for r in rows], VERDICT_COLOURS["in"], None),
        ("certified out", [r.outer_Ns for r in rows], VERDICT_COLOURS["out"], None),
    ]
    for mode in rows[0].to_rest_Ns:
        colour, name = _style(mode, "0.3")
        welded = [r.to_rest_Ns.get(mode) for r in rows]
        series.append((f"{name}, to rest, welded", welded, colour, None))
        if any(r.to_rest_ground_Ns for r in rows):
            ground = [r.to_rest_ground_Ns.get(mode) for r in rows]
            series.append((f"{name}, to rest, ground", ground, colour, "//"))
    return series


def draw_push_table(table: PushTable, path) -> None:
    """Largest push per direction: bounds, in, out, controllers (bars)."""
    rows = table.directions
    series = _push_series(rows)
    fig, ax = plt.subplots(figsize=(2.4 + 2.4 * len(rows), 5.0))
    width = 0.8 / len(series)
    x = np.arange(len(rows))
    for i, (label, values, colour, hatch) in enumerate(series):
        values = [np.nan if v is None else v for v in values]
        offset = (i - (len(series) - 1) / 2) * width
        ax.bar(x + offset, values, width, label=label, color=colour, hatch=hatch,
               edgecolor="k", linewidth=0.4)  # fmt: skip
    ax.set_xticks(x, [f"{r.angle_deg:g}°" for r in rows])
    shown = [v for _, values, _, _ in series for v in values if v is not None and v > 0]
    if shown and max(shown) > 20 * min(shown):
        # The momentum budget's out lies hundreds of times above the kernel.
        ax.set_yscale("log")
    ax.set_ylabel("largest impulse (N·s)")
    ax.set_title(f"{table.scenario}: largest push per direction", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    save(fig, path)


def _settings(preset, needed) -> dict:
    robots = [robot_registry.get(name) for name in robot_registry.having("limit_push")]
    tables = {robot.name: robot.preset(preset) for robot in robots}
    return {
        "grid": preset.limit_grid,
        "angles_deg": {name: list(t.limit_angles_deg) for name, t in tables.items()},
        "tolerance_Ns": {name: t.limit_tolerance_Ns for name, t in tables.items()},
    }


EXPERIMENT = Experiment(
    name="limit",
    scenarios=("two_dof_upright", "seven_dof_two_pushes", "g1_push_lateral"),
    settings=_settings,
    compute=compute,
    result=HowClose,
    claims=claims,
    figures=figures,
    sweeps=True,
)
