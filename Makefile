# pathrl: every target creates .venv when it is missing and installs into it.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
# pytest-xdist workers for make test / test-slow: one per core (the tests run one torch thread each);
# WORKERS=0 runs them in this process (for -x, -s or pdb)
WORKERS ?= auto
XDIST := -n $(WORKERS) --dist worksteal
STAMP := $(VENV)/.installed

.PHONY: install train test test-slow wheel-test lint bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	# setuptools: pyproject's build backend, for make wheel-test's build without isolation (a venv starts with 65)
	$(BIN)/pip install --quiet --upgrade pip "setuptools>=77"
	# torch first, by its exact pin: a CPU wheel on this machine (otherwise pip may pick a CUDA build)
	$(BIN)/pip install --quiet torch==2.13.0
	$(BIN)/pip install --quiet -e ".[dev,onnx]"
	touch $(STAMP)

install: $(STAMP)

train: $(STAMP)
	$(BIN)/python -m pathrl.train $(ARGS)

test: $(STAMP)
	$(BIN)/python -m pytest -q $(XDIST) $(ARGS)

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q $(XDIST) -m slow $(ARGS)

# the wheel installed into a fresh venv, each tool run from an empty directory (.ci/wheel_test.py; KEEP=1 keeps it)
wheel-test: $(STAMP)
	PY=$(PY) $(BIN)/python .ci/wheel_test.py

bench: $(STAMP)
	$(BIN)/python benchmarks/env_throughput.py

clean:
	rm -rf $(VENV) .pytest_cache
