"""Thesis 4.1.2, fig. 4.17: the 2-DOF basin map under invariance control."""

from __future__ import annotations

from pathlib import Path

from drake_ivc.experiments.experiment import Experiment
from drake_ivc.experiments.sweeps import BasinMap, basin_map
from drake_ivc.report.claims import Claim
from drake_ivc.report.figures import basin_figure


def compute(*, grid: int, range_deg: float, store, workers=None) -> BasinMap:
    return BasinMap.of(basin_map(grid=grid, range_deg=range_deg, store=store, workers=workers))


def claims(basin: BasinMap, needed) -> list[Claim]:
    classes = basin.classes
    g = len(classes)
    q1_mismatch = sum(classes[i][j] != classes[g - 1 - i][j] for i in range(g) for j in range(g))
    q2_mismatch = sum(classes[i][j] != classes[i][g - 1 - j] for i in range(g) for j in range(g))
    ok = q1_mismatch == 0 and q2_mismatch > 0 and basin.counts["corrected_ok"] > 0
    return [
        Claim(
            "4.1.2",
            "Basin map (fig. 4.17): blue/green/red starts; symmetric under q1 -> -q1, "
            "asymmetric under q2 -> -q2; invariance control enlarges the balanced region.",
            {
                "grid": f"{g}x{g}, q in [{basin.q1_deg[0]}, {basin.q1_deg[-1]}] deg",
                "counts": basin.counts,
                "cells differing from their q1 mirror": q1_mismatch,
                "cells differing from their q2 mirror": q2_mismatch,
                "sweep wall time (s)": basin.wall_s,
            },
            ["fig/fig_4_17_basin.png"],
            "reproduced" if ok else "differs",
        )
    ]


def figures(basin: BasinMap, runs, folder) -> None:
    basin_figure(basin.q1_deg, basin.q2_deg, basin.classes, Path(folder) / "fig_4_17_basin.png")


EXPERIMENT = Experiment(
    name="basin",
    scenarios=("two_dof_upright",),
    settings=lambda preset, needed: {"grid": preset.basin_grid, "range_deg": 20.0},
    compute=compute,
    result=BasinMap,
    claims=claims,
    figures=figures,
    sweeps=True,
)
