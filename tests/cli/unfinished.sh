#!/usr/bin/env bash
# Interrupted runs as inputs of the analysis tools: demrun marks a run stopped early (a signal, a
# guard) with finished = 0 and stop_reason. meshstats and scatter still produce their outputs
# (exit 0), print one warning line per such input, "TOOL: warning: TRAJ is an interrupted run
# (finished = 0, stop_reason: ...): ...", and record the count and the paths in
# /parameters/<tool> (inputs_unfinished, unfinished_inputs); alone and pooled with other seeds.
# usage: unfinished.sh BIN_DIR WORK_DIR PYTHON
source "$(dirname "$0")/common.sh"
D="$bin/demrun"; M="$bin/meshstats"; S="$bin/scatter"
"$bin/jetgen" --diameter 4 --length 3 --fill 0.8 --seed 7 -o jet7.h5 || exit 1
"$bin/jetgen" --diameter 4 --length 3 --fill 0.8 --seed 8 -o jet8.h5 || exit 1
"$bin/jetgen" --diameter 4 --length 3 --fill 0.8 --seed 9 -o jet9.h5 || exit 1
"$bin/wallgen" --diameter 5 -o wall.h5 || exit 1
for s in 7 8 9; do
  "$D" --jet "jet$s.h5" --wall wall.h5 --t-end 12 --virial --progress none -o "run$s.h5" || bad "demrun seed $s"
done
# A real interrupted run: the overlap guard stops it at the impact (t ~ 1).
"$D" --jet jet7.h5 --wall wall.h5 --t-end 5 --kn 20 --e 0.9 --overlap-limit 0.05 --virial --progress none \
  -o guard.h5 2>/dev/null
# Seeds 8 and 9 as if stopped by SIGINT (the flags demrun writes then; the frames are the full run's).
"$py" - <<'PY' || bad "could not mark the runs interrupted"
import shutil, h5py
for s in (8, 9):
    shutil.copyfile(f"run{s}.h5", f"int{s}.h5")
    with h5py.File(f"int{s}.h5", "r+") as f:
        f.attrs["finished"] = 0
        f.attrs["stop_reason"] = f"interrupted by SIGINT at step 480 (t = 9.6{s})"
PY

# expect_warnings TOOL N CMD...: exit 0, exactly N lines "TOOL: warning: X is an interrupted run
# (finished = 0, stop_reason: ...): ..." on stderr, and out.h5 written.
expect_warnings() {
  local tool=$1 n=$2; shift 2
  rm -f out.h5 out.tsv
  "$@" >/dev/null 2>stderr.txt; local st=$?
  [ "$st" = 0 ] && [ -e out.h5 ] || { bad "exit $st or no output: $*"; cat stderr.txt; return; }
  local got; got=$(grep -c "^$tool: warning: .* is an interrupted run (finished = 0, stop_reason: .*): ." stderr.txt)
  [ "$got" = "$n" ] && ok || { bad "$got interrupted-run warnings, wanted $n: $*"; cat stderr.txt; }
}
# recorded TOOL COUNT PATHS: /parameters/TOOL of out.h5 holds the count and the paths.
recorded() {
  "$py" - "$@" <<'PY' && ok || bad "out.h5 /parameters/$1 does not record the unfinished inputs $3"
import sys, h5py
tool, count, paths = sys.argv[1], int(sys.argv[2]), sys.argv[3]
p = h5py.File("out.h5")["parameters/" + tool].attrs
assert p["inputs_unfinished"] == count, dict(p)
got = p["unfinished_inputs"]
assert (got.decode() if isinstance(got, bytes) else got) == paths, got
PY
}

# meshstats: the guard's run alone, a finished run alone, seeds pooled with one or two interrupted.
expect_warnings meshstats 1 "$M" guard.h5 --tmin 0 --tmax 2 -o out.h5
grep -q "^meshstats: warning: guard.h5 is an interrupted run (finished = 0, stop_reason: overlap .* above the limit 0.05 d at step [0-9]* (t = 1.0[0-9]*) .*): its frames end at t = 1.0[0-9]*" stderr.txt \
  && ok || { bad "meshstats: the warning does not give the stop reason and the last frame"; cat stderr.txt; }
recorded meshstats 1 guard.h5
expect_warnings meshstats 0 "$M" run7.h5 --tmin 1 --tmax 12 -o out.h5
recorded meshstats 0 ""
expect_warnings meshstats 1 "$M" run7.h5 int8.h5 --tmin 1 --tmax 12 -o out.h5
grep -q "^meshstats: warning: int8.h5 is an interrupted run (finished = 0, stop_reason: interrupted by SIGINT at step 480 (t = 9.68)): .*pooled with the other seeds'" stderr.txt \
  && ok || { bad "meshstats: the warning for a pooled seed"; cat stderr.txt; }
recorded meshstats 1 int8.h5
expect_warnings meshstats 2 "$M" int8.h5 run7.h5 int9.h5 --tmin 1 --tmax 12 -o out.h5
recorded meshstats 2 "int8.h5 int9.h5"

# scatter: the same, on the /scattered records.
expect_warnings scatter 1 "$S" int8.h5 -o out.h5
grep -q "^scatter: warning: int8.h5 is an interrupted run (finished = 0, stop_reason: interrupted by SIGINT at step 480 (t = 9.68)): its /scattered holds only the [0-9]* grains* thrown off before it stopped$" stderr.txt \
  && ok || { bad "scatter: the warning"; cat stderr.txt; }
recorded scatter 1 int8.h5
[ -s out.tsv ] && ok || bad "scatter wrote no TSV for an interrupted run"
expect_warnings scatter 0 "$S" run7.h5 -o out.h5
recorded scatter 0 ""
expect_warnings scatter 1 "$S" run7.h5 int8.h5 -o out.h5
recorded scatter 1 int8.h5
expect_warnings scatter 2 "$S" int9.h5 int8.h5 run7.h5 -o out.h5
recorded scatter 2 "int9.h5 int8.h5"

# meshstats' default window: an interrupted run whose frames end inside it is used as far as it
# goes (a finished run that ends before the window's end is refused, as before).
"$py" - <<'PY' || bad "could not write the synthetic trajectories"
import h5py, numpy as np
rng = np.random.default_rng(1)
for name, finished in (("synth-int.h5", 0), ("synth-short.h5", 1)):
    with h5py.File(name, "w") as f:
        f.create_group("h5md").attrs["version"] = [1, 1]
        for tool, attrs in (("jetgen", dict(diameter=10.0, length=200.0, fill=0.9, seed=3, speed=1.0, gap=1.0)),
                            ("wallgen", dict(diameter=10.0)), ("demrun", dict(mu=0.2, e=0.75))):
            f.create_group(f"parameters/{tool}").attrs.update(attrs)
        n, frames = 200, 101          # t = 0 .. 100: the default window is [51, 171]
        x = np.empty((frames, n, 3)); r = 6 * np.sqrt(rng.random((frames, n))); th = 6.283 * rng.random((frames, n))
        x[..., 0], x[..., 1], x[..., 2] = r * np.cos(th), r * np.sin(th), 5 * rng.random((frames, n))
        values = dict(position=x, velocity=rng.normal(size=(frames, n, 3)),
                      virial=np.broadcast_to(np.eye(3), (frames, n, 3, 3)))
        for key, v in values.items():
            g = f.create_group(f"particles/grains/{key}")
            g["value"] = v; g["step"] = np.arange(frames, dtype=np.int64); g["time"] = np.arange(frames, dtype=float)
        f.attrs["finished"] = np.int64(finished)
        f.attrs["stop_reason"] = "interrupted by SIGTERM at step 5000 (t = 100)" if finished == 0 else "t_end"
        f.attrs["complete"] = np.int64(1)
PY
expect_warnings meshstats 1 "$M" synth-int.h5 -o out.h5
grep -q "its frames end at t = 100; the fields use its 50 frames in the window \[51, 171\]$" stderr.txt \
  && ok || { bad "meshstats: the default window of an interrupted run"; cat stderr.txt; }
rm -f out.h5
"$M" synth-short.h5 -o out.h5 2>stderr.txt
[ $? = 1 ] && grep -q "outside the run's frames" stderr.txt && [ ! -e out.h5 ] && ok \
  || { bad "meshstats: a finished run shorter than the default window is not refused"; cat stderr.txt; }

summary "unfinished inputs"
