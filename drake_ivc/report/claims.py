"""A claim of the report (each experiment's module builds its own from its
typed result), their order on the page, and the formatting the claims share."""

from __future__ import annotations

import statistics
from dataclasses import dataclass

# The thesis's sections, in its order: their claims come first on the page.
THESIS_SECTIONS = ("4.1.1", "4.1.2", "4.2")


@dataclass
class Claim:
    section: str
    claim: str  # the thesis's claim, one line
    numbers: dict  # ours
    figures: list  # paths relative to the report folder
    verdict: str  # "reproduced" | "differs" | "new" (beyond the thesis)
    how: str = ""  # how it differs, or what supports it


def in_report_order(claims: list[Claim]) -> list[Claim]:
    """The thesis's sections in its order, then every other claim in the
    order given (the experiments' order)."""
    rank = {section: k for k, section in enumerate(THESIS_SECTIONS)}
    return sorted(claims, key=lambda c: rank.get(c.section, len(rank)))


def mm(metres) -> float | None:
    return None if metres is None else 1000.0 * metres


def share(value) -> str:
    return "n/a" if value is None else f"{100 * value:.1f} %"


def fmt_ns(value) -> str:
    return "n/a" if value is None else f"{value:.2f}"


def outcome(run) -> str:
    """'balanced', or how and when it would have tipped or fell (a run with
    outcome, fall_reason and fall_time_s)."""
    if run.outcome == "would_tip":
        return f"would tip (ZMP off the sole at {run.fall_time_s:.2f} s)"
    if run.fall_reason:
        return f"fell ({run.fall_reason} at {run.fall_time_s:.2f} s)"
    return "balanced"


def median_ratio(values, bounds) -> float | None:
    """The median of value / bound where both are known."""
    ratios = [a / b for a, b in zip(values, bounds, strict=True) if a is not None and b]
    return statistics.median(ratios) if ratios else None
