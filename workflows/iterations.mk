# The I2SL iteration chain (paper §2.2) as a make graph. Run through the top-level Makefile (which
# bootstraps the venv); every step is a file target, so `make all` continues where it stopped and
# re-runs only what a change invalidates:
#
#   $(RUN)/zigzag.done             oracle zigzag              <- conf(1), params
#   $(RUN)/iter<i>/collect.done    dataset version E_i        <- iter<i-1>/train.done, conf(i), params
#   $(RUN)/iter<i>/aggregate.done  E after iteration i        <- iter<i>/collect.done, iter<i-1>/aggregate.done, conf(i), params
#   $(RUN)/iter<i>/train.done      models/iter<i>/model       <- iter<i>/aggregate.done, iter<i-1>/train.done, conf(i), params
#   $(RUN)/reference.done          eval-reference (the cache) <- conf(1), params
#   $(RUN)/iter<i>/evaluate.done   eval-iter<i>/summary.json  <- iter<i>/train.done, reference.done, conf(i), params
#   $(RUN)/report.done             report/report.md           <- iter<1..n>/{train,evaluate}.done, conf(1), params, report.params (, specmap.done)
#   $(RUN)/specmap.done            specmap/report.md          <- iter<n>/train.done, conf(n), conf/specmap, params (`make specmap` only)
#
# conf(i) is every YAML file under $(CONF) except the iteration files of other iterations (a coarse
# superset of what Hydra composes: a group file that is not selected still counts); the report and
# the zigzag compose iteration 1. params.txt holds OVR and SCALE, report.params ITERATIONS; each is
# rewritten only when its text changes, so another OVR re-runs everything and `make all
# ITERATIONS=4` after 3 adds iteration 4 and the report. Code changes are not tracked: `make
# chain-clean` starts over. Each stamp holds the path its command printed (`output: <path>`) and is
# written only after the command succeeded; a killed collect continues from its finished shards
# (--resume), a killed evaluation or zigzag leaves the previous directory in place
# (overwrite=true: the new one replaces it only once complete).
#
# `make -j2` runs the zigzag beside iteration 1, and evaluation i beside iteration i+1's collect,
# aggregate and train: they share only the run ledger (record files created exclusively, index
# lines appended under a lock) and read-only inputs.
#
#   make all                     the chain, then the report (continues where it stopped)
#   make iteration N=2           iteration 2 up to date (and iteration 1 if it is not)
#   make all OVR="model=paper"   any Hydra overrides, passed to every command
#   make graph                   this graph, with the real file names
#   make transfer                the last iteration on RotorPy (transfer cells, not part of all)
#   make rotorpy-iteration       one more DAgger iteration collected on RotorPy, then its evaluation
SHELL       := /bin/bash
.SHELLFLAGS := -o pipefail -ec
.DELETE_ON_ERROR:
.SUFFIXES:

I2SL       ?= .venv/bin/i2sl
ITERATIONS ?= 3
RUN        ?= runs/chain
CONF       ?= conf
OVR        ?=
SCALE      ?= small
N          ?=
CHAIN       = paths.datasets=$(RUN)/datasets paths.models=$(RUN)/models scale=$(SCALE)
# the commands compose the very files the graph depends on
export I2SL_CONF := $(abspath $(CONF))

ifeq ($(shell [ "$(ITERATIONS)" -ge 1 ] 2>/dev/null && echo ok),)
$(error ITERATIONS=$(ITERATIONS): must be an integer >= 1)
endif
ifneq ($(filter iteration,$(MAKECMDGOALS)),)
ifeq ($(shell [ "$(N)" -ge 1 ] 2>/dev/null && echo ok),)
$(error N=$(N): usage: make iteration N=<i> with i >= 1)
endif
endif

# --- the settings as files: rewritten only when they change (so their mtime marks a change) ---
PARAMS        := $(RUN)/params.txt
REPORT_PARAMS := $(RUN)/report.params
PARAMS_TEXT   := OVR=$(OVR) SCALE=$(SCALE)
REPORT_TEXT   := ITERATIONS=$(ITERATIONS)
# (not for `make chain-clean` or `make graph`, which build nothing)
ifneq ($(filter-out chain-clean graph graph-nothing,$(MAKECMDGOALS))$(if $(MAKECMDGOALS),,all),)
ifneq ($(file <$(PARAMS)),$(PARAMS_TEXT))
$(shell mkdir -p $(RUN))
$(file >$(PARAMS),$(PARAMS_TEXT))
endif
ifneq ($(file <$(REPORT_PARAMS)),$(REPORT_TEXT))
$(shell mkdir -p $(RUN))
$(file >$(REPORT_PARAMS),$(REPORT_TEXT))
endif
endif

CONF_FILES  := $(sort $(wildcard $(CONF)/*.yaml $(CONF)/*/*.yaml))
CONF_SHARED := $(filter-out $(CONF)/iteration/% $(CONF)/specmap/% $(CONF)/generalize/%,$(CONF_FILES))  # the spec map and the generalisation table are no chain steps
conf_of      = $(CONF_SHARED) $(CONF)/iteration/$(1).yaml
LAST        := $(shell n=$(ITERATIONS); m=$(or $(N),0); echo $$(( m > n ? m : n )))
ITERS       := $(shell seq 1 $(LAST))
prev         = $(word $(1),0 $(ITERS))

# A recipe's last line: the path after `output: ` in the command's log becomes the stamp.
define finish
@sed -n 's/^output: //p' $@.log | tail -n 1 > $@.tmp && test -s $@.tmp && mv -f $@.tmp $@ && rm -f $@.log
endef

.PHONY: all iteration oracle-zigzag report chain-clean graph transfer rotorpy-iteration

all: $(RUN)/zigzag.done $(RUN)/report.done

iteration: $(RUN)/iter$(N)/evaluate.done

oracle-zigzag: $(RUN)/zigzag.done

report: $(RUN)/report.done

chain-clean:
	rm -rf $(RUN)

$(RUN)/zigzag.done: $(call conf_of,1) $(PARAMS)
	@rm -rf $(RUN)/.tmp-zigzag-oracle-*
	$(I2SL) zigzag controller=oracle out=$(RUN)/zigzag-oracle overwrite=true $(CHAIN) $(OVR) | tee $@.log
	$(finish)

# The reference cells (the oracle's, the inverted baseline's, the EKF's: evaluate.cache) depend on no
# model: flown once into the cache beside iteration 1's collect and train, after the zigzag, so that
# every evaluation flies only its learned cells (and the last one IL4MRC's) and evaluation 1 is done
# before iteration 3's collect ends (a slot it would hold is one iteration 3's aggregate waits for).
$(RUN)/reference.done: $(call conf_of,1) $(PARAMS)
	@rm -rf $(RUN)/.tmp-eval-reference-*
	$(I2SL) evaluate iteration=1 out=$(RUN)/eval-reference overwrite=true $(CHAIN) $(OVR) evaluate.reference_only=true | tee $@.log
	$(finish)

# The last iteration's evaluation is on the critical path with nothing beside it: its cells fly
# EVAL_JOBS at a time. Earlier ones run beside the next iteration's training and leave IL4MRC out
# (the report's baseline rows come from the last evaluation), and only the last training fits it.
EVAL_JOBS ?= 2
eval_args = $(if $(filter $(1),$(ITERATIONS)),evaluate.jobs=$(EVAL_JOBS),'evaluate.controllers=[learned,oracle,inverted]')
train_args = $(if $(filter $(1),$(ITERATIONS)),,il4mrc.fit=false)

# One iteration's four steps; $(1) = i, $(2) = i - 1 (0 for the first iteration).
define iteration_rules
$(RUN)/iter$(1)/collect.done: $(call conf_of,$(1)) $(PARAMS) $(if $(filter-out 0,$(2)),$(RUN)/iter$(2)/train.done)
	@mkdir -p $$(@D)
	$(I2SL) collect --resume iteration=$(1) out=$(RUN)/collect-iter$(1) $$(CHAIN) $$(OVR) | tee $$@.log
	$$(finish)

$(RUN)/iter$(1)/aggregate.done: $(RUN)/iter$(1)/collect.done $(if $(filter-out 0,$(2)),$(RUN)/iter$(2)/aggregate.done) $(call conf_of,$(1)) $(PARAMS)
	$(I2SL) aggregate iteration=$(1) $$(CHAIN) $$(OVR) | tee $$@.log
	$$(finish)

$(RUN)/iter$(1)/train.done: $(RUN)/iter$(1)/aggregate.done $(if $(filter-out 0,$(2)),$(RUN)/iter$(2)/train.done) $(call conf_of,$(1)) $(PARAMS)
	$(I2SL) train iteration=$(1) $$(CHAIN) $(call train_args,$(1)) $$(OVR) | tee $$@.log
	$$(finish)

$(RUN)/iter$(1)/evaluate.done: $(RUN)/iter$(1)/train.done $(RUN)/reference.done $(call conf_of,$(1)) $(PARAMS)
	@rm -rf $(RUN)/.tmp-eval-iter$(1)-*
	$(I2SL) evaluate iteration=$(1) out=$(RUN)/eval-iter$(1) overwrite=true $$(CHAIN) $(call eval_args,$(1)) $$(OVR) | tee $$@.log
	$$(finish)
endef
$(foreach i,$(ITERS),$(eval $(call iteration_rules,$(i),$(call prev,$(i)))))

# Every training before any evaluation: make -j2 starts the ready prerequisite listed first, so a freed
# slot goes to the next iteration's collect (the critical path) rather than to an earlier evaluation,
# which fills the other core; the last evaluation first among them.
# The report is the last step, both cores free: a forked process flies half of its panel flights.
REPORT_JOBS ?= 2
REPORT_INPUTS := $(foreach i,$(shell seq 1 $(ITERATIONS)),$(RUN)/iter$(i)/train.done) \
	$(RUN)/iter$(ITERATIONS)/evaluate.done $(foreach i,$(shell seq 1 $(ITERATIONS)),$(RUN)/iter$(i)/evaluate.done)
$(RUN)/report.done: $(REPORT_INPUTS) $(call conf_of,1) $(PARAMS) $(REPORT_PARAMS) $(wildcard $(RUN)/specmap.done)
	@rm -rf $(RUN)/.tmp-report-*
	$(I2SL) report report.iterations=$(ITERATIONS) report.jobs=$(REPORT_JOBS) report.evals=$(RUN)/eval-iter out=$(RUN)/report $(CHAIN) $(OVR) | tee $@.log
	$(finish)

# Transfer (issue 11; not in `make all`: a RotorPy cell flies ~300x slower than a reduced one): the
# last iteration's learned controller, the oracle and the sensor-inverted baseline on RotorPy with
# and without gusts (TRANSFER_FLIGHTS flights per cell), beside the reduced model's own cells.
TRANSFER         ?= [rotorpy,rotorpy_gusty]
TRANSFER_FLIGHTS ?= 4
transfer: $(RUN)/transfer.done
$(RUN)/transfer.done: $(RUN)/iter$(ITERATIONS)/train.done $(call conf_of,$(ITERATIONS)) $(PARAMS)
	@rm -rf $(RUN)/.tmp-transfer-iter$(ITERATIONS)-*
	$(I2SL) evaluate iteration=$(ITERATIONS) out=$(RUN)/transfer-iter$(ITERATIONS) overwrite=true 'evaluate.controllers=[learned,oracle,inverted]' \
		'evaluate.transfer=$(TRANSFER)' evaluate.transfer_flights=$(TRANSFER_FLIGHTS) $(CHAIN) $(OVR) | tee $@.log
	$(finish)

# One more DAgger iteration collected on RotorPy (issue 11, "closing the gap"; not in `make all`):
# iteration ITERATIONS+1 flies pi = beta pi* + (1 - beta) pi_hat_ITERATIONS on sim=RP_SIM, the expert
# labels every state, the version (its physics in the manifest) aggregates into the same dataset,
# the model warm-starts from the last iteration, and the evaluation flies the transfer cells too.
# It is the chain's next iteration: do not also run `make all ITERATIONS=<that>` on the same RUN.
RP_SIM      ?= rotorpy
RP_EPISODES ?= 32
RP_ITER     := $(shell echo $$(( $(ITERATIONS) + 1 )))
RP_DIR      := $(RUN)/iter$(RP_ITER)-$(RP_SIM)
rotorpy-iteration: $(RP_DIR)/evaluate.done
$(RP_DIR)/collect.done: $(RUN)/iter$(ITERATIONS)/train.done $(RUN)/iter$(ITERATIONS)/aggregate.done $(call conf_of,$(RP_ITER)) $(PARAMS)
	@mkdir -p $(@D)
	$(I2SL) collect --resume iteration=$(RP_ITER) sim=$(RP_SIM) iteration.episodes=$(RP_EPISODES) out=$(RP_DIR)/collect $(CHAIN) $(OVR) | tee $@.log
	$(finish)
$(RP_DIR)/aggregate.done: $(RP_DIR)/collect.done
	$(I2SL) aggregate iteration=$(RP_ITER) $(CHAIN) $(OVR) | tee $@.log
	$(finish)
$(RP_DIR)/train.done: $(RP_DIR)/aggregate.done
	$(I2SL) train iteration=$(RP_ITER) $(CHAIN) $(OVR) | tee $@.log
	$(finish)
$(RP_DIR)/evaluate.done: $(RP_DIR)/train.done
	@rm -rf $(RP_DIR)/.tmp-eval-*
	$(I2SL) evaluate iteration=$(RP_ITER) out=$(RP_DIR)/eval overwrite=true 'evaluate.controllers=[learned,oracle,inverted]' \
		'evaluate.transfer=$(TRANSFER)' evaluate.transfer_flights=$(TRANSFER_FLIGHTS) $(CHAIN) $(OVR) | tee $@.log
	$(finish)

# The sensor-spec map of iteration $(SPECMAP_ITER)'s model (`make specmap`; not part of `all`): specmap/report.md.
SPECMAP_ITER ?= $(ITERATIONS)
.PHONY: specmap
specmap: $(RUN)/specmap.done
$(RUN)/specmap.done: $(RUN)/iter$(SPECMAP_ITER)/train.done $(call conf_of,$(SPECMAP_ITER)) $(wildcard $(CONF)/specmap/*.yaml) $(PARAMS)
	@rm -rf $(RUN)/.tmp-specmap-*
	$(I2SL) specmap iteration=$(SPECMAP_ITER) out=$(RUN)/specmap overwrite=true $(CHAIN) $(OVR) | tee $@.log
	$(finish)

# Every stamp with what it depends on, read from make's own rule database (conf files folded).
graph:
	@$(MAKE) --no-print-directory -pq -f $(firstword $(MAKEFILE_LIST)) RUN=$(RUN) CONF=$(CONF) \
		ITERATIONS=$(ITERATIONS) N=$(N) graph-nothing 2>/dev/null \
	| awk -v run='$(RUN)/' -v conf='$(CONF)/' ' \
		/^# Not a target/ { skip = 1; next } \
		index($$0, run) == 1 && /:/ && !skip { \
			split($$0, tp, ": "); out = ""; nc = 0; it = ""; \
			n = split(tp[2], d, " "); \
			for (k = 1; k <= n; k++) { \
				if (index(d[k], conf) == 1) { nc++; if (d[k] ~ /\/iteration\//) it = d[k]; continue } \
				out = out " " d[k] } \
			printf "%s <-%s conf(%d files: shared + %s)\n", tp[1], out, nc, it } \
		{ skip = 0 }' | sort -V

.PHONY: graph-nothing
graph-nothing: ;
