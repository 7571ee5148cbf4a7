"""The batch layer, below everything that runs many jobs (sweeps, the
report, the limit of balance, the bench): a local process pool or a Dask
cluster (runner.py), the result store that makes reruns resume, worker
recycling, the one worker cache (cache.py), the one bisection
(bisection.py) and progress for a terminal or a log (progress.py).

It knows simulations and nothing above them: a job of another kind names
its own runner by import path (``Task.job_runner``), so this package never
imports ``experiments``, ``limit`` or ``report``."""
