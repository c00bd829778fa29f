# make bench-sim: the simulator's speed beside RotorPy's, written into BENCHMARKS.md.
# make bench-plant-step: the plant's RK4 step at 1.2/2.4/4.8/9.6 kHz against each other (no RotorPy).
# Included by the top-level Makefile (which defines PYTHON, PY, STAMPS and $(STAMPS)/build).
#
# RotorPy lives in its own environment, $(BENCH_VENV), so that the project's .venv holds only what
# pyproject.toml pins; benchmarks/requirements-rotorpy.txt lists every package installed there, at
# exact versions (numpy and scipy at the project's pins). benchmarks/sim_bench.py runs in .venv and
# calls benchmarks/rotorpy_run.py with $(BENCH_VENV)'s interpreter.

BENCH_VENV ?= .venv-bench
BENCH_PY := $(BENCH_VENV)/bin/python
BENCH_PIP_VERSION ?= 26.3

.PHONY: bench-sim bench-venv bench-plant-step

## bench-venv: the benchmark environment with RotorPy (exact pins, nothing unlisted)
bench-venv: $(STAMPS)/venv-bench
$(STAMPS)/venv-bench: benchmarks/requirements-rotorpy.txt
	@mkdir -p $(STAMPS)
	test -x $(BENCH_PY) || $(PYTHON) -m venv $(BENCH_VENV)
	$(BENCH_PY) -m pip install -q pip==$(BENCH_PIP_VERSION)
	$(BENCH_PY) -m pip install -q --no-deps -r benchmarks/requirements-rotorpy.txt
	$(BENCH_PY) -m pip check
	@touch $@

## bench-sim: one 30 s paper scenario (tiltmrac) beside RotorPy at 100 Hz and 500 Hz, same run
bench-sim: $(STAMPS)/build $(STAMPS)/venv-bench
	$(PY) benchmarks/sim_bench.py --rotorpy-python $(BENCH_PY)

## bench-plant-step: the paper scenario at plant.rate_hz 1200/2400/4800/9600, why 1.2 kHz (BENCHMARKS.md)
bench-plant-step: $(STAMPS)/build
	$(PY) benchmarks/plant_step_study.py

.PHONY: bench-campaign
## bench-campaign: 1000 flights through Dask's LocalCluster; flights/s with 1 and 2 workers
bench-campaign: $(STAMPS)/build
	$(PY) benchmarks/campaign_bench.py

.PHONY: bench-flight-load
FLIGHT_LOAD_N ?= 10
## bench-flight-load: FLIGHT_LOAD_N README flights (sitl + fly) with no load, 1 and 2 cores of stress-ng; completion rates
bench-flight-load: $(STAMPS)/build
	$(PY) benchmarks/flight_load_study.py --n $(FLIGHT_LOAD_N)

.PHONY: bench-link-flights
LINK_FLIGHTS_N ?= 4
LINK_FLIGHTS_LOADS ?= 0 2
## bench-link-flights: LINK_FLIGHTS_N README flights over each autopilot link (MAVLink, PX4 uXRCE-DDS at stock and at the loop's rate), idle and with stress-ng --cpu 2
bench-link-flights: $(STAMPS)/build
	$(PY) benchmarks/link_flight_study.py --n $(LINK_FLIGHTS_N) --loads $(LINK_FLIGHTS_LOADS)
