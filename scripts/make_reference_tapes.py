"""Regenerates the committed reference tapes in tests/data/.

    .venv/bin/python scripts/make_reference_tapes.py     (or: make tapes)

Review the change in the test's numbers before committing a new tape: a tape
records what the code did, it does not prove it right.
"""

from pathlib import Path

from drake_ivc.tapes import TAPES, record_tape

if __name__ == "__main__":
    folder = Path(__file__).resolve().parent.parent / "tests" / "data"
    for name in TAPES:
        path = record_tape(name, folder)
        print(f"wrote {path}")
