"""``drake-ivc reproduce``: every experiment of the registry, with our
figures, numbers and a verdict per claim, as report/index.html.

Each experiment's numbers are stored in report/data/<name>_<preset>.json
once it has finished (its figures first), with the key of everything that determines
them (provenance.py); a rerun reuses them only while that key is unchanged,
so an interrupted report resumes where it stopped and an edited controller
is recomputed. The sweeps inside store every finished run too.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import time
from pathlib import Path

from drake_ivc.errors import DrakeIvcError
from drake_ivc.experiments.registry import EXPERIMENTS, PRESETS, Experiment
from drake_ivc.io import write_json, write_text
from drake_ivc.report import figures
from drake_ivc.report.claims import all_claims
from drake_ivc.report.page import page

# Experiment name -> its figures, drawn from its results: (results, numbers, folder).
FIGURES = {
    "two_dof_runs": lambda results, numbers, folder: figures.two_dof_figures(
        results, folder / "fig"
    ),
    "basin": lambda results, numbers, folder: figures.basin_figure(
        numbers, folder / "fig" / "fig_4_17_basin.png"
    ),
    "seven_dof_runs": lambda results, numbers, folder: figures.seven_dof_figures(
        results, folder / "fig"
    ),
    "envelope": lambda results, numbers, folder: figures.push_envelope_figure(
        numbers, folder / "fig" / "fig_push_envelope.png"
    ),
    "controllers": lambda results, numbers, folder: figures.comparison_figure(
        numbers, folder / "fig" / "fig_controllers.png"
    ),
    "g1": lambda results, numbers, folder: figures.g1_figures(results, numbers, folder),
    "ground": lambda results, numbers, folder: figures.ground_figures(results, numbers, folder),
    "limit": lambda results, numbers, folder: figures.limit_figures(numbers, folder / "fig"),
}


def experiment_key(experiment: Experiment, settings: dict) -> str:
    """What determines an experiment's numbers: its settings, the resolved
    scenarios it varies and their models, the source of the experiment
    module's import closure (the report's own modules are not in it) and
    the versions."""
    from drake_ivc import provenance
    from drake_ivc.scenario import dump_scenario, load_scenario

    scenarios = {name: load_scenario(name) for name in experiment.scenarios}
    text = json.dumps(
        [
            experiment.name,
            settings,
            {name: dump_scenario(s) for name, s in scenarios.items()},
            {
                s.robot.model_file: provenance.model_digest(s.robot.model_file)
                for s in scenarios.values()
            },
            provenance.source_digest(_module(experiment).__name__),
            provenance.versions(),
        ],
        sort_keys=True,
    )
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def cached(folder: Path, name: str, key: str, compute, *, log, drawn: Path | None = None):
    """report/data/<name>.json (name with its preset) if it holds ``key``, else compute() (which
    returns the numbers, having drawn its figures) stored with the key.
    ``drawn``: a stamp file naming the key the figures on disk were drawn
    for (another preset's, or none, means: compute and draw again)."""
    path = folder / "data" / f"{name}.json"
    if path.is_file():
        stored = json.loads(path.read_text())
        figures_current = drawn is None or (drawn.is_file() and drawn.read_text() == key)
        if stored.get("_key") == key and figures_current:
            log(f"[{name}] done earlier, reusing {path}")
            return stored
        log(f"[{name}] stored result or its figures are stale: recomputing")
    log(f"[{name}] running ...")
    start = time.perf_counter()
    data = compute()
    data["_wall_s"] = time.perf_counter() - start
    data["_key"] = key
    write_json(path, data)
    if drawn is not None:
        write_text(drawn, key)
    log(f"[{name}] finished in {data['_wall_s']:.1f} s")
    return data


def _module(experiment: Experiment):
    return importlib.import_module(f"drake_ivc.experiments.{experiment.module}")


def _run(experiment: Experiment, settings: dict, folder: Path, workers):
    kwargs = dict(settings)
    if experiment.sweeps:
        kwargs.update(store=folder / "runs" / experiment.name, workers=workers)
    output = getattr(_module(experiment), experiment.compute)(**kwargs)
    numbers, results = output if isinstance(output, tuple) else (output, None)
    if experiment.name in FIGURES:
        FIGURES[experiment.name](results, numbers, folder)
    return numbers


def selected(only) -> list[Experiment]:
    """The registry's experiments named in ``only`` and those whose numbers
    they need, in the registry's order (all of them for None)."""
    if only is None:
        return list(EXPERIMENTS)
    by_name = {e.name: e for e in EXPERIMENTS}
    unknown = sorted(set(only) - set(by_name))
    if unknown:
        raise DrakeIvcError(f"unknown experiment(s) {unknown}; experiments: {', '.join(by_name)}")
    wanted, todo = set(), list(only)
    while todo:
        name = todo.pop()
        if name not in wanted:
            wanted.add(name)
            todo += by_name[name].needs
    return [e for e in EXPERIMENTS if e.name in wanted]


def reproduce(
    *,
    output,
    full: bool = False,
    preset: str | None = None,
    only=None,
    workers=None,
    log=print,
) -> list:
    """Runs (or resumes) every experiment (``only``: those named, and what
    they need; their claims alone) and writes output/index.html."""
    folder = Path(output)
    preset = preset or ("full" if full else "default")
    if preset not in PRESETS:
        raise DrakeIvcError(f"unknown preset {preset!r}; presets: {', '.join(PRESETS)}")
    experiments = selected(only)
    (folder / "fig").mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    numbers = {}
    times = {}
    for experiment in experiments:
        settings = experiment.settings(PRESETS[preset], numbers)
        key = experiment_key(experiment, settings)
        section_start = time.perf_counter()
        numbers[experiment.name] = cached(
            folder,
            f"{experiment.name}_{preset}",
            key,
            lambda e=experiment, s=settings: _run(e, s, folder, workers),
            log=log,
            drawn=folder / "fig" / f".{experiment.name}.key"
            if experiment.name in FIGURES
            else None,
        )
        # Its compute time when it ran (stored), and this call's time.
        times[experiment.name] = (
            numbers[experiment.name]["_wall_s"],
            time.perf_counter() - section_start,
        )
    claims = all_claims(numbers)
    meta = {
        "preset": preset,
        "experiments": ", ".join(numbers),
        "report wall time this call (s)": f"{time.perf_counter() - start:.1f}",
    }
    if "upright_limit" in numbers:
        meta["largest recovering upright start a (deg)"] = numbers["upright_limit"][
            "largest_recovering_a_deg"
        ]
    write_text(folder / "index.html", page(claims, meta, times))
    write_json(folder / "claims.json", [c.__dict__ for c in claims])
    log(f"wrote {folder / 'index.html'}")
    return claims
