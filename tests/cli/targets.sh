#!/usr/bin/env bash
# The target that was built and the far-field direction: wallgen --centre site|hollow and its
# recorded outer_diameter, scatter's /scatter/X_built and --direction position, fitkin psi0 --x
# built. Expected values are worked out here from the lattice and from the definitions.
# usage: targets.sh BIN_DIR WORK_DIR PYTHON
source "$(dirname "$0")/common.sh"
W="$bin/wallgen"; S="$bin/scatter"; F="$bin/fitkin"

# wallgen: particle counts and extents of small targets, site- and hollow-centred (spacing d).
# site: rings at r = 0 (1), 1 (6), sqrt3 (6), 2 (6); hollow: r = 1/sqrt3 (3), 2/sqrt3 (3),
# sqrt(7/3) (6), sqrt(13/3) (6) ... so D_tar = 2.25 and 3.375 give 7 and 7 (site), 3 and 12 (hollow).
for c in "2.25 site 7 3" "3.375 site 7 3" "4.5 site 19 5" "2.25 hollow 3 2.1547" "3.375 hollow 12 4.0551"; do
  set -- $c
  "$W" --diameter "$1" --centre "$2" -o "w-$1-$2.h5" || { bad "wallgen --diameter $1 --centre $2"; continue; }
  "$py" - "w-$1-$2.h5" "$3" "$4" <<'PY' && ok || bad "wallgen --diameter $1 --centre $2: count or outer_diameter"
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1]); p = f["parameters/wallgen"].attrs
x = f["particles/wall/anchor"][()]
n, outer = int(sys.argv[2]), float(sys.argv[3])
assert len(x) == n == p["count"], (len(x), p["count"], n)
assert abs(p["outer_diameter"] - outer) < 1e-4, (p["outer_diameter"], outer)
assert abs(p["outer_diameter"] - 2 * (np.hypot(x[:, 0], x[:, 1]).max() + 0.5)) < 1e-12
# hollow: no particle on the axis, and the centre of mass on it (the lattice is symmetric there)
if p["centre"] in (b"hollow", "hollow"):
    assert np.hypot(x[:, 0], x[:, 1]).min() > 0.5
    assert np.abs(x[:, :2].mean(axis=0)).max() < 1e-12
PY
done
"$W" --diameter 3 --centre middle -o bad.h5 2>err.txt; st=$?
[ "$st" = 1 ] && grep -q "centre" err.txt && [ ! -e bad.h5 ] && ok || bad "wallgen --centre middle: exit $st"

# scatter on a synthetic trajectory whose /scattered rows are known: X_built from the wall's
# anchors, psi0 from velocities and from positions (the mean unit vector's direction).
"$bin/jetgen" --diameter 4 --length 3 --fill 0.8 --seed 3 -o jet.h5 || exit 1
"$bin/demrun" --jet jet.h5 --wall w-3.375-hollow.h5 --t-end 12 --progress none -o run.h5 || bad "demrun"
"$py" - <<'PY' || bad "could not write the synthetic /scattered rows"
import shutil, h5py, numpy as np
shutil.copyfile("run.h5", "syn.h5")
with h5py.File("syn.h5", "r+") as f:
    del f["scattered"]
    g = f.create_group("scattered")
    # two grains: velocity straight down at (3, 0, -4) (position direction psi = atan2(3, 4));
    # velocity flat outwards at (0, 5, 0) (psi = pi/2 both ways)
    g["id"] = np.array([0, 1], dtype=np.int64)
    g["time"] = np.array([5.0, 6.0])
    g["position"] = np.array([[3.0, 0, -4], [0, 5, 0]])
    g["velocity"] = np.array([[0, 0, -2.0], [0, 1.0, 0]])
PY
"$S" syn.h5 -o vel.h5 >/dev/null && "$S" syn.h5 --direction position -o pos.h5 >/dev/null || bad "scatter on syn.h5"
"$py" - <<'PY' && ok || bad "scatter: psi0 from velocities or positions, or X_built"
import h5py, numpy as np
v, p = h5py.File("vel.h5")["scatter"], h5py.File("pos.h5")["scatter"]
# velocities: <v_r> = (0 + 1)/2, <-v_z> = (2 + 0)/2
assert abs(v["psi0"][()] - np.arctan2(0.5, 1.0)) < 1e-12, v["psi0"][()]
# positions: unit vectors (0.6, 0, -0.8) and (0, 1, 0): <r> = 0.8, <-z> = 0.4
assert abs(p["psi0"][()] - np.arctan2(0.8, 0.4)) < 1e-12, p["psi0"][()]
assert abs(np.sort(p["psi"][()]) - np.sort([np.arctan2(3, 4), np.pi / 2])).max() < 1e-12
# the hollow wall of D_tar = 3.375: outer_diameter 4.0551, over the jet's D = 4
assert abs(v["X_built"][()] - 4.0551 / 4) < 1e-4 and abs(v["X"][()] - 3.375 / 4) < 1e-12
assert h5py.File("pos.h5")["parameters/scatter"].attrs["direction"] in (b"position", "position")
PY
head -1 vel.tsv | tr '\t' '\n' | tail -1 | grep -qx X_built && ok || bad "scatter's TSV has no X_built column"
"$S" syn.h5 --direction sideways -o bad.h5 2>err.txt; st=$?
[ "$st" = 1 ] && [ ! -e bad.h5 ] && ok || bad "scatter --direction sideways: exit $st"

# fitkin psi0 --x built fits against /scatter/X_built: synthetic scatter outputs at four X whose
# X_built is 1.5 X; the fitted curve at X_built must be the nominal fit's at X_built / 1.5, so
# C0 and C2 agree and C1 scales by 1/1.5.
"$py" - <<'PY' || bad "could not write synthetic scatter outputs"
import shutil, h5py, numpy as np
def model(x, c0, c1, c2):
    c = c0 - c2
    return np.sqrt(c * c * (1 - np.exp(-c1 * c1 * x * x / (c * c)))) + c2
for i, x in enumerate([0.5, 1, 2, 3, 4, 6]):
    shutil.copyfile("vel.h5", f"sc{i}.h5")  # a real scatter output, its values replaced
    with h5py.File(f"sc{i}.h5", "r+") as f:
        g = f["scatter"]
        for k, val in (("X", x), ("X_built", 1.5 * x), ("psi0", model(x, 1.7, 0.6, 0.4) + 0.003 * (-1) ** i),
                       ("psi0_sem", 0.003), ("psi0_sem_grains", 0.003)):
            g[k][()] = val
        if i == 5:
            shutil.copyfile(f"sc{i}.h5", "old.h5")
with h5py.File("old.h5", "r+") as f:
    del f["scatter/X_built"]
PY
"$F" psi0 sc?.h5 --bootstrap 0 -o fn.h5 >/dev/null && "$F" psi0 sc?.h5 --bootstrap 0 --x built -o fb.h5 >/dev/null \
  || bad "fitkin psi0 --x"
"$py" - <<'PY' && ok || bad "fitkin psi0 --x built: the constants do not follow the abscissa"
import h5py
n, b = h5py.File("fn.h5")["fit"], h5py.File("fb.h5")["fit"]
c = lambda f, k: float(f[k][()])
assert abs(c(n, "C0") - c(b, "C0")) < 1e-6 and abs(c(n, "C2") - c(b, "C2")) < 1e-6
assert abs(c(n, "C1") / 1.5 - c(b, "C1")) < 1e-6, (c(n, "C1"), c(b, "C1"))
assert abs(b["data"]["X"][0] - 0.75) < 1e-12
assert h5py.File("fb.h5")["parameters/fitkin"].attrs["x"] in (b"built", "built")
PY
"$F" psi0 old.h5 sc1.h5 sc2.h5 sc3.h5 --x built -o x.h5 2>err.txt; st=$?
[ "$st" = 1 ] && grep -q "old.h5: no /scatter/X_built" err.txt && [ ! -e x.h5 ] && ok \
  || { bad "fitkin --x built on a file without X_built: exit $st"; cat err.txt; }
summary targets
