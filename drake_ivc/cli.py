"""drake-ivc: the command line. Thin: it parses, calls the library, writes."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from drake_ivc import modes
from drake_ivc.errors import DrakeIvcError

# What ``reproduce --smoke`` computes (seconds, with the quick preset).
SMOKE_EXPERIMENTS = ("upright_limit", "basin")


def _add_scenario_args(p):
    p.add_argument("scenario", help="built-in scenario name (see 'list') or a YAML file")
    _add_overrides(p)


def _add_overrides(p):
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario key; VALUE is YAML (repeatable), e.g. controller.mode=basic",
    )


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="drake-ivc", description="Invariance-controlled one-foot balance on Drake."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the built-in scenarios")
    _add_run_commands(sub)
    _add_report_commands(sub)
    _add_pose(sub)
    for p in (*_add_sweep(sub), *_add_limit(sub)):
        p.add_argument("--output", type=Path, default=Path(f"out/{'_'.join(p.prog.split()[1:])}"))
        p.add_argument("--json", action="store_true", help="print the result as one JSON object")
        p.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
        p.add_argument("--scheduler", default=None, help="Dask scheduler address tcp://HOST:PORT")
    return parser


def _add_run_commands(sub) -> None:
    run = sub.add_parser("run", help="simulate a scenario")
    _add_scenario_args(run)
    run.add_argument("--output", type=Path, help="folder for logs (.npz), summary and figures")
    run.add_argument("--json", action="store_true", help="print the summary as one JSON object")

    diagram = sub.add_parser("diagram", help="render the wired diagram as SVG")
    _add_scenario_args(diagram)
    diagram.add_argument("--output", type=Path, required=True, help="the .svg file to write")


def _add_report_commands(sub) -> None:
    from drake_ivc.experiments import robot_registry
    from drake_ivc.experiments.declarations import PRESETS

    figures = sub.add_parser("figures", help="the thesis's figures for one robot")
    figures.add_argument("robot", choices=list(robot_registry.having("figures")))
    figures.add_argument("--output", type=Path, required=True, help="folder for the PNGs")
    figures.add_argument(
        "--falling-start-deg",
        type=float,
        default=12.0,
        help="where the figures show upright starts: the falling one (a, a), beside the "
        "recovering one",
    )
    reproduce = sub.add_parser("reproduce", help="every thesis experiment, as an HTML report")
    reproduce.add_argument("--output", type=Path, default=Path("report"))
    reproduce.add_argument("--full", action="store_true", help="the fine grids (slower)")
    reproduce.add_argument(
        "--preset", choices=list(PRESETS), default=None,
        help="how fine the sweeps are (--full is --preset full; quick: coarse, for checks)",
    )  # fmt: skip
    reproduce.add_argument(
        "--only", default=None, metavar="NAME,...",
        help="only these experiments (and those whose numbers they need), their claims alone",
    )  # fmt: skip
    reproduce.add_argument(
        "--smoke", action="store_true",
        help=f"seconds long: --preset quick --only {','.join(SMOKE_EXPERIMENTS)}",
    )  # fmt: skip
    reproduce.add_argument(
        "--workers", type=int, default=None, help="processes (default: all cores)"
    )

    bench = sub.add_parser("bench", help="speed and memory ratios against Drake's C++ floor")
    bench.add_argument("--json", action="store_true", help="print the results as one JSON object")
    bench.add_argument("--repeats", type=int, default=3)
    bench.add_argument("--skip-basin", action="store_true", help="skip the 41x41 basin timing")
    bench.add_argument(
        "--skip-limit", action="store_true", help="skip the 21x21 limit-of-balance slice timing"
    )
    bench.add_argument(
        "--smoke", action="store_true", help="seconds long: the 2-DOF once and the tapes check"
    )


def _add_pose(sub) -> None:
    pose = sub.add_parser(
        "pose", help="a statically balanced posture: the CoM over the sole's centroid"
    )
    _add_scenario_args(pose)
    pose.add_argument(
        "--fix",
        action="append",
        default=[],
        metavar="JOINT=DEG",
        help="hold a joint at an angle (repeatable), e.g. right_knee_joint=60",
    )
    pose.add_argument("--tolerance-mm", type=float, default=1.0, help="CoM to centroid, mm")


def _add_sweep(sub) -> tuple:
    """sweep basin and sweep push; --robot: the robots with that sweep's base."""
    from drake_ivc.experiments import robot_registry

    sweep = sub.add_parser("sweep", help="map where balance holds")
    sweep_sub = sweep.add_subparsers(dest="sweep", required=True)
    basin = sweep_sub.add_parser("basin", help="basin map over upright starts (fig. 4.17)")
    robots = list(robot_registry.having("basin"))
    basin.add_argument("--robot", default=robots[0], choices=robots)
    basin.add_argument("--grid", type=int, default=21, help="cells per axis")
    basin.add_argument("--range-deg", type=float, default=20.0, help="q(0) in [-R, R]^2")
    basin.add_argument("--controller", default="invariance", choices=modes.names())
    push = sweep_sub.add_parser("push", help="push envelope: impulse survived per direction")
    robots = list(robot_registry.having("envelope"))
    push.add_argument("--robot", default=robots[0], choices=robots)
    push.add_argument("--directions", type=int, default=16)
    push.add_argument("--tolerance", type=float, default=0.05, help="bisection tolerance, N·s")
    return basin, push, _add_robustness(sweep_sub), _add_gains(sweep_sub)


def _add_gains(sweep_sub):
    gains = sweep_sub.add_parser(
        "gains", help="tracking error and corrective share over a grid of kp, kd (and W)"
    )
    _add_scenario_args(gains)
    gains.add_argument("--kp", default="5,25,100,400", help="comma-separated kp, 1/s²")
    gains.add_argument("--kd", default="2.5,10,20,40", help="comma-separated kd, 1/s")
    gains.add_argument(
        "--weights", default=None, metavar="W1,W2,...;...",
        help="W diagonals separated by ';' (default: the scenario's own W)",
    )  # fmt: skip
    gains.add_argument(
        "--to-rest", nargs="?", const="", default=None, metavar="PUSHED_SCENARIO",
        help="per cell, the push thresholds to rest (the limit's criterion) of this scenario's "
        "last push (default: SCENARIO's own)",
    )  # fmt: skip
    gains.add_argument(
        "--to-rest-angles-deg", default=None, help="comma-separated push directions, deg "
        "(default: the push's own)",
    )  # fmt: skip
    gains.add_argument("--to-rest-tolerance-Ns", type=float, default=0.25,
                       help="the to-rest bisection's tolerance, N·s")  # fmt: skip
    gains.add_argument("--upright-limit", action="store_true",
                       help="per (kp, kd), the 2-DOF upright limit (thesis 4.1.2) too")  # fmt: skip
    gains.add_argument("--upright-tolerance-deg", type=float, default=0.5,
                       help="the upright limit's bisection tolerance, deg")  # fmt: skip
    return gains


def _add_robustness(sweep_sub):
    from drake_ivc.experiments.robustness import LEVELS

    robustness = sweep_sub.add_parser(
        "robustness",
        help="Monte-Carlo on the ground: balanced fraction per uncertainty level and margin",
    )
    _add_scenario_args(robustness)
    robustness.add_argument("--seeds", type=int, default=20, help="runs per (level, margin)")
    robustness.add_argument(
        "--levels", default=",".join(LEVELS), metavar="NAME,...",
        help=f"comma-separated levels of {', '.join(LEVELS)}",
    )  # fmt: skip
    robustness.add_argument(
        "--margins-mm", default="0,10,20", metavar="MM,...",
        help="comma-separated sole margins (controller.margin_m), mm",
    )  # fmt: skip
    robustness.add_argument(
        "--one-at-a-time-margin-mm", type=float, default=None,
        help="the margin of the one-at-a-time runs, mm (default: the smallest)",
    )  # fmt: skip
    robustness.add_argument(
        "--no-one-at-a-time", action="store_true", help="the combined levels only"
    )
    return robustness


def _add_limit(sub) -> tuple:
    from drake_ivc.experiments import robot_registry

    limit = sub.add_parser(
        "limit", help="the limit of balance: the recoverable set (viability kernel)"
    )
    limit_sub = limit.add_subparsers(dest="limit", required=True)
    limit_basin = limit_sub.add_parser(
        "basin", help="kernel and controllers on three slices (q1,q2), (q2,q2dot), (q1,q1dot)"
    )
    (slices_base, *_) = robot_registry.having("limit_basin").values()
    limit_basin.add_argument(
        "scenario", nargs="?", default=slices_base.scenario, help="built-in name or YAML file"
    )
    limit_basin.add_argument("--grid", type=int, default=21, help="cells per axis")
    limit_basin.add_argument("--range-deg", type=float, default=20.0, help="joint offsets, deg")
    limit_basin.add_argument(
        "--range-deg-s", type=float, default=120.0, help="joint speeds on the velocity slices"
    )
    limit_basin.add_argument(
        "--slices", default="q1_q2,q2_q2dot,q1_q1dot", help="comma-separated slice names"
    )
    limit_basin.add_argument(
        "--modes", default=None,
        help="comma-separated controller modes scored against the kernel (default: the modes "
        "compared with it, e.g. nominal,invariance,capture; recover may be added)",
    )  # fmt: skip
    limit_push = limit_sub.add_parser(
        "push", help="the largest recoverable push per direction, with bounds and controllers"
    )
    limit_push.add_argument("scenario", help="built-in name or YAML file (with a push)")
    limit_push.add_argument("--directions", type=int, default=8)
    limit_push.add_argument(
        "--angles-deg",
        default=None,
        help="comma-separated directions, deg (instead of --directions)",
    )
    limit_push.add_argument(
        "--tolerance", type=float, default=0.05, help="bisection tolerance, N·s"
    )
    limit_push.add_argument(
        "--push", type=int, default=-1, help="which of the scenario's pushes (default: the last)"
    )
    limit_push.add_argument(
        "--ground", action="store_true",
        help="each controller's to-rest threshold on real ground too (robot.contact: ground)",
    )  # fmt: skip
    limit_push.add_argument(
        "--flat-foot", action="store_true",
        help="the kernel for a real foot too: the pulse inside the transcription, the ZMP with "
        "the push force on the sole through it (the welded kernel holds the foot through it)",
    )  # fmt: skip
    for p in (limit_basin, limit_push):
        _add_overrides(p)
    return limit_basin, limit_push


def _cmd_reproduce(args) -> int:
    from drake_ivc.experiments.reproduce import reproduce

    preset, only = args.preset, args.only.split(",") if args.only else None
    if args.smoke:
        preset, only = "quick", list(SMOKE_EXPERIMENTS)
    claims = reproduce(
        output=args.output, full=args.full, preset=preset, only=only, workers=args.workers
    )
    for c in claims:
        print(f"  {c.verdict:10s} §{c.section} {c.claim}")
    return 0


def _cmd_bench(args) -> int:
    from drake_ivc.bench import run_benchmark

    result = run_benchmark(
        repeats=args.repeats,
        basin=not args.skip_basin,
        limit=not args.skip_limit,
        smoke=args.smoke,
        log=(lambda m: print(m, file=sys.stderr)) if args.json else print,
    )
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:36s} {value:.4g}" if isinstance(value, float) else f"{key:36s} {value}")
    if not result["matches_reference_tapes"]:
        print("error: the results differ from the reference tapes:", file=sys.stderr)
        for problem in result["tape_differences"]:
            print(f"  {problem}", file=sys.stderr)
        return 1
    return 0


def _cmd_sweep(args) -> int:
    from drake_ivc.experiments.sweeps import basin_map, push_envelope
    from drake_ivc.report.figures import basin_figure, push_envelope_figure

    if args.sweep == "robustness":
        return _cmd_robustness(args)
    if args.sweep == "gains":
        return _cmd_gains(args)
    common = dict(
        robot=args.robot,
        store=args.output / "runs",
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.json,
    )
    if args.sweep == "push":
        if args.directions < 1 or not args.tolerance > 0:
            raise DrakeIvcError("--directions must be >= 1 and --tolerance > 0")
        envelope = push_envelope(directions=args.directions, tol=args.tolerance, **common)
        return _write_sweep(
            args,
            envelope,
            "push_envelope",
            lambda e, path: push_envelope_figure(
                e["theta_deg"], e["invariance_Ns"], e["nominal_zmp_inside_Ns"], e["lip_bound_Ns"],
                path,
            ),
            f"push envelope over {args.directions} directions",
        )  # fmt: skip
    if args.grid < 2 or not args.range_deg > 0:
        raise DrakeIvcError("--grid must be >= 2 and --range-deg > 0")
    basin = basin_map(
        grid=args.grid, range_deg=args.range_deg, controller=args.controller, **common
    )
    return _write_sweep(
        args,
        basin,
        "basin",
        lambda b, path: basin_figure(b["q1_deg"], b["q2_deg"], b["class"], path),
        f"basin {args.grid}x{args.grid}: {basin['counts']}",
    )


def _cmd_robustness(args) -> int:
    from drake_ivc.experiments.robustness import robustness_figure, robustness_sweep, study_of
    from drake_ivc.scenario import load_scenario

    try:
        margins = [float(m) / 1000 for m in args.margins_mm.split(",") if m.strip()]
    except ValueError:
        raise DrakeIvcError(f"--margins-mm: not numbers: {args.margins_mm!r}") from None
    oat = args.one_at_a_time_margin_mm
    study = robustness_sweep(
        load_scenario(args.scenario, args.overrides),
        seeds=args.seeds,
        levels=[name.strip() for name in args.levels.split(",") if name.strip()],
        margins_m=margins,
        one_at_a_time=not args.no_one_at_a_time,
        one_at_a_time_margin_m=None if oat is None else oat / 1000,
        store=args.output / "runs",
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.json,
    )
    typed = study_of(study)
    line = "; ".join(
        f"{c.level} @ {1000 * c.margin_m:g} mm: {c.balanced}/{c.seeds} balanced "
        f"[{c.balanced_interval[0]:.2f}, {c.balanced_interval[1]:.2f}], {c.flat} flat"
        for c in typed.cells
    )
    if typed.breaks_first is not None:
        line += f"; breaks first alone: {typed.breaks_first.error}"
    return _write_sweep(
        args, study, "robustness", lambda s, path: robustness_figure(study_of(s), path), line
    )


def _numbers(text: str, option: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise DrakeIvcError(f"{option}: not numbers: {text!r}") from None


def _cmd_gains(args) -> int:
    from drake_ivc.experiments.gains import ToRestSpec, gains_figure, gains_map
    from drake_ivc.scenario import load_scenario

    weights = None
    if args.weights:
        weights = [_numbers(w, "--weights") for w in args.weights.split(";")]
    base = load_scenario(args.scenario, args.overrides)
    to_rest = None
    if args.to_rest is not None:
        pushed = load_scenario(args.to_rest, args.overrides) if args.to_rest else base
        angles = args.to_rest_angles_deg
        to_rest = ToRestSpec(
            scenario=pushed,
            angles_deg=None if angles is None else tuple(_numbers(angles, "--to-rest-angles-deg")),
            tolerance_Ns=args.to_rest_tolerance_Ns,
        )
    result = gains_map(
        base,
        kp=_numbers(args.kp, "--kp"),
        kd=_numbers(args.kd, "--kd"),
        weights=weights,
        to_rest=to_rest,
        upright_tolerance_deg=args.upright_tolerance_deg if args.upright_limit else None,
        store=args.output / "runs",
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.json,
    )
    balanced = sum(c["outcome"] == "balanced" for c in result["cells"])
    return _write_sweep(
        args, result, "gains", gains_figure,
        f"gains: {balanced} of {len(result['cells'])} cells balanced",
    )  # fmt: skip


def _cmd_limit(args) -> int:
    from drake_ivc.experiments.how_close import LimitBasin, PushTable, draw_push_table, draw_slices
    from drake_ivc.limit.kernel import SLICES, limit_basin, limit_push
    from drake_ivc.scenario import load_scenario

    scenario = load_scenario(args.scenario, args.overrides)
    if scenario.robot.contact != "welded":
        raise DrakeIvcError("limit: the kernel is defined for the welded foot (robot.contact)")
    common = dict(
        store=args.output / "runs",
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.json,
    )
    if args.limit == "push":
        if not scenario.pushes:
            raise DrakeIvcError(f"limit push: scenario {scenario.name!r} has no push")
        if not -len(scenario.pushes) <= args.push < len(scenario.pushes):
            raise DrakeIvcError(f"--push: the scenario has {len(scenario.pushes)} push(es)")
        if args.directions < 1 or not args.tolerance > 0:
            raise DrakeIvcError("--directions must be >= 1 and --tolerance > 0")
        angles = None
        if args.angles_deg:
            try:
                angles = [float(a) for a in args.angles_deg.split(",")]
            except ValueError:
                raise DrakeIvcError(f"--angles-deg: not numbers: {args.angles_deg!r}") from None
        table = limit_push(
            scenario, directions=args.directions, angles_deg=angles, push=args.push,
            tol=args.tolerance, ground=args.ground, flat_foot=args.flat_foot, **common,
        )  # fmt: skip
        brackets = {
            f"{r['angle_deg']:g} deg": [r["kernel_Ns"], r["outer_Ns"]] for r in table["directions"]
        }
        return _write_sweep(
            args, table, "limit_push", lambda t, path: draw_push_table(PushTable.of(t), path),
            f"push limit per direction, [certified in, certified out] (N·s; None: not "
            f"found): {brackets}",
        )  # fmt: skip
    slices = tuple(s for s in args.slices.split(",") if s)
    unknown = [s for s in slices if s not in SLICES]
    if unknown or not slices:
        raise DrakeIvcError(f"--slices: unknown {unknown}; slices: {', '.join(SLICES)}")
    if args.grid < 2 or not args.range_deg > 0 or not args.range_deg_s > 0:
        raise DrakeIvcError("--grid must be >= 2, --range-deg and --range-deg-s > 0")
    modes = None
    if args.modes is not None:
        from drake_ivc import modes as mode_registry

        modes = tuple(m for m in args.modes.split(",") if m)
        unknown = [m for m in modes if m not in mode_registry.names()]
        if unknown or not modes:
            raise DrakeIvcError(
                f"--modes: unknown {unknown}; modes: {', '.join(mode_registry.names())}"
            )
    basin = limit_basin(
        scenario, grid=args.grid, range_deg=args.range_deg, range_deg_s=args.range_deg_s,
        slices=slices, modes=modes, **common,
    )  # fmt: skip
    return _write_sweep(
        args, basin, "limit_basin", lambda b, path: draw_slices(LimitBasin.of(b), path),
        "verdicts: " + "; ".join(
            f"{name} {e['in']} in, {e['out']} out, {e['unknown']} unknown"
            for name, e in basin["slices"].items()
        ) + f"; share of the optimizer's own in-cells recovered: {basin['fraction_of_kernel']}",
    )  # fmt: skip


def _write_sweep(args, result: dict, name: str, figure, summary: str) -> int:
    """NAME.json and NAME.png in --output; the JSON or a summary line on stdout."""
    from drake_ivc.io import write_json

    write_json(args.output / f"{name}.json", result)
    figure(result, args.output / f"{name}.png")
    print(json.dumps(result) if args.json else f"{summary}; wrote {args.output}")
    return 0


def _cmd_pose(args) -> int:
    from pydrake.systems.framework import DiagramBuilder

    from drake_ivc.robots.builder import add_robot
    from drake_ivc.robots.pose import balanced_posture
    from drake_ivc.robots.start import check_posture
    from drake_ivc.scenario import bind, load_scenario

    scenario = load_scenario(args.scenario, args.overrides)
    fixed = {}
    for item in args.fix:
        name, sep, value = item.partition("=")
        try:
            fixed[name.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep:
            raise DrakeIvcError(f"--fix expects JOINT=DEG, got {item!r}")
    robot = add_robot(DiagramBuilder(), robot=scenario.robot, gravity=scenario.gravity)
    guess = bind(scenario, robot.plant).q0
    tolerance_m = args.tolerance_mm / 1000
    posture = balanced_posture(robot, guess_q=guess, fixed_deg=fixed, tolerance_m=tolerance_m)
    # Its own constraints, or exit 2 naming the one missed.
    check_posture(robot, posture.q, com_offset_m=posture.com_offset_m, tolerance_m=tolerance_m)
    named = {k: v for k, v in posture.by_joint_deg.items() if abs(v) > 1e-6}
    print(f"# CoM {1000 * posture.com_offset_m:.2f} mm from the sole's centroid; lowest link")
    print(f"# {1000 * posture.lowest_link_z_m:.1f} mm above the ground (the fall rule's points)")
    print(f"initial_q_deg: {json.dumps(named)}")
    print(f"reference: {{offset_deg: {json.dumps(named)}}}")
    return 0


def _cmd_list(args) -> int:
    from drake_ivc.scenario import builtin_scenarios

    for name, path in sorted(builtin_scenarios().items()):
        first = path.read_text().splitlines()[0].lstrip("# ").strip()
        print(f"{name:24s} {first}")
    return 0


def _cmd_run(args) -> int:
    import numpy as np

    from drake_ivc.diagram import build_diagram
    from drake_ivc.io import write_json, write_npz, write_text
    from drake_ivc.robots.start import check_start
    from drake_ivc.scenario import bind, dump_scenario, load_scenario
    from drake_ivc.simulation import simulate

    scenario = load_scenario(args.scenario, args.overrides)
    balance = build_diagram(scenario)
    # A start no plant can begin from is refused, not run to a fall at 1 ms.
    check_start(balance.robot, bind(scenario, balance.plant).q0)
    result = simulate(scenario, balance=balance)
    if result.details["message"]:
        print(f"drake-ivc: run stopped: {result.details['message']}", file=sys.stderr)
    if args.output is not None:
        from drake_ivc.report.figures import run_figures

        # The joint columns' names (q, qdot, q_des, u, tau, ...), as details.json lists them.
        names = np.array(result.details["joint_names"])
        write_npz(args.output / "logs.npz", {**result.logs, "joint_names": names})
        write_json(args.output / "summary.json", result.summary)
        write_json(args.output / "details.json", result.details)
        write_text(args.output / "scenario.yaml", dump_scenario(scenario))
        run_figures(result, args.output)
    if args.json:
        print(json.dumps(result.summary))
    else:
        s = result.summary
        line = f"{s['scenario']}: {s['outcome']}"
        if s["fall_reason"]:
            line += f" ({s['fall_reason']} at {s['fall_time_s']:.3f} s)"
        line += (
            f"; ZMP left sole: {s['zmp_left_sole']}; corrective steps {s['corrective_steps']}"
            f"; {s['simulated_s']:.2f} s simulated in {s['wall_s']:.2f} s"
        )
        print(line)
    return 0


def _cmd_diagram(args) -> int:
    from drake_ivc.diagram import build_diagram
    from drake_ivc.io import write_text
    from drake_ivc.report.diagram_svg import render_svg
    from drake_ivc.scenario import load_scenario

    balance = build_diagram(load_scenario(args.scenario, args.overrides))
    write_text(args.output, render_svg(balance.diagram))
    print(f"wrote {args.output}")
    return 0


def _cmd_figures(args) -> int:
    """The report experiment that draws the robot's figures, run alone (its
    settings from the options it takes; no sweeps), into --output."""
    import inspect

    from drake_ivc.experiments import registry, robot_registry

    experiment = registry.get(robot_registry.get(args.robot).figures)
    options = {"falling_start_deg": args.falling_start_deg}
    taken = inspect.signature(experiment.compute).parameters
    result, runs = experiment.run(**{k: v for k, v in options.items() if k in taken})
    experiment.figures(result, runs, args.output)
    print(f"wrote figures to {args.output}")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    commands = {
        "list": _cmd_list,
        "run": _cmd_run,
        "diagram": _cmd_diagram,
        "figures": _cmd_figures,
        "reproduce": _cmd_reproduce,
        "sweep": _cmd_sweep,
        "limit": _cmd_limit,
        "pose": _cmd_pose,
        "bench": _cmd_bench,
    }
    try:
        return commands[args.command](args)
    except DrakeIvcError as e:
        print(f"drake-ivc: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        # An output path that cannot be written (a file where a folder goes,
        # no permission, a full disk).
        print(f"drake-ivc: error: cannot write: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
