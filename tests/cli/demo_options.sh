#!/usr/bin/env bash
# Changed make variables remake what they touch (pipelines/options.mk), on the demo pipeline of
# Makefile.runs at a tiny size: an analysis window remakes the mesh and not the run, a run's
# friction the run and not the jet; make -n and -q say so first and write nothing; the same
# values again change nothing; options files removed after make read the makefiles
# (make clean-demo demo) are written by their rules.
# usage: demo_options.sh BIN_DIR WORK_DIR PYTHON
src=$(cd "$(dirname "$0")/../.." && pwd)
source "$(dirname "$0")/common.sh"

R=$work/runs
D=$R/demo
# a 3 d jet of 6 d (55 grains) on a 6 d target, to t = 12
mk() {
  make -C "$src" -f Makefile.runs --no-print-directory RUNS="$R" BIN="$bin" PYTHON="$py" DEMO_BUILD= \
    DEMO_DIAMETER=3 DEMO_LENGTH=6 DEMO_TARGET=6 DEMO_T_END=12 DEMO_TMIN=2 DEMO_TMAX=10 "$@"
}
attr() {  # FILE GROUP NAME
  "$py" -c "import h5py; print(h5py.File('$1')['parameters/$2'].attrs['$3'])"
}
date_of() { stat -c %Y "$1"; }

mk -n "$D/mesh.h5" >plan.txt 2>&1 && [ ! -e "$R" ] && ok || { bad "make -n wrote files or failed"; cat plan.txt; }
mk "$D/mesh.h5" >run.txt 2>&1 && ok || { bad "make mesh.h5 failed"; tail -20 run.txt; }
for f in jet.cfg wall.cfg run.cfg mesh.cfg jet.h5 wall.h5 traj.h5 mesh.h5; do
  [ -s "$D/$f" ] && ok || bad "missing $D/$f"
done
grep -qx "meshstats --tmin 2 --tmax 10" "$D/mesh.cfg" && ok || bad "mesh.cfg holds: $(cat "$D/mesh.cfg")"
mk -q "$D/mesh.h5" && ok || bad "make -q after the run: not up to date"

# a new window: the mesh alone is remade
jet=$(date_of "$D/jet.h5"); traj=$(date_of "$D/traj.h5"); cfg=$(date_of "$D/mesh.cfg")
sleep 1
mk -q DEMO_TMAX=9 "$D/mesh.h5"; [ $? = 1 ] && ok || bad "make -q with a new window: up to date"
mk -n DEMO_TMAX=9 "$D/mesh.h5" >plan2.txt 2>&1
grep -q "meshstats .*--tmax 9 " plan2.txt && ! grep -q "demrun\|jetgen" plan2.txt \
  && ok || { bad "make -n with a new window: not the mesh alone"; cat plan2.txt; }
[ "$(date_of "$D/mesh.cfg")" = "$cfg" ] && ok || bad "make -n rewrote mesh.cfg"
mk DEMO_TMAX=9 "$D/mesh.h5" >/dev/null 2>&1 && ok || bad "make with DEMO_TMAX=9 failed"
[ "$(attr "$D/mesh.h5" meshstats tmax)" = 9.0 ] && [ "$(date_of "$D/traj.h5")" = "$traj" ] \
  && ok || bad "after DEMO_TMAX=9: mesh tmax $(attr "$D/mesh.h5" meshstats tmax), or the run was remade"

# a run's friction: the run and the mesh, not the jet
sleep 1
mk DEMO_TMAX=9 DEMO_MU=0 "$D/mesh.h5" >/dev/null 2>&1 && ok || bad "make with DEMO_MU=0 failed"
[ "$(attr "$D/traj.h5" demrun mu)" = 0.0 ] && [ "$(date_of "$D/jet.h5")" = "$jet" ] \
  && [ "$(date_of "$D/mesh.h5")" -ge "$(date_of "$D/traj.h5")" ] \
  && ok || bad "after DEMO_MU=0: mu $(attr "$D/traj.h5" demrun mu), or the jet remade, or the mesh not"

# the same values again: nothing to do, no options file rewritten
cfg=$(date_of "$D/run.cfg")
sleep 1
mk -q DEMO_TMAX=9 DEMO_MU=0 "$D/mesh.h5" && ok || bad "the same values again: not up to date"
mk DEMO_TMAX=9 DEMO_MU=0 "$D/mesh.h5" >/dev/null 2>&1
[ "$(date_of "$D/run.cfg")" = "$cfg" ] && ok || bad "run.cfg rewritten with the same values"

# clean-demo before the files: the options files come from their rules
mk clean-demo "$D/mesh.h5" >clean.txt 2>&1 && [ -s "$D/mesh.h5" ] && grep -qx "demrun --mu 0.2 .*" "$D/run.cfg" \
  && ok || { bad "make clean-demo mesh.h5 failed"; tail clean.txt; cat "$D/run.cfg"; }

summary demo_options.sh
