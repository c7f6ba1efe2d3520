# pipelines/accuracy.mk: the accuracy-cost study (docs/ACCURACY.md). Included from
# Makefile.runs; uses its PYTHON, BIN, RUNS and its `build` target.
#   accuracy        dt from 0.005 t_c up to demrun's stability bound, integrators ab2 and vv: e and
#                   t_c of a binary collision, the energy drift of an elastic gas, psi0, sigma_zz and
#                   T_g of a small jet, each against a fine-step reference; writes
#                   runs/accuracy/{accuracy.tsv, meta.tsv, accuracy.png, summary.md} (~5 min of
#                   one core on a quiet machine; docs/ACCURACY.md has the results)
#   ACCURACY_FLAGS=--quick   three steps per integrator (a smoke run, ~2 min)
#   ACCURACY_TOL=0.01        the tolerance that defines the knee (relative error)
AC := $(RUNS)/accuracy
ACCURACY_FLAGS ?=
ACCURACY_TOL   ?= 0.01

.PHONY: accuracy clean-accuracy

# the two values through options files (pipelines/options.mk): a changed one remakes its step
AC_ACTIVE := $(filter accuracy $(AC)/%,$(MAKECMDGOALS))
$(call options_file,$(AC)/sweep.cfg,accuracy.py $(ACCURACY_FLAGS),$(AC_ACTIVE))
$(call options_file,$(AC)/plot.cfg,plot_accuracy.py --tol $(ACCURACY_TOL),$(AC_ACTIVE))

# the driver writes meta.tsv, then accuracy.tsv last: the table exists only for a finished sweep
$(AC)/accuracy.tsv: bench/accuracy.py $(AC)/sweep.cfg | build
	$(PYTHON) bench/accuracy.py --bin $(BIN) --out $(AC) $(ACCURACY_FLAGS)

$(AC)/accuracy.png: $(AC)/accuracy.tsv pipelines/plot_accuracy.py $(AC)/plot.cfg
	$(PYTHON) pipelines/plot_accuracy.py $< --meta $(AC)/meta.tsv --tol $(ACCURACY_TOL) \
	  --summary $(AC)/summary.md -o $@

accuracy: $(AC)/accuracy.png
	@cat $(AC)/summary.md
	@echo "figure: $(AC)/accuracy.png; table: $(AC)/accuracy.tsv"

clean-accuracy:
	rm -rf $(AC)
