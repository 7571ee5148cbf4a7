"""Algorithm 2 as the tests call it (the switch's default mode and tolerance)."""

import numpy as np

from drake_ivc.systems.switch import SwitchConfig, decide


def switch_config(mode="invariance", *, solution="weighted", weights, **qp) -> SwitchConfig:
    """The switch's settings as the scenario's defaults give them (tolerance 1e-9 m)."""
    return SwitchConfig(
        mode=mode,
        solution=solution,
        weights=np.asarray(weights, dtype=float),
        tolerance_m=1e-9,
        **qp,
    )


def algorithm_2(zmp_map, sole, u_nom, *, u_cur=None, solution="weighted", weights=None):
    """decide() in mode "invariance", tolerance 1e-9 m; u_cur defaults
    to u_nom and the weights to W = I."""
    u_nom = np.asarray(u_nom, dtype=float)
    return decide(
        zmp_map=zmp_map,
        sole=sole,
        u_nom=u_nom,
        u_cur=u_nom if u_cur is None else np.asarray(u_cur, dtype=float),
        config=switch_config(
            solution=solution, weights=np.ones(len(u_nom)) if weights is None else weights
        ),
    )
