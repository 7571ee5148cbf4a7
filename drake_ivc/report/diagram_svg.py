"""Rendering the wired diagram to SVG with Graphviz ``dot``."""

from __future__ import annotations

import shutil
import subprocess

from drake_ivc.errors import DrakeIvcError


def graphviz_source(diagram) -> str:
    # plant/split avoids drawing loops through the plant (Drake's own advice).
    return diagram.GetGraphvizString(max_depth=1, options={"plant/split": "I/O"})


def render_svg(diagram) -> str:
    dot = shutil.which("dot")
    if dot is None:
        raise DrakeIvcError("Graphviz 'dot' is not installed (Debian: apt-get install graphviz)")
    result = subprocess.run(
        [dot, "-Tsvg"], input=graphviz_source(diagram), capture_output=True, text=True, check=False
    )
    if result.returncode != 0:
        raise DrakeIvcError(f"dot failed: {result.stderr.strip()}")
    return result.stdout
