#!/usr/bin/env bash
# No input is ever overwritten and no run starts that could not keep its result: every tool
# refuses, before any work, an output that names one of its inputs (by any spelling: ./, a
# symlink, a hard link) or another output, and an output in a missing folder. demrun also
# refuses what a run would silently ignore or never finish: options a resume cannot change, a
# trajectory given as a jet, grains that start on top of each other, a step count no machine
# gets through.
# usage: outputs.sh BIN_DIR WORK_DIR PYTHON
source "$(dirname "$0")/common.sh"
D="$bin/demrun"
"$bin/jetgen" --diameter 4 --length 12 --fill 0.9 --seed 4 -o jet.h5 || exit 1
"$bin/jetgen" --diameter 6 --length 200 --fill 0.9 --seed 1 -o long.h5 || exit 1
"$bin/wallgen" --diameter 9 -o wall.h5 || exit 1
"$D" --jet jet.h5 --wall wall.h5 --t-end 12 --virial --checkpoint ck.h5 --progress none -o traj.h5 || exit 1
"$bin/meshstats" traj.h5 --tmin 1 --tmax 12 -o mesh.h5 2>/dev/null || exit 1
"$bin/scatter" traj.h5 -o scatter.h5 || exit 1
ln -s traj.h5 link.h5
ln traj.h5 hard.h5
mkdir -p sub

# refused STATUS PATTERN CMD...: exit STATUS, one stderr line matching PATTERN, no line naming a
# temporary, every file of the folder unchanged (the inputs above and everything else), and no
# new file left behind.
refused() {
  local want=$1 pat=$2; shift 2
  local before; before=$(find . -maxdepth 2 -type f ! -name '*.err' -exec md5sum {} + | sort)
  "$@" >/dev/null 2>refused.err; local got=$?
  local after; after=$(find . -maxdepth 2 -type f ! -name '*.err' -exec md5sum {} + | sort)
  if [ "$got" != "$want" ]; then bad "exit $got, wanted $want: $*"; cat refused.err; return; fi
  [ "$(wc -l <refused.err)" = 1 ] || { bad "stderr is not one line: $*"; cat refused.err; return; }
  grep -q -- "$pat" refused.err || { bad "stderr lacks '$pat': $*"; cat refused.err; return; }
  ! grep -q '\.tmp\.' refused.err || { bad "the message names a temporary: $*"; cat refused.err; return; }
  [ "$before" = "$after" ] || { bad "files changed or were left: $*"; diff <(echo "$before") <(echo "$after"); return; }
  ok
}
same="an output never replaces an input"

# --- an output that is an input, for every tool ----------------------------------------------
refused 1 "$same" "$D" --jet jet.h5 --wall wall.h5 --progress none -o jet.h5
refused 1 "$same" "$D" --jet jet.h5 --wall wall.h5 --progress none -o wall.h5
refused 1 "$same" "$D" --jet jet.h5 --wall wall.h5 --progress none -o ./jet.h5
refused 1 "$same" "$D" --jet jet.h5 --wall wall.h5 --progress none -o sub/../wall.h5
refused 1 "$same" "$D" --jet jet.h5 --wall wall.h5 --checkpoint jet.h5 --progress none -o out.h5
refused 1 "$same" "$D" --resume ck.h5 --progress none -o ck.h5
refused 1 "$same" "$bin/meshstats" traj.h5 --tmin 1 --tmax 12 -o traj.h5
refused 1 "$same" "$bin/meshstats" traj.h5 --tmin 1 --tmax 12 --tsv traj.h5 -o m2.h5
refused 1 "$same" "$bin/meshstats" traj.h5 --tmin 1 --tmax 12 -o link.h5
refused 1 "$same" "$bin/meshstats" link.h5 --tmin 1 --tmax 12 -o hard.h5
refused 1 "$same" "$bin/scatter" traj.h5 -o traj.h5
refused 1 "$same" "$bin/scatter" traj.h5 -o ./link.h5
for sub in eos viscosity yield; do
  refused 1 "$same" "$bin/fitkin" "$sub" mesh.h5 -o mesh.h5
done
refused 1 "$same" "$bin/fitkin" psi0 scatter.h5 scatter.h5 scatter.h5 -o scatter.h5
# the TSV written beside an output is an output too (-o t2.h5 writes t2.tsv)
cp traj.h5 t2.tsv
refused 1 "$same" "$bin/meshstats" t2.tsv --tmin 1 --tmax 12 -o t2.h5
refused 1 "$same" "$bin/scatter" t2.tsv -o t2.h5
rm t2.tsv
# two outputs that are one file
refused 1 "name the same file" "$D" --jet jet.h5 --wall wall.h5 --checkpoint o.h5 --progress none -o o.h5
refused 1 "name the same file" "$D" --jet jet.h5 --wall wall.h5 --checkpoint ./o.h5 --progress none -o sub/../o.h5
refused 1 "name the same file" "$bin/meshstats" traj.h5 --tmin 1 --tmax 12 --tsv m3.h5 -o m3.h5

# --- a folder that is not there: refused before the first step, not after the run ------------
# (the long jet runs for minutes: a refusal that came after the run would time out here)
refused 1 "folder 'nodir' does not exist" timeout 20 "$D" --jet long.h5 --wall wall.h5 --t-end 400 \
  --checkpoint nodir/c.h5 --progress none -o out.h5
refused 1 "folder 'nodir' does not exist" timeout 20 "$D" --jet long.h5 --wall wall.h5 --t-end 400 \
  --progress none -o nodir/out.h5
refused 1 "folder 'nodir' does not exist" "$bin/meshstats" traj.h5 --tmin 1 --tmax 12 --tsv nodir/x.tsv -o m4.h5
refused 1 "folder 'nodir' does not exist" "$bin/fitkin" eos mesh.h5 -o nodir/e.h5
refused 1 "is a folder" "$bin/scatter" traj.h5 -o sub

# What stays allowed: a checkpoint written over the --resume file it continues (the pipelines'
# resume), and an output written over an earlier output.
"$D" --resume ck.h5 --checkpoint ck.h5 --t-end 13 --progress none -o traj2.h5 2>resume.err \
  && [ ! -s resume.err ] && "$py" -c "
import h5py
assert h5py.File('ck.h5')['checkpoint'].attrs['time'] > 12.5
assert h5py.File('traj2.h5').attrs['finished'] == 1" && ok || { bad "--resume ck.h5 --checkpoint ck.h5 failed"; cat resume.err; }
"$bin/scatter" traj.h5 -o scatter.h5 && ok || bad "scatter could not write over its own earlier output"

# --- demrun: what a run would silently ignore or never finish ---------------------------------
refused 2 "--mu cannot change on --resume" "$D" --resume ck.h5 --mu 0.5 --progress none -o out.h5
refused 2 "--jet cannot change on --resume" "$D" --resume ck.h5 --jet jet.h5 --progress none -o out.h5
refused 2 "--virial cannot change on --resume" "$D" --resume ck.h5 --virial --progress none -o out.h5
refused 1 "is a demrun trajectory, not a jet" "$D" --jet traj.h5 --wall wall.h5 --progress none -o out.h5
refused 1 "is a demrun trajectory, not a jet" "$D" --jet ck.h5 --wall wall.h5 --progress none -o out.h5
# two grains at one place, and two that overlap by 0.5 d, in a copy of the jet
"$py" - <<'PY' || bad "could not make the overlapping jets"
import shutil, h5py, numpy as np
for name, shift in (("same.h5", 0.0), ("half.h5", 0.5)):
    shutil.copy("jet.h5", name)
    with h5py.File(name, "r+") as f:
        x = f["particles/grains/position/value"]
        v = x[()]
        v[-1, 7] = v[-1, 3] + np.array([shift, 0, 0])
        x[...] = v
PY
refused 1 "grains 3 and 7 overlap by 1 d (at the same position)" "$D" --jet same.h5 --wall wall.h5 --progress none -o out.h5
refused 1 "grains [0-9]* and 7 overlap by" "$D" --jet half.h5 --wall wall.h5 --progress none -o out.h5
refused 1 "1e+10" timeout 20 "$D" --jet jet.h5 --wall wall.h5 --dt 1e-12 --progress none -o out.h5
# a very long run says so before it starts
"$D" --jet jet.h5 --wall wall.h5 --dt 1e-8 --t-end 2 --progress none -o slow.h5 2>slow.err & slow=$!
for _ in $(seq 50); do [ -s slow.err ] && break; sleep 0.1; done
kill "$slow"; wait "$slow" 2>/dev/null
grep -q "note: 2e+08 steps of dt = 1e-08" slow.err && ok || { bad "no note before a run of 2e8 steps"; cat slow.err; }

summary "outputs cli"
