# i2sl — make-driven I2SL runs. `make all` and `make test` bootstrap the venv themselves.
# The iteration chain is a make graph (workflows/iterations.mk): `make all` continues where it
# stopped, re-runs only what a change of conf/ or OVR/SCALE invalidates, and is safe with -j2.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
I2SL   := $(BIN)/i2sl
STAMP  := $(VENV)/.installed
BENCH_STAMP := $(VENV)/.installed-bench
ITERATIONS ?= 3
OVR ?=
SCALE ?= small
N ?=
# ITERATIONS, OVR, SCALE, N and RUN given on the command line reach the chain's make through MAKEFLAGS.
CHAIN_MAKE = $(MAKE) --no-print-directory -f workflows/iterations.mk I2SL=$(I2SL)

.PHONY: all test lint bench venv clean zigzag iteration report chain-clean graph specmap

# Two jobs by default: evaluation i flies beside iteration i+1's collection and training (2 cores).
JOBS ?= 2
all: $(STAMP)
	$(CHAIN_MAKE) -j$(JOBS) all

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev]'
	touch $(STAMP)

# The peers the bench compares against (VMAS, RotorPy): the [bench] extra, on top of the venv.
$(BENCH_STAMP): $(STAMP) pyproject.toml
	$(BIN)/python -m pip install -q -e '.[bench]'
	touch $(BENCH_STAMP)

venv: $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q -p no:cacheprovider
	$(BIN)/ruff check i2sl tests
	$(BIN)/lint-imports

lint: $(STAMP)
	$(BIN)/ruff check i2sl tests
	$(BIN)/lint-imports

# Throughput table (bench/results.md + .json), with the peers installed and a `make all` into a
# temporary directory timed in the same run. `make bench BENCH=--quick` is a smoke run.
BENCH ?=
bench: $(BENCH_STAMP)
	$(I2SL) bench $(BENCH)

zigzag: $(STAMP)
	$(I2SL) zigzag out=runs/zigzag-oracle

clean:
	rm -rf runs datasets models reports

iteration: $(STAMP)
	$(CHAIN_MAKE) iteration

report: $(STAMP)
	$(CHAIN_MAKE) report

# The sensor-spec map of the chain's last model (runs/chain/specmap/report.md; builds the chain's training first).
specmap: $(STAMP)
	$(CHAIN_MAKE) specmap

chain-clean:
	$(CHAIN_MAKE) chain-clean

graph:
	@$(CHAIN_MAKE) graph
