# pipelines/options.mk: remaking what a changed make variable touches. Make compares the dates of
# files, not the values of variables: a file whose recipe reads variables (a scene's size, a run's
# friction, an analysis window) depends on an options file that holds their values, rewritten
# while make reads the makefiles, and only when they change. Included first by Makefile.runs.
#
#   $(call options_file,FILE,TEXT,ACTIVE)
#     With ACTIVE not empty (the goals need FILE): FILE is written with TEXT where it holds
#     something else, so that its date remakes what depends on it. Under -n / -q nothing is
#     written: a changed or missing FILE is made phony instead, so that what depends on it shows
#     as out of date. FILE also gets a rule that writes TEXT, for a FILE removed after make read
#     the makefiles (make clean-demo demo). Every FILE written or marked so is added to
#     OPTIONS_CHANGED.

# -n or -q: a dry run, which changes no file
DRY := $(if $(findstring n,$(firstword -$(MAKEFLAGS)))$(findstring q,$(firstword -$(MAKEFLAGS))),yes)
# whether two texts differ, blanks aside (empty when they are the same word for word): GNU make
# 4.3's $(file <FILE) keeps the file's last newline now and then, depending on what was expanded
# before, so that an exact comparison would see a change where there is none
different = $(or $(subst x$(strip $1),,x$(strip $2)),$(subst x$(strip $2),,x$(strip $1)))
options_file = $(if $3,$(if $(call different,$(file <$1),$2),$(eval OPTIONS_CHANGED += $1)$(if $(DRY),$(eval .PHONY: $1),$(shell mkdir -p $(dir $1))$(file >$1,$2)))$(eval $(call options_rule,$1,$2)))
define options_rule
$1:
	@mkdir -p $$(@D) && printf '%s\n' '$(subst ','\'',$2)' > $$@
endef
