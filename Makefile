# pgn: `make help` lists the targets. Every target installs into its own .venv first.
SHELL := /bin/bash
.DEFAULT_GOAL := help
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
SCALE ?= small

.PHONY: help install test test-all bench reproduce compare mutants lint clean

help: ## show this list
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-10s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q -e '.[dev]' 2>&1 | grep -v 'is ignored' || true
	$(PY) -c "import pgn, torch, hydra, tensorboard, matplotlib"
	touch $(STAMP)

install: $(STAMP) ## create .venv and install pgn with its dev tools

test: $(STAMP) ## fast test suite (under 10 minutes on 2 cores)
	$(PY) -m pytest -q

test-all: $(STAMP) ## every test, including those marked slow
	$(PY) -m pytest -q -m "slow or not slow"

mutants: $(STAMP) ## swap each formula for its nearest neighbour; a test must fail (docs/results/mutants.md)
	$(PY) -m tests.mutants

bench: $(STAMP) ## run benches/ and rewrite BENCHMARKS.md
	$(PY) -m benches.run

reproduce: $(STAMP) ## the main job: figures and tables under runs/reproduce/ (SCALE=small|paper)
	$(PY) -m pgn.experiments.reproduce --scale $(SCALE) --out runs/reproduce

COMPARE_VENV := .venv-compare
COMPARE_STAMP := $(COMPARE_VENV)/.installed-stamp

$(COMPARE_STAMP): pyproject.toml
	python3 -m venv $(COMPARE_VENV)
	$(COMPARE_VENV)/bin/python -m pip install -q -e '.[compare]' 2>&1 | grep -v 'is ignored' || true
	$(COMPARE_VENV)/bin/python -c "import pgn, stable_baselines3, sb3_contrib, rliable, mujoco"
	touch $(COMPARE_STAMP)

compare: $(COMPARE_STAMP) ## pgn against TRPO and PPO on Gymnasium, docs/results/gymnasium.md (SCALE=small|full)
	$(COMPARE_VENV)/bin/python -m pgn.experiments.compare --scale $(SCALE) --out runs/compare-$(SCALE) \
		--publish docs/results \
		--plan docs/preregistration/gymnasium.yaml $(COMPARE_ARGS)

lint: $(STAMP) ## ruff
	$(VENV)/bin/ruff check pgn tests benches examples
	$(VENV)/bin/ruff format --check pgn tests benches examples

clean: ## remove the venv, caches and runs/
	rm -rf $(VENV) $(COMPARE_VENV) runs dist build .pytest_cache .ruff_cache .hypothesis *.egg-info
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
