"""Regenerates the committed reference tapes in drake_ivc/experiments/tapes/.

    .venv/bin/python scripts/make_reference_tapes.py     (or: make tapes)

Review the change in the test's numbers before committing a new tape: a tape
records what the code did, it does not prove it right.
"""

from drake_ivc.experiments.tapes import TAPE_DIR, TAPES, record_tape

if __name__ == "__main__":
    for name in TAPES:
        path = record_tape(name, TAPE_DIR)
        print(f"wrote {path}")
