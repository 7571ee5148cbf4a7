import os
import shutil

os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from drake_ivc import provenance  # noqa: E402
from drake_ivc.robots.sole import SolePolygon  # noqa: E402
from drake_ivc.scenario import THESIS_SOLE_POLYGON  # noqa: E402


@pytest.fixture
def sole():
    return SolePolygon(vertices=THESIS_SOLE_POLYGON, p_WAnkle_xy=[0.0, 0.0])


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


@pytest.fixture
def package_copy(tmp_path):
    """A copy of the package's source, for tests that edit it."""
    root = tmp_path / "drake_ivc"
    shutil.copytree(provenance.PACKAGE_DIR, root, ignore=shutil.ignore_patterns("__pycache__"))
    return root


def edit_source(path, old, new):
    text = path.read_text()
    assert old in text, f"{old!r} not in {path}"
    path.write_text(text.replace(old, new, 1))
