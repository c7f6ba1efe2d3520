#!/usr/bin/env bash
# The object references of every file the tools write resolve within that file: small outputs of
# each tool (jetgen, wallgen, demrun fresh with a wall and checkpoints, a checkpoint written
# mid-run, a run stopped by its guard, a resumed run and its checkpoints, meshstats, scatter,
# fitkin eos/viscosity/yield/psi0) are walked whole by h5md_refs.py, which dereferences every
# reference-typed attribute and dataset and checks each connectivity dataset's particles_group
# names /particles/<name> of the same file.
# usage: h5md_refs.sh BIN_DIR WORK_DIR PYTHON
here=$(cd "$(dirname "$0")" && pwd)
source "$here/common.sh"
check() { "$py" "$here/h5md_refs.py" "$@"; }
D="$bin/demrun"
run() {  # NAME CMD...: runs a tool, counts a failure if it does not exit 0
  local name=$1; shift
  "$@" >"$name.out" 2>"$name.err" || { bad "$name: exit $?: $*"; cat "$name.err"; }
}

run jetgen "$bin/jetgen" --diameter 4 --length 3 --fill 0.8 --seed 7 -o jet.h5
run wallgen "$bin/wallgen" --diameter 5 --jitter 0.05 --seed 4 -o wall.h5
# Fresh run with a wall: checkpoints every 2 (each overwrites the last) and at the end.
run fresh "$D" --jet jet.h5 --wall wall.h5 --t-end 12 --virial --checkpoint-dt 2 --checkpoint ck.h5 \
  --progress none -o traj.h5
# A run the overlap guard stops at the impact: its checkpoint is the one written mid-run.
"$D" --jet jet.h5 --wall wall.h5 --t-end 5 --kn 20 --e 0.9 --overlap-limit 0.05 --virial \
  --checkpoint-dt 0.5 --checkpoint guard.ck.h5 --progress none -o guard.h5 2>guard.err
[ $? = 1 ] && grep -q "overlap" guard.err && ok || { bad "the guard did not stop the run"; cat guard.err; }
# Resumed from the fresh run's last checkpoint (writing mid-run checkpoints of its own and one at
# the end), then from that one.
run resume "$D" --resume ck.h5 --t-end 16 --checkpoint-dt 2 --checkpoint res.ck.h5 --progress none -o res.h5
run resume2 "$D" --resume res.ck.h5 --t-end 18 --checkpoint res2.ck.h5 --progress none -o res2.h5
# No wall: no connectivity, nothing to reference.
run nowall "$D" --jet jet.h5 --t-end 2 --checkpoint nowall.ck.h5 --progress none -o nowall.h5
# The analysis tools on the trajectory.
run meshstats "$bin/meshstats" traj.h5 --tmin 1 --tmax 12 --dz 3 --rings 2 -o mesh.h5  # (D_rz finite)
run scatter "$bin/scatter" traj.h5 -o sc.h5
for k in eos viscosity yield; do run "fitkin-$k" "$bin/fitkin" "$k" mesh.h5 -o "fit-$k.h5"; done
# fitkin psi0 needs points at several X: copies of the scatter output moved to other X and psi0.
"$py" - <<'PY' || bad "could not write the scatter outputs at other X"
import shutil, h5py, numpy as np
for i, X in enumerate([0.5, 1.0, 1.5, 2.0, 3.0, 4.0]):
    shutil.copyfile("sc.h5", f"sc{i}.h5")
    with h5py.File(f"sc{i}.h5", "r+") as f:
        a = 1.25
        f["scatter/X"][()] = X
        f["scatter/psi0"][()] = np.sqrt(a * a * (1 - np.exp(-0.49 * X * X / (a * a)))) + 0.05 + 0.003 * (-1) ** i
PY
run fitkin-psi0 "$bin/fitkin" psi0 sc0.h5 sc1.h5 sc2.h5 sc3.h5 sc4.h5 sc5.h5 -o fit-psi0.h5

# Each file alone, so that a failure names it: the wall file, every demrun output and every
# checkpoint hold the two particles_group references of /connectivity; the others none.
for f in wall.h5 traj.h5 ck.h5 guard.h5 guard.ck.h5 res.h5 res.ck.h5 res2.h5 res2.ck.h5; do
  check --expect "$f=2" "$f" && ok || bad "$f: object references do not resolve (above)"
done
for f in jet.h5 nowall.h5 nowall.ck.h5 mesh.h5 sc.h5 fit-eos.h5 fit-viscosity.h5 fit-yield.h5 fit-psi0.h5; do
  [ -e "$f" ] || { bad "$f was not written"; continue; }
  check --expect "$f=0" "$f" && ok || bad "$f: object references (above)"
done

# The checker itself finds a NULL reference (as HDF5 leaves one copied across files) and a
# reference to the wrong group.
"$py" - <<'PY' || bad "could not write the files with bad references"
import h5py, numpy as np
with h5py.File("nullref.h5", "w") as f:
    f["particles/wall/position/value"] = np.zeros((1, 3, 3))
    d = f.create_dataset("connectivity/wall_links", data=np.array([[0, 1]], dtype=np.int64))
    d.attrs.create("particles_group", h5py.Reference(), dtype=h5py.ref_dtype)
with h5py.File("wrongref.h5", "w") as f:
    f["particles/wall/position/value"] = np.zeros((1, 3, 3))
    f["particles/grains/position/value"] = np.zeros((1, 3, 3))
    d = f.create_dataset("connectivity/wall_links", data=np.array([[0, 1]], dtype=np.int64))
    d.attrs["particles_group"] = f["particles/grains"].ref
PY
check nullref.h5 >nullref.txt; [ $? = 1 ] && grep -q "NULL object reference" nullref.txt && ok \
  || bad "the checker does not see a NULL reference: $(cat nullref.txt)"
check wrongref.h5 >wrongref.txt; [ $? = 1 ] && grep -q "not the group /particles/wall" wrongref.txt && ok \
  || bad "the checker does not see a reference to the wrong group: $(cat wrongref.txt)"

# demrun refuses a wall whose links name another particle group, with one line and no output;
# a wall whose references are NULL (as copies of earlier versions had them) still gives an
# output whose references resolve.
"$py" - <<'PY' || bad "could not write the walls with other references"
import shutil, h5py
shutil.copyfile("wall.h5", "wall-other.h5"); shutil.copyfile("wall.h5", "wall-null.h5")
with h5py.File("wall-other.h5", "r+") as f:
    f["connectivity/wall_links"].attrs["particles_group"] = f["h5md"].ref
with h5py.File("wall-null.h5", "r+") as f:
    for k in ("wall_links", "wall_rest_length"):
        f["connectivity/" + k].attrs.create("particles_group", h5py.Reference(), dtype=h5py.ref_dtype)
PY
"$D" --jet jet.h5 --wall wall-other.h5 --t-end 1 --progress none -o other.h5 2>other.err
[ $? = 1 ] && [ "$(wc -l <other.err)" = 1 ] && grep -q "^demrun: wall-other.h5: /connectivity/wall_links has particles_group /h5md" other.err \
  && [ ! -e other.h5 ] && ok || { bad "a wall linking another group is not refused"; cat other.err; }
run wall-null "$D" --jet jet.h5 --wall wall-null.h5 --t-end 1 --progress none -o null.h5
check --expect null.h5=2 null.h5 && ok || bad "null.h5: object references do not resolve (above)"

summary "h5md refs"
