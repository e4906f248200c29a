# Two commands for a fresh machine: `make demo` (the main job) and `make test` (lint + tests).
# Both create .venv when missing and install the project into it.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

# torch: where the CPU build 2.13.0 lies as a local wheel (in PIP_FIND_LINKS or /opt/wheels), installing it
# first keeps pip from downloading a multi-GB CUDA build for stable-baselines3. Elsewhere, pip's usual
# resolution applies (set TORCH_SPEC to choose).
TORCH_WHEEL := $(firstword $(wildcard $(addsuffix /torch-2.13.0*.whl,$(subst :, ,$(PIP_FIND_LINKS))) /opt/wheels/torch-2.13.0*.whl))
ifneq ($(TORCH_WHEEL),)
TORCH_SPEC ?= torch==2.13.0
else
TORCH_SPEC ?= torch>=2.3
endif

.PHONY: demo test test-fast lint bench venv clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet "$(TORCH_SPEC)"
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/hwround demo --out out

# ruff (style, imports, complexity) and mypy (types; its settings and the modules not yet clean: pyproject.toml).
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy

# The suite runs in PYTEST_WORKERS processes (pytest-xdist), one file per worker at a time: module fixtures
# are made once, and the tests of a file share its worker's CPU as they would in one process. The Ray tier runs
# after it, alone: Ray nices its workers, which then starve beside a busy test.
PYTEST_WORKERS ?= 2
PYTEST := $(BIN)/python -m pytest -n $(PYTEST_WORKERS) --dist loadfile

test: lint
	$(PYTEST) -m "not ray"
	$(BIN)/python -m pytest -m ray

# The edit loop: every test but the tiers that take minutes or start processes (each test file marks its own: pytestmark).
test-fast: lint
	$(PYTEST) -m "not slow and not processes and not ray and not wheel"

bench: $(STAMP)
	$(BIN)/python -m benchmarks.sim_speed
	$(BIN)/python -m benchmarks.traffic

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache
