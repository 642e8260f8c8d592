# Shared by deployment.mk and compare.mk: shell quoting, the check of every path a pipeline
# carries, and the step macro. Include it before any variable that uses a checked path is
# expanded (docs/pipeline.md, section Paths).

# $(call q,TEXT): TEXT as one single-quoted shell word.
q = '$(subst ','\'',$(1))'

# Paths may hold ASCII letters and digits, `. _ - + , @ /` and non-ASCII (UTF-8) characters.
# These cannot be carried: make reads `: ; # % = ~ $` and white space in a rule or assignment,
# globs `* ? [ ]`, and the rest mean something to a shell.
PIPESCAN_BAD_CHARS := ! " \# $$ % & ' ( ) * : ; < > = ? [ \ ] ^ ` { | } ~

# The value of VAR as given (unexpanded when it came from the command line or the environment:
# expanding it could run `$(shell ...)`); this file's own defaults are expanded.
path_value = $(if $(filter file default undefined automatic,$(origin $(1))),$($(1)),$(value $(1)))

# $(call check_path,VAR): stops make (exit 2) naming VAR and its value when the path holds a
# character it cannot carry.
check_path = $(if $(or $(filter-out 0 1,$(words $(call path_value,$(1)))),$(strip $(foreach c,$(PIPESCAN_BAD_CHARS),$(findstring $(c),$(call path_value,$(1)))))),$(error $(1)=$(call path_value,$(1)): the pipeline cannot carry this path safely: a path may hold only letters, digits, . _ - + , @ / and non-ASCII characters (docs/pipeline.md, section Paths)))

# A step: run a tool with its stderr in the step log; on failure show the log's tail.
# $(1) = step name, $(2) = command (its paths quoted with $(call q,...)).
define step
@mkdir -p $(call q,$(LOGS)) $(call q,$(dir $@))
@echo $(call q,pipeline: $(1) -> $@)
@( $(2) ) 2> $(call q,$(LOGS)/$(1).log) || { tail -n 5 $(call q,$(LOGS)/$(1).log) >&2; exit 1; }
endef
