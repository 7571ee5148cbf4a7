import os

os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from drake_ivc.robots.sole import SolePolygon  # noqa: E402
from drake_ivc.scenario import THESIS_SOLE_POLYGON  # noqa: E402


@pytest.fixture
def sole():
    return SolePolygon(vertices=THESIS_SOLE_POLYGON, p_WAnkle_xy=[0.0, 0.0])


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)
