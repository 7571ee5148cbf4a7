"""Beyond the thesis (issue 24, item 5): recovery to rest after a push,
welded and on real ground. Per direction the push thresholds to rest of qp,
capture and recover, by the limit's own push jobs (limit.jobs: welded from
the kernel's post-push state, on the ground jobs.ground_to_rest) and its one
bisection (batch.bisection.bisect_together), beside what the limit certified
(its kernel, welded, the foot held through the pulse); and the thesis's
2.3 N·s lateral push replayed on the ground under recover with the momentum
observer (docs/method.md §15.1): the contact CoP against the controller's
ZMP, and the foot's tilt. The report's section "Recovery"."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_ivc.batch.bisection import bisect_together
from drake_ivc.batch.runner import run_tasks
from drake_ivc.experiments.declarations import Variant
from drake_ivc.experiments.experiment import Experiment
from drake_ivc.report.claims import Claim, fmt_ns, outcome, share
from drake_ivc.report.figures import plt, save
from drake_ivc.scenario import scenario_to_data

SCENARIO = "seven_dof_two_pushes"
PUSH = 1  # the thesis's second push: 2.3 N·s along +y at 3 s, 10 ms at the torso
LATERAL_DEG = 90.0
MODES = ("qp", "capture", "recover")
# recover as measured best on the ground (docs/method.md §15.1): the filter's
# margin 5 mm, the plan's 8 mm, the MPC at 100 Hz, the momentum observer, and
# the terminal velocity and posture weighed 10 times the default (chosen on
# single runs at 90° and 45°; the 8 directions measured after, §15.1).
RECOVER_GROUND = {
    "controller.mode": "recover",
    "controller.margin_m": 0.005,
    "controller.options": {
        "wrench_feedback": 2, "margin_m": 0.008, "period_s": 0.01, "terminal_v_weight": 1e4,
        "terminal_q_weight": 1e5,
    },
}  # fmt: skip
# Welded, recover runs with its defaults from the kernel's post-push state:
# that run has no pulse (the impulse is the kernel's Δv at its start), so a
# wrench sensor would measure nothing there, and the post-push state stays
# the kernel's (the scenario's own controller up to the push).
RECOVER_WELDED = "recover's defaults (margin 0.5 mm, 50 Hz, no wrench feedback)"
# The bracket's top: twice the thesis's push (sweep gains --to-rest's rule).
UPPER_NS = 4.6
# On the ground, "flat" (limit.jobs.GROUND_TILT_DEG's value).
FLAT_DEG = 0.5
GROUND_RUN = (
    "on the ground (limit/jobs.ground_to_rest): the scenario's own run up to the push (its "
    "dance and its earlier push, 2.6 N·s along x at 1 s, under the mode itself), the pulse "
    "(10 ms at the torso), the mean posture held from the push's time on "
    "(reference.hold_from_s); to rest: balanced, the foot in contact, tilted < 0.5° and its "
    "CoP on the sole within the contact geometry's tolerance (robots/ground.cop_tolerance: "
    "the 5 mm spheres' r sin 0.5° plus friction at the contact's depth, 43.7 µm) "
    "throughout, at rest at the end (n/a: not even 0 N·s)"
)
WELDED_RUN = (
    "welded (the limit's push job with a mode): from the kernel's post-push state (the "
    "scenario's own run to 3 s plus Δv), the mean posture held, at rest within the horizon "
    "(limit.kernel.recovered)"
)
KERNEL_ASSUMES = (
    "the limit's kernel is welded: the impulse is a velocity change Δv = M⁻¹Jᵀι with the "
    "foot held through the pulse (limit/jobs.post_push_state), so the weld returns whatever "
    "moment the pulse needs; a real sole returns at most its weight times its width"
)


@dataclass
class LimitAt:
    """What the limit experiment found at one direction (None: not computed
    in this preset)."""

    kernel_Ns: float | None  # the largest certified in
    kernel_finder: str | None
    outer_Ns: float | None  # the smallest certified out
    tolerance_Ns: float | None
    # The limit's single job at the thesis's push (its "thesis_push"): certified in?
    thesis_push_in: bool | None


@dataclass
class Direction:
    angle_deg: float
    limit: LimitAt
    welded_Ns: dict[str, float | None]  # by mode, to rest from the kernel's post-push state
    ground_Ns: dict[str, float | None]  # by mode, on the ground (jobs.ground_to_rest)
    capped: dict[str, bool]  # a bracket's top passed, welded or ground
    # By mode: the ground job's answer at the smallest impulse that failed
    # (what failed: the outcome, the CoP on the sole, the foot flat, at rest).
    ground_failed: dict[str, str]
    ground_failed_Ns: dict[str, float | None]  # that impulse (None: none failed)
    # The kernel for a real foot (limit/jobs.pulsed_push: the pulse inside the
    # transcription, the foot flat through it; the optimizer alone): the
    # largest certified in, and the smallest not found (unknown, not out).
    flat_foot_Ns: float | None = None
    flat_foot_unknown_Ns: float | None = None


@dataclass
class Thresholds:
    scenario: str
    push: int
    upper_Ns: float
    tolerance_Ns: float
    recover_ground: str  # recover's settings on the ground
    recover_welded: str
    directions: list[Direction]
    wall_s: float


@dataclass
class Replay:
    """The thesis's 2.3 N·s lateral push on the ground under recover with
    the momentum observer: the run's outcome, what the foot did through the
    pulse and after, and the traces the figure draws (1 kHz)."""

    duration_s: float  # asked (the quick preset's is short)
    outcome: str
    fall_reason: str | None
    fall_time_s: float | None
    pulse_start_s: float
    pulse_end_s: float
    max_tilt_in_pulse_deg: float
    tilt_at_pulse_end_deg: float
    max_tilt_deg: float
    flat_until_s: float | None  # the first time the tilt reaches FLAT_DEG (None: never)
    # The CoP's largest signed distance past an edge in the pulse (< 0: inside), m.
    cop_beyond_sole_in_pulse_m: float
    max_cop_zmp_gap_in_pulse_m: float
    # The same from the pulse's second step on (the feedback's Δw is one period old).
    max_cop_zmp_gap_after_first_step_m: float
    angular_impulse_Nms: float  # the pulse's, about the +y edge (J × the push point's height)
    sole_moment_impulse_Nms: float  # at most W × the sole's width × the pulse's length
    sole_y_m: list[float]  # the sole's lateral extent (min, max), m
    sole_x_m: list[float]
    t: list[float]
    cop_x: list[float]
    cop_y: list[float]
    zmp_x: list[float]
    zmp_y: list[float]
    tilt_deg: list[float]


@dataclass
class Recovery:
    thresholds: Thresholds | None  # None: not measured in this preset
    replay: Replay


def _none_or(value) -> float | None:
    return None if value is None else float(value)


def replay_scenario(duration_s: float | None = None):
    """The thesis's two pushes on the ground under recover (RECOVER_GROUND);
    ``duration_s`` shortens it."""
    changes = {**RECOVER_GROUND, "robot.contact": "ground"}
    if duration_s is not None:
        changes["duration_s"] = duration_s
    return Variant(SCENARIO, changes).build()


def replay_of(result) -> Replay:
    """The Replay of a run of replay_scenario."""
    from drake_ivc.systems.foot_sensor import FootReading

    scenario, logs = result.scenario, result.logs
    t = np.asarray(logs["t"])
    foot = FootReading(np.asarray(logs["foot"]).T)
    tilt = np.asarray(foot.tilt_deg, float)
    cop = np.column_stack([foot.cop_x, foot.cop_y])
    zmp = np.asarray(logs["zmp_applied"], float)
    p = scenario.pushes[PUSH]
    t0, t1 = p.time_s, p.time_s + p.duration_s
    pulse = (t >= t0 - 1e-9) & (t < t1 - 1e-9)
    sole = result.balance.robot.sole
    beyond = np.max(sole.h(cop[pulse]), axis=1)
    gap = np.linalg.norm(cop[pulse] - zmp[pulse], axis=1)
    flat_until = np.flatnonzero(tilt >= FLAT_DEG)
    # The pulse's angular impulse about the +y edge: |J| times the push
    # point's height (at the pulse's start) over the sole.
    plant = result.balance.plant
    context = plant.CreateDefaultContext()
    k0 = int(np.argmin(np.abs(t - t0)))
    plant.SetPositions(context, logs["q"][k0])
    frame = plant.GetBodyByName(p.body).body_frame()
    p_WQ = plant.CalcPointsPositions(
        context, frame, np.asarray(p.p_BoBq_B, float).reshape(3, 1), plant.world_frame()
    )[:, 0]
    weight = plant.CalcTotalMass(context) * 9.81
    polygon = np.asarray(scenario.robot.sole_polygon, float)
    width = float(polygon[:, 1].max() - polygon[:, 1].min())
    impulse = float(np.linalg.norm(p.impulse_Ns))

    def listed(a):
        return [float(x) for x in a]

    return Replay(
        duration_s=scenario.duration_s, outcome=result.summary["outcome"],
        fall_reason=result.summary["fall_reason"], fall_time_s=result.summary["fall_time_s"],
        pulse_start_s=t0, pulse_end_s=t1,
        max_tilt_in_pulse_deg=float(tilt[pulse].max()),
        tilt_at_pulse_end_deg=float(tilt[min(int(np.searchsorted(t, t1 - 1e-9)), len(t) - 1)]),
        max_tilt_deg=float(tilt.max()),
        flat_until_s=float(t[flat_until[0]]) if flat_until.size else None,
        cop_beyond_sole_in_pulse_m=float(beyond.max()),
        max_cop_zmp_gap_in_pulse_m=float(gap.max()),
        max_cop_zmp_gap_after_first_step_m=float(gap[1:].max()),
        angular_impulse_Nms=impulse * float(p_WQ[2]),
        sole_moment_impulse_Nms=weight * width * p.duration_s,
        sole_y_m=[float(polygon[:, 1].min()), float(polygon[:, 1].max())],
        sole_x_m=[float(polygon[:, 0].min()), float(polygon[:, 0].max())],
        t=listed(t), cop_x=listed(cop[:, 0]), cop_y=listed(cop[:, 1]),
        zmp_x=listed(zmp[:, 0]), zmp_y=listed(zmp[:, 1]), tilt_deg=listed(tilt),
    )  # fmt: skip


def _smallest_failed(asked: dict, mode: str, k: int) -> float | None:
    failed = [
        J for (m, where, kk, J), a in asked.items()
        if m == mode and where == "ground" and kk == k and not a.get("recoverable")
    ]  # fmt: skip
    return min(failed) if failed else None


def _failed(asked: dict, mode: str, k: int) -> str:
    """The ground answer at the smallest impulse that failed, in words."""
    failed = sorted(
        (J, a) for (m, where, kk, J), a in asked.items()
        if m == mode and where == "ground" and kk == k and not a.get("recoverable")
    )  # fmt: skip
    if not failed:
        return "none failed"
    J, a = failed[0]
    beyond = a.get("max_cop_beyond_sole_m")
    return (
        f"{J:.3f} N·s: {a.get('outcome')}, CoP on the sole throughout {a.get('cop_inside')}"
        + ("" if beyond is None else f" (at most {1e6 * beyond:.1f} µm past an edge)")
        + f", flat {a.get('flat')} (largest tilt {a.get('max_foot_tilt_deg', float('nan')):.2f}°)"
        f", at rest {a.get('at_rest')}"
        + (", failed before the push" if a.get("failed_before_push") else "")
    )


def _thresholds(angles_deg, tolerance_Ns, limit: dict, store, workers) -> Thresholds:
    """Each mode's largest impulse to rest per direction, welded and on the
    ground, by the limit's push jobs and bisect_together."""
    import time

    from drake_ivc.limit.jobs import job_task

    start = time.perf_counter()
    base = Variant(SCENARIO).build()
    ground_recover = Variant(SCENARIO, RECOVER_GROUND).build()
    keys = list(range(len(angles_deg)))
    found, asked = {}, {}

    def push_answers(data, items, extra: dict, what: str) -> list[dict]:
        """The limit's push jobs at (direction k, impulse J) with ``extra``."""
        tasks = [
            job_task(data, {"kind": "push", "push": PUSH, "angle_deg": angles_deg[k],
                            "impulse_Ns": float(J), **extra})
            for k, J in items
        ]  # fmt: skip
        return run_tasks(tasks, store=store, workers=workers, description=f"recovery: {what}")

    for mode in MODES:
        for where in ("welded", "ground"):
            # The scenario's own data (the kernel's post-push state) but for
            # recover on the ground, whose options the run needs from t = 0.
            on_ground = where == "ground"
            data = scenario_to_data(ground_recover if on_ground and mode == "recover" else base)

            def passes(items, label, mode=mode, data=data, on_ground=on_ground, where=where):
                extra = {"mode": mode, **({"ground": True} if on_ground else {})}
                answers = push_answers(data, items, extra, f"{mode} to rest, {where} ({label})")
                for (k, J), answer in zip(items, answers, strict=True):
                    asked[(mode, where, k, float(J))] = answer
                return [bool(a.get("recoverable")) for a in answers]

            found[(mode, where)] = bisect_together(keys, UPPER_NS, tolerance_Ns, passes)
    data = scenario_to_data(base)

    def flat_passes(items, label):
        answers = push_answers(
            data, items, {"pulsed": True}, f"the kernel for a real foot ({label})"
        )
        ok = [bool(a.get("optimizer_alone")) for a in answers]
        for (k, J), passed in zip(items, ok, strict=True):
            if not passed:
                flat_unknown[k] = min(flat_unknown.get(k, math.inf), float(J))
        return ok

    flat_unknown: dict[int, float] = {}
    flat = bisect_together(keys, UPPER_NS, tolerance_Ns, flat_passes)
    directions = []
    for k, angle in enumerate(angles_deg):
        at = limit.get(f"{angle:g}") or {}
        directions.append(
            Direction(
                angle_deg=float(angle),
                limit=LimitAt(
                    kernel_Ns=_none_or(at.get("kernel_Ns")),
                    kernel_finder=at.get("kernel_finder"),
                    outer_Ns=_none_or(at.get("outer_Ns")),
                    tolerance_Ns=_none_or(at.get("tolerance_Ns")),
                    thesis_push_in=at.get("thesis_push_in"),
                ),  # fmt: skip
                welded_Ns={m: found[(m, "welded")][k][0] for m in MODES},
                ground_Ns={m: found[(m, "ground")][k][0] for m in MODES},
                capped={
                    m: bool(found[(m, "welded")][k][1] or found[(m, "ground")][k][1]) for m in MODES
                },
                ground_failed={m: _failed(asked, m, k) for m in MODES},
                ground_failed_Ns={m: _smallest_failed(asked, m, k) for m in MODES},
                flat_foot_Ns=flat[k][0],
                flat_foot_unknown_Ns=flat_unknown.get(k),
            )
        )
    return Thresholds(
        scenario=SCENARIO, push=PUSH, upper_Ns=UPPER_NS, tolerance_Ns=tolerance_Ns,
        recover_ground=f"{RECOVER_GROUND}", recover_welded=RECOVER_WELDED,
        directions=directions, wall_s=time.perf_counter() - start,
    )  # fmt: skip


def compute(
    *, angles_deg, tolerance_Ns, replay_duration_s, limit: dict, store, workers=None
) -> tuple[Recovery, dict]:
    from drake_ivc.simulation import simulate

    thresholds = (
        _thresholds(list(angles_deg), tolerance_Ns, limit, store, workers) if angles_deg else None
    )
    run = simulate(replay_scenario(replay_duration_s))
    return Recovery(thresholds=thresholds, replay=replay_of(run)), {"replay": run}


SECTION = "Recovery"


def _limit_text(at: LimitAt) -> str:
    if at.kernel_Ns is not None:
        return (
            f"kernel (welded) {fmt_ns(at.kernel_Ns)} N·s ({at.kernel_finder}, bisected to "
            f"{at.tolerance_Ns:g}), certified out from {fmt_ns(at.outer_Ns)} N·s"
        )
    if at.thesis_push_in is not None:
        return "kernel (welded) not bisected in this preset; the limit's job at 2.3 N·s: " + (
            "certified in, so kernel_Ns ≥ 2.3" if at.thesis_push_in else "unknown"
        )
    return "kernel not computed in this preset"


def _thresholds_claim(th: Thresholds) -> Claim:
    numbers = {
        "the kernel assumes": KERNEL_ASSUMES, "welded criterion": WELDED_RUN,
        "ground criterion": GROUND_RUN,
    }  # fmt: skip
    ratios, flat_ratios = [], []
    for d in th.directions:
        key = f"{d.angle_deg:g}°"
        numbers[f"{key}: limit"] = _limit_text(d.limit)
        for m in MODES:
            capped = " (capped: the bracket's top passed)" if d.capped[m] else ""
            numbers[f"{key}: {m} to rest, welded / ground (N·s)"] = (
                f"{fmt_ns(d.welded_Ns[m])} / {fmt_ns(d.ground_Ns[m])}{capped}"
            )
            numbers[f"{key}: {m} on the ground, the smallest impulse that failed"] = (
                d.ground_failed[m]
            )
        numbers[f"{key}: the kernel for a real foot (N·s)"] = (
            f"certified in up to {fmt_ns(d.flat_foot_Ns)}, not found at "
            f"{fmt_ns(d.flat_foot_unknown_Ns)} (unknown, not out)"
        )
        lo, hi = d.ground_Ns["recover"], d.ground_failed_Ns["recover"]
        if d.flat_foot_Ns and hi is not None:
            low = 0.0 if lo is None else lo / d.flat_foot_Ns
            flat_ratios.append((key, f"[{fmt_ns(lo)}, {fmt_ns(hi)}) / {fmt_ns(d.flat_foot_Ns)} "
                                f"N·s: {share(low)} or more", low))  # fmt: skip
        kernel = d.limit.kernel_Ns
        bracket = f"[{fmt_ns(lo)}, {fmt_ns(hi)})"
        if kernel and hi is not None:
            low = 0.0 if lo is None else lo / kernel
            ratios.append((key, f"{bracket} N·s: {share(low)} to {share(hi / kernel)}", low))
        elif d.limit.thesis_push_in and d.angle_deg == LATERAL_DEG and hi is not None:
            # kernel_Ns ≥ 2.3: the share is below hi / 2.3.
            ratios.append((key, f"{bracket} N·s: below {share(hi / 2.3)} (kernel ≥ 2.3)", None))
    numbers["recover's settings, ground"] = th.recover_ground
    numbers["recover's settings, welded"] = th.recover_welded
    numbers["bracket, tolerance (N·s)"] = f"[0, {th.upper_Ns:g}], {th.tolerance_Ns:g}"
    numbers["recover's ground threshold (passed, failed) / the welded kernel"] = {
        key: text for key, text, _ in ratios
    } or "no kernel in this preset"
    numbers["recover's ground threshold / the kernel for a real foot (both certified)"] = {
        key: text for key, text, _ in flat_ratios
    } or "no kernel for a real foot in this preset"
    lateral = next((d for d in th.directions if d.angle_deg == LATERAL_DEG), None)
    how = []
    if lateral is not None:
        failed = lateral.ground_failed_Ns
        under = [m for m in MODES if failed[m] is not None and failed[m] <= 2.3 + 1e-9]
        how.append(
            f"lateral, on the ground: {len(under)} of {len(MODES)} modes ({', '.join(under)}) "
            "failed at an impulse at or below the thesis's 2.3 N·s; recover passed "
            f"{fmt_ns(lateral.ground_Ns['recover'])} and failed {fmt_ns(failed['recover'])} N·s "
            f"(welded: passed {fmt_ns(lateral.welded_Ns['recover'])})"
        )
    met = bool(ratios) and all(low is not None and low >= 0.9 for _, _, low in ratios)
    how.append(
        "issue 24's target (recover on the ground ≥ 90 % of the welded kernel in each "
        "direction): " + ("met" if met else "NOT met")
    )
    if flat_ratios:
        worst = min(low for _, _, low in flat_ratios)
        how.append(
            f"against the kernel for a real foot (the pulse modelled), recover's ground "
            f"threshold reaches {share(worst)} or more in the worst direction"
        )
    return Claim(
        SECTION,
        f"{th.scenario}: the largest push per direction (at the torso, 10 ms) that each mode "
        "brings to rest, welded (from the kernel's post-push state) and on real ground (the "
        "pulse itself, the foot flat and its CoP on the sole throughout), against the limit's "
        "welded kernel.",
        numbers,
        ["fig/fig_recovery_thresholds.png"],
        "new",
        "; ".join(how),
    )


def _shortened(r: Replay) -> bool:
    """The quick preset's replay: ended before the scenario's own end, not by a fall."""
    return r.fall_time_s is None and r.duration_s < Variant(SCENARIO).build().duration_s


def _replay_claim(r: Replay) -> Claim:
    shortened = _shortened(r)
    numbers = {
        "run": f"{SCENARIO} on the ground, {RECOVER_GROUND}"
        + (f", shortened to {r.duration_s:g} s" if shortened else ""),
        "outcome": outcome(r),
        "pulse (s)": f"{r.pulse_start_s:g} to {r.pulse_end_s:g}",
        "largest tilt in the pulse / at its end (deg)": (
            f"{r.max_tilt_in_pulse_deg:.3f} / {r.tilt_at_pulse_end_deg:.3f}"
        ),
        "contact CoP past the sole's edge in the pulse (mm; < 0: inside)": (
            1000 * r.cop_beyond_sole_in_pulse_m
        ),
        "contact CoP to the controller's ZMP (its map corrected by the feedback), largest in "
        "the pulse / from its second step on (mm)": (
            f"{1000 * r.max_cop_zmp_gap_in_pulse_m:.1f} / "
            f"{1000 * r.max_cop_zmp_gap_after_first_step_m:.1f}"
        ),
        f"foot flat (tilt < {FLAT_DEG}°) until (s)": (
            "throughout" if r.flat_until_s is None else f"{r.flat_until_s:.3f}"
        ),
        "largest tilt in the run (deg)": r.max_tilt_deg,
        "the pulse's angular impulse about the +y edge (N·m·s)": r.angular_impulse_Nms,
        "the most a flat sole returns in the pulse, W × width × 10 ms (N·m·s)": (
            r.sole_moment_impulse_Nms
        ),
    }
    flat = r.max_tilt_in_pulse_deg < FLAT_DEG and r.cop_beyond_sole_in_pulse_m <= 1e-6
    how = (
        ("the foot stays flat with its CoP on the sole through the pulse"
         if flat else "the foot does NOT stay flat through the pulse")
        + f"; then {outcome(r)}: the angular impulse is "
        f"{r.angular_impulse_Nms / r.sole_moment_impulse_Nms:.0f} times what the sole can "
        "return during the pulse, so the robot keeps it"
    )  # fmt: skip
    figures = ["fig/fig_recovery_replay.png"]
    if not shortened:
        figures.append("replay_recovery_ground.html")
    return Claim(
        SECTION,
        "The thesis's 2.3 N·s lateral push (with its first push) on real ground under recover "
        "with the momentum observer (wrench_feedback 2): the contact CoP against the "
        "controller's ZMP, and the foot's tilt.",
        numbers,
        figures,
        "new",
        how,
    )


def claims(r: Recovery, needed) -> list[Claim]:
    out = [] if r.thresholds is None else [_thresholds_claim(r.thresholds)]
    return [*out, _replay_claim(r.replay)]


def figures(r: Recovery, runs: dict, folder) -> None:
    folder = Path(folder)
    if r.thresholds is not None:
        _thresholds_figure(r.thresholds, folder / "fig_recovery_thresholds.png")
    _replay_figure(r.replay, folder / "fig_recovery_replay.png")
    if "replay" in runs and not _shortened(r.replay):
        from drake_ivc.report.replay import write_replay

        write_replay(runs["replay"], folder.parent / "replay_recovery_ground.html")


def _thresholds_figure(th: Thresholds, path) -> None:
    from drake_ivc import modes

    rows = th.directions
    series = [("kernel (welded, foot held)", [d.limit.kernel_Ns for d in rows], "#a6dba0", None),
              ("kernel for a real foot (pulse modelled)", [d.flat_foot_Ns for d in rows],
               "#5aae61", "..")]  # fmt: skip
    for m in MODES:
        colour = modes.get(m).style.colour
        series.append((f"{m}, welded", [d.welded_Ns[m] for d in rows], colour, None))
        series.append((f"{m}, ground", [d.ground_Ns[m] for d in rows], colour, "//"))
    fig, ax = plt.subplots(figsize=(max(7.0, 2.0 + 2.2 * len(rows)), 5.4))
    width = 0.8 / len(series)
    x = np.arange(len(rows))
    for i, (label, values, colour, hatch) in enumerate(series):
        at = x + (i - (len(series) - 1) / 2) * width
        ax.bar(at, [np.nan if v is None else v for v in values], width, label=label,
               color=colour, hatch=hatch, edgecolor="k", linewidth=0.4, alpha=0.85)  # fmt: skip
        for where, v in zip(at, values, strict=True):
            if v is None:  # not even 0 N·s (or, for the kernel, not bisected here)
                ax.text(where, 0.02, "n/a", rotation=90, ha="center", va="bottom", fontsize=7)
    certified = any(d.limit.thesis_push_in for d in rows)
    ax.axhline(2.3, color="0.3", ls=":", lw=1, label="the thesis's 2.3 N·s" + (
        ": certified in at 90° (welded, the limit's job)" if certified else ""))  # fmt: skip
    ax.set_xticks(x, [f"{d.angle_deg:g}°" for d in rows])
    ax.set_ylabel(f"largest impulse to rest (N·s, ± {th.tolerance_Ns:g})")
    ax.set_title(f"{th.scenario}: to rest after a push at the torso", fontsize=10)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=3)
    fig.tight_layout()
    save(fig, path)


def _replay_figure(r: Replay, path) -> None:
    t = np.asarray(r.t)
    fig, axes = plt.subplots(3, 2, figsize=(12, 8), sharex="col")
    near = (t >= r.pulse_start_s - 0.03) & (t <= r.pulse_end_s + 0.15)
    for column, mask in enumerate((np.ones_like(t, dtype=bool), near)):
        for row, (name, cop, zmp, edges) in enumerate(
            (("y", r.cop_y, r.zmp_y, r.sole_y_m), ("x", r.cop_x, r.zmp_x, r.sole_x_m))
        ):
            ax = axes[row, column]
            ax.plot(t[mask], 1000 * np.asarray(cop)[mask], lw=0.9, label=f"contact CoP {name}")
            ax.plot(t[mask], 1000 * np.asarray(zmp)[mask], lw=0.9, ls="--",
                    label=f"controller's ZMP {name}")  # fmt: skip
            for edge in edges:
                ax.axhline(1000 * edge, color="0.4", lw=0.8, ls=":")
            ax.set_ylabel(f"{name} (mm; sole's extent dotted)")
            ax.legend(fontsize=7)
        ax = axes[2, column]
        ax.plot(t[mask], np.asarray(r.tilt_deg)[mask], lw=0.9, color="tab:red")
        ax.axhline(FLAT_DEG, color="0.4", lw=0.8, ls=":")
        ax.set_ylabel("foot tilt (deg)")
        ax.set_xlabel("t (s)")
        for a in axes[:, column]:
            a.axvspan(r.pulse_start_s, r.pulse_end_s, color="orange", alpha=0.25)
    axes[0, 0].set_title(f"the whole run: {outcome(r)}", fontsize=9)
    axes[0, 1].set_title("around the 10 ms pulse (shaded)", fontsize=9)
    fig.suptitle("2.3 N·s lateral push on the ground, recover with the momentum observer",
                 fontsize=10)  # fmt: skip
    fig.tight_layout()
    save(fig, path)


# Per preset: the directions (deg), the bisection's tolerance (N·s) and the
# replay's length (s; None: the scenario's 8 s, which ends at the fall).
PLAN = {
    "quick": ((), 0.0, 3.2),
    "default": ((LATERAL_DEG,), 0.3, None),
    "full": (tuple(range(0, 360, 45)), 0.1, None),
}


def _limit_found(needed) -> dict:
    """What the limit experiment found on the 7-DOF, by direction ("90"):
    its push table's row where it has one, and its job at the thesis's push."""
    limit = needed.get("limit")
    if limit is None:
        return {}
    found = {}
    table = limit.pushes.get("seven_dof")
    for row in table.directions if table is not None else ():
        found[f"{row.angle_deg:g}"] = {
            "kernel_Ns": row.kernel_Ns, "kernel_finder": row.kernel_finder,
            "outer_Ns": row.outer_Ns, "tolerance_Ns": table.tolerance_Ns,
        }  # fmt: skip
    thesis = limit.thesis_push
    if thesis.model == "seven_dof":
        key = f"{thesis.angle_deg:g}"
        found.setdefault(key, {})["thesis_push_in"] = bool(thesis.kernel.get("recoverable"))
    return found


def _settings(preset, needed) -> dict:
    angles, tolerance, duration = PLAN[preset.name]
    return {
        "angles_deg": list(angles), "tolerance_Ns": tolerance,
        "replay_duration_s": duration, "limit": _limit_found(needed),
    }  # fmt: skip


EXPERIMENT = Experiment(
    name="recovery",
    scenarios=(SCENARIO,),
    settings=_settings,
    compute=compute,
    result=Recovery,
    claims=claims,
    figures=figures,
    needs=("limit",),
    sweeps=True,
)
