"""The report page: every claim with its verdict, numbers and figures."""

from __future__ import annotations

import html

from drake_ivc.report.claims import Claim


def _times_table(times: dict) -> str:
    """Per section: the wall time of its computation (when it ran) and of
    this call (a reused section costs only its loading)."""
    if not times:
        return ""
    rows = "".join(
        f"<tr><td>{html.escape(name)}</td><td>{computed:.1f}</td><td>{now:.1f}</td></tr>"
        for name, (computed, now) in times.items()
    )
    total = sum(c for c, _ in times.values())
    return (
        "<h3>Time per section (s)</h3><table><tr><td>section</td><td>computed in</td>"
        f"<td>this call</td></tr>{rows}<tr><td>total</td><td>{total:.1f}</td>"
        f"<td>{sum(n for _, n in times.values()):.1f}</td></tr></table>"
    )


def page(claims: list[Claim], meta: dict, times: dict | None = None) -> str:
    rows = []
    for c in claims:
        figures = "".join(
            f'<a href="{html.escape(f)}"><img src="{html.escape(f)}" alt="{html.escape(f)}"></a>'
            if f.endswith(".png")
            else f'<p><a class="replay" href="{html.escape(f)}">3D replay: {html.escape(f)}</a></p>'
            for f in c.figures
        )
        numbers = "".join(
            f"<tr><td>{html.escape(str(k))}</td><td>{html.escape(_fmt(v))}</td></tr>"
            for k, v in c.numbers.items()
        )
        rows.append(
            f'<section class="{c.verdict}"><h2>§{c.section}: {html.escape(c.claim)}</h2>'
            f'<p class="verdict">{c.verdict}</p>'
            + (f"<p>{html.escape(c.how)}</p>" if c.how else "")
            + f"<table>{numbers}</table><div class='figs'>{figures}</div></section>"
        )
    summary = ", ".join(
        f"{sum(c.verdict == v for c in claims)} {v}" for v in ("reproduced", "differs", "new")
    )
    meta_rows = "".join(
        f"<li>{html.escape(k)}: {html.escape(str(v))}</li>" for k, v in meta.items()
    )
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>drake-ivc: reproduction of the thesis's experiments</title>
<style>
body {{ font-family: sans-serif; max-width: 1100px; margin: 2em auto; color: #222; }}
section {{ border-left: 6px solid #999; padding: 0.2em 1em; margin: 1.5em 0; }}
section.reproduced {{ border-color: #2a8a2a; }} section.differs {{ border-color: #c0392b; }}
section.new {{ border-color: #2c6fbb; }} .new .verdict {{ color: #2c6fbb; }}
.verdict {{ font-weight: bold; text-transform: uppercase; }}
.reproduced .verdict {{ color: #2a8a2a; }} .differs .verdict {{ color: #c0392b; }}
table {{ border-collapse: collapse; font-size: 0.9em; }}
td {{ border: 1px solid #ddd; padding: 2px 8px; }}
.figs img {{ max-width: 520px; margin: 4px; border: 1px solid #eee; }}
h2 {{ font-size: 1.05em; }}
</style></head><body>
<h1>Invariance control for balance: reproduction report</h1>
<p>Each section states one claim of the thesis (chapter 4), our numbers and figures, and a
verdict. Summary: {summary}.</p><ul>{meta_rows}</ul>
{_times_table(times or {})}
{"".join(rows)}
</body></html>
"""


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    if isinstance(value, dict):
        return ", ".join(f"{k}: {_fmt(v)}" for k, v in value.items())
    return str(value)
