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

# Pass-through options for the entry points (empty ones are left out).
OPTS = $(if $(N),--n $(N)) $(if $(SEED),--seed $(SEED)) $(if $(CONFIG),--config $(CONFIG)) \
       $(if $(SCHEDULER),--scheduler $(SCHEDULER)) $(foreach s,$(SET),--set $(s))

.DEFAULT_GOAL := help
.PHONY: help setup dataset train search paper nightly bench test test-full lint all clean

help:  ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-10s %s\n", $$1, $$2}'
	@echo "  variables: N= SEED= TRIALS= SCHEDULER= STORAGE= CONFIG= SET=\"section.key=value ...\""

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e ".[dev]"
	@touch $(STAMP)

setup: $(STAMP)  ## create .venv and install the project

dataset: $(STAMP)  ## simulate the Latin hypercube into artifacts/datasets/ (N=, SEED=, SCHEDULER=)
	$(BIN)/python -m data_gen $(OPTS)

train: $(STAMP)  ## fit, evaluate and register the surrogates
	$(BIN)/python -m training train $(if $(CONFIG),--config $(CONFIG)) $(foreach s,$(SET),--set $(s))

search: $(STAMP)  ## Optuna design search on the surrogate, verified with the physics (TRIALS=, STORAGE=)
	$(BIN)/python -m training search $(if $(TRIALS),--trials $(TRIALS)) $(if $(STORAGE),--storage $(STORAGE)) $(if $(CONFIG),--config $(CONFIG)) $(foreach s,$(SET),--set $(s))

nightly: $(STAMP)  ## one nightly round: grow the data, train a challenger, gated promotion (N=)
	$(BIN)/python -m training nightly $(if $(N),--n $(N)) $(if $(CONFIG),--config $(CONFIG)) $(foreach s,$(SET),--set $(s))

paper: $(STAMP)  ## reproduce the paper's observations into artifacts/paper/
	$(BIN)/python -m rom.paper

bench: $(STAMP)  ## speed and accuracy benchmarks (prints ratios)
	$(BIN)/python benchmarks/run_all.py

lint: $(STAMP)
	$(BIN)/ruff check rom data_gen training tests benchmarks

test: $(STAMP)  ## ruff + pytest (slow physics checks in their short form)
	$(BIN)/ruff check rom data_gen training tests benchmarks
	$(BIN)/python -m pytest -q

test-full: $(STAMP)  ## the slow physics checks in full
	$(BIN)/python -m pytest -q --full

all: dataset train search  ## set-up, then dataset -> train -> search on the embedded defaults

clean:  ## remove generated artifacts (keeps .venv)
	find artifacts -mindepth 1 ! -name README.md -exec rm -rf {} +
