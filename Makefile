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

.PHONY: all test lint bench venv clean zigzag iteration report chain-clean graph experts generalize large transfer rotorpy-iteration specmap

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

# The generalisation table (conf/generalize/default.yaml: F = 3..20, line and random spawns) of the
# chain's last iteration, learned vs its expert on the same seeds: runs/generalize/generalize.md.
GEN_OUT ?= runs/generalize
generalize: $(STAMP)
	rm -rf $(GEN_OUT)
	$(I2SL) generalize iteration=$(ITERATIONS) paths.models=runs/chain/models paths.datasets=runs/chain/datasets \
		scale=$(SCALE) $(OVR) out=$(GEN_OUT)

iteration: $(STAMP)
	$(CHAIN_MAKE) iteration

report: $(STAMP)
	$(CHAIN_MAKE) report

# One chain per other expert (runs/expert-<x>/report/report.md): the default chain is reynolds_safe
# (runs/chain), the paper's reynolds is `make all RUN=runs/recipe-paper OVR=recipe=paper`.
EXPERTS ?= olfati_saber vasarhelyi
experts: $(STAMP)
	for x in $(EXPERTS); do $(CHAIN_MAKE) -j$(JOBS) all RUN=runs/expert-$$x OVR="flocking=$$x $(OVR)" || exit 1; done

# The last iteration's controllers on RotorPy, with and without gusts (issue 11; after `make all`).
transfer: $(STAMP)
	$(CHAIN_MAKE) transfer

# One more DAgger iteration collected on RotorPy (RP_SIM, RP_EPISODES), aggregated, trained, evaluated.
rotorpy-iteration: $(STAMP)
	$(CHAIN_MAKE) rotorpy-iteration

# The sensor-spec map of the chain's last model (runs/chain/specmap/report.md; builds the chain's training first).
specmap: $(STAMP)
	$(CHAIN_MAKE) specmap

chain-clean:
	$(CHAIN_MAKE) chain-clean

graph:
	@$(CHAIN_MAKE) graph

# The large-swarm table (README "Large swarms"): F = 100 and 1,000, learned (k = 8 strongest readings)
# against its expert on the k-nearest cut-off, with the default chain's iteration-3 model.
LARGE ?=
large: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/python bench/large_swarms.py $(LARGE) paths.models=runs/chain/models
