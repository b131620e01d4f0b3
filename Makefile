# i2sl — make-driven I2SL runs. `make all` and `make test` bootstrap the venv themselves.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
I2SL   := $(BIN)/i2sl
STAMP  := $(VENV)/.installed
ITERATIONS ?= 3
OVR ?=
SCALE ?= small
N ?=

.PHONY: all test lint bench venv clean zigzag iteration report

all: $(STAMP)
	$(MAKE) --no-print-directory -f workflows/iterations.mk all I2SL=$(I2SL) ITERATIONS=$(ITERATIONS) OVR='$(OVR)' SCALE=$(SCALE)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev]'
	touch $(STAMP)

venv: $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q -p no:cacheprovider
	$(BIN)/ruff check i2sl tests
	$(BIN)/lint-imports

lint: $(STAMP)
	$(BIN)/ruff check i2sl tests
	$(BIN)/lint-imports

# Throughput table (bench/results.md + .json); peers need the extra: pip install -e '.[bench]'.
# `make bench BENCH=--quick` is a smoke run.
BENCH ?=
bench: $(STAMP)
	$(I2SL) bench $(BENCH)

zigzag: $(STAMP)
	$(I2SL) zigzag out=runs/zigzag-oracle

clean:
	rm -rf runs datasets models reports

iteration: $(STAMP)
	$(MAKE) --no-print-directory -f workflows/iterations.mk iteration N=$(N) I2SL=$(I2SL) OVR='$(OVR)' SCALE=$(SCALE)

report: $(STAMP)
	$(MAKE) --no-print-directory -f workflows/iterations.mk report I2SL=$(I2SL) ITERATIONS=$(ITERATIONS) OVR='$(OVR)'
