"""Sweeps: classification, symmetry, resume after SIGKILL, Dask = local pool."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from drake_ivc.batch.runner import Task, run_tasks
from drake_ivc.experiments.declarations import UPRIGHT
from drake_ivc.experiments.sweeps import basin_map, classify
from drake_ivc.scenario import load_scenario
from drake_ivc.simulation import simulate

GRID, RANGE = 5, 12.0  # q(0) in {-12, -6, 0, 6, 12}²


@pytest.fixture(scope="module")
def basin(tmp_path_factory):
    store = tmp_path_factory.mktemp("basin")
    return basin_map(grid=GRID, range_deg=RANGE, store=store, workers=2, progress=False)


def test_cells_match_single_runs(basin):
    for i, j in [(2, 2), (0, 0), (1, 2), (2, 1), (4, 4)]:
        q1, q2 = basin["q1_deg"][i], basin["q2_deg"][j]
        single = simulate(load_scenario("two_dof_upright", [f"initial_q_deg=[{q1}, {q2}]"]))
        assert basin["class"][i][j] == classify(single.summary), (q1, q2)


def test_map_is_symmetric_under_q1_mirror_not_under_q2(basin):
    c = basin["class"]
    assert all(c[i][j] == c[GRID - 1 - i][j] for i in range(GRID) for j in range(GRID))
    assert any(c[i][j] != c[i][GRID - 1 - j] for i in range(GRID) for j in range(GRID))
    assert sum(basin["counts"].values()) == GRID * GRID
    assert basin["class"][2][2] == "nominal_ok"  # upright start needs nothing


def _sweep_cmd(out):
    return [
        sys.executable,
        "-m",
        "drake_ivc.cli",
        "sweep",
        "basin",
        "--grid",
        "4",
        "--range-deg",
        "10",
        "--workers",
        "1",
        "--json",
        "--output",
        str(out),
    ]


def test_resume_after_sigkill_repeats_no_finished_run(tmp_path):
    reference = subprocess.run(_sweep_cmd(tmp_path / "ref"), capture_output=True, text=True)
    assert reference.returncode == 0, reference.stderr
    expected = json.loads(reference.stdout)

    out = tmp_path / "killed"
    proc = subprocess.Popen(_sweep_cmd(out), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    runs = out / "runs"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(runs.glob("*.json"))) < 5:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = {p: p.stat().st_mtime_ns for p in runs.glob("*.json")}
    assert 5 <= len(finished) < 16, "the kill should land mid-sweep"

    resumed = subprocess.run(_sweep_cmd(out), capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    result = json.loads(resumed.stdout)
    assert result["class"] == expected["class"] and result["counts"] == expected["counts"]
    for path, mtime in finished.items():
        assert path.stat().st_mtime_ns == mtime, f"{path.name} was run again"
    assert len(list(runs.glob("*.json"))) == 16


def test_dask_local_cluster_gives_the_local_pools_results(tmp_path):
    distributed = pytest.importorskip("distributed")
    tasks = [
        Task.of(UPRIGHT.build({"initial_q_deg": [float(a), float(b)]}))
        for a, b in [(0, 0), (6, 6), (9, 0), (-9, -9), (3, -7)]
    ]
    local = run_tasks(tasks, store=tmp_path / "local", workers=2, progress=False)
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        host="127.0.0.1",
    ) as cluster:
        remote = run_tasks(
            tasks, store=tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False
        )
    drop = ("wall_s", "realtime_factor")
    for a, b in zip(local, remote, strict=True):
        assert {k: v for k, v in a.items() if k not in drop} == {
            k: v for k, v in b.items() if k not in drop
        }
    assert Path(tmp_path / "dask").is_dir()


@pytest.mark.parametrize(
    "start",
    [
        [3, 3],
        [8, 8],
        [8.68, 8.68],
        [-8.68, 8.68],
        [8.7, 8.7],
        [0, -9],
        [0, -10],
        [9, 0],
        [-7, -3],
        [6, 12],
        [-9, -9],
        [5, -8],
    ],
)
def test_early_stop_when_settled_never_changes_the_class(start):
    q = f"initial_q_deg=[{start[0]}, {start[1]}]"
    full = simulate(load_scenario("two_dof_upright", [q]))
    early = simulate(load_scenario("two_dof_upright", [q, "stop_when_settled_deg=0.5"]))
    assert classify(early.summary) == classify(full.summary)
    if early.details["settled_s"] is not None:
        assert early.summary["simulated_s"] < full.summary["simulated_s"]
        # Settled means nominal from there on in the full run too.
        k = int(round(early.details["settled_s"] / 1e-3))
        assert not full.logs["mode"][k:].any()


def test_push_envelope_marks_an_impulse_survived_at_the_upper_limit(tmp_path):
    from drake_ivc.experiments.sweeps import push_envelope

    # 0.5 N·s along +x is survived by both controllers (thresholds ~2.7 / ~2.0).
    env = push_envelope(directions=1, hi=0.5, store=tmp_path, workers=1, progress=False)
    assert env["invariance_Ns"] == [0.5] and env["invariance_capped"] == [True]
    assert env["nominal_zmp_inside_Ns"] == [0.5] and env["nominal_capped"] == [True]
    # The LIP bound along +x by hand: m ω (x_toe − x_CoM) with the toe at 0.197 m.
    assert 3.0 < env["lip_bound_Ns"][0] < 5.0


def test_lip_bound_by_hand():
    from drake_ivc.limit.bounds import LipState, lip_bound
    from drake_ivc.robots.sole import SolePolygon

    square = SolePolygon(vertices=[[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]])
    omega = (9.81 / 0.5) ** 0.5

    def at(xi):
        return LipState(mass_kg=2.0, moving_mass_kg=2.0, omega=omega, xi_xy=np.array(xi), g=9.81)

    assert lip_bound(square, at([0.0, 0.0]), 0.0) == pytest.approx(2 * omega * 0.1)
    # Towards a corner the distance is the half-diagonal; off-centre it shrinks.
    assert lip_bound(square, at([0.0, 0.0]), 3.141592653589793 / 4) == pytest.approx(
        2 * omega * 0.1 * 2**0.5
    )
    assert lip_bound(square, at([0.05, 0.0]), 0.0) == pytest.approx(2 * omega * 0.05)
