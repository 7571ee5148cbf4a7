"""Running many simulations: a local process pool (default) or a Dask
cluster, each finished run stored at once (atomic write) so that rerunning
the same command resumes without repeating finished runs.

Memory stays flat: a worker builds one diagram per scenario structure
(diagram.structure_key) and runs every task of that structure on a fresh
context of it, instead of building (and, through Drake's Python systems,
leaking about 1.5 MB) per run; and pool workers are recycled after
``max_tasks_per_child`` tasks, so that whatever still leaks stays bounded.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import gc
import importlib
import json
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from drake_ivc import modes
from drake_ivc.batch.cache import WorkerCache
from drake_ivc.batch.progress import progress as progress_bar
from drake_ivc.io import write_json
from drake_ivc.modes import register as register_mode

# Pool workers are replaced after this many tasks (None: never).
MAX_TASKS_PER_CHILD = 400
# BLAS/OpenMP threads per worker: one task at a time, one thread each.
_ONE_THREAD = {v: "1" for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}


@dataclass(frozen=True)
class Task:
    """One simulation: a resolved scenario as plain data
    (scenario.scenario_to_data: picklable, JSON-able, floats exact); with a
    ``job`` (plain data too), a job of another kind on that scenario instead,
    run by ``job_runner``: ``"module:function"``, called as
    ``function(scenario, job)`` and returning the summary to store. The kind
    is named by its owner (limit/jobs.py's JOB_RUNNER), never known here: a
    spawned or Dask worker imports it by that path, and the module's source
    is in the task's key. ``mode_modules``: the controller modes registered by
    import path beyond the built-in ones (drake_ivc.modes), which the worker
    registers first; their source is in the key too."""

    scenario: dict
    job: dict | None = None
    job_runner: str | None = None
    mode_modules: tuple[str, ...] = dataclasses.field(default_factory=modes.external_modules)

    def __post_init__(self):
        if (self.job is None) != (self.job_runner is None):
            raise ValueError("Task: a job needs its job_runner, and a job_runner a job")

    @staticmethod
    def of(scenario) -> Task:
        from drake_ivc.scenario import scenario_to_data

        return Task(scenario=scenario_to_data(scenario))

    @functools.cached_property
    def key(self) -> str:
        """provenance.run_key: changes whenever anything that decides the
        result does (scenario, model files, simulation source, versions)."""
        from drake_ivc.provenance import module_digest, run_key

        model_file = self.scenario["robot"]["model_file"]
        extra = (
            {"modes": {m: module_digest(m) for m in self.mode_modules}}
            if self.mode_modules
            else None
        )
        if self.job is None:
            text = json.dumps(self.scenario if extra is None else [self.scenario, extra],
                              sort_keys=True)  # fmt: skip
            return run_key(text, model_file)
        parts = [self.scenario, self.job] if extra is None else [self.scenario, self.job, extra]
        return run_key(json.dumps(parts, sort_keys=True), model_file,
                       self.job_runner.partition(":")[0])  # fmt: skip


# A worker's built diagrams by structure_key (a few, oldest dropped).
_DIAGRAMS = WorkerCache()


def _diagram(scenario):
    from drake_ivc.diagram import build_diagram, structure_key
    from drake_ivc.provenance import cached_model_digest

    # The model's bytes too, as the run's key sees them (once per worker
    # process: recycling bounds how long an edit can go unseen).
    key = structure_key(scenario) + cached_model_digest(scenario.robot.model_file)
    return _DIAGRAMS.get(key, lambda: build_diagram(scenario))


def _job_function(job_runner: str):
    module, _, name = job_runner.partition(":")
    return getattr(importlib.import_module(module), name)


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def run_task_measured(task: Task, *, reuse: bool = True) -> dict:
    """Simulates one task on this worker's diagram of its structure (or a
    fresh one, ``reuse=False``): its summary, its key as this worker computes
    it (its own code and files), the CPU time of the run's own Initialize +
    AdvanceTo, and the worker's pid and RSS after it."""
    from drake_ivc.scenario import scenario_from_data
    from drake_ivc.simulation import simulate

    for module in task.mode_modules:
        register_mode(module)
    scenario = scenario_from_data(task.scenario)
    if task.job is not None:
        run_job = _job_function(task.job_runner)
        cpu_start = time.process_time()
        with _DIAGRAMS.lock:
            summary = run_job(scenario, task.job)
        advance_cpu_s = time.process_time() - cpu_start
    else:
        with _DIAGRAMS.lock:
            balance = _diagram(scenario) if reuse else None
            result = simulate(scenario, balance=balance)
        summary, advance_cpu_s = result.summary, result.details["advance_cpu_s"]
    return {
        "summary": summary,
        "key": dataclasses.replace(task).key,
        "advance_cpu_s": advance_cpu_s,
        "pid": os.getpid(),
        "rss_mb": _rss_mb(),
    }


def _stored(store: Path, task: Task):
    path = store / f"{task.key}.json"
    if path.is_file():
        return json.loads(path.read_text())["summary"]
    return None


def _pending(tasks, store: Path):
    """The stored summaries by key, and the tasks still to run (once each)."""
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
    return results, todo


@contextlib.contextmanager
def _one_thread_env():
    """Workers spawned meanwhile inherit one BLAS/OpenMP thread each."""
    saved = {k: os.environ.get(k) for k in _ONE_THREAD}
    os.environ.update(_ONE_THREAD)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _run_pool(todo, workers, finish, max_tasks_per_child, reuse):
    # Recycling is a new pool every workers x max_tasks_per_child tasks, not
    # the executor's own max_tasks_per_child: with tasks still queued, a
    # worker that exits at its limit may never be replaced, and the pool
    # hangs (CPython gh-115634, Python 3.11 to 3.13; seen here on a 21x21
    # limit slice after 800 runs).
    todo = list(todo)
    batch = len(todo) if not max_tasks_per_child else workers * max_tasks_per_child
    for start in range(0, len(todo), max(batch, 1)):
        _run_one_pool(todo[start : start + batch], workers, finish, reuse)


def _run_one_pool(todo, workers, finish, reuse):
    # Spawned workers (recycling needs them; the parent's state is not copied).
    context = multiprocessing.get_context("spawn")
    with (
        _one_thread_env(),
        ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool,
    ):
        run = functools.partial(run_task_measured, reuse=reuse)
        futures = {pool.submit(run, task): task for task in todo}
        try:
            for future in as_completed(futures):
                finish(futures[future], future.result())
        except BaseException:
            # Do not run the rest of the queue before the error shows.
            pool.shutdown(wait=True, cancel_futures=True)
            raise


def run_tasks(
    tasks: list[Task],
    *,
    store,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    description: str = "runs",
    max_tasks_per_child: int | None = MAX_TASKS_PER_CHILD,
    stats: dict | None = None,
    reuse: bool = True,
) -> list[dict]:
    """Summaries of every task, in order; finished ones are read from
    ``store`` (a folder), the rest run and are stored as they finish.

    ``workers=1`` runs in this process; more use a pool of spawned
    processes, each recycled after ``max_tasks_per_child`` tasks. ``stats``,
    if given, receives per-run measurements (bench uses them); ``reuse=False``
    builds a diagram per run (the old way, for comparison).
    """
    store = Path(store)
    results, todo = _pending(tasks, store)
    bar = None
    if progress and todo:
        bar = progress_bar(total=len(tasks), initial=len(tasks) - len(todo), desc=description)
    runs = stats.setdefault("runs", []) if stats is not None else None

    def finish(task, measured):
        summary = measured["summary"]
        # Stored under the key of the code that ran it (a worker spawned after
        # an edit, or a Dask worker of another install, differs from ours).
        record = {"scenario": task.scenario, "summary": summary}
        if task.job is not None:
            record.update(job=task.job, job_runner=task.job_runner)
        write_json(store / f"{measured['key']}.json", record)
        results[task.key] = summary
        if runs is not None:
            runs.append({k: v for k, v in measured.items() if k != "summary"})
        if bar is not None:
            bar.update(1)

    start = time.perf_counter()
    if todo and (scheduler or (workers or os.cpu_count() or 1) > 1):
        # Drake objects left in reference cycles (Python systems, programs
        # with Python constraints) are collected here, in this thread, not
        # by a collection the pool's helper threads happen to trigger: one
        # such collection aborted the process (pytest, after in-process
        # limit jobs).
        gc.collect()
    if scheduler:
        _run_dask(todo, scheduler, finish, reuse)
    elif todo:
        workers = workers or os.cpu_count() or 1
        if workers == 1:
            for task in todo:
                finish(task, run_task_measured(task, reuse=reuse))
        else:
            _run_pool(todo, workers, finish, max_tasks_per_child, reuse)
    if stats is not None:
        stats["wall_s"] = stats.get("wall_s", 0.0) + time.perf_counter() - start
    if bar is not None:
        bar.close()
    return [results[task.key] for task in tasks]


def _run_dask(todo, scheduler, finish, reuse):
    """On a Dask cluster. Start its workers with ``--nthreads 1`` (one task
    at a time each) and OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 in their
    environment, and, to bound memory, ``--lifetime`` with
    ``--lifetime-restart``: a retiring worker hands its tasks back to the
    scheduler, and ``retries`` covers a worker that dies."""
    from dask.distributed import Client
    from dask.distributed import as_completed as dask_completed

    with Client(scheduler) as client:
        futures = {
            client.submit(run_task_measured, task, reuse=reuse, pure=False, retries=2): task
            for task in todo
        }
        for future in dask_completed(list(futures)):
            finish(futures[future], future.result())


def pick(summary: dict, keys) -> dict:
    """The summary's values at keys (what a report table shows of a run)."""
    return {key: summary[key] for key in keys}


def run_scenarios(scenarios, *, store, **options) -> list[dict]:
    """run_tasks for a list of Scenario objects (options as run_tasks)."""
    return run_tasks([Task.of(s) for s in scenarios], store=store, **options)
