# PROFILE=quick: every study of docs/MODEL.md on small jets with few seeds, so that
#   make -f Makefile.runs -j2 PROFILE=quick all
# runs in a few minutes on 2 cores (CI's smoke test, the README's first command). Each value can be
# set on the command line (make ... PSI0_SEEDS=4); pipelines/profile-paper.mk has the full sizes.
# What the values mean: pipelines/studies.mk and docs/STUDIES.md.

MASTER_SEED   ?= 20261214
DEMRUN_FLAGS  ?=
FLOAT32       ?=
PROGRESS      ?= none
CHECKPOINT_DT ?=

# 1. psi0 against X = D_tar/D_jet, several e (docs/MODEL.md: frictional, f = 0.90, D_jet = 4.5 d)
PSI0_JET      ?= 4.5
PSI0_LENGTH   ?= 40
PSI0_FILL     ?= 0.9
PSI0_MU       ?= 0.2
PSI0_E        ?= 0.5 0.75 0.95
PSI0_X        ?= 0.5 1 1.5 2 3 4 6
PSI0_SEEDS    ?= 2
PSI0_TMIN     ?= 20
PSI0_TMAX     ?= 40
PSI0_T_END    ?= $(PSI0_TMAX)
PSI0_FRAME_DT ?= 5

# 2. v2 against the eccentricity at a fixed cross-section area (docs/MODEL.md: 16 d^2, f = 0.90, e = 0.75)
V2_AREA       ?= 16
V2_ASPECT     ?= 1 1.5 2 3
V2_LENGTH     ?= 40
V2_ORIENTATION ?= aligned
V2_FILL       ?= 0.9
V2_MU         ?= 0.2
V2_E          ?= 0.75
V2_TARGET     ?= 13.5
V2_SEEDS      ?= 2
V2_TMIN       ?= 20
V2_TMAX       ?= 40
V2_T_END      ?= $(V2_TMAX)
V2_FRAME_DT   ?= 5

# 3. the flow near the target for six fills, frictional and frictionless (docs/MODEL.md: D_jet = 10 d,
#    D_tar = 22 d, ~20,000 grains, ten seeds; here the same X = 2.2 at D_jet = 6 d)
RHEO_JET      ?= 6
RHEO_TARGET   ?= 13.2
RHEO_LENGTH   ?= 50
RHEO_FILLS    ?= 0.30 0.40 0.45 0.50 0.80 0.90
RHEO_MUS      ?= 0.2 0
RHEO_E        ?= 0.75
RHEO_SEEDS    ?= 2
RHEO_TMIN     ?= 15
RHEO_TMAX     ?= 45
RHEO_T_END    ?= $(RHEO_TMAX)
RHEO_FRAME_DT ?= 0.5

# 4. strong friction (docs/MODEL.md: mu = 1.0, the scene of study 3)
STRONG_MU     ?= 1.0
STRONG_FILLS  ?= 0.30 0.90
STRONG_SEEDS  ?= 2

# the cost estimate printed before a study starts: grain-steps per CPU second of one demrun thread
# in pipelines/studies_cost.py's model, frictional and frictionless runs; the estimate's wall time on
# WORKERS=N workers uses the same rates. Measured on paper-size runs: docs/STUDIES.md, "Cost".
COST_RATE_FRICTIONAL   ?= 6e7
COST_RATE_FRICTIONLESS ?= 1e8
