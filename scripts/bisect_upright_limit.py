"""Bisect the largest a (to 0.01°) for which the upright start q(0) = (a, a)
recovers (thesis section 4.1.2), and print the nominal sine task's first ZMP
exit. Prints JSON. Usage: python scripts/bisect_upright_limit.py [--set K=V]..."""

import argparse
import json

from drake_ivc.experiments.sweeps import bisect_upright_limit, nominal_first_exit
from drake_ivc.scenario import load_scenario

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--set", dest="overrides", action="append", default=[])
    parser.add_argument("--lo", type=float, default=0.0)
    parser.add_argument("--hi", type=float, default=30.0)
    parser.add_argument("--tol", type=float, default=0.01)
    args = parser.parse_args()
    base = load_scenario("two_dof_upright", args.overrides)
    result = bisect_upright_limit(lo=args.lo, hi=args.hi, tol=args.tol, base=base)
    result["nominal_sine_first_exit"] = nominal_first_exit()
    print(json.dumps(result, indent=2))
