# The I2SL iteration chain (paper §2.2): for each iteration i, collect -> aggregate -> train -> evaluate.
# Included by the top-level Makefile; every target can also be run on its own:
#   make iteration N=2            one iteration's commands (needs iteration N-1's model)
#   make all ITERATIONS=3         the whole chain from scratch, then the report
#   make all OVR="model=paper"    any Hydra overrides, passed to every command
I2SL       ?= .venv/bin/i2sl
ITERATIONS ?= 3
RUN        ?= runs/chain
OVR        ?=
SCALE      ?= small
CHAIN       = paths.datasets=$(RUN)/datasets paths.models=$(RUN)/models
ifeq ($(SCALE),paper)
CHAIN += scale=paper
endif

.PHONY: all iteration oracle-zigzag report chain-clean

all: chain-clean oracle-zigzag
	@for i in $$(seq 1 $(ITERATIONS)); do $(MAKE) --no-print-directory -f workflows/iterations.mk iteration N=$$i I2SL=$(I2SL) RUN=$(RUN) OVR='$(OVR)' SCALE=$(SCALE) || exit 1; done
	$(MAKE) --no-print-directory -f workflows/iterations.mk report I2SL=$(I2SL) RUN=$(RUN) OVR='$(OVR)' ITERATIONS=$(ITERATIONS) SCALE=$(SCALE)

chain-clean:
	rm -rf $(RUN)

oracle-zigzag:
	$(I2SL) zigzag controller=oracle out=$(RUN)/zigzag-oracle $(CHAIN) $(OVR)

iteration:
	@test -n "$(N)" || (echo "usage: make iteration N=<i>" >&2; exit 2)
	$(I2SL) collect iteration=$(N) out=$(RUN)/collect-iter$(N) $(CHAIN) $(OVR)
	$(I2SL) aggregate iteration=$(N) $(CHAIN) $(OVR)
	$(I2SL) train iteration=$(N) $(CHAIN) $(OVR)
	$(I2SL) evaluate iteration=$(N) out=$(RUN)/eval-iter$(N) $(CHAIN) $(OVR)

report:
	$(I2SL) report report.iterations=$(ITERATIONS) report.evals=$(RUN)/eval-iter out=$(RUN)/report $(CHAIN) $(OVR)
