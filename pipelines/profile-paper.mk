# PROFILE=paper: the studies of docs/MODEL.md at their full sizes (about 20,000 grains for the
# near-target flow, ten seeds per point). Hours on 2 cores: the estimate is printed before it
# starts, and docs/STUDIES.md ("Cost") gives a measured one. Run it with
#   make -f Makefile.runs -j2 PROFILE=paper all
# Any value can be set on the command line; an interrupted run resumes (make again).

MASTER_SEED   ?= 20261214
DEMRUN_FLAGS  ?=
FLOAT32       ?= --float32
PROGRESS      ?= log
CHECKPOINT_DT ?=

# 1. psi0 against X = D_tar/D_jet, several e (frictional, f = 0.90, D_jet = 4.5 d)
PSI0_JET      ?= 4.5
PSI0_LENGTH   ?= 200
PSI0_FILL     ?= 0.9
PSI0_MU       ?= 0.2
PSI0_E        ?= 0.5 0.75 0.95
PSI0_X        ?= 0.5 0.75 1 1.5 2 3 4 6
PSI0_SEEDS    ?= 10
PSI0_TMIN     ?= 51
PSI0_TMAX     ?= 171
PSI0_T_END    ?= $(PSI0_TMAX)
PSI0_FRAME_DT ?= 5

# 2. v2 against the eccentricity at a fixed area of 16 d^2 (frictional, f = 0.90, e = 0.75)
V2_AREA       ?= 16
V2_ASPECT     ?= 1 1.25 1.5 2 2.5 3
V2_LENGTH     ?= 200
V2_ORIENTATION ?= aligned
V2_FILL       ?= 0.9
V2_MU         ?= 0.2
V2_E          ?= 0.75
V2_TARGET     ?= 13.5
V2_SEEDS      ?= 10
V2_TMIN       ?= 51
V2_TMAX       ?= 171
V2_T_END      ?= $(V2_TMAX)
V2_FRAME_DT   ?= 5

# 3. the flow near the target: D_jet = 10 d, D_tar = 22 d, L = 200 d (20,500 grains at f = 0.90),
#    e = 0.75, six fills, mu = 0.2 and 0, ten seeds; docs/MODEL.md's steady window [t_imp + 50, t_imp + L - 30]
RHEO_JET      ?= 10
RHEO_TARGET   ?= 22
RHEO_LENGTH   ?= 200
RHEO_FILLS    ?= 0.30 0.40 0.45 0.50 0.80 0.90
RHEO_MUS      ?= 0.2 0
RHEO_E        ?= 0.75
RHEO_SEEDS    ?= 10
RHEO_TMIN     ?= 51
RHEO_TMAX     ?= 171
RHEO_T_END    ?= $(RHEO_TMAX)
RHEO_FRAME_DT ?= 1

# 4. strong friction: mu = 1.0, the scene of study 3, the six fills
STRONG_MU     ?= 1.0
STRONG_FILLS  ?= $(RHEO_FILLS)
STRONG_SEEDS  ?= $(RHEO_SEEDS)

# grain-steps per CPU second in pipelines/studies_cost.py's model (see profile-quick.mk)
COST_RATE_FRICTIONAL   ?= 6e7
COST_RATE_FRICTIONLESS ?= 1e8
