"""``drake-ivc reproduce``: every experiment of the registry, with our
figures, numbers and a verdict per claim, as report/index.html.

Each experiment's typed result is stored as report/data/<name>_<preset>.json
(its ``to_data``, with ``_key`` and ``_wall_s``) once it has finished (its
figures first), keyed by everything that determines it (provenance.py); a
rerun reads it back into the result's dataclass while that key is
unchanged, so an interrupted report resumes where it stopped and an edited
controller is recomputed. The sweeps inside store every finished run too.
"""

from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path

from drake_ivc.errors import DrakeIvcError
from drake_ivc.experiments.declarations import PRESETS
from drake_ivc.experiments.experiment import Experiment, from_data, to_data
from drake_ivc.experiments.registry import EXPERIMENTS
from drake_ivc.io import write_json, write_text
from drake_ivc.report.claims import in_report_order
from drake_ivc.report.page import page

# What only shows a result: outside every experiment's key.
SHOWN_ONLY = "drake_ivc.report"


def source_digest(experiment: Experiment) -> str:
    """A digest of the source of the import closure of the module that
    defines the experiment's ``compute`` (its result, figures and claims
    with it), leaving out what only shows (the report's shared modules); the
    source as this process runs it (provenance.source_bytes)."""
    from drake_ivc import provenance

    closure = provenance.import_closure(experiment.compute.__module__)
    files = {
        name: hashlib.sha256(provenance.source_bytes(path)).hexdigest()
        for name, path in sorted(closure.items())
        if not (name == SHOWN_ONLY or name.startswith(SHOWN_ONLY + "."))
    }
    return hashlib.sha256(json.dumps(files).encode()).hexdigest()


def experiment_key(experiment: Experiment, settings: dict) -> str:
    """What determines an experiment's result: its settings, the resolved
    scenarios it varies and their models, its module's source closure
    (source_digest) and the versions."""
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
            source_digest(experiment),
            provenance.versions(),
        ],
        sort_keys=True,
    )
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def cached(folder: Path, name: str, key: str, compute, *, log, drawn: Path | None = None):
    """report/data/<name>.json (name with its preset) if it holds ``key``, else compute() (which
    returns the data, having drawn its figures) stored with the key.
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


def run_experiment(experiment: Experiment, settings: dict, folder: Path, workers) -> dict:
    """Computes the experiment, checks its result (its type, and every
    field as it will read back), draws its figures into folder/fig and
    returns the result's data."""
    kwargs = dict(settings)
    if experiment.sweeps:
        kwargs.update(store=folder / "runs" / experiment.name, workers=workers)
    result, runs = experiment.run(**kwargs)
    data = to_data(result)
    checked = from_data(experiment.result, data)
    if experiment.figures is not None:
        experiment.figures(checked, runs, folder / "fig")
    return data


def read_result(experiment: Experiment, data: dict):
    """The typed result from its stored data (without _key, _wall_s)."""
    return from_data(experiment.result, {k: v for k, v in data.items() if not k.startswith("_")})


def selected(only) -> list[Experiment]:
    """The registry's experiments named in ``only`` and those they need, in
    the registry's order (all of them for None)."""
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


def _compute_all(experiments, preset: str, folder: Path, workers, log) -> tuple[dict, dict]:
    """Each experiment's typed result (computed or stored) and its times:
    (when it ran, this call)."""
    results, times = {}, {}
    for experiment in experiments:
        needed = {name: results[name] for name in experiment.needs}
        settings = experiment.settings(PRESETS[preset], needed)
        key = experiment_key(experiment, settings)
        start = time.perf_counter()
        data = cached(
            folder,
            f"{experiment.name}_{preset}",
            key,
            lambda e=experiment, s=settings: run_experiment(e, s, folder, workers),
            log=log,
            drawn=folder / "fig" / f".{experiment.name}.key" if experiment.figures else None,
        )
        results[experiment.name] = read_result(experiment, data)
        times[experiment.name] = (data["_wall_s"], time.perf_counter() - start)
    return results, times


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
    results, times = _compute_all(experiments, preset, folder, workers, log)
    claims = []
    for e in experiments:
        claims += e.claims(results[e.name], {name: results[name] for name in e.needs})
    claims = in_report_order(claims)
    meta = {
        "preset": preset,
        "experiments": ", ".join(results),
        "report wall time this call (s)": f"{time.perf_counter() - start:.1f}",
    }
    for e in experiments:
        if e.meta is not None:
            meta.update(e.meta(results[e.name]))
    write_text(folder / "index.html", page(claims, meta, times))
    write_json(folder / "claims.json", [c.__dict__ for c in claims])
    log(f"wrote {folder / 'index.html'}")
    return claims
