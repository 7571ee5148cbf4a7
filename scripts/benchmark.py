"""Speed and memory ratios (issue: closed loop within 2x of Drake's C++ floor).

    .venv/bin/python scripts/benchmark.py [--json] [--skip-basin] [--repeats N]

Targets: ratio_to_cpp_floor <= 2.0; two_dof_realtime_factor >= 8;
seven_dof_realtime_factor >= 7; basin_41x41_wall_s <= 300 on 2 cores.
"""

import sys

from drake_ivc.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
