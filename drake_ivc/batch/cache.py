"""The one worker cache: what a worker process builds once and reuses
across its tasks (a diagram per structure, a limit job's models), a few
entries by key, the oldest dropped first."""

from __future__ import annotations

import threading
from collections.abc import Callable


class WorkerCache:
    """Up to ``size`` built objects by key; ``lock`` makes a multi-threaded
    Dask worker run one task at a time (Drake contexts are not shared)."""

    def __init__(self, size: int = 4):
        self._size = size
        self._built: dict[str, object] = {}
        self.lock = threading.Lock()

    def get(self, key: str, build: Callable[[], object]):
        if key not in self._built:
            if len(self._built) >= self._size:
                self._built.pop(next(iter(self._built)))
            self._built[key] = build()
        return self._built[key]
