# The whole set-up on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: venv demo test lint diagrams tapes clean

venv: $(STAMP)

# Re-installs only when the project's dependencies change (idempotent).
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: venv
	$(BIN)/drake-ivc reproduce --output report

test: venv
	$(BIN)/python -m pytest -q

lint: venv
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

diagrams: venv
	$(BIN)/drake-ivc diagram two_dof_sine --output diagrams/two_dof_sine.svg

# Regenerates the committed reference tapes (review the diff before committing).
tapes: venv
	$(BIN)/python scripts/make_reference_tapes.py

clean:
	rm -rf $(VENV) report
