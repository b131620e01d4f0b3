# The learning study of issue 27 (`make study`; i2sl.workflow.study): DAgger against behaviour cloning
# at the same data budget, the imitation error on the learner's own flights, and ablations, each
# chain a `make all` of workflows/iterations.mk into its own RUN, then one markdown file:
#
#   $(STUDY)/study.md        the three tables (DAgger vs BC, imitation error, ablations)
#
# Behaviour cloning is `beta=constant beta.value=1`: every iteration's episodes flown by the expert
# only, aggregated and trained exactly as DAgger's. The DAgger chain of the paper radio is the
# default chain (runs/chain, `make all`). STUDY_RADIOS and STUDY_ABLATIONS select what runs;
# a finished chain is not flown again (its stamps), and the tables list what exists.
SHELL       := /bin/bash
.SHELLFLAGS := -o pipefail -ec
I2SL       ?= .venv/bin/i2sl
ITERATIONS ?= 3
STUDY      ?= runs/study
CHAIN_RUN  ?= runs/chain
STUDY_RADIOS    ?= paper realistic
STUDY_ABLATIONS ?= h1 mean repel1 f2_off f1_off
CHAIN_MAKE  = $(MAKE) --no-print-directory -f workflows/iterations.mk I2SL=$(I2SL) ITERATIONS=$(ITERATIONS) -j2
BC         := beta=constant beta.value=1
# radio -> Hydra overrides; ablation -> overrides of its chain (f1_off, f2_off fly the default chain's model)
radio_ovr    = $(if $(filter paper,$(1)),,$(if $(filter uwb_twr,$(1)),platform=crazyflie )sensor=$(1))  # the range-only radio flies the Crazyflie
dagger_run   = $(if $(filter paper,$(1)),$(CHAIN_RUN),$(STUDY)/dagger-$(1))
abl_ovr_h1     := model.history=1
abl_ovr_mean   := model.pooling=mean
abl_ovr_repel1 := trainer.repel_weight=1
ITERS := $(shell seq 1 $(ITERATIONS))

.PHONY: study study-chains study-imitation study-reports study-tables
study: study-tables

# one chain: $(1) = RUN, $(2) = OVR
chain = $(CHAIN_MAKE) all RUN=$(1) OVR="$(2)"
# the imitation error of every iteration of a chain: $(1) = RUN, $(2) = OVR
define imitation
for i in $(ITERS); do test -s $(1)/imitation/iter$$i.json || \
  $(I2SL) study imitation iteration=$$i paths.models=$(1)/models paths.datasets=$(1)/datasets out=$(1)/imitation $(2); done
endef

study-chains:
	+$(foreach r,$(STUDY_RADIOS),$(call chain,$(call dagger_run,$(r)),$(call radio_ovr,$(r))) && \
		$(call chain,$(STUDY)/bc-$(r),$(call radio_ovr,$(r)) $(BC)) && ) true
	+$(foreach a,$(filter-out f1_off f2_off,$(STUDY_ABLATIONS)),$(call chain,$(STUDY)/abl-$(a),$(abl_ovr_$(a))) && ) true

study-imitation: study-chains
	$(foreach r,$(STUDY_RADIOS),$(call imitation,$(call dagger_run,$(r)),$(call radio_ovr,$(r))) && \
		$(call imitation,$(STUDY)/bc-$(r),$(call radio_ovr,$(r)) $(BC)) && ) true
	$(foreach h,$(filter f1_off f2_off,$(STUDY_ABLATIONS)),test -s $(STUDY)/heads/$(h).json || \
		$(I2SL) study heads --off $(h) --oracle $(CHAIN_RUN)/eval-iter$(ITERATIONS)/metrics.parquet \
		iteration=$(ITERATIONS) paths.models=$(CHAIN_RUN)/models out=$(STUDY)/heads && ) true

# each chain's report again, now with the imitation-error columns beside val_nmse_f2
study-reports: study-imitation
	+$(foreach r,$(STUDY_RADIOS),rm -f $(call dagger_run,$(r))/report.done $(STUDY)/bc-$(r)/report.done && \
		$(call chain,$(call dagger_run,$(r)),$(call radio_ovr,$(r))) && \
		$(call chain,$(STUDY)/bc-$(r),$(call radio_ovr,$(r)) $(BC)) && ) true

study-tables: study-reports
	$(I2SL) study tables --out $(STUDY)/study.md --iterations $(ITERATIONS) --command "make study" \
		--figure $(STUDY)/learning_curve.png \
		$(foreach r,$(STUDY_RADIOS),--versus $(r)=$(call dagger_run,$(r)),$(STUDY)/bc-$(r) \
		  --imitation dagger-$(r)=$(call dagger_run,$(r)) --imitation bc-$(r)=$(STUDY)/bc-$(r)) \
		--ablation default=$(CHAIN_RUN) \
		$(foreach a,$(STUDY_ABLATIONS),--ablation $(a)=$(if $(filter f1_off f2_off,$(a)),$(STUDY)/heads/$(a).json,$(STUDY)/abl-$(a)))
