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

.PHONY: setup run test reproduce bags bench clean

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

# Two workers (test/conftest.py: the ROS tests on one, the core's files on the other).
test: $(STAMP)
	$(BIN)/python -m pytest -n 2 --dist loadgroup

clean:
	rm -rf $(VENV) build install log out .pytest_cache
