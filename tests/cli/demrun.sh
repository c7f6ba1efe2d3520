#!/usr/bin/env bash
# demrun run as a user runs it: bad input refused (exit 1/2, one line, no file), frictionless
# output without spins, restart and thread determinism, SIGINT keeps frames and a checkpoint.
# usage: demrun.sh BIN_DIR WORK_DIR PYTHON
source "$(dirname "$0")/common.sh"
D="$bin/demrun"
"$bin/jetgen" --diameter 4 --length 12 --fill 0.9 --seed 4 -o jet.h5 || exit 1
"$bin/wallgen" --diameter 9 -o wall.h5 || exit 1
echo "not hdf5" > text.h5

expect 1 "no such file"        "$D" --jet missing.h5 -o out.h5
expect 1 "not an HDF5 file"    "$D" --jet text.h5 -o out.h5
expect 1 "missing particle group" "$D" --jet wall.h5 -o out.h5
expect 1 "no such file"        "$D" --jet jet.h5 --wall missing.h5 -o out.h5
expect 1 "stable limit"        "$D" --jet jet.h5 --wall wall.h5 --dt 0.05 -o out.h5
expect 2 "excludes"            "$D" --jet jet.h5 --e 0.8 --eta-n 2 -o out.h5
expect 1 "--mu"                "$D" --jet jet.h5 --mu -1 -o out.h5
expect 1 "--e"                 "$D" --jet jet.h5 --e 1.5 -o out.h5
expect 1 "--kn"                "$D" --jet jet.h5 --kn nan -o out.h5
# More threads than cores: the run goes on, with one note that it will be slower.
cores=$(env -u OMP_NUM_THREADS -u OMP_THREAD_LIMIT nproc)  # (as OpenMP counts them)
over=$(( cores + 1 ))
if "$D" --jet jet.h5 --wall wall.h5 --t-end 0.5 --threads "$over" --progress none -o over.h5 2>stderr.txt; then
  [ "$(wc -l <stderr.txt)" = 1 ] && grep -q -- "--threads $over is more than the $cores cores" stderr.txt && [ -s over.h5 ] \
    && ok || { bad "--threads $over: no note, or no output"; cat stderr.txt; }
else
  bad "--threads $over failed"; cat stderr.txt
fi
expect 1 "--t-end"             "$D" --jet jet.h5 --t-end 0 -o out.h5
expect 1 "--integrator"        "$D" --jet jet.h5 --integrator euler -o out.h5
expect 2 "--jet"               "$D" -o out.h5
expect 2 "checkpoint-dt needs" "$D" --jet jet.h5 --checkpoint-dt 1 -o out.h5
expect 1 "--thread-policy"     "$D" --jet jet.h5 --thread-policy sometimes -o out.h5

# The overlap guard stops a too-soft impact with one line, and keeps the frames so far (finished = 0).
"$D" --jet jet.h5 --wall wall.h5 --t-end 5 --kn 20 --e 0.9 --overlap-limit 0.05 --progress none -o guard.h5 2>guard.err
st=$?
[ "$st" = 1 ] && [ "$(wc -l <guard.err)" = 1 ] && grep -q "overlap .* above the limit 0.05 d at step" guard.err && ok \
  || { bad "overlap guard: exit $st"; cat guard.err; }
"$py" -c "import h5py; f = h5py.File('guard.h5'); assert f.attrs['finished'] == 0 and 'overlap' in f.attrs['stop_reason']" \
  && ok || bad "the guard did not keep the frames so far"

# Frictionless: no angular_velocity, no virial unless asked; frictional with --virial: both.
"$D" --jet jet.h5 --wall wall.h5 --mu 0 --t-end 3 --progress none -o smooth.h5 && \
"$D" --jet jet.h5 --wall wall.h5 --mu 0.2 --t-end 3 --virial --progress none -o rough.h5 || bad "demrun runs failed"
"$py" - <<'PY' && ok || bad "outputs do not hold what the scene calls for"
import h5py
s, r = h5py.File("smooth.h5"), h5py.File("rough.h5")
assert "angular_velocity" not in s["particles/grains"] and "virial" not in s["particles/grains"]
assert "angular_velocity" in r["particles/grains"] and r["particles/grains/virial/value"].shape[2:] == (3, 3)
for f in (s, r):
    assert f.attrs["complete"] == 1 and f.attrs["finished"] == 1
    p = f["parameters/demrun"].attrs
    for k in ("kn", "eta_n", "kt", "eta_t", "mu", "kp", "eta_p", "dt", "integrator", "e", "t_c"):
        assert k in p, k
    assert "jetgen" in f["parameters"] and "wallgen" in f["parameters"]
    n = f["particles/grains/position/value"].shape
    assert f["particles/grains/state/value"].shape == n[:2]
    for k in ("kinetic_energy", "contacts", "max_overlap", "target_force"):
        assert f[f"observables/{k}/value"].shape[0] == n[0], k
assert abs(s["parameters/demrun"].attrs["e"] - 0.75) < 1e-3
PY

# A config file sets options, the command line overrides it, every value lands in /parameters/demrun.
printf 'mu = 0.3\nt-end = 1\ne = 0.9\n' > run.toml
"$D" --jet jet.h5 --config run.toml --t-end 0.5 --progress none -o config.h5 || bad "demrun --config failed"
"$py" -c "
import h5py
p = h5py.File('config.h5')['parameters/demrun'].attrs
assert p['mu'] == 0.3 and p['t_end'] == 0.5 and abs(p['e'] - 0.9) < 1e-12, dict(p)
" && ok || bad "config values not used"

# Restart: a run stopped at t = 4 and resumed to t = 8 equals the run that never stopped, bitwise;
# and 2 threads equal 1 thread. The jet is long enough that part of its crystal is still dormant
# at the checkpoint, so the resumed crystal (a third of the grains) must move on with the velocity it had.
"$bin/jetgen" --diameter 4 --length 40 --fill 0.9 --seed 4 -o restart_jet.h5 || exit 1
"$D" --jet restart_jet.h5 --wall wall.h5 --t-end 8 --virial --progress none -o full.h5 && \
"$D" --jet restart_jet.h5 --wall wall.h5 --t-end 4 --virial --checkpoint ck.h5 --progress none -o half.h5 && \
"$D" --resume ck.h5 --t-end 8 --progress none --thread-policy fixed -o resumed.h5 && \
"$D" --jet restart_jet.h5 --wall wall.h5 --t-end 8 --virial --threads 2 --progress none -o threads.h5 || bad "restart runs failed"
"$py" - <<'PY' && ok || bad "resumed or 2-thread run differs from the uninterrupted one"
import h5py, numpy as np
with h5py.File("ck.h5") as ck:
    dormant = int(ck["checkpoint/dormant"][()].sum())
    assert dormant > 100, f"only {dormant} dormant grains at the checkpoint"
def data(path):
    out = {}
    with h5py.File(path) as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and not name.startswith("parameters"):
                out[name] = obj[()]
        f.visititems(visit)
    return out
a, b, c = data("full.h5"), data("resumed.h5"), data("threads.h5")
assert a.keys() == b.keys() == c.keys(), (a.keys() ^ b.keys())
for k in a:
    assert np.array_equal(a[k], b[k]), f"resume differs in {k}"
    assert np.array_equal(a[k], c[k]), f"threads differ in {k}"
PY

# A checkpoint between frames of a run on two threads whose dormant crystal is large (over 4,096
# grains, which are brought up to date on several threads): the checkpoint's writer, a forked
# child, has no OpenMP team, so the parent brings the crystal up to date before the fork and the
# child runs on one thread. Before that, the child hung in its first parallel region and the run
# with it (the KILL timeout ends such a run).
"$bin/jetgen" --diameter 10 --length 60 --fill 0.9 --seed 4 -o crystal_jet.h5 || exit 1
timeout -s KILL 60 "$D" --jet crystal_jet.h5 --wall wall.h5 --t-end 1 --frame-dt 5 --checkpoint-dt 0.5 --threads 2 \
  --checkpoint crystal_ck.h5 --progress none -o crystal.h5 && ok || bad "a run on 2 threads hung or failed at a checkpoint"
"$py" -c 'import h5py, sys
ck = h5py.File("crystal_ck.h5")
sys.exit(not (ck["checkpoint/dormant"][()].sum() > 4096 and ck["checkpoint"].attrs["step"] > 0))' \
  && ok || bad "the checkpoint lacks its dormant crystal"
"$D" --jet crystal_jet.h5 --wall wall.h5 --t-end 1 --frame-dt 5 --progress none -o crystal_one.h5 || bad "crystal run failed"
same crystal.h5 crystal_one.h5 && ok || bad "the checkpointed 2-thread run differs from the 1-thread run"

# SIGINT: frames so far and a checkpoint, exit 1; resuming finishes the run.
"$bin/jetgen" --diameter 6 --length 200 --fill 0.9 --seed 1 -o long.h5
"$D" --jet long.h5 --wall wall.h5 --t-end 400 --checkpoint int.ck.h5 --progress none -o int.h5 2>int.err &
pid=$!; sleep 2; kill -INT $pid; wait $pid; st=$?
[ "$st" = 1 ] && grep -q "interrupted by SIGINT" int.err && ok || { bad "SIGINT: exit $st"; cat int.err; }
"$py" - <<'PY' && ok || bad "SIGINT did not leave a complete trajectory and a checkpoint"
import h5py
f = h5py.File("int.h5"); c = h5py.File("int.ck.h5")
assert f.attrs["complete"] == 1 and f.attrs["finished"] == 0 and "SIGINT" in f.attrs["stop_reason"]
assert f["particles/grains/position/value"].shape[0] >= 2 and "checkpoint" in c
PY
# Resuming integrates on from the checkpoint's time: 5 d/u0 more, every frame written after the
# resume bitwise that of a run never interrupted (so a resume that lost its state, or one that
# wrote nothing new, fails).
t_int=$("$py" -c 'import h5py; print(repr(float(h5py.File("int.ck.h5")["checkpoint"].attrs["time"])))')
t_end=$("$py" -c "print(repr($t_int + 5))")
"$D" --resume int.ck.h5 --t-end "$t_end" --progress none -o int2.h5 2>/dev/null && \
"$D" --jet long.h5 --wall wall.h5 --t-end "$t_end" --progress none -o int_full.h5 2>/dev/null || bad "resume after SIGINT failed"
"$py" - "$t_int" int2.h5 int_full.h5 <<'PY' && ok || bad "frames after the SIGINT resume differ from the uninterrupted run"
import sys, h5py, numpy as np
t_int = float(sys.argv[1])
with h5py.File(sys.argv[2]) as r, h5py.File(sys.argv[3]) as u:
    assert r.attrs["finished"] == 1, "the resumed run did not finish"
    series = []  # every H5MD time series: /particles and /observables
    r.visititems(lambda n, o: series.append(n) if n.endswith("/value") and n[:-5] + "time" in r else None)
    assert "particles/grains/position/value" in series and "observables/kinetic_energy/value" in series, series
    # The scattered grains' records (those before the resume copied, the rest recorded after).
    for name in ("scattered/id", "scattered/time", "scattered/position", "scattered/velocity"):
        assert np.array_equal(r[name][()], u[name][()]), f"{name} differs"
    assert (r["scattered/time"][()] > t_int).sum() > 0, "no grain scattered after the resume"
    for name in series:
        tr = r[name[:-len("value")] + "time"][()]
        tu = u[name[:-len("value")] + "time"][()]
        after = np.flatnonzero(tr > t_int + 1e-9)
        assert after.size >= 4, f"{name}: only {after.size} frames after the resume at t = {t_int}"
        assert np.array_equal(tr, tu), f"{name}: frame times differ"
        a, b = r[name][()], u[name][()]
        assert a.shape == b.shape, f"{name}: {a.shape} != {b.shape}"
        for k in after:
            assert np.array_equal(a[k], b[k]), f"{name}: frame {k} (t = {tr[k]}) differs after the resume"
PY

# --virial-wall 0: the same run, the virial of grain pairs alone; grains touching no wall particle
# keep their virial bitwise, the others lose the grain-wall half (checked against the forces' sign:
# the wall pushes up, so the zz part of a grain resting on it drops); recorded, and kept on resume.
"$D" --jet jet.h5 --wall wall.h5 --t-end 8 --virial --checkpoint vw.ck.h5 --virial-wall 0 --progress none -o vw0.h5 \
  && "$D" --jet jet.h5 --wall wall.h5 --t-end 8 --virial --progress none -o vw1.h5 || bad "--virial-wall runs failed"
"$D" --resume vw.ck.h5 --t-end 9 --progress none -o vw0r.h5 || bad "resume of a --virial-wall 0 run failed"
"$py" - <<'PY' && ok || bad "--virial-wall 0 does not leave out exactly the grain-wall contacts"
import h5py, numpy as np
a, b, r = h5py.File("vw0.h5"), h5py.File("vw1.h5"), h5py.File("vw0r.h5")
assert a["parameters/demrun"].attrs["virial_wall"] == 0 and "virial_wall" not in b["parameters/demrun"].attrs
assert r["parameters/demrun"].attrs["virial_wall"] == 0
assert np.array_equal(a["particles/grains/position/value"][()], b["particles/grains/position/value"][()])
va, vb = a["particles/grains/virial/value"][-1], b["particles/grains/virial/value"][-1]
x, w = a["particles/grains/position/value"][-1], a["particles/wall/position/value"][-1]
d = np.sqrt(((x[:, None, :] - w[None, :, :]) ** 2).sum(-1)).min(1)
far, near = d > 1.0 + 1e-9, d < 1.0 - 1e-6
assert far.any() and near.any(), (far.sum(), near.sum())
assert np.array_equal(va[far], vb[far])
assert (vb[near, 2, 2] - va[near, 2, 2] > 0).all()   # F_z > 0 from the wall, r_z > 0: a positive half
PY
# --progress: log ends with the one-line summary, none prints nothing, and --help says so.
"$D" --jet jet.h5 --wall wall.h5 --t-end 2 --progress log -o plog.h5 2>plog.err \
  && "$D" --jet jet.h5 --wall wall.h5 --t-end 2 --progress none -o pnone.h5 2>pnone.err \
  && tail -1 plog.err | grep -q "^demrun: .*pair-list builds" && [ ! -s pnone.err ] \
  && "$D" --help | tr -s ' \n' ' ' | grep -q "none (nothing but notes, warnings and errors); all but none end with a one-line summary" \
  && ok || { bad "--progress log/none and its --help disagree"; cat plog.err pnone.err; }
# The summary's work per step: with no dormant crystal every grain is awake (none has left by
# t = 2), and the pairs in contact are some of the listed pairs.
"$D" --jet jet.h5 --wall wall.h5 --t-end 2 --wake-tol 0 --progress log -o pwork.h5 2>pwork.err \
  && "$py" - "$(tail -1 pwork.err)" <<'PY' && ok || { bad "the summary's work per step"; tail -1 pwork.err; }
import re, sys, h5py
g, l, c = map(int, re.search(r"work per step: (\d+) awake grains, (\d+) listed pairs, (\d+) pairs in contact",
                             sys.argv[1]).groups())
n = h5py.File("pwork.h5")["particles/grains/position/value"].shape[1]
assert g == n and 0 < c < l, (g, n, l, c)
PY
# ... and where the loop's time went: six shares, none negative, adding up to 100 % (to the
# rounding of each to 0.1 %), the force pass the largest. (A jet of 1,545 grains, whose steps
# take some 40 ms in all: one descheduling of a few ms, as on a loaded machine, then cannot
# make another part the largest, as it could in the 7 ms of the small jet's.)
"$bin/jetgen" --diameter 8 --length 24 --fill 0.9 --seed 4 -o time_jet.h5 || exit 1
"$D" --jet time_jet.h5 --wall wall.h5 --t-end 2 --progress log -o ptime.h5 2>ptime.err || bad "the timed run failed"
"$py" - "$(tail -1 ptime.err)" <<'PY' && ok || { bad "the summary's time per part"; tail -1 ptime.err; }
import re, sys
m = re.search(r"time: forces ([\d.]+) %, integration ([\d.]+) %, pair-list builds ([\d.]+) %, "
              r"scattering and wakes ([\d.]+) %, output ([\d.]+) %, the rest (-?[\d.]+) % \(of ([\d.e+-]+) s of steps\)$",
              sys.argv[1])
assert m, sys.argv[1]
parts = [float(x) for x in m.groups()[:6]]
assert all(p >= 0 for p in parts) and abs(sum(parts) - 100) <= 0.35, parts
assert parts[0] == max(parts) and float(m.group(7)) > 0, parts
PY
summary "demrun cli"
