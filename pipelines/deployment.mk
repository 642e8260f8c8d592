# The deployment pipeline: one `make` turns a deployment folder into pipescan's derived outputs.
#
#   make -f pipelines/deployment.mk DEPLOY=<deployment> [OUT=<dir>] [BIN=<dir>] [-j2]
#   make -f pipelines/deployment.mk DEPLOY=<deployment> rectified    (optional: rectified images)
#   make -f pipelines/deployment.mk DEPLOY=<deployment> MODEL=<model>   (adds RFID poses: pflocalise)
#   make -f pipelines/deployment.mk DEPLOY=<deployment> LAB=<lab model> [TAG_MAP=<map>]   (RFID SLAM: rfidslam)
#   make -f pipelines/deployment.mk DEPLOY=<deployment> CONFIG=<pipescan.yml>   (per-pipe configuration)
#   pipelines/nightly <root>     (every deployment under a folder; docs/pipeline.md)
#
# Steps: checkdeploy -> triangulate (also fitcircle's circles.csv) -> raycast -> defects -> heatmap
# (the sheets outline defects.json's defects) -> report.html; with colour frames also visual
# odometry (raycast --vo-only), with MODEL= or LAB= also pflocalise / rfidslam -> fuseposes (one
# trajectory), which raycast then places the rings by (RFID-true chainage in every output).
#
# Outputs go to OUT (default <deployment>/derived); the deployment itself is never written.
# Every step is a real file target written atomically by its tool, so a second run does
# nothing, a killed run restarts where it stopped, and `make -n` shows the plan. Each step's
# stderr goes to OUT/logs/<step>.log (shown when the step fails). Paths are refused (before
# anything runs) when they hold white space or a character make or a shell would act on
# (docs/pipeline.md, section Paths); every path in a recipe is quoted.
ifndef DEPLOY
$(error set DEPLOY=<deployment folder>)
endif
PIPELINES := $(dir $(lastword $(MAKEFILE_LIST)))
include $(PIPELINES)common.mk
$(foreach v,DEPLOY OUT BIN MODEL LAB TAG_MAP CONFIG,$(call check_path,$(v)))
BIN ?= $(PIPELINES)../build/bin
OUT ?= $(DEPLOY)/derived
LOGS := $(OUT)/logs
$(foreach v,OUT BIN,$(call check_path,$(v)))
TOOL_FLAGS ?=
UNDISTORT_FLAGS ?=
REPORT_FLAGS ?=
# The printable report (report --pdf: report.pdf beside report.html); PDF=0 leaves it out.
PDF ?= 1
ifeq ($(filter 0 1,$(PDF)),)
$(error PDF: expected 0 or 1, got '$(PDF)')
endif

# Per-pipe configuration (pipescan.yml, docs/layout.md#pipescanyml): CONFIG=<the site's pipescan.yml>
# (pipelines/nightly passes its root's) and <deployment>/pipescan.yml, which overrides it for this
# folder. pipescan-config writes the entry of the deployment's pipe_id as OUT/config.mk, which make
# remakes (when a pipescan.yml, deployment.yml or the tool changed) and reads before anything else,
# and a stamp per tool, OUT/config/<tool>.flags, rewritten only when that tool's configuration
# changes: each step depends on its own stamp. The command line (MODEL=, LAB=, TAG_MAP=) wins over
# the entry; CFG_<TOOL>_FLAGS come before the *_FLAGS variables on each tool's command line.
CONFIG ?=
CONFIG_FILES := $(strip $(CONFIG) $(wildcard $(DEPLOY)/pipescan.yml))
CFG_DIR :=
ifneq ($(CONFIG_FILES),)
ifneq ($(CONFIG),)
ifeq ($(wildcard $(CONFIG)),)
$(error CONFIG=$(CONFIG): no such file (the site's pipescan.yml))
endif
endif
CFG_DIR := $(OUT)/config
CFG_RUN = $(call step,pipescan-config,$(call q,$(BIN)/pipescan-config) $(TOOL_FLAGS) $(if $(CONFIG),--site $(call q,$(CONFIG))) $(call q,$(DEPLOY)) $(call q,$(OUT)/config.mk))
include $(OUT)/config.mk
endif
# $(call cfg_dep,TOOL): the tool's stamp, when a pipescan.yml is in use.
cfg_dep = $(if $(CFG_DIR),$(CFG_DIR)/$(1).flags)

.DELETE_ON_ERROR:
.SUFFIXES:

HAS_FRAMES := $(wildcard $(DEPLOY)/frames/frames.csv)

TARGETS := $(OUT)/checkdeploy.txt
REPORT_OUT := $(OUT)/report.html $(OUT)/report.html.meta.json $(if $(filter 1,$(PDF)),$(OUT)/report.pdf $(OUT)/report.pdf.meta.json)
ifneq ($(HAS_FRAMES),)
# A tool writes its output, then the output's sidecar: where the sidecar is written last it is a
# target too (grouped with the output, `&:`, and listed here, since make only remakes a missing
# group member that is asked for), so a run killed between the two is redone. Such recipes name
# their output, not $@, which is whichever member make was asked for.
TARGETS += $(OUT)/points.ply $(OUT)/points.ply.meta.json $(OUT)/circles.csv $(OUT)/circles.csv.meta.json \
  $(OUT)/rings/rings.csv $(OUT)/rings/rings.csv.meta.json $(OUT)/pipe.vtk.meta.json $(OUT)/defects.json.meta.json \
  $(REPORT_OUT)
endif

# RFID localisation, only when a measurement model is given (MODEL=<gptrain model file>) and the
# deployment has reads: derived/poses/pf.csv and derived/poses/encoder.csv (pflocalise,
# docs/rfid-localisation.md); PF_FLAGS adds pflocalise options. pf.csv's sidecar is written last.
# From pipescan.yml: `model` gives MODEL; `train` (training runs) gives MODEL = OUT/rfid/gp_model.json,
# which gptrain trains from them and retrains when one of their files changes.
CFG_TRAINED := $(if $(CFG_TRAIN),$(OUT)/rfid/gp_model.json)
MODEL ?= $(or $(CFG_TRAINED),$(CFG_MODEL))
PF_FLAGS ?=
TRAJ_SOURCES :=
TRAJ_DEPS :=
TRAINING :=
# A missing model stops make: at once when the command line names it; from pipescan.yml through a
# failing rule, since make reads an updated pipescan.yml (remakes config.mk) only after this file.
MODEL_MISSING :=
ifneq ($(MODEL),)
ifeq ($(MODEL),$(CFG_TRAINED))
TRAINING := 1
else ifeq ($(wildcard $(MODEL)),)
MODEL_MISSING = MODEL=$(MODEL): no such file (the RFID measurement model for this pipe: gptrain's model file$(if $(filter file,$(origin MODEL)),; named by $(CFG_MODEL_WHERE)))
ifneq ($(filter file,$(origin MODEL)),file)
$(error $(MODEL_MISSING))
endif
endif
ifneq ($(wildcard $(DEPLOY)/rfid/reads.csv),)
TARGETS += $(if $(TRAINING),$(CFG_TRAINED).meta.json) $(OUT)/poses/pf.csv.meta.json
TRAJ_SOURCES += --pf $(call q,$(OUT)/poses/pf.csv)
TRAJ_DEPS += $(OUT)/poses/pf.csv.meta.json
else
$(warning MODEL given, but $(DEPLOY) has no rfid/reads.csv: chainage from the encoder alone)
endif
endif

# RFID SLAM in unknown terrain, only when a lab model is given (LAB=<gptrain model file of a lab run,
# or the lab deployment folder>) and the deployment has reads and odometry/cmd.csv:
# derived/poses/slam.csv, derived/rfid/slam_tags.csv (the tag map), derived/rfid/slam.matches.png
# and, with a model file, derived/rfid/handover_model.json: the lab model moved onto the map,
# pflocalise's MODEL for later runs of the pipe (the hand-over to known terrain). TAG_MAP=<an
# earlier run's slam_tags.csv> is used as the tag prior (--tag-prior); SLAM_FLAGS adds options.
# docs/rfid-slam.md. The last file written (a sidecar) is the target.
LAB ?= $(CFG_LAB)
TAG_MAP ?= $(CFG_TAG_MAP)
SLAM_FLAGS ?=
ifneq ($(LAB),)
ifneq ($(wildcard $(DEPLOY)/rfid/reads.csv),)
ifneq ($(wildcard $(DEPLOY)/odometry/cmd.csv),)
ifeq ($(wildcard $(LAB)/.),)
SLAM_HANDOVER := --handover-model $(call q,$(OUT)/rfid/handover_model.json)
SLAM_LAST := $(OUT)/rfid/handover_model.json.meta.json
else
SLAM_HANDOVER :=
SLAM_LAST := $(OUT)/rfid/slam.matches.png.meta.json
endif
TARGETS += $(SLAM_LAST)
TRAJ_SOURCES += --slam $(call q,$(OUT)/poses/slam.csv)
TRAJ_DEPS += $(SLAM_LAST)
endif
endif
endif
LAB_MISSING :=
ifneq ($(LAB),)
ifeq ($(wildcard $(LAB)),)
LAB_MISSING = LAB=$(LAB): no such file or folder (the RFID lab model: a gptrain model file or a lab deployment)
ifneq ($(filter file,$(origin LAB)),file)
$(error $(LAB_MISSING))
endif
endif
endif

# Visual odometry (raycast --vo-only, docs/profiling.md#travel-from-the-cameras-motion): the
# camera's travel from the colour frames, scaled by the measured wall, as derived/poses/vo.csv,
# fuseposes' third chainage source (--vo): independent of wheel slip. Only with colour frames
# (frames/rgb/) and an encoder; VO=0 leaves it out. Where the frames give no travel the file has
# no rows (the sidecar says why) and fuseposes leaves it out. Its sidecar is written last: the target.
VO ?= 1
ifeq ($(filter 0 1,$(VO)),)
$(error VO: expected 0 or 1, got '$(VO)')
endif
VO_POSES :=
ifeq ($(VO),1)
ifneq ($(HAS_FRAMES),)
ifneq ($(wildcard $(DEPLOY)/frames/rgb/.),)
ifneq ($(wildcard $(DEPLOY)/odometry/encoder.csv),)
VO_POSES := $(OUT)/poses/vo.csv
TRAJ_SOURCES += --vo $(call q,$(VO_POSES))
TRAJ_DEPS += $(VO_POSES).meta.json
else
$(info deployment.mk: visual odometry skipped: $(DEPLOY) has no odometry/encoder.csv to fuse it with)
endif
else
$(info deployment.mk: visual odometry skipped: $(DEPLOY) has no colour frames (frames/rgb/))
endif
endif
endif

# One trajectory from the encoder and the RFID pose sources above (fuseposes, docs/trajectory.md):
# derived/poses/trajectory.csv, which raycast then places the rings by, so rings, clouds, heat
# maps, defect tables and the report carry RFID-true chainage. Only when an RFID source is
# configured or visual odometry runs, and the deployment has an encoder; otherwise raycast uses
# the encoder directly.
$(foreach v,MODEL LAB TAG_MAP,$(call check_path,$(v)))
TRAJ :=
ifneq ($(strip $(TRAJ_SOURCES)),)
ifneq ($(wildcard $(DEPLOY)/odometry/encoder.csv),)
TRAJ := $(OUT)/poses/trajectory.csv
TARGETS += $(TRAJ).meta.json
endif
endif

.PHONY: all
all: $(TARGETS)

# checkdeploy writes to stdout: publish through a temp file so a failure (exit 1, also when its
# stdout could not be written) leaves nothing.
$(OUT)/checkdeploy.txt: $(wildcard $(DEPLOY)/deployment.yml $(DEPLOY)/calib/stereo.yml $(DEPLOY)/frames/frames.csv $(DEPLOY)/odometry/*.csv $(DEPLOY)/rfid/*.csv) $(call cfg_dep,checkdeploy) $(BIN)/checkdeploy
	$(call step,checkdeploy,{ $(call q,$(BIN)/checkdeploy) $(TOOL_FLAGS) $(CFG_CHECKDEPLOY_FLAGS) $(call q,$(DEPLOY)) > $(call q,$@.tmp) && mv $(call q,$@.tmp) $(call q,$@); } || { rm -f $(call q,$@.tmp); false; })

# triangulate also writes circles.csv (fitcircle's DT search, points fit: `--circles`, the same
# bytes as `fitcircle`) from the left images it decodes anyway: one decode of each image and one
# process instead of two. It publishes points.ply, then circles.csv, then their sidecars with
# circles.csv's last.
$(OUT)/points.ply $(OUT)/points.ply.meta.json $(OUT)/circles.csv $(OUT)/circles.csv.meta.json &: $(OUT)/checkdeploy.txt $(DEPLOY)/frames/frames.csv $(DEPLOY)/calib/stereo.yml $(call cfg_dep,triangulate) $(BIN)/triangulate
	$(call step,triangulate,$(call q,$(BIN)/triangulate) $(TOOL_FLAGS) $(CFG_TRIANGULATE_FLAGS) --circles $(call q,$(OUT)/circles.csv) $(call q,$(DEPLOY)) $(call q,$(OUT)/points.ply))

# What every raycast run reads (the rings step and the vo step alike).
RAYCAST_INPUTS = $(OUT)/points.ply $(DEPLOY)/deployment.yml $(DEPLOY)/frames/frames.csv $(wildcard $(DEPLOY)/odometry/encoder.csv $(DEPLOY)/odometry/imu.csv) $(call cfg_dep,raycast) $(BIN)/raycast

# raycast publishes rings/profiles.csv and rings/cloud.ply, then rings/rings.csv, then the three
# sidecars with rings.csv's last: a run killed anywhere in between is redone.
$(OUT)/rings/rings.csv $(OUT)/rings/rings.csv.meta.json &: $(RAYCAST_INPUTS) $(if $(TRAJ),$(TRAJ).meta.json)
	$(call step,raycast,$(call q,$(BIN)/raycast) $(TOOL_FLAGS) $(CFG_RAYCAST_FLAGS) $(if $(TRAJ),--poses $(call q,$(TRAJ))) $(call q,$(DEPLOY)) $(call q,$(OUT)/points.ply) $(call q,$(OUT)/rings))

# The visual odometry step: raycast's motion tracking and ring fits, no rings written.
ifneq ($(VO_POSES),)
$(VO_POSES).meta.json: $(RAYCAST_INPUTS) $(DEPLOY)/calib/stereo.yml
	$(call step,vo,$(call q,$(BIN)/raycast) $(TOOL_FLAGS) $(CFG_RAYCAST_FLAGS) --vo-only --vo-poses $(call q,$(VO_POSES)) $(call q,$(DEPLOY)) $(call q,$(OUT)/points.ply) $(call q,$(OUT)/poses))
endif

# fuseposes publishes trajectory.csv and then its sidecar: the target.
$(OUT)/poses/trajectory.csv.meta.json: $(OUT)/checkdeploy.txt $(DEPLOY)/deployment.yml $(DEPLOY)/odometry/encoder.csv $(wildcard $(DEPLOY)/frames/frames.csv) $(TRAJ_DEPS) $(call cfg_dep,fuseposes) $(BIN)/fuseposes
	$(call step,fuseposes,$(call q,$(BIN)/fuseposes) $(TOOL_FLAGS) $(CFG_FUSEPOSES_FLAGS) $(TRAJ_SOURCES) $(call q,$(DEPLOY)) $(call q,$(OUT)/poses/trajectory.csv))

# heatmap publishes heatmap/sheet_NNN.png, heatmap/heatmap.exr, cloud_heat.ply, mesh.ply and
# pipe.vtk, then their sidecars; pipe.vtk's sidecar is the last file written: the target. It runs
# after defects: the sheets outline and number defects.json's defects (--defects).
$(OUT)/pipe.vtk.meta.json: $(OUT)/rings/rings.csv $(OUT)/defects.json.meta.json $(DEPLOY)/deployment.yml $(call cfg_dep,heatmap) $(BIN)/heatmap
	$(call step,heatmap,$(call q,$(BIN)/heatmap) $(TOOL_FLAGS) $(CFG_HEATMAP_FLAGS) --defects $(call q,$(OUT)/defects.json) $(call q,$(DEPLOY)) $(call q,$(OUT)/rings) $(call q,$(OUT)))

# defects publishes defects.csv, ovality.csv, ovality_per_m.csv and defects.json, then their
# sidecars in that order; defects.json's sidecar is the last file written: the target.
$(OUT)/defects.json.meta.json: $(OUT)/rings/rings.csv $(DEPLOY)/deployment.yml $(call cfg_dep,defects) $(BIN)/defects
	$(call step,defects,$(call q,$(BIN)/defects) $(TOOL_FLAGS) $(CFG_DEFECTS_FLAGS) $(call q,$(DEPLOY)) $(call q,$(OUT)/rings) $(call q,$(OUT)))

$(OUT)/poses/pf.csv.meta.json: $(OUT)/checkdeploy.txt $(DEPLOY)/deployment.yml $(DEPLOY)/rfid/reads.csv $(wildcard $(DEPLOY)/odometry/cmd.csv $(DEPLOY)/odometry/encoder.csv) $(MODEL) $(call cfg_dep,pflocalise) $(BIN)/pflocalise
	$(call step,pflocalise,$(call q,$(BIN)/pflocalise) $(TOOL_FLAGS) $(CFG_PFLOCALISE_FLAGS) $(PF_FLAGS) $(call q,$(DEPLOY)) $(call q,$(MODEL)) $(call q,$(OUT)/poses/pf.csv))

$(SLAM_LAST): $(OUT)/checkdeploy.txt $(DEPLOY)/deployment.yml $(DEPLOY)/rfid/reads.csv $(DEPLOY)/odometry/cmd.csv $(wildcard $(DEPLOY)/rfid/tags.csv) $(if $(wildcard $(LAB)/.),$(wildcard $(LAB)/rfid/reads.csv),$(LAB)) $(TAG_MAP) $(call cfg_dep,rfidslam) $(BIN)/rfidslam
	@mkdir -p $(call q,$(OUT)/poses)
	$(call step,rfidslam,$(call q,$(BIN)/rfidslam) $(TOOL_FLAGS) $(CFG_RFIDSLAM_FLAGS) $(SLAM_FLAGS) $(if $(TAG_MAP),--tag-prior $(call q,$(TAG_MAP))) --plot $(call q,$(OUT)/rfid/slam.matches.png) $(SLAM_HANDOVER) $(call q,$(DEPLOY)) $(call q,$(LAB)) $(call q,$(OUT)/poses/slam.csv) $(call q,$(OUT)/rfid/slam_tags.csv))

# gptrain (pipescan.yml `train`): the model from the entry's training runs, retrained when one of
# their files, the gptrain options or the tool changes. It writes the model, then its sidecar.
ifneq ($(TRAINING),)
GPTRAIN_INPUTS := $(foreach r,$(CFG_TRAIN),$(wildcard $(r)/deployment.yml $(r)/odometry/laser.csv $(r)/rfid/reads.csv $(r)/rfid/tags.csv))
$(CFG_TRAINED) $(CFG_TRAINED).meta.json &: $(GPTRAIN_INPUTS) $(call cfg_dep,gptrain) $(BIN)/gptrain
	$(call step,gptrain,$(call q,$(BIN)/gptrain) $(TOOL_FLAGS) $(CFG_GPTRAIN_FLAGS) $(foreach r,$(CFG_TRAIN),$(call q,$(r))) $(call q,$(CFG_TRAINED)))
endif

# A model or lab model named by pipescan.yml that does not exist (see MODEL_MISSING).
ifneq ($(MODEL_MISSING),)
$(MODEL):
	@echo $(call q,make: *** $(MODEL_MISSING)) >&2; exit 1
endif
ifneq ($(LAB_MISSING),)
$(LAB):
	@echo $(call q,make: *** $(LAB_MISSING)) >&2; exit 1
endif

# pipescan-config (see CONFIG above): the fragment is remade when its inputs change; a stamp
# deleted by hand is written again (an existing stamp is current by construction).
ifneq ($(CFG_DIR),)
$(OUT)/config.mk: $(CONFIG_FILES) $(DEPLOY)/deployment.yml $(BIN)/pipescan-config
	$(CFG_RUN)
$(CFG_DIR)/%.flags:
	$(CFG_RUN)
endif

# The last step: one self-contained page from the deployment and every output above (all of
# them: the page lists every sidecar's tool version).
REPORT_INPUTS := $(filter-out $(REPORT_OUT),$(TARGETS))
$(REPORT_OUT) &: $(REPORT_INPUTS) $(DEPLOY)/deployment.yml $(call cfg_dep,report) $(BIN)/report
	$(call step,report,$(call q,$(BIN)/report) $(TOOL_FLAGS) $(CFG_REPORT_FLAGS) $(if $(filter 1,$(PDF)),--pdf) $(REPORT_FLAGS) $(call q,$(DEPLOY)) $(call q,$(OUT)) $(call q,$(OUT)/report.html))

# Optional, not part of `all`: the rectified IR pair as images (OUT/rectified/left, right) and the
# rectification; UNDISTORT_FLAGS adds e.g. --rgb. rectification.yml is published last.
.PHONY: rectified
rectified: $(OUT)/rectified/rectification.yml

$(OUT)/rectified/rectification.yml: $(OUT)/checkdeploy.txt $(DEPLOY)/frames/frames.csv $(DEPLOY)/calib/stereo.yml $(BIN)/undistort
	$(call step,undistort,$(call q,$(BIN)/undistort) $(TOOL_FLAGS) --images $(UNDISTORT_FLAGS) $(call q,$(DEPLOY)) $(call q,$(OUT)/rectified))

# Optional, not part of `all` (it needs Debian's libjs-three): the offline viewer page
# OUT/viewer.html (docs/viewer.md) from the rings, the defect table, the trajectory when there is
# one, and the frames; VIEWER_FLAGS adds viewer options. Its sidecar is written last: the target.
VIEWER_FLAGS ?=
.PHONY: viewer
viewer: $(OUT)/viewer.html.meta.json

$(OUT)/viewer.html.meta.json: $(OUT)/rings/rings.csv.meta.json $(OUT)/defects.json.meta.json $(if $(TRAJ),$(TRAJ).meta.json) $(DEPLOY)/deployment.yml $(BIN)/viewer
	$(call step,viewer,$(call q,$(BIN)/viewer) $(TOOL_FLAGS) $(VIEWER_FLAGS) --derived-dir $(call q,$(OUT)) $(call q,$(DEPLOY)) $(call q,$(OUT)/viewer.html))
