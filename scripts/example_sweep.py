"""Sweep a parameter: the upright start q(0) = (a, a) of ``two_dof_upright``
over a few angles a, built with ``vary`` and run on a process pool by
``run_scenarios``. Each finished run is stored in ``--store`` as JSON, so
rerunning with the same store resumes instead of repeating runs.

    .venv/bin/python scripts/example_sweep.py --values 4 8 12 --workers 2 [--store DIR]
"""

import argparse
import sys
import tempfile

from drake_ivc.batch.runner import run_scenarios
from drake_ivc.scenario import load_scenario, vary


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--values", type=float, nargs="+", default=[4.0, 8.0, 12.0], help="deg")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time, s")
    parser.add_argument("--store", help="folder of finished runs (default: a temporary one)")
    parser.add_argument("--workers", type=int, default=1, help="processes")
    args = parser.parse_args(argv)

    base = vary(load_scenario("two_dof_upright"), {"duration_s": args.duration})
    scenarios = [vary(base, {"initial_q_deg": [a, a]}) for a in args.values]
    with tempfile.TemporaryDirectory() as scratch:
        store = args.store or scratch
        summaries = run_scenarios(scenarios, store=store, workers=args.workers, progress=True)
    print(f"{'a (deg)':>8}  {'outcome':<9} {'corrective_steps':>16}")
    for a, summary in zip(args.values, summaries, strict=True):
        print(f"{a:8.2f}  {summary['outcome']:<9} {summary['corrective_steps']:16d}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
