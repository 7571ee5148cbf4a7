"""From an installed (non-editable) package: the wheel built from this
checkout, installed into a folder of its own and imported from outside the
checkout, loads the published G1 URDF unmodified and runs its scenario."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

SCRIPT = """
import json, drake_ivc
from drake_ivc.robots.loading import SDF_DIR
from drake_ivc.scenario import load_scenario
from drake_ivc.simulation import simulate
summary = simulate(load_scenario("g1_one_leg_dance", ["duration_s=1.0"])).summary
print(json.dumps({"package": drake_ivc.__file__, "sdf": str(SDF_DIR), **summary}))
"""


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("installed")
    source = tmp / "source"
    top = {".venv", "build", "drake_ivc.egg-info", "report", "out", ".git"}

    def ignore(folder, names):  # what the checkout holds beside the source
        return [n for n in names if Path(folder) == ROOT and n in top]

    shutil.copytree(ROOT, source, ignore=ignore)
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    wheels = tmp / "wheels"
    subprocess.run(
        [*pip, "wheel", "--no-deps", "--no-build-isolation", "-w", str(wheels), str(source)],
        check=True,
        capture_output=True,
    )
    (wheel,) = wheels.glob("drake_ivc-*.whl")
    site = tmp / "site"
    subprocess.run(
        [*pip, "install", "--no-deps", "--target", str(site), str(wheel)],
        check=True,
        capture_output=True,
    )
    return tmp, site


def test_installed_package_runs_the_published_g1(installed):
    tmp, site = installed
    env = {**os.environ, "PYTHONPATH": str(site), "DRAKE_IVC_CACHE": str(tmp / "cache")}
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT],
        cwd=tmp,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    result = json.loads(out.stdout.strip().splitlines()[-1])
    # The wheel's copy, not this checkout's (an editable install would be).
    assert result["package"].startswith(str(site)) and result["sdf"].startswith(str(site))
    assert result["robot"] == "g1" and result["outcome"] == "balanced"
    assert result["corrective_steps"] > 0 and not result["zmp_left_sole"]
    # The STL meshes were converted into the cache, not beside the model.
    assert list((tmp / "cache" / "meshes").glob("*.obj"))
