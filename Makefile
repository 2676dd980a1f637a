# Poppet workbench. `make help` lists the targets.
SHELL := /bin/bash
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
N ?=
SEED ?=
TRIALS ?=
SCHEDULER ?=
STORAGE ?=
CONFIG ?=
SET ?=
NAME ?=
STUDY ?=
MULTI ?=
VALVE ?=

# Pass-through options for the `poppet` entry points (empty ones are left out). SET goes as
# one string: a new override starts at each `section.key=`, so values may hold spaces.
CFG = $(if $(CONFIG),--config $(CONFIG)) $(if $(SET),--sets '$(SET)') \
  $(if $(VALVE),--set dataset.valve=$(VALVE))

.DEFAULT_GOAL := help
.PHONY: help setup dataset train search paper nightly bench test test-full test-floor browser lint docs typecheck all clean

help:  ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-10s %s\n", $$1, $$2}'
	@echo "  variables: N= SEED= NAME= (dataset) TRIALS= STORAGE= STUDY= MULTI=1 (search)"
	@echo "             VALVE=dsrv (another valve type: its dataset, model and search)"
	@echo "             SCHEDULER= CONFIG=file.toml SET=\"section.key=value section.key={ lo = 1, hi = 2 }\""

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e ".[dev]"
	@touch $(STAMP)

setup: $(STAMP)  ## create .venv and install the project

dataset: $(STAMP)  ## simulate the Latin hypercube into artifacts/datasets/ (N=, SEED=, NAME=, SCHEDULER=)
	$(BIN)/poppet dataset $(if $(N),--n $(N)) $(if $(SEED),--seed $(SEED)) \
	  $(if $(NAME),--name $(NAME)) $(if $(SCHEDULER),--scheduler $(SCHEDULER)) $(CFG)

train: $(STAMP)  ## fit, evaluate and register the surrogates
	$(BIN)/poppet train $(CFG)

search: $(STAMP)  ## the quietest in-spec design, on the surrogate, verified with the physics (TRIALS=, STORAGE=, STUDY=, MULTI=1)
	$(BIN)/poppet search $(if $(TRIALS),--trials $(TRIALS)) $(if $(STORAGE),--storage $(STORAGE)) \
	  $(if $(STUDY),--study $(STUDY)) $(if $(MULTI),--multi-objective) \
	  $(if $(SCHEDULER),--scheduler $(SCHEDULER)) $(CFG)

nightly: $(STAMP)  ## one nightly round: grow the data, train a challenger, gated promotion (N=)
	$(BIN)/poppet nightly $(if $(N),--n $(N)) $(CFG)

paper: $(STAMP)  ## reproduce the paper's observations into artifacts/paper/
	$(BIN)/poppet paper

bench: $(STAMP)  ## speed and accuracy benchmarks (prints ratios)
	$(BIN)/poppet bench

typecheck: $(STAMP)  ## mypy over the packages against .ci/mypy-baseline.txt (the known errors; it only shrinks)
	$(BIN)/python .ci/typecheck.py

FLOOR = .venv-floor
FLOOR_TESTS = tests/test_design.py tests/test_equilibrium_linear.py tests/test_dsrv.py \
	tests/test_measurements.py tests/test_data_gen.py tests/test_search.py
test-floor:  ## every direct dependency at its floor (pyproject.toml) in .venv-floor, a smoke subset
	python3 -m venv $(FLOOR)
	$(FLOOR)/bin/pip install -q --upgrade pip
	$(FLOOR)/bin/pip install -q "torch==2.13.0"
	python3 .ci/floor_constraints.py > $(FLOOR)/floor.txt
	$(FLOOR)/bin/pip install -q -c $(FLOOR)/floor.txt -e . "pytest>=8" "hypothesis>=6.100"
	$(FLOOR)/bin/python .ci/floor_constraints.py --installed
	$(FLOOR)/bin/python -m pytest -q -p no:cacheprovider $(FLOOR_TESTS) -k "not optuna_dashboard"

docs: $(STAMP)  ## the documentation site (mkdocs, warnings are errors) into artifacts/site/
	$(BIN)/mkdocs build --strict

lint: $(STAMP)  ## ruff on every package, the tests and the benchmarks
	$(BIN)/ruff check rom data_gen training studies poppet tests benchmarks

test: $(STAMP) browser  ## ruff + mypy at its baseline + pytest (slow checks short, the browser tests)
	$(BIN)/ruff check rom data_gen training studies poppet tests benchmarks
	$(BIN)/python .ci/typecheck.py
	$(BIN)/python -m pytest -q

browser:  ## Debian's chromium + chromium-driver for the explorer's UI tests (installed when missing)
	@bash .ci/install-browser.sh

test-full: $(STAMP) browser  ## the slow physics checks in full
	$(BIN)/python -m pytest -q --full

all: dataset train search  ## set-up, then dataset -> train -> search on the embedded defaults (VALVE=dsrv: the relief valve's)

clean:  ## remove generated artifacts (keeps .venv)
	find artifacts -mindepth 1 ! -name README.md -exec rm -rf {} +
