# smc-lab: `make run` serves the dashboard, `make test` checks lint, format and types, then runs
# every test. Both bootstrap .venv first, with nothing but python3 and pip. `make run ARGS="..."`
# passes flags to the dashboard (say ARGS="--open out" to replay a run folder).

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test lint bench figures clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/python -m app $(ARGS)

test: lint
	$(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python bench/bench_core.py

figures: $(STAMP)
	$(BIN)/smc-sim figures --out docs/figures

clean:
	rm -rf $(VENV) out figures .pytest_cache
