"""Beyond the thesis: how close the controllers come to the limit of balance
(docs/method.md §13). The 2-DOF kernel on three slices against nominal
control, Algorithm 2 and the capture mode; per robot a push table (the LIP
and LIP-plus-flywheel bounds, the kernel, Algorithm 2, capture); and the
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
    """One slice: per cell (row: the first axis), whether the kernel holds
    it, who found it ("both", "trajopt", "controller", ""), each mode's
    recovered set and the optimizer's alone."""

    axes: list[Axis]
    kernel: list[list[bool]]
    source: list[list[str]]
    recovered: dict[str, list[list[bool]]]  # by mode
    trajopt: list[list[bool]]
    trajopt_cells: int
    solve_s: float
    solves: int
    static_zmp_inside: list[list[bool]] | None = None  # on a (q, q) slice

    @classmethod
    def of(cls, entry: dict) -> Slice:
        return cls(**{**entry, "axes": [Axis(**a) for a in entry["axes"]]})


@dataclass
class LimitBasin:
    scenario: str
    kernel: str
    horizon_s: float
    rest_tolerance_deg: float
    rest_tolerance_deg_s: float
    kernel_cells: dict[str, int]  # by slice
    fraction_of_kernel: dict[str, dict[str, float | None]]  # slice -> mode -> share
    slices: dict[str, Slice]
    wall_s: float

    @classmethod
    def of(cls, basin: dict) -> LimitBasin:
        slices = {name: Slice.of(entry) for name, entry in basin["slices"].items()}
        return cls(**{**basin, "slices": slices})


_ROW_KEYS = ("angle_deg", "lip_bound_Ns", "flywheel_bound_Ns", "kernel_Ns", "kernel_capped",
             "upper_limit_Ns")  # fmt: skip


@dataclass
class PushRow:
    """One direction: the bounds (flywheel None: unbounded), the kernel's
    limit (capped: at least), and per mode the largest impulse survived
    running the scenario as it is and by the kernel's criterion (to rest)."""

    angle_deg: float
    lip_bound_Ns: float
    flywheel_bound_Ns: float | None
    kernel_Ns: float | None
    kernel_capped: bool
    upper_limit_Ns: float
    survived_Ns: dict[str, float | None]
    to_rest_Ns: dict[str, float | None]

    @classmethod
    def of(cls, row: dict) -> PushRow:
        by_mode = [k.removesuffix("_to_rest_Ns") for k in row if k.endswith("_to_rest_Ns")]
        known = {*_ROW_KEYS, *(f"{m}_Ns" for m in by_mode), *(f"{m}_to_rest_Ns" for m in by_mode)}
        if set(row) - known:
            raise KeyError(f"PushRow: unknown key(s) {sorted(set(row) - known)}")
        return cls(
            **{k: row[k] for k in _ROW_KEYS},
            survived_Ns={m: row[f"{m}_Ns"] for m in by_mode},
            to_rest_Ns={m: row[f"{m}_to_rest_Ns"] for m in by_mode},
        )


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
    kernel: str
    push: PushSpec
    rest_criterion: str
    flywheel: dict[str, Flywheel]  # by hip joint assumed a flywheel
    tolerance_Ns: float
    directions: list[PushRow]
    wall_s: float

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
            tol=tolerance_Ns[model], store=store / model, workers=workers,
        ))  # fmt: skip
    return HowClose(
        basin=LimitBasin.of(basin),
        pushes=pushes,
        thesis_push=_thesis_push(store / "thesis_push", workers),
    )


SECTION = "How close to the limit"


def _slice_numbers(name: str, entry: Slice, basin: LimitBasin) -> dict:
    fractions = basin.fraction_of_kernel[name]
    capture = entry.recovered.get("capture")
    lost = [
        f"({entry.axes[0].values[i]:g}, {entry.axes[1].values[j]:g})"
        for i, row in enumerate(entry.recovered.get("invariance", []))
        for j, cell in enumerate(row)
        if cell and not (capture if capture is not None else [[True] * len(row)] * len(row))[i][j]
    ]
    return {
        f"{name}: kernel cells (inner approx.)": (
            f"{basin.kernel_cells[name]} of {len(entry.kernel) ** 2}; the optimizer alone "
            f"finds {entry.trajopt_cells} ({entry.solves} solves, {entry.solve_s:.0f} s)"
        ),
        f"{name}: share of the kernel recovered": ", ".join(
            f"{mode} {share(v)}" for mode, v in fractions.items()
        ),
        f"{name}: cells Algorithm 2 recovers and capture does not": ", ".join(lost) or "none",
    }


def _slices_claim(basin: LimitBasin) -> Claim:
    numbers = {
        "recoverable": f"at rest within {basin.rest_tolerance_deg}° and "
        f"{basin.rest_tolerance_deg_s}°/s of the mean posture within {basin.horizon_s} s, "
        "every step admissible (ZMP on the sole, D ≥ D_min, joint rule)",
    }
    velocity_ok = True
    for name, entry in basin.slices.items():
        numbers.update(_slice_numbers(name, entry, basin))
        if name != "q1_q2" and (basin.fraction_of_kernel[name].get("capture") or 0.0) < 0.99:
            velocity_ok = False
    rest = basin.slices.get("q1_q2")
    if rest is not None and rest.static_zmp_inside is not None:
        numbers["q1_q2: Algorithm 2's set at rest = the static-ZMP set"] = (
            rest.recovered.get("invariance") == rest.static_zmp_inside
        )
    return Claim(
        SECTION,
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


def _push_row(r: PushRow) -> str:
    kernel, capture = r.kernel_Ns, r.survived_Ns.get("capture")
    fly = r.flywheel_bound_Ns
    return (
        f"LIP {r.lip_bound_Ns:.2f} | LIP+flywheel "
        f"{'unbounded' if fly is None else f'{fly:.2f}'} | kernel "
        f"{'n/a' if kernel is None else f'{kernel:.2f}'}"
        f"{' (at least: capped)' if r.kernel_capped else ''} | survived "
        f"(to rest): Algorithm 2 {fmt_ns(r.survived_Ns.get('invariance'))} "
        f"({fmt_ns(r.to_rest_Ns.get('invariance'))}), capture {fmt_ns(capture)} "
        f"({fmt_ns(r.to_rest_Ns.get('capture'))})"
    )


def _push_claim(model: str, table: PushTable) -> Claim:
    rows = {}
    ratios, rest_ratios, beyond_lip = [], [], []
    for r in table.directions:
        kernel, capture = r.kernel_Ns, r.survived_Ns.get("capture")
        to_rest = r.to_rest_Ns.get("capture")
        rows[f"{r.angle_deg:g}°"] = _push_row(r)
        if kernel and capture is not None:
            ratios.append(capture / kernel)
        if kernel and to_rest is not None:
            rest_ratios.append(to_rest / kernel)
        if kernel and kernel > r.lip_bound_Ns:
            beyond_lip.append(capture is not None and capture > r.lip_bound_Ns)
    rows["rest criterion"] = table.rest_criterion
    flywheel = {name: dataclasses.asdict(w) for name, w in table.flywheel.items()}
    rows["flywheel assumed"] = flywheel or "none (no hip joint above the ankle)"
    worst = min(ratios) if ratios else None
    rows["capture survived / kernel, worst direction"] = share(worst)
    rows["capture to rest / kernel, worst direction"] = share(
        min(rest_ratios) if rest_ratios else None
    )
    met = worst is not None and worst >= 0.9 and all(beyond_lip)
    return Claim(
        SECTION,
        f"{model}: the largest push per direction ({table.scenario}, at "
        f"{table.push.time_s} s on {table.push.body}): bounds, kernel, "
        "controllers. Target: capture survives at least 90 % of the kernel's limit, "
        "and beyond the LIP bound where the kernel is.",
        rows,
        [f"fig/fig_limit_push_{model}.png"],
        "new",
        ("target met" if met else "target NOT met")
        + f"; bisection tolerance {table.tolerance_Ns} N·s",
    )


def _thesis_push_claim(t: ThesisPush, pushes: dict[str, PushTable]) -> Claim:
    kernel, table = t.kernel, pushes.get(t.model)
    bound = None
    if table is not None:
        bound = next(
            (r.flywheel_bound_Ns for r in table.directions if r.angle_deg == t.angle_deg), None
        )
    if kernel["recoverable"]:
        verdict_text = (
            "the physics allows it: the kernel recovers it (certified), so the reconstructed "
            "robot could survive the thesis's push; falling there is the controller's weakness"
        )
    elif bound is not None and bound < t.impulse_Ns:
        verdict_text = "the physics rules it out: the LIP-plus-flywheel bound is below the push"
    else:
        verdict_text = "undecided: no recovery found, and no outer bound rules it out"
    return Claim(
        SECTION,
        f"The 'differs' verdict of §4.2 revisited: can the reconstructed 7-DOF robot recover "
        f"from the thesis's {t.impulse_Ns} N·s lateral push at all?",
        {
            "kernel (post-push state recoverable)": kernel["recoverable"],
            "kernel: how": kernel.get("reason") or "found and certified",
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
        _thesis_push_claim(n.thesis_push, n.pushes),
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


def draw_slices(basin: LimitBasin, path) -> None:
    """Each slice: the cells each controller recovers (filled markers, one
    colour per mode, drawn smallest set last) and the kernel's boundary."""
    from matplotlib.lines import Line2D

    names = list(basin.slices)
    fig, axes = plt.subplots(1, len(names), figsize=(5.2 * len(names), 4.8), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        _draw_slice(ax, basin.slices[name])
        ax.set_title(f"{name}: kernel {basin.kernel_cells[name]} cells", fontsize=10)
    handles, labels = axes[0][0].get_legend_handles_labels()
    handles.append(Line2D([], [], color="k", label="kernel boundary (inner approx.)"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    save(fig, path)


def _draw_slice(ax, entry: Slice) -> None:
    a, b = (np.array(axis.values) for axis in entry.axes)
    A, B = np.meshgrid(a, b, indexing="ij")
    kernel = np.array(entry.kernel, dtype=float)
    ax.scatter(A, B, s=4, c="0.85")
    sizes = {"nominal": 60, "capture": 38, "invariance": 18, "qp": 10}
    # Largest markers first, so every set shows.
    for mode in sorted(entry.recovered, key=lambda m: -sizes.get(m, 20)):
        mask = np.array(entry.recovered[mode], dtype=bool)
        colour, label = _style(mode, "k")
        ax.scatter(A[mask], B[mask], s=sizes.get(mode, 20), c=colour, label=label, alpha=0.8)
    trajopt = np.array(entry.source) == "trajopt"
    ax.scatter(A[trajopt], B[trajopt], s=30, marker="x", c="k", label="optimizer only")
    missed = np.array(entry.source) == "controller"
    ax.scatter(A[missed], B[missed], s=30, marker="+", c="r", label="controllers only")
    if len(a) > 1 and kernel.any() and not kernel.all():
        ax.contour(A, B, kernel, levels=[0.5], colors="k", linewidths=1.4)
    (xa, ya) = entry.axes
    ax.set_xlabel(f"{xa.name}(0) ({xa.unit})")
    ax.set_ylabel(f"{ya.name}(0) ({ya.unit})")


_BOUNDS = {  # field -> (label, colour)
    "lip_bound_Ns": ("LIP ankle bound m·ω·d", "0.85"),
    "flywheel_bound_Ns": ("LIP + flywheel bound", "0.65"),
    "kernel_Ns": ("kernel (inner approx.)", "0.1"),
}


def _push_series(rows: list[PushRow]) -> list[tuple]:
    """(label, values, colour, hatch) per bar of a direction: the bounds,
    the kernel, then per mode survived and to rest."""
    series = [
        (label, [getattr(r, key) for r in rows], colour, None)
        for key, (label, colour) in _BOUNDS.items()
    ]
    for mode in rows[0].to_rest_Ns:
        colour, name = _style(mode, "0.3")
        series.append((f"{name}, survived (scenario as it is)",
                       [r.survived_Ns.get(mode) for r in rows], colour, None))  # fmt: skip
        series.append((f"{name}, to rest", [r.to_rest_Ns.get(mode) for r in rows], colour, "//"))
    return series


def draw_push_table(table: PushTable, path) -> None:
    """Largest push per direction: bounds, kernel, controllers (bars)."""
    rows = table.directions
    series = _push_series(rows)
    fig, ax = plt.subplots(figsize=(1.6 + 1.9 * len(rows), 4.6))
    width = 0.8 / len(series)
    x = np.arange(len(rows))
    for i, (label, values, colour, hatch) in enumerate(series):
        values = [np.nan if v is None else v for v in values]
        offset = (i - (len(series) - 1) / 2) * width
        ax.bar(x + offset, values, width, label=label, color=colour, hatch=hatch,
               edgecolor="k", linewidth=0.4)  # fmt: skip
    ax.set_xticks(x, [f"{r.angle_deg:g}°" for r in rows])
    ax.set_ylabel("largest impulse (N·s)")
    ax.set_title(f"{table.scenario}: largest push per direction", fontsize=10)
    ax.legend(fontsize=7, loc="upper right")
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
