# Two commands do all set-up on a fresh machine:
#   make demo   -- creates .venv on first use, installs the package, runs the main job
#   make test   -- same venv, runs the whole test suite
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench experiments docs lint clean

$(STAMP): pyproject.toml
	test -d $(VENV) || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip
	$(BIN)/pip install -e '.[test,mocap,plot,experiments]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/edmps-drake pickup --out out

test: $(STAMP)
	$(BIN)/python -m pytest -q

experiments: $(STAMP)
	$(BIN)/edmps-drake experiments --out out/experiments --quick

bench: $(STAMP)
	$(BIN)/pip install -e '.[bench]'
	$(BIN)/python benchmarks/bench_core.py
	$(BIN)/python benchmarks/bench_learning.py
	$(BIN)/python benchmarks/bench_simulation.py
	$(BIN)/python benchmarks/bench_generalization.py
	$(BIN)/python benchmarks/bench_region.py
	$(BIN)/python benchmarks/bench_sweep.py

# The API reference and the example gallery (run at build time), warnings as errors.
docs: $(STAMP)
	$(BIN)/pip install -e '.[docs]'
	rm -rf docs/api/generated   # pages of names that are gone would be orphans (an error with -W)
	$(BIN)/python -m sphinx -W --keep-going -b html docs docs/_build/html

# Lint and format check over the code, type check of the numerical core (configured in pyproject.toml).
LINT_PATHS := edmps_drake tests benchmarks docs scripts
lint: $(STAMP)
	$(BIN)/pip install -e '.[lint]'
	$(BIN)/ruff check $(LINT_PATHS)
	$(BIN)/mypy edmps_drake/math edmps_drake/dmp edmps_drake/learning edmps_drake/metrics.py
	$(BIN)/ruff format --check $(LINT_PATHS)

clean:
	rm -rf $(VENV) out docs/_build docs/auto_examples docs/api/generated docs/sg_execution_times.rst
