"""Running many simulations: a local process pool (default) or a Dask
cluster, each finished run stored at once (atomic write) so that rerunning
the same command resumes without repeating finished runs."""

from __future__ import annotations

import functools
import json
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from drake_ivc.io import write_json


@dataclass(frozen=True)
class Task:
    """One simulation: a resolved scenario, carried as its YAML dump (Drake's
    config structs do not pickle; the dump round-trips every float exactly)."""

    scenario_yaml: str
    model_file: str

    @staticmethod
    def of(scenario) -> Task:
        from drake_ivc.scenario import dump_scenario

        return Task(scenario_yaml=dump_scenario(scenario), model_file=scenario.robot.model_file)

    @functools.cached_property
    def key(self) -> str:
        """provenance.run_key: changes whenever anything that decides the
        result does (scenario, model files, simulation source, versions)."""
        from drake_ivc.provenance import run_key

        return run_key(self.scenario_yaml, self.model_file)


def run_task(task: Task) -> dict:
    """Simulates one task; returns its summary (picklable, JSON-able)."""
    from drake_ivc.scenario import scenario_from_yaml
    from drake_ivc.simulation import simulate

    return simulate(scenario_from_yaml(task.scenario_yaml)).summary


def _stored(store: Path, task: Task):
    path = store / f"{task.key}.json"
    if path.is_file():
        return json.loads(path.read_text())["summary"]
    return None


def run_tasks(
    tasks: list[Task],
    *,
    store,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    description: str = "runs",
) -> list[dict]:
    """Summaries of every task, in order; finished ones are read from
    ``store`` (a folder), the rest run and are stored as they finish."""
    store = Path(store)
    store.mkdir(parents=True, exist_ok=True)
    results: dict[str, dict] = {}
    todo, queued = [], set()
    for task in tasks:
        done = _stored(store, task)
        if done is not None:
            results[task.key] = done
        elif task.key not in queued:
            todo.append(task)
            queued.add(task.key)
    bar = None
    if progress and todo:
        from tqdm import tqdm

        bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), desc=description, unit="run")

    def finish(task, summary):
        write_json(
            store / f"{task.key}.json",
            {"scenario": task.scenario_yaml, "summary": summary},
        )
        results[task.key] = summary
        if bar is not None:
            bar.update(1)

    if scheduler:
        _run_dask(todo, scheduler, finish)
    elif todo:
        workers = workers or os.cpu_count() or 1
        if workers == 1:
            for task in todo:
                finish(task, run_task(task))
        else:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                futures = {pool.submit(run_task, task): task for task in todo}
                for future in as_completed(futures):
                    finish(futures[future], future.result())
    if bar is not None:
        bar.close()
    return [results[task.key] for task in tasks]


def _run_dask(todo, scheduler, finish):
    from dask.distributed import Client
    from dask.distributed import as_completed as dask_completed

    with Client(scheduler) as client:
        futures = {client.submit(run_task, task, pure=False): task for task in todo}
        for future in dask_completed(list(futures)):
            finish(futures[future], future.result())


def run_scenarios(scenarios, *, store, **options) -> list[dict]:
    """run_tasks for a list of Scenario objects (options as run_tasks)."""
    return run_tasks([Task.of(s) for s in scenarios], store=store, **options)
