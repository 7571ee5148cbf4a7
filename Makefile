# The whole set-up on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: venv graphviz chromium demo test lint diagrams tapes clean

venv: $(STAMP)

# Graphviz `dot` renders the diagram SVGs; Debian's package when missing.
graphviz:
	@command -v dot >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    apt-get update -qq && apt-get install -y -qq graphviz >/dev/null; \
	  else echo "Graphviz 'dot' is missing: install the graphviz package" >&2; exit 1; fi; }

# Debian's Chromium for the browser tests of the report and the 3D replays.
chromium:
	@command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    apt-get update -qq && apt-get install -y -qq chromium >/dev/null; \
	  else echo "Chromium is missing: install the chromium package" >&2; exit 1; fi; }

# Re-installs only when the project's dependencies change (idempotent).
$(STAMP): pyproject.toml setup.py
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: venv graphviz
	$(BIN)/drake-ivc reproduce --output report

test: venv graphviz chromium
	$(BIN)/python -m pytest -q -n auto --dist loadfile

lint: venv
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

diagrams: venv graphviz
	$(BIN)/drake-ivc diagram two_dof_sine --output diagrams/two_dof_sine.svg
	$(BIN)/drake-ivc diagram seven_dof_two_pushes --output diagrams/seven_dof_two_pushes.svg
	$(BIN)/drake-ivc diagram g1_one_leg_dance --output diagrams/g1_one_leg_dance.svg

# Regenerates the committed reference tapes (review the diff before committing).
tapes: venv
	$(BIN)/python scripts/make_reference_tapes.py

clean:
	rm -rf $(VENV) report
