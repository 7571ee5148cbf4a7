"""The one bisection: a bracket [lo, hi] with lo passing and hi failing,
halved until it is narrower than a tolerance; sequential (``bisect``) or
many brackets advancing one round of parallel runs at a time
(``bisect_together``)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass
class Bisection:
    """A bracket [lo, hi] with lo passing and hi failing, halved by update().
    ``decimals``: the midpoint rounded to that many decimals (the 7-DOF
    layout search's, so that its results stay bit-identical)."""

    lo: float
    hi: float
    tolerance: float
    decimals: int | None = None

    @property
    def done(self) -> bool:
        return not self.hi - self.lo > self.tolerance

    @property
    def mid(self) -> float:
        mid = 0.5 * (self.lo + self.hi)
        return mid if self.decimals is None else round(mid, self.decimals)

    def update(self, x: float, passed: bool) -> None:
        if passed:
            self.lo = x
        else:
            self.hi = x


def bisect(
    passes: Callable[[float], bool], lo: float, hi: float, tol: float, *, decimals=None
) -> tuple[float | None, float | None]:
    """The largest value that passes and the smallest that fails, to tol, for
    a test that passes below one threshold in [lo, hi] and fails above it.
    Returns (last pass, first fail); None where the bracket holds no pass
    (lo fails) or no fail (hi passes)."""
    if not passes(lo):
        return None, lo
    if passes(hi):
        return hi, None
    bracket = Bisection(lo, hi, tol, decimals)
    while not bracket.done:
        mid = bracket.mid
        bracket.update(mid, passes(mid))
    return bracket.lo, bracket.hi


def bisect_together(keys, hi, tol: float, run) -> dict:
    """Per key, the largest impulse in [0, hi] (``hi``: a number, or one per
    key) that passes, bisected to tol, all keys advancing one round at a
    time; ``run([(key, J), ...], label)`` tells which pass. Returns key ->
    (largest passed or None, capped at hi)."""
    upper = hi if isinstance(hi, dict) else dict.fromkeys(keys, hi)
    # Round 0: the bracket ends; a bracket is open when 0 passes and hi fails.
    ends = [(key, J) for key in keys for J in (0.0, upper[key])]
    passed = dict(zip(ends, run(ends, "ends"), strict=True))
    result = {}
    open_brackets = {}
    for key in keys:
        if not passed[(key, 0.0)]:
            result[key] = (None, False)
        elif passed[(key, upper[key])]:
            result[key] = (upper[key], True)
        else:
            open_brackets[key] = Bisection(0.0, upper[key], tol)
    rounds = 0
    while any(not b.done for b in open_brackets.values()):
        rounds += 1
        todo = [(key, b.mid) for key, b in open_brackets.items() if not b.done]
        for (key, J), ok in zip(todo, run(todo, f"round {rounds}"), strict=True):
            open_brackets[key].update(J, ok)
    result.update({key: (b.lo, False) for key, b in open_brackets.items()})
    return result
