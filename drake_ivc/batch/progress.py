"""Progress that suits where it goes: tqdm's bar on a terminal; in a log
(CI, ``make demo > log``), one line when a batch starts and one about every
tenth of it, never carriage-return updates."""

from __future__ import annotations

import sys
import time

# A log line about every this share of a batch.
LOG_STEP = 0.1


class LogProgress:
    """tqdm's update/close, as whole lines on ``stream``."""

    def __init__(self, *, total: int, initial: int, desc: str, stream=None):
        self._stream = stream if stream is not None else sys.stderr
        self._total, self._done, self._desc = total, initial, desc
        self._start = time.perf_counter()
        self._next = initial + max(1, round(LOG_STEP * total))
        self._say(f"{initial}/{total} done before, {total - initial} to run")

    def _say(self, text: str) -> None:
        print(f"{self._desc}: {text}", file=self._stream, flush=True)

    def update(self, n: int = 1) -> None:
        self._done += n
        if self._done >= self._next and self._done < self._total:
            self._next = self._done + max(1, round(LOG_STEP * self._total))
            share = 100 * self._done / self._total
            self._say(f"{self._done}/{self._total} ({share:.0f} %)")

    def close(self) -> None:
        wall = time.perf_counter() - self._start
        self._say(f"{self._done}/{self._total} in {wall:.1f} s")


def progress(*, total: int, initial: int, desc: str, unit: str = "run", stream=None):
    """A bar on a terminal, log lines elsewhere."""
    stream = stream if stream is not None else sys.stderr
    if stream.isatty():
        from tqdm import tqdm

        return tqdm(total=total, initial=initial, desc=desc, unit=unit, file=stream)
    return LogProgress(total=total, initial=initial, desc=desc, stream=stream)
