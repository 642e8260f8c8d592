# The comparison pipeline: two scans of one pipe (pre/post lining, or two surveys) aligned and
# compared, on top of each scan's deployment pipeline.
#
#   make -f pipelines/compare.mk PRE=<deployment-a> POST=<deployment-b> [OUT=<dir>] [BIN=<dir>]
#        [PRE_OUT=<dir>] [POST_OUT=<dir>] [ALIGN_FLAGS='--min-thickness-mm 1.5'] [-j2]
#
# Steps: deployment.mk on PRE and on POST (each does nothing when up to date) -> align-scans
# -> compare-report. OUT (default <POST>/derived/compare) receives align-scans' files and
# report.html; PRE_OUT/POST_OUT are the scans' derived folders (deployment.mk's OUT). Every
# step is a real file target written atomically, so a second run does nothing (docs/pipeline.md).
ifndef PRE
$(error set PRE=<deployment a> (e.g. the pre-lining scan))
endif
ifndef POST
$(error set POST=<deployment b> (e.g. the post-lining scan))
endif
THIS := $(lastword $(MAKEFILE_LIST))
PIPELINES := $(dir $(THIS))
BIN ?= $(PIPELINES)../build/bin
PRE_OUT ?= $(PRE)/derived
POST_OUT ?= $(POST)/derived
OUT ?= $(POST_OUT)/compare
LOGS := $(OUT)/logs
ALIGN_FLAGS ?=
REPORT_FLAGS ?=
TOOL_FLAGS ?=

.DELETE_ON_ERROR:
.SUFFIXES:

define step
@mkdir -p $(LOGS) $(dir $@)
@echo "pipeline: $(1) -> $@"
@( $(2) ) 2> $(LOGS)/$(1).log || { tail -n 5 $(LOGS)/$(1).log >&2; exit 1; }
endef

# The scans' own pipelines first (sub-makes: their targets are theirs), then this file's targets.
.PHONY: all compare
all:
	@$(MAKE) --no-print-directory -f $(PIPELINES)deployment.mk DEPLOY=$(PRE) OUT=$(PRE_OUT) BIN=$(BIN)
	@$(MAKE) --no-print-directory -f $(PIPELINES)deployment.mk DEPLOY=$(POST) OUT=$(POST_OUT) BIN=$(BIN)
	@$(MAKE) --no-print-directory -f $(THIS) compare PRE=$(PRE) POST=$(POST) OUT=$(OUT) BIN=$(BIN) PRE_OUT=$(PRE_OUT) POST_OUT=$(POST_OUT)

compare: $(OUT)/report.html.meta.json

SCAN_INPUTS := $(foreach d,$(PRE_OUT) $(POST_OUT),$(d)/rings/rings.csv $(d)/rings/profiles.csv $(wildcard $(d)/rings/cloud.ply $(d)/poses/pf.csv $(d)/poses/slam.csv))

# align-scans writes align.json then the sidecars, align.json's last: the target.
$(OUT)/align.json.meta.json: $(SCAN_INPUTS) $(PRE)/deployment.yml $(POST)/deployment.yml $(BIN)/align-scans
	$(call step,align-scans,$(BIN)/align-scans $(TOOL_FLAGS) $(ALIGN_FLAGS) --derived-a $(PRE_OUT) --derived-b $(POST_OUT) $(PRE) $(POST) $(OUT))

$(OUT)/report.html.meta.json: $(OUT)/align.json.meta.json $(BIN)/compare-report
	$(call step,compare-report,$(BIN)/compare-report $(TOOL_FLAGS) $(REPORT_FLAGS) $(OUT) $(OUT)/report.html)
