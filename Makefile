# Two commands on a fresh machine: `make run` (set up, then the paper scenario) and
# `make test` (set up, then the whole suite). Both are idempotent: the virtual environment in
# .venv is made once and reinstalled only when setup.py changes.
# The ROS 2 Jazzy wheels exist for CPython 3.11 only, hence python3.11.
PYTHON ?= python3.11
VENV := .venv
STAMP := $(VENV)/.installed
BIN := $(VENV)/bin

# DDS stays on this machine: shared-memory transport only, localhost discovery.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export FASTDDS_BUILTIN_TRANSPORTS := SHM

.PHONY: setup run test test-core reproduce bags bench docs sweep-docs clean

setup: $(STAMP)

$(STAMP): setup.py setup.cfg package.xml
	@command -v $(PYTHON) >/dev/null || { echo "error: $(PYTHON) not found; the ROS 2 Jazzy wheels need CPython 3.11 (set PYTHON=/path/to/python3.11)"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[ros,blas,test,bench,sweep]'
	touch $(STAMP)

run: $(STAMP)
	rm -rf bags/latest
	$(BIN)/auv-domp run --params config/paper.yaml --speed 20 --plot out/paper.png --bag bags/latest

# The sample recordings in bags/samples: run A of the paper (250 s) with and without observer.
bags: $(STAMP)
	rm -rf bags/samples/paper_A_observer bags/samples/paper_A_no_observer
	$(BIN)/auv-domp run --params config/paper.yaml --duration 250 --speed 20 --bag bags/samples/paper_A_observer
	$(BIN)/auv-domp run --params config/paper.yaml --duration 250 --speed 20 --no-observer --bag bags/samples/paper_A_no_observer

reproduce: $(STAMP)
	$(BIN)/auv-domp reproduce --params config/paper.yaml --out out/reproduce

bench: $(STAMP)
	$(BIN)/auv-domp bench

# The figures the README and docs/ quote, from the runs that print them (test_docs_figures.py
# checks them): the paper table, the 3-D survey, the suite's size.
docs: $(STAMP)
	$(BIN)/python -m auv_domp.docs_figures

# The robustness sweep of docs/routes.md run again (800 runs of 500 s: about 6.5 minutes on 2
# cores): its rows, figures and summary into docs/, then the pages' figures from them.
sweep-docs: $(STAMP)
	rm -rf out/sweep200
	$(BIN)/auv-domp sweep --params config/paper.yaml --n 200 --seed 0 --jobs 2 --out out/sweep200
	mkdir -p docs/data
	cp out/sweep200/results.csv docs/data/sweep200.csv
	cp out/sweep200/summary.json docs/data/sweep200.json
	cp out/sweep200/boxplots.png docs/sweep_boxplots.png
	cp out/sweep200/worst_cases.png docs/sweep_worst_cases.png
	$(BIN)/python -m auv_domp.docs_figures

# Two workers (test/conftest.py: the ROS tests on one, the core's files on the other), then
# the core on Python 3.12.
test: $(STAMP)
	$(BIN)/python -m pytest -n 2 --dist loadgroup
	@$(MAKE) --no-print-directory test-core

# The core without ROS on Jazzy's own Python (Ubuntu 24.04 ships 3.12; the ROS wheels here are
# cp311-only): its own environment with the core's dependencies, and the tests of the model,
# observer, MPC (the native step compiled under it), parameters and routes. Skipped, saying
# so, where no 3.12 runs (pyenv's shim answers to python3.12 without one).
PYTHON_CORE ?= $(firstword $(wildcard $(HOME)/.pyenv/versions/3.12*/bin/python3.12) python3.12)
CORE_VENV := .venv-py312
CORE_STAMP := $(CORE_VENV)/.installed
CORE_TESTS := test/test_core_imports.py test/test_model.py test/test_observer.py \
	test/test_mpc.py test/test_native.py test/test_params.py test/test_geometry.py \
	test/test_route.py test/test_gate.py test/test_metrics.py test/test_command.py \
	test/test_currents.py test/test_speed.py

test-core:
	@if $(PYTHON_CORE) -c 'import sys; sys.exit(sys.version_info[:2] != (3, 12))' 2>/dev/null; \
	then $(MAKE) --no-print-directory $(CORE_STAMP) && \
		$(CORE_VENV)/bin/python -m pytest -q -p no:cacheprovider $(CORE_TESTS); \
	else echo "test-core: skipped: no Python 3.12 runs here (PYTHON_CORE=$(PYTHON_CORE));" \
		"the core's claim to run on 3.12 is not tested"; fi

$(CORE_STAMP): setup.py setup.cfg package.xml
	$(PYTHON_CORE) -m venv $(CORE_VENV)
	$(CORE_VENV)/bin/python -m pip install --quiet --upgrade pip
	$(CORE_VENV)/bin/python -m pip install --quiet -e . 'pytest>=8,<10' 'pytest-xdist>=3.5,<4' \
		'hypothesis>=6.100,<7'
	touch $(CORE_STAMP)

clean:
	rm -rf $(VENV) $(CORE_VENV) build install log out .pytest_cache
