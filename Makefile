# tiltmrac: `make all` sets up, derives, builds, runs the cross-check self-test, then flies the
# paper's cart-pulling test with all four laws and writes its report (runs/paper/report/);
# `make test` runs every test. Both start from nothing on a fresh machine.
# Every target that compiles or installs lists all the files it reads, so an edit anywhere in
# generated/, cpp/ (cpp/sim/ too), runtime/ or derive/ rebuilds (tests/test_makefile.py).
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
STAMPS := .stamps

DERIVE_SRC := $(shell find derive -name '*.py' -o -name '*.jinja') $(shell find cpp -name '*.pyi')
# every file below generated/ and cpp/ (a wildcard would list the folder cpp/sim, not its files)
BUILD_SRC := $(shell find generated cpp -type f) $(shell find runtime derive -name '*.py') CMakeLists.txt pyproject.toml

.PHONY: all setup derive build selftest paper lint test test-fast mutants bench clean

all: paper

## setup: the virtual environment with every pinned dependency (pyproject.toml)
setup: $(STAMPS)/venv
$(STAMPS)/venv: $(STAMPS)/requirements.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip
	$(PIP) install -q $$(cat $<)
	@touch $@

# pyproject.toml's pins, one a line; rewritten only when they change, so an edit elsewhere in
# pyproject.toml (a pytest marker) does not reinstall the environment and rederive
$(STAMPS)/requirements.txt: pyproject.toml
	@mkdir -p $(STAMPS)
	@$(PYTHON) -c "import tomllib; d = tomllib.load(open('pyproject.toml', 'rb')); \
	  p = d['project']; print('\n'.join(d['build-system']['requires'] + p['dependencies'] + \
	  [r for extra in p['optional-dependencies'].values() for r in extra]))" > $@.tmp
	@if cmp -s $@.tmp $@; then rm $@.tmp; else mv $@.tmp $@; fi

## derive: regenerate generated/ from derive/ (only when a derivation source changed)
derive: $(STAMPS)/derive
$(STAMPS)/derive: $(DERIVE_SRC) $(STAMPS)/venv
	PYTHONHASHSEED=0 $(PY) -m derive
	@touch $@

## build: compile generated/ + cpp/ into tiltmrac.kernels and tiltmrac.kernels_f32
build: $(STAMPS)/build
$(STAMPS)/build: $(STAMPS)/derive $(BUILD_SRC)
	$(PIP) install -q --no-build-isolation --no-deps .
	@touch $@

## selftest: the generated kernels against the independent transcription of the paper
selftest: $(STAMPS)/build
	$(PY) tests/selftest.py

## paper: the paper's flight test in simulation, four laws, Figs. 4-10 and Table I (docs/simulation.md)
paper: selftest
	$(VENV)/bin/tiltmrac paper --out runs/paper --force

## lint: ruff (pyflakes, pycodestyle, isort, bugbear) over the tree, mypy over runtime/ and derive/,
## and mypy's stubtest of generated/kernels*.pyi against the installed extensions (pyproject.toml;
## the stubs' known differences from pybind11 in tools/stubtest-allowlist.txt); make test runs it
lint: $(STAMPS)/build
	$(VENV)/bin/ruff check --quiet .
	$(VENV)/bin/mypy
	$(PY) -m mypy.stubtest --allowlist tools/stubtest-allowlist.txt tiltmrac.kernels tiltmrac.kernels_f32

## test: make lint, then every test (cross-checks, symbolic proofs, property tests, staleness, flights in real time)
test: lint
	$(PY) -m pytest -q

## test-fast: the suite without the tests marked slow (real-time flights, multi-process Dask, the long
## exhaustive checks; tests/conftest.py marks them) and each property test on a fiftieth of its
## examples (the hypothesis profile "fast" of tests/conftest.py), for the edit-test loop
test-fast: $(STAMPS)/build
	$(PY) -m pytest -q -m "not slow" --hypothesis-profile=fast

## mutants: apply each mutant of tests/mutants/*.toml in a scratch copy, run its tests, report
## killed / survived / stale (on demand; MUTANTS=name,... picks some)
mutants: $(STAMPS)/build
	$(PY) tools/mutants.py $(if $(MUTANTS),--only $(MUTANTS))

## bench: derive time, kernel sizes, the control step's speed, firmware size, stack and instructions into BENCHMARKS.md
bench: $(STAMPS)/build firmware firmware-host firmware-base bench-sim bench-plant-step bench-campaign
	$(PY) benchmarks/derive_bench.py
	$(PY) benchmarks/step_bench.py
	$(PY) benchmarks/firmware_report.py

clean:
	rm -rf build $(STAMPS) runs

# make firmware / firmware-host / firmware-run / firmware-report (the Cortex-M4F image under QEMU)
include firmware/firmware.mk
# make bench-sim (the simulator beside RotorPy, in its own .venv-bench)
include benchmarks/bench.mk

# ---------------------------------------------------------------------------- the barrier study
## barrier-study: (46) against (47) and pd over h_max, M, random draws, controller rates and a 300 s
## hover, as campaigns (runs/barrier-study/), written into docs/barrier-study.md and its figures
.PHONY: barrier-study
barrier-study: $(STAMPS)/build
	$(PY) -m tiltmrac.runtime.campaign.barrier_study --runs runs/barrier-study \
	    --page docs/barrier-study.md --figures docs/barrier-study
