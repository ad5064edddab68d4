# smc-lab: `make run` serves the dashboard, `make test` checks lint, format and types, then runs
# every test. Both bootstrap .venv first, with nothing but python3 and pip. `make run ARGS="..."`
# passes flags to the dashboard (say ARGS="--open out" to replay a run folder). `make test-fast`
# runs the tests that start no browser; `make test-rounding` the docs' numbers with another CPU's
# rounding; `make docs` builds the documentation site into site/.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test test-fast test-rounding lint docs bench figures clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/python -m app $(ARGS)

# The tests that start no browser run in two processes (pytest-xdist, a file's tests together, so
# that a module's dashboard is built once); the browser tests then run alone, as Chromium renders
# WebGL on the same two cores.
FAST := -m "not browser" -n 2 --dist loadfile

test: lint
	$(BIN)/python -m pytest $(FAST)
	$(BIN)/python -m pytest -m browser

test-fast: lint
	$(BIN)/python -m pytest $(FAST)

# The tests that recompute the docs' numbers, again with two other CPUs' rounding: OpenBLAS's kernels
# for old Intel cores, whose last bits differ from this machine's (a number that holds only to the
# last bit fails here, not on a reader's machine).
test-rounding: $(STAMP)
	OPENBLAS_CORETYPE=Prescott $(BIN)/python -m pytest -m docs_numbers -n 2 --dist loadfile
	OPENBLAS_CORETYPE=Sandybridge $(BIN)/python -m pytest -m docs_numbers -n 2 --dist loadfile

DOCS_STAMP := $(VENV)/.docs-installed

$(DOCS_STAMP): pyproject.toml $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[docs]'
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python bench/bench_core.py

figures: $(STAMP)
	$(BIN)/smc-sim figures --out docs/figures

clean:
	rm -rf $(VENV) out figures site .pytest_cache
