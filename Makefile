# sphbench: `make benchmarks` installs and runs the default benchmark matrix and writes the
# report; `make test` runs the tests, then the quick matrix and its gates (what CI runs).
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test compile benchmarks benchmarks-quick benchmarks-full gate perf hostile install clean clean-cache pysph

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	@touch $(STAMP)

install: $(STAMP)

# numba's cache of every step-loop family, compiled in parallel processes.
compile: $(STAMP)
	$(BIN)/sphbench compile

# The default case: the hydrostatic tank at 40 particles across the depth.
run: $(STAMP)
	$(BIN)/sphbench run hydrostatic

# `sphbench compile` first: numba compiles each step-loop family once, all cores at once
# (otherwise the tests compile them one after the other, and two matrix workers the same twice).
test: $(STAMP)
	$(BIN)/sphbench compile
	$(BIN)/python -m pytest -q
	$(BIN)/sphbench bench --quick
	$(BIN)/sphbench gate --quick

# The stability study (sphbench stability: the time-step sweeps the case files declare, about
# 2 min), then the default matrix ([benchmark] default of every case file x every installed
# backend that supports the case's physics) on an embedded Dask LocalCluster, then
# reports/index.html and reports/report.md.  Results already computed are reused (content-addressed).
# SPHBENCH_SCHEDULER=tcp://HOST:PORT runs the same matrix on an existing Dask cluster.
benchmarks: $(STAMP)
	$(BIN)/sphbench compile
	$(BIN)/sphbench stability
	$(BIN)/sphbench bench

benchmarks-quick: $(STAMP)
	$(BIN)/sphbench bench --quick

# Every point of every sweep (the finer resolutions: opt-in, much longer).
benchmarks-full: $(STAMP)
	$(BIN)/sphbench bench --full

# The latest results of the default matrix against the gates and benchmarks/baselines.toml.
gate: $(STAMP)
	$(BIN)/sphbench gate

# The performance benchmark: particle-steps per second, scaling to 1e6 particles, memory,
# start-up, wall times of the main cases (reports/perf/perf.md).  PERF_AGAINST=REV also
# measures another revision in the same run and prints the ratios.
perf: $(STAMP)
	$(BIN)/sphbench perf $(if $(PERF_AGAINST),--against $(PERF_AGAINST),)

# Hostile and careless case files (property-based, 1,000 of them): each is refused in one
# line or works; no traceback, no hang over 10 s, nothing written under reports/.
hostile: $(STAMP)
	SPHBENCH_HOSTILE_EXAMPLES=1000 $(BIN)/python -m pytest -q tests/test_hostile_input.py

# PySPH 1.0b2 in an environment of its own (.pysph/venv) for the pysph-wcsph backend, which
# runs it in a subprocess; without it the backend is listed as unavailable.
pysph:
	PYTHON=$(PYTHON) sh solvers/pysph_adapter/build_pysph.sh .pysph

clean-cache:
	rm -rf $(HOME)/.cache/sphbench/numba

clean:
	rm -rf $(VENV) reports/runs .pytest_cache
