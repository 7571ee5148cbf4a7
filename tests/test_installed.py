"""The package as a user installs it: the wheel built from this checkout,
installed (not editable) into a fresh virtual environment, run with ``-I``
from a folder outside the checkout. Every CLI subcommand runs once, small,
and every ``drake_ivc`` module it imported, and every module of the package,
must come from that environment's site-packages: the dev venv's editable
finder cannot hide a package the wheel lacks (it once lacked
``drake_ivc.limit``).

The fresh environment reuses the dev venv's installed dependencies through a
``.pth`` line (a path added that way is not scanned for ``.pth`` files, so
the dev venv's editable finder for drake_ivc is not installed there)."""

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# Runs the CLI's subcommands in one process, then reports where every
# drake_ivc module it imported (and every module of the package) lives.
SCRIPT = r"""
import importlib, json, pkgutil, sys
import drake_ivc
from drake_ivc.cli import main

calls = [
    ["list"],
    ["run", "two_dof_sine", "--set", "duration_s=0.5", "--json"],
    ["diagram", "two_dof_sine", "--output", "out/two_dof_sine.svg"],
    ["figures", "two_dof", "--output", "out/figures"],
    ["pose", "two_dof_upright"],
    ["sweep", "basin", "--grid", "3", "--workers", "2", "--output", "out/basin", "--json"],
    ["limit", "basin", "--slices", "q1_q2", "--grid", "3", "--workers", "1",
     "--output", "out/limit", "--json"],
    ["bench", "--smoke", "--json"],
    ["reproduce", "--smoke", "--workers", "2", "--output", "out/report"],
]
codes = {call[0] + (" " + call[1] if call[0] in ("sweep", "limit") else ""): main(call)
         for call in calls}
used = {name: m.__file__ for name, m in sys.modules.items()
        if name.startswith("drake_ivc") and getattr(m, "__file__", None)}
every = [info.name for info in pkgutil.walk_packages(drake_ivc.__path__, "drake_ivc.")]
for name in every:
    importlib.import_module(name)
files = {name: sys.modules[name].__file__ for name in ["drake_ivc", *every]}
print("RESULT " + json.dumps({"codes": codes, "used": used, "every": files}))
"""


@pytest.fixture(scope="module")
def environment(tmp_path_factory):
    """(folder, the fresh environment's python, its site-packages)."""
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
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = Path(
        subprocess.run(
            [str(python), "-I", "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.strip()
    )
    # The dev venv's dependencies (drake, numpy, ...), not its drake_ivc.
    (site / "dev_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        [*pip, "--python", str(python), "install", "--no-deps", "--no-index", str(wheel)],
        check=True,
        capture_output=True,
    )
    shutil.rmtree(source)  # nothing of the checkout's copy is left to import
    return tmp, python, site


def _env(tmp):
    return {**os.environ, "DRAKE_IVC_CACHE": str(tmp / "cache"), "MPLBACKEND": "Agg"}


def test_every_subcommand_runs_from_the_installed_wheel(environment):
    tmp, python, site = environment
    work = tmp / "elsewhere"
    work.mkdir()
    out = subprocess.run(
        [str(python), "-I", "-c", SCRIPT],
        cwd=work,
        env=_env(tmp),
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    (line,) = [x for x in out.stdout.splitlines() if x.startswith("RESULT ")]
    result = json.loads(line.removeprefix("RESULT "))
    assert all(code == 0 for code in result["codes"].values()), result["codes"]
    # Every subpackage the checkout has is in the wheel, and imports from it.
    packages = {
        ".".join(p.relative_to(ROOT).parent.parts)
        for p in (ROOT / "drake_ivc").rglob("__init__.py")
    }
    assert packages <= set(result["every"]), packages - set(result["every"])
    for kind in ("used", "every"):
        outside = {n: f for n, f in result[kind].items() if not f.startswith(str(site))}
        assert not outside, f"{kind} modules not from the installed wheel: {outside}"
    # What the calls wrote: the limit's JSON counts its 3x3 grid, the report
    # its two smoke experiments' claims.
    limit = json.loads((work / "out" / "limit" / "limit_basin.json").read_text())
    q1_q2 = limit["slices"]["q1_q2"]
    grid = q1_q2["verdict"]
    assert len(grid) == 3 and all(len(row) == 3 for row in grid)
    assert q1_q2["in"] + q1_q2["out"] + q1_q2["unknown"] == 9
    assert (work / "out" / "report" / "index.html").is_file()
    claims = json.loads((work / "out" / "report" / "claims.json").read_text())
    assert len(claims) == 2 and {c["section"] for c in claims} == {"4.1.2"}


def test_the_console_script_is_installed(environment):
    tmp, python, site = environment
    script = python.parent / "drake-ivc"
    out = subprocess.run(
        [str(script), "run", "g1_one_leg_dance", "--set", "duration_s=0.3", "--json"],
        cwd=tmp,
        env=_env(tmp),
        capture_output=True,
        text=True,
        check=True,
    )
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    # The published G1 through package://, its meshes converted into the cache.
    assert summary["robot"] == "g1" and summary["outcome"] == "balanced"
    assert list((tmp / "cache" / "meshes").glob("*.obj"))
