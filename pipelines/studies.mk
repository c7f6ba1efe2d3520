# pipelines/studies.mk: the studies of docs/MODEL.md ("The studies a user runs with it"), from the jets to
# the figures, tables and one report per profile. Included by Makefile.runs (uses its PYTHON, BIN,
# RUNS and its `build` target).
#
#   make -f Makefile.runs -j2 [PROFILE=quick|paper] STUDY [NAME=VALUE ...]
#     psi0             psi0 against X = D_tar/D_jet for several e, with the fit      -> $(P)/psi0/
#     v2               v2 against the eccentricity at a fixed cross-section area    -> $(P)/v2/
#     rheology         near-target flow, six fills, mu = 0.2 and 0                  -> $(P)/rheology/
#     strong-friction  mu = 1.0: flatness and R/T_g                                  -> $(P)/strong-friction/
#     snapshot         the jet on the target (a frame of a rheology run)            -> $(P)/snapshot.png
#     all              all of them, the mu comparison, and $(P)/report.md
#     check            assert the outputs exist and are sane (check-quick: the same, PROFILE=quick)
#     report           rewrite $(P)/report.md from what exists
#     clean-traj       remove the trajectories (and checkpoints, sidecars): results stay, make
#                      does not rerun them; clean-studies removes the whole $(P)
# with P = $(RUNS)/$(PROFILE). The profiles are pipelines/profile-NAME.mk (every value `?=`, so the
# command line wins). Layout: $(P)/STUDY/POINT/{point.cfg, jet-K.h5, wall.h5, traj-K.h5, traj-K.xmf,
# traj-K.time, scatter.cfg and scatter.h5 | mesh.cfg and mesh.h5}, K = 1..SEEDS, one file per step
# and seed (make -j runs seeds in parallel; an interrupted study resumes: demrun continues from its
# checkpoint). point.cfg holds the point's tool options, scatter.cfg and mesh.cfg its analysis
# window, $(P)/STUDY/points.cfg the study's points and $(P)/snapshot.cfg the snapshot's run and
# time; each is rewritten only when its options change (pipelines/options.mk), so changing a value
# on the command line remakes exactly the files it touches (a window: the analysis, not the runs). The seed of
# realisation K is sh pipelines/seed.sh MASTER_SEED STUDY POINT K (a hash, not 1, 2, 3).

PROFILE ?= quick
PROFILES := $(patsubst pipelines/profile-%.mk,%,$(wildcard pipelines/profile-*.mk))
ifeq ($(filter $(PROFILE),$(PROFILES)),)
$(error PROFILE=$(PROFILE): no pipelines/profile-$(PROFILE).mk (profiles: $(PROFILES)))
endif
include pipelines/profile-$(PROFILE).mk
P := $(RUNS)/$(PROFILE)
# the tools are built first (Makefile.runs' $(BUILD)/tools.stamp, remade only when a source is newer,
# so that a finished study is up to date under make -q); STUDY_BUILD= skips that (tests/cli/studies.sh)
STUDY_BUILD ?= $(TOOLS_STAMP)
# RUNNER: a command that prefixes the compute-heavy steps (demrun, meshstats, scatter) and nothing
# else, e.g. RUNNER='srun -n1 -c1 --exact' inside a Slurm allocation (docs/CLUSTER.md). Under a
# RUNNER, demrun is given no --threads and takes the CPUs of its job step (SLURM_CPUS_PER_TASK);
# RUN_THREADS sets them either way.
RUNNER ?=
RUN_THREADS ?= $(if $(strip $(RUNNER)),,1)

STUDY_TARGETS := psi0 v2 rheology strong-friction snapshot friction all check check-quick report
.PHONY: $(STUDY_TARGETS) clean-traj clean-studies
.DEFAULT_GOAL := all
ifneq ($(filter check-quick,$(MAKECMDGOALS)),)
ifneq ($(PROFILE),quick)
$(error check-quick checks PROFILE=quick (this is PROFILE=$(PROFILE)): use `check`)
endif
endif
.SECONDEXPANSION:

# Parameters are written to point.cfg and the cost printed only when a study is asked for (not
# for `make test`), and never under -n / -q (a dry run changes no file: DRY, pipelines/options.mk,
# which also defines `different`).
ACTIVE := $(if $(MAKECMDGOALS),$(filter $(STUDY_TARGETS) $(P)/%,$(MAKECMDGOALS)),yes)

NUMBERS := $(shell seq 1 1000)
seeds = $(wordlist 1,$1,$(NUMBERS))
# acfg_update FILE,TOOL,OPTIONS,OUTPUT: the options of an analysis step (its time window) in FILE
# (scatter.cfg, mesh.cfg beside point.cfg), which OUTPUT depends on (options_file,
# pipelines/options.mk): a changed window remakes the analysis and what reads it, not the runs. A
# FILE written for the first time beside an OUTPUT that the same options made
# (pipelines/same_options.py) takes the OUTPUT's date, so that no output is remade for want of it
# (make -n, which writes nothing, shows such an output remade all the same).
acfg_update = $(if $(and $(ACTIVE),$(if $(DRY),,yes),$(if $(wildcard $1),,$(wildcard $4))),$(if $(shell $(PYTHON) pipelines/same_options.py $4 $2 $3 && echo same),$(shell mkdir -p $(dir $1))$(file >$1,$2 $3)$(shell touch -r $4 $1)))$(call options_file,$1,$2 $3,$(ACTIVE))
calc = $(shell awk 'BEGIN { printf "%.6g", $1 }')

CHECKPOINT_FLAGS = $(if $(CHECKPOINT_DT),--checkpoint-dt $(CHECKPOINT_DT))
RUN_FLAGS = --progress $(PROGRESS)$(if $(RUN_THREADS), --threads $(RUN_THREADS)) $(CHECKPOINT_FLAGS)
# one run: pipelines/run_demrun.sh (resumes an interrupted run from its checkpoint, times it into
# traj-K.time, writes the XDMF sidecar traj-K.xmf)
DEMRUN = BIN=$(BIN) PYTHON=$(PYTHON) RUN_FLAGS='$(RUN_FLAGS)' $(RUNNER) sh pipelines/run_demrun.sh

# POINT study,name,seeds,jetgen args,wallgen args,demrun args,cost descriptor: the rules of one point
# (the cost descriptor is "area length fill mu t_end zone_radius frame_dt virial" for studies_cost.py)
define POINT
$(call options_file,$(P)/$1/$2/point.cfg,jetgen $4 | wallgen $5 | demrun $6 $(DEMRUN_FLAGS) $(FLOAT32) | master_seed $(MASTER_SEED),$(ACTIVE))
$1_POINTS += $2
$1/$2_TRAJS := $(foreach k,$(call seeds,$3),$(P)/$1/$2/traj-$k.h5)
ALL_TRAJS += $$($1/$2_TRAJS)
COST_POINTS += "$1 $2 $3 $7"
$(foreach k,$(call seeds,$3),$(P)/$1/$2/jet-$k.h5): $(P)/$1/$2/jet-%.h5: $(P)/$1/$2/point.cfg | $(STUDY_BUILD)
	$$(BIN)/jetgen $4 --seed $$$$(sh pipelines/seed.sh $(MASTER_SEED) $1 $2 $$*) -o $$@
$(P)/$1/$2/wall.h5: $(P)/$1/$2/point.cfg | $(STUDY_BUILD)
	$$(BIN)/wallgen $5 -o $$@
$$($1/$2_TRAJS): $(P)/$1/$2/traj-%.h5: $(P)/$1/$2/jet-%.h5 $(P)/$1/$2/wall.h5
	$$(DEMRUN) $$@ $$< $(P)/$1/$2/wall.h5 $6 $$(DEMRUN_FLAGS) $$(FLOAT32)
endef

# --- 1. psi0(X) --------------------------------------------------------------------------------------
PSI0 := $(P)/psi0
psi0_name = e$1-X$2
psi0_dtar = $(call calc,$2 * $(PSI0_JET))
psi0_zone = $(call calc,$(call psi0_dtar,$1,$2) / 2 + 5)
$(foreach e,$(PSI0_E),$(foreach x,$(PSI0_X),$(eval $(call POINT,psi0,$(call psi0_name,$e,$x),$(PSI0_SEEDS),\
  --diameter $(PSI0_JET) --length $(PSI0_LENGTH) --fill $(PSI0_FILL) --speed 1,\
  --diameter $(call psi0_dtar,$e,$x),\
  --mu $(PSI0_MU) --e $e --t-end $(PSI0_T_END) --frame-dt $(PSI0_FRAME_DT),\
  $(call calc,3.14159265 * $(PSI0_JET)^2 / 4) $(PSI0_LENGTH) $(PSI0_FILL) $(PSI0_MU) $(PSI0_T_END) $(call psi0_zone,$e,$x) $(PSI0_FRAME_DT) 0))))
PSI0_SCATTER := $(foreach n,$(psi0_POINTS),$(PSI0)/$n/scatter.h5)
PSI0_WINDOW := --tmin $(PSI0_TMIN) --tmax $(PSI0_TMAX)
$(foreach n,$(psi0_POINTS),$(call acfg_update,$(PSI0)/$n/scatter.cfg,scatter,$(PSI0_WINDOW),$(PSI0)/$n/scatter.h5))
$(PSI0_SCATTER): $(PSI0)/%/scatter.h5: $$(psi0/$$*_TRAJS) $(PSI0)/%/scatter.cfg | $(STUDY_BUILD)
	$(RUNNER) $(BIN)/scatter $(filter %.h5,$^) $(PSI0_WINDOW) -o $@
# each study's points (their names) in its points.cfg: a changed list (PSI0_X, RHEO_FILLS, ...)
# remakes the fits, tables and figures over them, which their inputs' dates alone would not
$(call options_file,$(PSI0)/points.cfg,$(psi0_POINTS),$(ACTIVE))
PSI0_FITS := $(foreach e,$(PSI0_E),$(PSI0)/fit-e$e.psi0.h5)
$(PSI0_FITS): $(PSI0)/fit-e%.psi0.h5: $$(foreach x,$$(PSI0_X),$$(PSI0)/$$(call psi0_name,$$*,$$x)/scatter.h5) $(PSI0)/points.cfg | $(STUDY_BUILD)
	$(BIN)/fitkin psi0 $(filter %.h5,$^) -o $@
$(PSI0)/psi0.png: $(PSI0_FITS) $(PSI0)/points.cfg
	$(PYTHON) pipelines/plot_fitkin.py psi0 $(filter %.h5,$^) $(foreach e,$(PSI0_E),--label 'e = $e') -o $@
$(PSI0)/scatter-e%.png: $$(foreach x,$$(PSI0_X),$$(PSI0)/$$(call psi0_name,$$*,$$x)/scatter.h5) $(PSI0)/points.cfg
	$(PYTHON) pipelines/plot_scatter.py $(filter %.h5,$^) -o $@
$(PSI0)/psi0.tsv: $(PSI0_SCATTER) $(PSI0_FITS) $(PSI0)/points.cfg
	$(PYTHON) pipelines/studies_tables.py psi0 $(PSI0_SCATTER) -o $@
$(PSI0)/psi0-fit.tsv: $(PSI0_FITS) $(PSI0)/points.cfg
	$(PYTHON) pipelines/studies_tables.py psi0-fit $(filter %.h5,$^) -o $@
PSI0_OUT := $(PSI0)/psi0.png $(PSI0)/psi0.tsv $(PSI0)/psi0-fit.tsv $(foreach e,$(PSI0_E),$(PSI0)/scatter-e$e.png)

# --- 2. v2(eps) ----------------------------------------------------------------------------------------
V2 := $(P)/v2
# V2_ORIENTATION=random turns each seed's lattice at random (jetgen --orientation); aligned leaves
# the points' options, and so their files, as they were
V2_JET_FLAGS := $(if $(filter random,$(V2_ORIENTATION)), --orientation random)
v2_semi = $(call calc,sqrt($(V2_AREA) * $1 / 3.14159265))
$(foreach l,$(V2_ASPECT),$(eval $(call POINT,v2,l$l,$(V2_SEEDS),\
  --area $(V2_AREA) --aspect $l --length $(V2_LENGTH) --fill $(V2_FILL) --speed 1$(V2_JET_FLAGS),\
  --diameter $(V2_TARGET),\
  --mu $(V2_MU) --e $(V2_E) --t-end $(V2_T_END) --frame-dt $(V2_FRAME_DT),\
  $(V2_AREA) $(V2_LENGTH) $(V2_FILL) $(V2_MU) $(V2_T_END) $(call calc,$(V2_TARGET) / 2 + 5) $(V2_FRAME_DT) 0)))
V2_SCATTER := $(foreach n,$(v2_POINTS),$(V2)/$n/scatter.h5)
V2_WINDOW := --tmin $(V2_TMIN) --tmax $(V2_TMAX)
$(foreach n,$(v2_POINTS),$(call acfg_update,$(V2)/$n/scatter.cfg,scatter,$(V2_WINDOW),$(V2)/$n/scatter.h5))
$(V2_SCATTER): $(V2)/%/scatter.h5: $$(v2/$$*_TRAJS) $(V2)/%/scatter.cfg | $(STUDY_BUILD)
	$(RUNNER) $(BIN)/scatter $(filter %.h5,$^) $(V2_WINDOW) -o $@
$(call options_file,$(V2)/points.cfg,$(v2_POINTS),$(ACTIVE))
$(V2)/v2.png: $(V2_SCATTER) $(V2)/points.cfg
	$(PYTHON) pipelines/plot_studies.py v2 $(filter %.h5,$^) -o $@
$(V2)/dNdphi.png: $(V2_SCATTER) $(V2)/points.cfg
	$(PYTHON) pipelines/plot_scatter.py $(filter %.h5,$^) -o $@
$(V2)/v2.tsv: $(V2_SCATTER) $(V2)/points.cfg
	$(PYTHON) pipelines/studies_tables.py v2 $(filter %.h5,$^) -o $@
V2_OUT := $(V2)/v2.png $(V2)/dNdphi.png $(V2)/v2.tsv

# --- 3. rheology near the target, and 4. strong friction ------------------------------------------------
RHEO := $(P)/rheology
STRONG := $(P)/strong-friction
rheo_name = mu$1-f$2
RHEO_AREA := $(call calc,3.14159265 * $(RHEO_JET)^2 / 4)
RHEO_ZONE := $(call calc,$(RHEO_TARGET) / 2 + 5)
# rheo_point study,mu,fill,seeds
define rheo_point
$(call POINT,$1,$(call rheo_name,$2,$3),$4,\
  --diameter $(RHEO_JET) --length $(RHEO_LENGTH) --fill $3 --speed 1,\
  --diameter $(RHEO_TARGET),\
  --mu $2 --e $(RHEO_E) --t-end $(RHEO_T_END) --frame-dt $(RHEO_FRAME_DT) --virial,\
  $(RHEO_AREA) $(RHEO_LENGTH) $3 $2 $(RHEO_T_END) $(RHEO_ZONE) $(RHEO_FRAME_DT) 1)
endef
$(foreach mu,$(RHEO_MUS),$(foreach f,$(RHEO_FILLS),$(eval $(call rheo_point,rheology,$(mu),$f,$(RHEO_SEEDS)))))
$(foreach f,$(STRONG_FILLS),$(eval $(call rheo_point,strong-friction,$(STRONG_MU),$f,$(STRONG_SEEDS))))
RHEO_MESH := $(foreach n,$(rheology_POINTS),$(RHEO)/$n/mesh.h5)
STRONG_MESH := $(foreach n,$(strong-friction_POINTS),$(STRONG)/$n/mesh.h5)
RHEO_WINDOW := --tmin $(RHEO_TMIN) --tmax $(RHEO_TMAX)
$(foreach m,$(RHEO_MESH) $(STRONG_MESH),$(call acfg_update,$(m:.h5=.cfg),meshstats,$(RHEO_WINDOW),$m))
$(RHEO_MESH): $(RHEO)/%/mesh.h5: $$(rheology/$$*_TRAJS) $(RHEO)/%/mesh.cfg | $(STUDY_BUILD)
	$(RUNNER) $(BIN)/meshstats $(filter %.h5,$^) $(RHEO_WINDOW) -o $@
$(STRONG_MESH): $(STRONG)/%/mesh.h5: $$(strong-friction/$$*_TRAJS) $(STRONG)/%/mesh.cfg | $(STUDY_BUILD)
	$(RUNNER) $(BIN)/meshstats $(filter %.h5,$^) $(RHEO_WINDOW) -o $@
$(call options_file,$(RHEO)/points.cfg,$(rheology_POINTS),$(ACTIVE))
$(call options_file,$(STRONG)/points.cfg,$(strong-friction_POINTS),$(ACTIVE))
rheo_meshes = $(foreach f,$(RHEO_FILLS),$(RHEO)/$(call rheo_name,$1,$f)/mesh.h5)
RHEO_FITKIN := $(foreach mu,$(RHEO_MUS),$(foreach k,eos viscosity yield,$(RHEO)/mu$(mu).$k.h5))
$(foreach mu,$(RHEO_MUS),$(foreach k,eos viscosity yield,$(eval $(RHEO)/mu$(mu).$k.h5: $(call rheo_meshes,$(mu)) $(RHEO)/points.cfg | $(STUDY_BUILD))))
$(RHEO_FITKIN):
	$(BIN)/fitkin $(subst .,,$(suffix $(basename $@))) $(filter %.h5,$^) -o $@
# the eos, viscosity and yield figures come from pipelines/analysis.mk's %.eos.png ... rules
RHEO_PNG := $(foreach f,stress ratio vdf fields,$(RHEO)/$f.png) $(RHEO_FITKIN:.h5=.png)
$(foreach f,stress ratio vdf fields,$(RHEO)/$f.png): $(RHEO)/%.png: $(RHEO_MESH) $(RHEO)/points.cfg
	$(PYTHON) pipelines/plot_studies.py $* $(filter %.h5,$^) -o $@
$(RHEO)/flatness.tsv: $(RHEO_MESH) $(RHEO)/points.cfg
	$(PYTHON) pipelines/studies_tables.py flatness $(filter %.h5,$^) -o $@
$(RHEO)/yield.tsv: $(filter %.yield.h5,$(RHEO_FITKIN)) $(RHEO)/points.cfg
	$(PYTHON) pipelines/studies_tables.py yield $(filter %.h5,$^) -o $@
$(RHEO)/viscosity.tsv: $(filter %.viscosity.h5,$(RHEO_FITKIN)) $(RHEO)/points.cfg
	$(PYTHON) pipelines/studies_tables.py viscosity $(filter %.h5,$^) -o $@
RHEO_OUT := $(RHEO_PNG) $(RHEO)/flatness.tsv $(RHEO)/yield.tsv $(RHEO)/viscosity.tsv

$(STRONG)/strong.png: $(STRONG_MESH) $(STRONG)/points.cfg
	$(PYTHON) pipelines/plot_studies.py strong $(filter %.h5,$^) -o $@
$(STRONG)/strong.tsv: $(STRONG_MESH) $(STRONG)/points.cfg
	$(PYTHON) pipelines/studies_tables.py flatness $(filter %.h5,$^) -o $@
STRONG_OUT := $(STRONG)/strong.png $(STRONG)/strong.tsv

# flatness and R/T_g against phi for mu = 0, 0.2 (rheology) and 1.0 (strong friction)
$(P)/friction.png: $(RHEO_MESH) $(STRONG_MESH) $(RHEO)/points.cfg $(STRONG)/points.cfg
	$(PYTHON) pipelines/plot_studies.py strong $(filter %.h5,$^) -o $@

# --- 5. snapshot: the frame nearest the middle of the window, of the first seed at the densest fill
SNAP_MU   ?= $(firstword $(RHEO_MUS))
SNAP_FILL ?= $(lastword $(RHEO_FILLS))
SNAP_TIME ?= $(call calc,($(RHEO_TMIN) + $(RHEO_TMAX)) / 2)
SNAP_TRAJ := $(RHEO)/$(call rheo_name,$(SNAP_MU),$(SNAP_FILL))/traj-1.h5
$(call options_file,$(P)/snapshot.cfg,snapshot $(SNAP_TRAJ) --time $(SNAP_TIME),$(ACTIVE))
$(P)/snapshot.png: $(SNAP_TRAJ) $(P)/snapshot.cfg
	$(PYTHON) pipelines/plot_scene.py $< --time $(SNAP_TIME) -o $@

# --- the study targets, the report, the checks ----------------------------------------------------------
.SECONDARY: $(ALL_TRAJS)
# tables come as TSV and Markdown (FILE.md beside FILE.tsv)
# the settable values: those of the profile file, and the snapshot's
STUDY_VARS := PROFILE $(shell sed -n 's/^\([A-Z0-9_]*\) *?=.*/\1/p' pipelines/profile-$(PROFILE).mk) SNAP_MU SNAP_FILL SNAP_TIME
# the report reads the values used from $(P)/settings.txt (one `NAME = value` a line), rewritten
# (under a temporary name, then renamed) only when a value changes, so that its date and the
# report's say whether the report is current; under -n / -q a changed one only marks the report stale
define nl


endef
SETTINGS := $(subst @NL@,,$(subst @NL@ ,$(nl),$(foreach v,$(sort $(STUDY_VARS)),$v = $($v)$(if $(filter command line environment,$(origin $v)), [$(origin $v)])@NL@)))
ifneq ($(ACTIVE),)
ifneq ($(call different,$(file <$(P)/settings.txt),$(SETTINGS)),)
ifeq ($(DRY),)
$(shell mkdir -p $(P))$(file >$(P)/.settings.txt.tmp,$(SETTINGS))$(shell mv -f $(P)/.settings.txt.tmp $(P)/settings.txt)
else
.PHONY: $(P)/settings.txt
endif
endif
endif
REPORT = mkdir -p $(P) && $(PYTHON) pipelines/studies_report.py $(P) --bin $(BIN)
# report.md from its inputs: every output of `all`, the values, the tools (their versions) and the
# script; `all` is then up to date (make -q) once a study has finished
REPORT_TOOLS := $(wildcard $(foreach t,jetgen wallgen demrun meshstats scatter fitkin,$(BIN)/$t))
ALL_OUT := $(PSI0_OUT) $(V2_OUT) $(RHEO_OUT) $(STRONG_OUT) $(P)/snapshot.png $(P)/friction.png
$(P)/report.md: $(ALL_OUT) $(P)/settings.txt $(REPORT_TOOLS) pipelines/studies_report.py
	@$(REPORT)
# the estimate's wall time is for make's own -j (read from its command line) and, with WORKERS=N
# (an environment or make variable), for N workers too (docs/CLUSTER.md); its time step is the one
# $(BIN)/demrun resolves for the runs' DEMRUN_FLAGS (their contact law), so that a law with a shorter
# step is priced by it
WORKERS ?=
COST = $(PYTHON) pipelines/studies_cost.py --profile $(PROFILE) --dir $(P) --make-pid $$PPID $(if $(WORKERS),--workers $(WORKERS)) \
  --rate-frictional $(COST_RATE_FRICTIONAL) --rate-frictionless $(COST_RATE_FRICTIONLESS) --e $(RHEO_E) $(if $(FLOAT32),--float32) \
  --bin $(BIN) --law='$(DEMRUN_FLAGS)' $(foreach f,$(filter $(P)/%/point.cfg,$(OPTIONS_CHANGED)),--changed $(f:$(P)/%/point.cfg=%))
COST_GOALS := $(filter psi0 v2 rheology strong-friction snapshot friction all check check-quick,$(or $(MAKECMDGOALS),all))
COST_STUDIES := $(sort $(foreach g,$(COST_GOALS),$(if $(filter all,$g),psi0 v2 rheology strong-friction,\
  $(if $(filter check check-quick,$g),psi0 rheology,$(if $(filter friction,$g),rheology strong-friction,$g)))))
ifneq ($(COST_GOALS),)
$(shell $(COST) $(foreach s,$(COST_STUDIES),--study $s) --snapshot rheology/$(call rheo_name,$(SNAP_MU),$(SNAP_FILL)) $(COST_POINTS) >&2)
endif

psi0: $(PSI0_OUT)
	@$(REPORT)
v2: $(V2_OUT)
	@$(REPORT)
rheology: $(RHEO_OUT)
	@$(REPORT)
strong-friction: $(STRONG_OUT)
	@$(REPORT)
snapshot: $(P)/snapshot.png
	@$(REPORT)
friction: $(P)/friction.png
all: $(ALL_OUT) $(P)/report.md
report:
	@$(REPORT)

# check: the outputs of `all` (made first) exist and are sane (pipelines/check_studies.py says what
# and how tight); check-quick is the same for PROFILE=quick, CI's smoke test
check: all
	$(PYTHON) pipelines/check_studies.py $(P)
check-quick: check


# publish: the results of $(P) (tables, figures, the report, the per-point analysis files and
# options) copied into results/$(PROFILE)/ with the same layout, for committing; the scenes,
# trajectories and checkpoints stay behind. Refused over PUBLISH_MAX_MB (default 30) in all.
PUBLISH_DIR    ?= results/$(PROFILE)
PUBLISH_MAX_MB ?= 30
PUBLISH_FILES   = -name '*.tsv' -o -name '*.png' -o -name '*.md' -o -name '*.cfg' -o -name 'traj-*.time' \
                  -o \( -name '*.h5' ! -name 'traj-*' ! -name 'jet-*' ! -name 'wall*.h5' ! -name '.*' \)
.PHONY: publish
publish:
	@test -f $(P)/report.md || { echo "publish: $(P)/report.md is missing: run the studies first (make ... PROFILE=$(PROFILE) all)" >&2; exit 1; }
	@size=$$(cd $(P) && find . -type f \( $(PUBLISH_FILES) \) -print0 | du -cm --files0-from=- | tail -1 | cut -f1); \
	  if [ "$$size" -gt $(PUBLISH_MAX_MB) ]; then echo "publish: $$size MB to publish, more than PUBLISH_MAX_MB=$(PUBLISH_MAX_MB)" >&2; exit 1; fi
	rm -rf $(PUBLISH_DIR).new && mkdir -p $(PUBLISH_DIR).new
	cd $(P) && find . -type f \( $(PUBLISH_FILES) \) -print0 | xargs -0 -r cp --parents -t $(abspath $(PUBLISH_DIR).new)
	rm -rf $(PUBLISH_DIR) && mv $(PUBLISH_DIR).new $(PUBLISH_DIR)
	@echo "publish: $(P) -> $(PUBLISH_DIR) ($$(du -sh $(PUBLISH_DIR) | cut -f1))"

clean-traj:
	find $(P) -name 'traj-*.h5' -o -name 'traj-*.ckpt.h5' -o -name 'traj-*.xmf' -o -name '.traj-*.tmp.*' | xargs -r rm -f
clean-studies:
	rm -rf $(P)
