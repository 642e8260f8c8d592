# The comparison pipeline: two scans of one pipe (pre/post lining, or two surveys) aligned and
# compared, on top of each scan's deployment pipeline.
#
#   make -f pipelines/compare.mk PRE=<deployment-a> POST=<deployment-b> [OUT=<dir>] [BIN=<dir>]
#        [PRE_OUT=<dir>] [POST_OUT=<dir>] [ALIGN_FLAGS='--min-thickness-mm 1.5'] [CONFIG=<pipescan.yml>] [-j2]
#
# Steps: deployment.mk on PRE and on POST (each does nothing when up to date) -> align-scans
# -> compare-report. OUT (default <POST>/derived/compare) receives align-scans' files and
# report.html; PRE_OUT/POST_OUT are the scans' derived folders (deployment.mk's OUT). Every
# step is a real file target written atomically, so a second run does nothing (docs/pipeline.md).
# CONFIG (the site's pipescan.yml) goes to both scans' pipelines; align-scans and compare-report
# take the options POST's entry gives them (its POST_OUT/config.mk, docs/layout.md#pipescanyml).
ifndef PRE
$(error set PRE=<deployment a> (e.g. the pre-lining scan))
endif
ifndef POST
$(error set POST=<deployment b> (e.g. the post-lining scan))
endif
THIS := $(lastword $(MAKEFILE_LIST))
PIPELINES := $(dir $(THIS))
include $(PIPELINES)common.mk
$(foreach v,PRE POST OUT BIN PRE_OUT POST_OUT CONFIG,$(call check_path,$(v)))
BIN ?= $(PIPELINES)../build/bin
PRE_OUT ?= $(PRE)/derived
POST_OUT ?= $(POST)/derived
OUT ?= $(POST_OUT)/compare
LOGS := $(OUT)/logs
ALIGN_FLAGS ?=
REPORT_FLAGS ?=
TOOL_FLAGS ?=
CONFIG ?=

$(foreach v,OUT BIN PRE_OUT POST_OUT,$(call check_path,$(v)))

.DELETE_ON_ERROR:
.SUFFIXES:

# The scans' own pipelines first (sub-makes: their targets are theirs), then this file's targets.
.PHONY: all compare
all:
	@$(MAKE) --no-print-directory -f $(call q,$(PIPELINES)deployment.mk) DEPLOY=$(call q,$(PRE)) OUT=$(call q,$(PRE_OUT)) BIN=$(call q,$(BIN)) CONFIG=$(call q,$(CONFIG))
	@$(MAKE) --no-print-directory -f $(call q,$(PIPELINES)deployment.mk) DEPLOY=$(call q,$(POST)) OUT=$(call q,$(POST_OUT)) BIN=$(call q,$(BIN)) CONFIG=$(call q,$(CONFIG))
	@$(MAKE) --no-print-directory -f $(call q,$(THIS)) compare PRE=$(call q,$(PRE)) POST=$(call q,$(POST)) OUT=$(call q,$(OUT)) BIN=$(call q,$(BIN)) PRE_OUT=$(call q,$(PRE_OUT)) POST_OUT=$(call q,$(POST_OUT)) CONFIG=$(call q,$(CONFIG))

compare: $(OUT)/report.html.meta.json

# POST's pipescan.yml entry, as its deployment.mk wrote it (only in the `compare` sub-make, after
# the scans' pipelines): the options of align-scans and compare-report, each step on its stamp.
CFG_STAMPS :=
ifneq ($(filter compare,$(MAKECMDGOALS)),)
ifneq ($(wildcard $(POST_OUT)/config.mk),)
include $(POST_OUT)/config.mk
CFG_STAMPS := $(POST_OUT)/config
endif
endif
cfg_dep = $(if $(CFG_STAMPS),$(wildcard $(CFG_STAMPS)/$(1).flags))

SCAN_INPUTS := $(foreach d,$(PRE_OUT) $(POST_OUT),$(d)/rings/rings.csv $(d)/rings/profiles.csv $(wildcard $(d)/rings/cloud.ply $(d)/poses/pf.csv $(d)/poses/slam.csv))

# align-scans writes align.json then the sidecars, align.json's last: the target.
$(OUT)/align.json.meta.json: $(SCAN_INPUTS) $(PRE)/deployment.yml $(POST)/deployment.yml $(call cfg_dep,align-scans) $(BIN)/align-scans
	$(call step,align-scans,$(call q,$(BIN)/align-scans) $(TOOL_FLAGS) $(CFG_ALIGN_SCANS_FLAGS) $(ALIGN_FLAGS) --derived-a $(call q,$(PRE_OUT)) --derived-b $(call q,$(POST_OUT)) $(call q,$(PRE)) $(call q,$(POST)) $(call q,$(OUT)))

$(OUT)/report.html.meta.json: $(OUT)/align.json.meta.json $(call cfg_dep,compare-report) $(BIN)/compare-report
	$(call step,compare-report,$(call q,$(BIN)/compare-report) $(TOOL_FLAGS) $(CFG_COMPARE_REPORT_FLAGS) $(REPORT_FLAGS) $(call q,$(OUT)) $(call q,$(OUT)/report.html))
