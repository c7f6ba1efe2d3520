#!/usr/bin/env bash
# The study pipelines (pipelines/studies.mk) on one tiny point: make -n changes nothing, one file
# per step and seed, seeds hashed from the master seed, clean-traj keeps results (and make then
# has nothing to do), a changed parameter remakes the point; the XDMF sidecar points at the right
# datasets; check_studies.py fails on a missing study and passes on a complete one.
# usage: studies.sh BIN_DIR WORK_DIR PYTHON
src=$(cd "$(dirname "$0")/../.." && pwd)
source "$(dirname "$0")/common.sh"

R=$work/runs
PT=$R/quick/psi0/e0.75-X1
# a 4.5 d jet of 6 d (~120 grains) on a 4.5 d target, to t = 14, two seeds
mk() {
  make -C "$src" -f Makefile.runs --no-print-directory RUNS="$R" BIN="$bin" PYTHON="$py" STUDY_BUILD= \
    PROFILE=quick PSI0_E=0.75 PSI0_X=1 PSI0_LENGTH=6 PSI0_TMIN=1 PSI0_TMAX=14 PSI0_SEEDS=2 \
    PSI0_FRAME_DT=2 "$@"
}

# make -n shows the plan and writes nothing
mk -n "$PT/scatter.h5" >plan.txt 2>&1; rc=$?
[ "$rc" = 0 ] && grep -q "jetgen .*--seed" plan.txt && grep -q "run_demrun.sh $PT/traj-2.h5" plan.txt \
  && grep -q "scatter $PT/traj-1.h5 $PT/traj-2.h5" plan.txt \
  && ok || { bad "make -n: no plan (rc $rc)"; cat plan.txt; }
# a study target prints its cost first: 1 point of 2 seeds
mk -n psi0 >plan2.txt 2>&1
grep -q "psi0 *2 of *2 runs to go" plan2.txt && grep -q "fitkin psi0" plan2.txt && grep -q "plot_fitkin.py psi0" plan2.txt \
  && ok || { bad "make -n psi0: no cost or plan"; cat plan2.txt; }
[ ! -e "$R" ] && ok || bad "make -n wrote files under $R"

# the run: one jet and one trajectory (with sidecar and timing) per seed, one scatter per point
mk "$PT/scatter.h5" >run.txt 2>&1 && ok || { bad "make scatter.h5 failed"; tail -20 run.txt; }
for f in point.cfg wall.h5 jet-1.h5 jet-2.h5 traj-1.h5 traj-2.h5 traj-1.xmf traj-2.xmf traj-1.time scatter.h5; do
  [ -s "$PT/$f" ] && ok || bad "missing $PT/$f"
done
s1=$(sh "$src/pipelines/seed.sh" 20261214 psi0 e0.75-X1 1); s2=$(sh "$src/pipelines/seed.sh" 20261214 psi0 e0.75-X1 2)
got=$("$py" -c "import h5py; print(*[h5py.File('$PT/jet-%d.h5' % k)['parameters/jetgen'].attrs['seed'] for k in (1, 2)])")
[ "$got" = "$s1 $s2" ] && [ "$s1" != "$s2" ] && ok || bad "jet seeds '$got', wanted '$s1 $s2' (seed.sh)"
[ "$(sh "$src/pipelines/seed.sh" 20261214 psi0 e0.75-X1 1)" = "$s1" ] && ok || bad "seed.sh is not deterministic"
[ "$s1" -lt 281474976710656 ] && ok || bad "seed $s1 is not below 2^48"
sh "$src/pipelines/seed.sh" 1 2 3 >/dev/null 2>&1; [ $? = 2 ] && ok || bad "seed.sh with 3 words: not exit 2"

mk -q "$PT/scatter.h5" >/dev/null 2>&1 && ok || bad "make -q after the run: not up to date"
# clean-traj removes trajectories and sidecars, keeps the result; make has nothing to redo
mk clean-traj >/dev/null 2>&1
[ ! -e "$PT/traj-1.h5" ] && [ ! -e "$PT/traj-1.xmf" ] && [ -s "$PT/scatter.h5" ] && [ -s "$PT/jet-1.h5" ] \
  && ok || bad "clean-traj: wrong files removed"
mk -q "$PT/scatter.h5" >/dev/null 2>&1 && ok || bad "make -q after clean-traj: would rerun"
# a changed parameter remakes the point (point.cfg changes), an unchanged one does not touch it
before=$(stat -c %Y "$PT/point.cfg")
# (the cost estimate first: the point's runs are all to go again, its files there or not)
mk -n psi0 2>&1 | grep -q "psi0 *0 of *2 runs to go" && mk -n PSI0_LENGTH=7 psi0 2>&1 | grep -q "psi0 *2 of *2 runs to go" \
  && ok || bad "the cost estimate does not count a changed point's runs as to go"
sleep 1
mk PSI0_LENGTH=7 "$PT/scatter.h5" >run2.txt 2>&1 && ok || { bad "rerun with PSI0_LENGTH=7 failed"; tail run2.txt; }
cl=$("$py" -c "import h5py; print(h5py.File('$PT/scatter.h5')['parameters/jetgen'].attrs['command_line'])")
case "$cl" in *"--length 7 "*) ok ;; *) bad "after PSI0_LENGTH=7 the scatter file's jet was made by: $cl" ;; esac
[ "$(stat -c %Y "$PT/point.cfg")" != "$before" ] && ok || bad "point.cfg not rewritten"
after=$(stat -c %Y "$PT/point.cfg")
sleep 1
mk PSI0_LENGTH=7 -q "$PT/scatter.h5" >/dev/null 2>&1 && ok || bad "same parameters again: would rerun"
mk PSI0_LENGTH=7 "$PT/scatter.h5" >/dev/null 2>&1
[ "$(stat -c %Y "$PT/point.cfg")" = "$after" ] && ok || bad "point.cfg rewritten with the same parameters"

# a changed analysis window remakes the analysis (scatter.cfg changes), not the runs; make -q and
# make -n say so first
tmin_of() { "$py" -c "import h5py; print(h5py.File('$PT/scatter.h5')['parameters/scatter'].attrs['tmin'])"; }
traj_date=$(stat -c %Y "$PT/traj-1.h5")
mk PSI0_LENGTH=7 PSI0_TMIN=2 -q "$PT/scatter.h5" >/dev/null 2>&1; [ $? = 1 ] && ok || bad "make -q with a new window: up to date"
mk PSI0_LENGTH=7 PSI0_TMIN=2 -n "$PT/scatter.h5" >plan3.txt 2>&1
grep -q "scatter .*--tmin 2 " plan3.txt && ! grep -q "run_demrun\|jetgen" plan3.txt \
  && ok || { bad "make -n with a new window: not the analysis alone"; cat plan3.txt; }
grep -q -- "--tmin 1 " "$PT/scatter.cfg" && ok || bad "make -n rewrote scatter.cfg"
sleep 1
mk PSI0_LENGTH=7 PSI0_TMIN=2 "$PT/scatter.h5" >run3.txt 2>&1 && ok || { bad "rerun with PSI0_TMIN=2 failed"; tail run3.txt; }
[ "$(tmin_of)" = 2.0 ] && [ "$(stat -c %Y "$PT/traj-1.h5")" = "$traj_date" ] \
  && ok || bad "after PSI0_TMIN=2: scatter tmin $(tmin_of), or the runs were remade"
# a point analysed before it had scatter.cfg: the file is written with the output's date when
# the output was made with the same window (nothing remade), and remakes it otherwise
scatter_date=$(stat -c %Y "$PT/scatter.h5")
rm "$PT/scatter.cfg"
mk PSI0_LENGTH=7 PSI0_TMIN=2 "$PT/scatter.h5" >/dev/null 2>&1
[ "$(stat -c %Y "$PT/scatter.h5")" = "$scatter_date" ] && [ "$(stat -c %Y "$PT/scatter.cfg")" = "$scatter_date" ] \
  && ok || bad "a new scatter.cfg with the output's window remade the output, or has another date"
rm "$PT/scatter.cfg"
sleep 1
mk PSI0_LENGTH=7 PSI0_TMIN=3 "$PT/scatter.h5" >/dev/null 2>&1
[ "$(tmin_of)" = 3.0 ] && ok || bad "a new scatter.cfg with another window than the output's: not remade (tmin $(tmin_of))"

# a shorter list of points remakes the table over them (points.cfg), though its remaining inputs
# are older than it: the v2 table over two aspect ratios, then over one
V2T=$R/quick/v2/v2.tsv
v2mk() { mk V2_SEEDS=1 V2_LENGTH=6 V2_T_END=14 V2_TMIN=1 V2_TMAX=14 V2_FRAME_DT=2 "$@"; }
rows() { grep -vc "^aspect\|^#" "$V2T"; }
v2mk V2_ASPECT="1 2" "$V2T" >v2.txt 2>&1 && [ "$(rows)" = 2 ] && ok || { bad "v2.tsv over two points: $(rows) rows"; tail v2.txt; }
sleep 1
v2mk V2_ASPECT=1 -q "$V2T"; [ $? = 1 ] && ok || bad "make -q with one point fewer: up to date"
v2mk V2_ASPECT=1 "$V2T" >/dev/null 2>&1 && [ "$(rows)" = 1 ] && ok || bad "v2.tsv over one point: $(rows) rows"

# the XDMF sidecar: every HDF reference resolves, with the declared dimensions and one hyperslab per frame
cp "$src/testdata/golden/traj_tiny.h5" traj.h5
"$py" "$src/pipelines/xdmf.py" traj.h5 2>/dev/null && ok || bad "xdmf.py traj_tiny.h5 failed"
"$py" - <<'PY' && ok || bad "traj.xmf does not match traj.h5"
import re, sys, xml.etree.ElementTree as ET
import h5py, numpy as np
root = ET.parse("traj.xmf").getroot()
f = h5py.File("traj.h5", "r")
steps = root.find("Domain/Grid").findall("Grid")
times = f["particles/grains/position/time"][()]
assert len(steps) == len(times), (len(steps), len(times))
for k, step in enumerate(steps):
    assert abs(float(step.find("Time").get("Value")) - times[k]) < 1e-12
    for grid in step.findall("Grid"):
        for item in grid.iter("DataItem"):
            if item.get("ItemType") != "HyperSlab":
                continue
            sel, data = list(item)
            name, path = data.text.split(":")
            assert name == "traj.h5", name
            ds = f[path]
            assert tuple(int(x) for x in data.get("Dimensions").split()) == ds.shape, (path, ds.shape)
            v = [int(x) for x in sel.text.split()]
            r = len(v) // 3
            start, count = v[:r], v[2 * r:]
            assert start[0] == k and count[0] == 1 and count[1:] == list(ds.shape[1:]), (path, v)
            assert tuple(int(x) for x in item.get("Dimensions").split()) == ds.shape[1:]
        n = int(grid.find("Topology").get("NumberOfElements"))
        assert n == f[f"particles/{grid.get('Name')}/position/value"].shape[1]
PY
# a refused input: one line, exit 1, no sidecar
"$py" -c "import h5py; f = h5py.File('bad.h5', 'w'); f.attrs['complete'] = 0"
"$py" "$src/pipelines/xdmf.py" bad.h5 2>err.txt; rc=$?
[ "$rc" = 1 ] && [ "$(wc -l <err.txt)" = 1 ] && grep -q "^xdmf: " err.txt && [ ! -e bad.xmf ] && ok \
  || bad "xdmf.py on an incomplete file: rc $rc, $(cat err.txt)"
# (ParaView's own reader of the sidecar: tests/cli/paraview.sh, skipped where pvbatch is missing)

# check_studies.py fails (exit 1) where a study's outputs are missing
"$py" "$src/pipelines/check_studies.py" "$R/quick" >check.txt 2>&1; rc=$?
[ "$rc" = 1 ] && grep -q "FAIL" check.txt && ok || { bad "check_studies.py on a partial profile: rc $rc"; cat check.txt; }

# ... and passes (exit 0) on a complete profile: every output it checks, in the layout the
# studies write (figures, tables with their Markdown, report.md, psi0 rising over 3 X, a real
# meshstats output as the rheology mesh, flatness near 3); then each sanity check fails on its own.
C=$work/complete
"$py" - "$C" "$src/testdata/golden/mesh_tiny.h5" <<'PY' || bad "could not write the complete profile"
import os, shutil, struct, sys, zlib
import numpy as np
C, mesh = sys.argv[1], sys.argv[2]
def png(path):  # a real 64 x 64 RGB PNG of noise (over 10 kB, as the check wants)
    rows = np.random.default_rng(1).integers(0, 256, (64, 1 + 64 * 3), dtype=np.uint8)
    rows[:, 0] = 0
    chunk = lambda t, d: struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))
    data = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 64, 64, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows.tobytes(), 0)) + chunk(b"IEND", b""))
    open(path, "wb").write(data)
def table(path, header, rows):
    with open(path, "w") as f:
        f.write("\t".join(header) + "\n" + "".join("\t".join(map(str, r)) + "\n" for r in rows))
    open(path[:-4] + ".md", "w").write("| table |\n")
for d in ("psi0", "rheology/f0.9-mu0.2"):
    os.makedirs(os.path.join(C, d))
png(os.path.join(C, "psi0", "psi0.png"))
png(os.path.join(C, "rheology", "flatness.png"))
open(os.path.join(C, "report.md"), "w").write("![](psi0/psi0.png)\n![](rheology/flatness.png)\n")
table(os.path.join(C, "psi0", "psi0.tsv"), ["e", "X", "psi0", "psi0_sem", "psi0_sem_grains"],
      [[0.75, 0.5, 0.40, 0.02, 0.01], [0.75, 1.0, 0.70, 0.02, 0.01], [0.75, 2.0, 0.95, 0.03, 0.01]])
table(os.path.join(C, "rheology", "flatness.tsv"), ["mu", "fill", "flatness_r", "flatness_theta", "flatness_z"],
      [[0.2, 0.9, 3.1, 2.9, 2.3]])
shutil.copy(mesh, os.path.join(C, "rheology", "f0.9-mu0.2", "mesh.h5"))
PY
"$py" "$src/pipelines/check_studies.py" "$C" >complete.txt 2>&1; rc=$?
[ "$rc" = 0 ] && ! grep -q "FAIL" complete.txt && grep -q "check_studies: .* 0 failed" complete.txt \
  && [ "$(grep -c '^check: ok' complete.txt)" -ge 8 ] && ok || { bad "check_studies.py on a complete profile: rc $rc"; cat complete.txt; }
# spoil NAME PYTHON-LINE: a copy of the complete profile with one thing wrong fails, naming it
spoil() {
  rm -rf spoilt && cp -r "$C" spoilt
  (cd spoilt && "$py" -c "$2")
  "$py" "$src/pipelines/check_studies.py" spoilt >spoilt.txt 2>&1; local rc=$?
  [ "$rc" = 1 ] && grep -q "FAIL $1" spoilt.txt && ok || { bad "check_studies.py passed with $1 spoilt (rc $rc)"; cat spoilt.txt; }
}
spoil "psi0 rises" "t = open('psi0/psi0.tsv').read(); open('psi0/psi0.tsv', 'w').write(t.replace('0.95', '0.41'))"
spoil "psi0 never falls" "t = open('psi0/psi0.tsv').read(); open('psi0/psi0.tsv', 'w').write(t.replace('\\t1.0\\t0.7\\t', '\\t1.0\\t1.5\\t'))"
spoil "flatness near 3" "t = open('rheology/flatness.tsv').read(); open('rheology/flatness.tsv', 'w').write(t.replace('3.1', '6.0'))"
spoil "report.md shows" "open('report.md', 'w').write('![](psi0/psi0.png)')"
spoil "P > 0" "import h5py; f = h5py.File('rheology/f0.9-mu0.2/mesh.h5', 'r+'); f['fields/P'][1] = -1.0"

summary studies.sh
