"""Run one scenario from Python: load a built-in scenario, change it in code
with ``vary`` (typed values at dotted keys), simulate, print the summary.

    .venv/bin/python scripts/example_run.py [--mode basic] [--duration 2] [--output DIR]

With ``--output DIR`` the logs (arrays on the control-step times) go to
DIR/logs.npz, which ``scripts/example_plot.py --logs`` can draw.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

from drake_ivc.scenario import load_scenario, vary
from drake_ivc.simulation import simulate

SHOWN = ("outcome", "fall_reason", "zmp_left_sole", "corrective_steps", "max_zmp_violation_m")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenario", default="two_dof_sine", help="built-in name or .yaml file")
    parser.add_argument("--mode", default="invariance", help="nominal | basic | invariance | qp")
    parser.add_argument("--duration", type=float, default=2.0, help="simulated time, s")
    parser.add_argument("--output", type=Path, help="folder for logs.npz")
    args = parser.parse_args(argv)

    scenario = load_scenario(args.scenario)
    scenario = vary(scenario, {"controller.mode": args.mode, "duration_s": args.duration})
    result = simulate(scenario)
    for key in SHOWN:
        print(f"{key}: {result.summary[key]}")
    print(f"logged {len(result.logs['t'])} control steps")
    if args.output is not None:
        args.output.mkdir(parents=True, exist_ok=True)
        np.savez(args.output / "logs.npz", **result.logs)
        print(f"wrote {args.output / 'logs.npz'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
