# pipelines/analysis.mk: fitkin and scatter outputs turned into PNGs, and the fitkin demo.
# Included at the end of Makefile.runs; uses its PYTHON, BIN, RUNS and its `build` target.
#
# A file's kind is the word before .h5; the rules chain from a meshstats file or a trajectory:
#   make -f Makefile.runs DIR/mesh.eos.png         fitkin eos       DIR/mesh.h5 -> DIR/mesh.eos.h5 -> png
#   make -f Makefile.runs DIR/mesh.viscosity.png   fitkin viscosity DIR/mesh.h5 -> DIR/mesh.viscosity.h5 -> png
#   make -f Makefile.runs DIR/mesh.yield.png       fitkin yield     DIR/mesh.h5 -> DIR/mesh.yield.h5 -> png
#   make -f Makefile.runs DIR/traj.scatter.png     scatter          DIR/traj.h5 -> DIR/traj.scatter.h5 -> png
#   make -f Makefile.runs DIR/NAME.psi0.png        draws DIR/NAME.psi0.h5 (fitkin psi0 takes several
#                                                  scatter files: make it yourself, or see fitkin-demo)
#   make -f Makefile.runs DIR/NAME.theory.png      draws DIR/NAME.theory.tsv (`fitkin theory > ...`,
#                                                  or the *.theory.tsv fitkin writes beside its outputs)
# Options for the tools: SCATTER_FLAGS (e.g. --tmin 60 --tmax 200), THEORY_LABEL (legend of a
# `fitkin theory` table, which does not say its e).
#   fitkin-demo     five targets, one jet: scatter -> psi0(X) fit; one meshstats file -> eos,
#                   viscosity, yield; the theory table; every figure in runs/fitkin-demo/*.png
PYTHON ?= /usr/bin/python3
BIN    ?= build/bin
RUNS   ?= runs

SCATTER_FLAGS ?=
THEORY_LABEL  ?=

.PHONY: fitkin-demo clean-fitkin-demo
# the fitkin outputs a chain makes are kept (make would otherwise delete them as intermediates)
.PRECIOUS: %.eos.h5 %.viscosity.h5 %.yield.h5 %.scatter.h5

%.eos.h5: %.h5 | build
	$(BIN)/fitkin eos $< -o $@
%.viscosity.h5: %.h5 | build
	$(BIN)/fitkin viscosity $< -o $@
%.yield.h5: %.h5 | build
	$(BIN)/fitkin yield $< -o $@
%.scatter.h5: %.h5 | build
	$(BIN)/scatter $< $(SCATTER_FLAGS) -o $@

%.psi0.png: %.psi0.h5
	$(PYTHON) pipelines/plot_fitkin.py psi0 $< -o $@
%.eos.png: %.eos.h5
	$(PYTHON) pipelines/plot_fitkin.py eos $< -o $@
%.viscosity.png: %.viscosity.h5
	$(PYTHON) pipelines/plot_fitkin.py viscosity $< -o $@
%.yield.png: %.yield.h5
	$(PYTHON) pipelines/plot_fitkin.py yield $< -o $@
%.scatter.png: %.scatter.h5
	$(PYTHON) pipelines/plot_scatter.py $< -o $@
%.theory.png: %.theory.tsv
	$(PYTHON) pipelines/plot_fitkin.py theory $< $(if $(THEORY_LABEL),--label '$(THEORY_LABEL)') -o $@

# --- fitkin-demo ------------------------------------------------------------------------------------
# One 4.5 d jet (about 520 grains) on five targets X = D_tar/D_jet = 0.5 .. 4, one seed each (the
# unweighted psi0 fit needs 5 points for 3 constants); the mesh from the X = 3 run.
FD := $(RUNS)/fitkin-demo
FD_JET      ?= 4.5
FD_LENGTH   ?= 40
FD_FILL     ?= 0.9
FD_SEED     ?= 1
FD_MU       ?= 0.2
FD_TARGETS  ?= 2.25 4.5 9 13.5 18
FD_MESH_TAR ?= 13.5
FD_T_END    ?= 60
FD_TMIN     ?= 15
FD_TMAX     ?= 40
FD_PHI      ?= $(shell seq -s, 0.01 0.01 0.62)

FD_WALLS   := $(foreach D,$(FD_TARGETS),$(FD)/wall-D$(D).h5)
FD_TRAJS   := $(foreach D,$(FD_TARGETS),$(FD)/traj-D$(D).h5)
FD_SCATTER := $(foreach D,$(FD_TARGETS),$(FD)/traj-D$(D).scatter.h5)
FD_PNG     := $(FD)/fit.psi0.png $(FD)/mesh.eos.png $(FD)/mesh.viscosity.png $(FD)/mesh.yield.png \
              $(FD)/traj-D$(FD_MESH_TAR).scatter.png $(FD)/all.scatter.png $(FD)/kinetic.theory.png

# the steps read the FD_* values through options files (pipelines/options.mk): a changed value
# remakes the steps it touches
FD_ACTIVE  := $(filter fitkin-demo $(FD)/%,$(MAKECMDGOALS))
FD_JETGEN  := --diameter $(FD_JET) --length $(FD_LENGTH) --fill $(FD_FILL) --seed $(FD_SEED)
FD_DEMRUN  := --mu $(FD_MU) --t-end $(FD_T_END) --virial
FD_WINDOW  := --tmin $(FD_TMIN) --tmax $(FD_TMAX)
$(call options_file,$(FD)/jet.cfg,jetgen $(FD_JETGEN),$(FD_ACTIVE))
$(call options_file,$(FD)/run.cfg,demrun $(FD_DEMRUN),$(FD_ACTIVE))
$(call options_file,$(FD)/scatter.cfg,scatter --tmin $(FD_TMIN) --tmax $(FD_T_END),$(FD_ACTIVE))
$(call options_file,$(FD)/targets.cfg,targets $(FD_TARGETS),$(FD_ACTIVE))
$(call options_file,$(FD)/mesh.cfg,meshstats $(FD_WINDOW) on D$(FD_MESH_TAR),$(FD_ACTIVE))
$(call options_file,$(FD)/theory.cfg,theory --phi $(FD_PHI) on D$(FD_MESH_TAR),$(FD_ACTIVE))

$(FD)/jet.h5: $(FD)/jet.cfg | build
	$(BIN)/jetgen $(FD_JETGEN) -o $@

# static pattern rules: only these files (a plain pattern would also match traj-D9.scatter.h5)
$(FD_WALLS): $(FD)/wall-D%.h5: | build
	@mkdir -p $(@D)
	$(BIN)/wallgen --diameter $* -o $@

$(FD_TRAJS): $(FD)/traj-D%.h5: $(FD)/jet.h5 $(FD)/wall-D%.h5 $(FD)/run.cfg
	$(BIN)/demrun --jet $< --wall $(FD)/wall-D$*.h5 $(FD_DEMRUN) --progress none -o $@

$(FD)/%.scatter.h5: SCATTER_FLAGS = --tmin $(FD_TMIN) --tmax $(FD_T_END)
$(FD_SCATTER): $(FD)/scatter.cfg

$(FD)/fit.psi0.h5: $(FD_SCATTER) $(FD)/targets.cfg | build
	$(BIN)/fitkin psi0 $(filter %.h5,$^) -o $@

$(FD)/mesh.h5: $(FD)/traj-D$(FD_MESH_TAR).h5 $(FD)/mesh.cfg
	$(BIN)/meshstats $< $(FD_WINDOW) -o $@

# all targets' scatter distributions on one figure
$(FD)/all.scatter.png: $(FD_SCATTER) $(FD)/targets.cfg
	$(PYTHON) pipelines/plot_scatter.py $(filter %.h5,$^) -o $@

# the theory table at the runs' e_bar(e, mu), e and mu read from the trajectory behind the mesh
FD_E_MU = $(PYTHON) -c "import h5py; a = h5py.File('$(FD)/traj-D$(FD_MESH_TAR).h5')['parameters/demrun'].attrs; \
  print(a['e'], a['mu'])"
$(FD)/kinetic.theory.tsv: $(FD)/traj-D$(FD_MESH_TAR).h5 $(FD)/theory.cfg
	set -- $$($(FD_E_MU)) && e=$$($(BIN)/fitkin ebar --e $$1 --mu $$2) && \
	  $(BIN)/fitkin theory --e $$e --phi $(FD_PHI) > $@.tmp && mv $@.tmp $@
$(FD)/kinetic.theory.png: $(FD)/kinetic.theory.tsv
	set -- $$($(FD_E_MU)) && e=$$($(BIN)/fitkin ebar --e $$1 --mu $$2) && \
	  $(PYTHON) pipelines/plot_fitkin.py theory $< \
	    --label "$$(printf 'e_bar = %.4f (e = %.4f, mu = %g)' $$e $$1 $$2)" -o $@

fitkin-demo: $(FD_PNG)
	@echo "fitkin-demo: figures in $(FD)/:"; cd $(FD) && ls *.png | sed 's/^/  /'
	@awk -F'\t' 'NR == 2 { printf "psi0(X) fit: C0 = %.3f +- %.3f, C1 = %.3f +- %.3f, C2 = %.3f +- %.3f\n", \
	  $$1, $$2, $$3, $$4, $$5, $$6 }' $(FD)/fit.psi0.tsv

clean-fitkin-demo:
	rm -rf $(FD)
