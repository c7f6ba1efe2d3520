#!/usr/bin/env bash
# Faults from outside: SIGTERM and SIGINT during demrun leave a complete trajectory of the frames
# so far (finished = 0) and a checkpoint that --resume continues, bitwise on the frame grid;
# kill -9 leaves no file under the output's name (only a temporary, which the next writer of that
# name removes) so Make reruns the step; a full disk (RLIMIT_FSIZE, SIGXFSZ ignored so writes fail
# with EFBIG) gives one line, exit 1 and no output, for demrun and the analysis tools, except a
# checkpoint that does not fit: the run goes on and keeps its trajectory (tests/cli/fulldisk.sh
# does the same on a real full file system).
# usage: faults.sh BIN_DIR WORK_DIR PYTHON
source "$(dirname "$0")/common.sh"
D="$bin/demrun"
"$bin/jetgen" --diameter 4 --length 12 --fill 0.9 --seed 4 -o jet.h5 || exit 1
"$bin/jetgen" --diameter 6 --length 200 --fill 0.9 --seed 1 -o long.h5 || exit 1
"$bin/wallgen" --diameter 9 -o wall.h5 || exit 1

# Starts a long demrun in the background (pid in $run_pid) and waits until it is stepping: its
# temporary output exists and frame 0 is behind it.
start_long() {  # OUTPUT [more options]
  local out=$1; shift
  "$D" --jet long.h5 --wall wall.h5 --t-end 400 --frame-dt 0.5 --progress none -o "$out" "$@" 2>"$out.err" &
  run_pid=$!
  for _ in $(seq 100); do
    [ -e ".$out.tmp.$run_pid" ] && break
    sleep 0.1
  done
  sleep 2.5
}

# --- SIGTERM and SIGINT ------------------------------------------------------------------------
t_ends=""
for sig in TERM INT; do
  start_long "$sig.h5" --checkpoint "$sig.ck.h5"
  kill -"$sig" "$run_pid"; wait "$run_pid"; st=$?
  [ "$st" = 1 ] && [ "$(wc -l <"$sig.h5.err")" = 1 ] && grep -q "^demrun: interrupted by SIG$sig at step" "$sig.h5.err" \
    && grep -q -- "--resume $sig.ck.h5" "$sig.h5.err" && ok || { bad "SIG$sig: exit $st"; cat "$sig.h5.err"; }
  [ -z "$(ls -A | grep "^\.$sig\.")" ] && ok || bad "SIG$sig left a temporary: $(ls -A | grep '\.tmp\.')"
  # A complete trajectory: every element readable, frames consistent, finished = 0.
  "$py" - "$sig" <<'PY' && ok || bad "SIG$sig: the trajectory of the frames so far is not valid"
import sys, h5py, numpy as np
sig = sys.argv[1]
with h5py.File(f"{sig}.h5") as f, h5py.File(f"{sig}.ck.h5") as c:
    assert f.attrs["complete"] == 1 and f.attrs["finished"] == 0, dict(f.attrs)
    assert f"SIG{sig}" in f.attrs["stop_reason"], f.attrs["stop_reason"]
    frames = f["particles/grains/position/time"].shape[0]
    assert frames >= 2, frames  # frame 0 and the stopping state at least
    for g in ("particles/grains", "particles/wall", "observables"):
        for name, el in f[g].items():
            if not isinstance(el, h5py.Group) or "value" not in el:
                continue
            v = el["value"][()]
            assert v.shape[0] == el["time"].shape[0] == el["step"].shape[0] == frames, (g, name)
            assert np.isfinite(v).all(), (g, name)
    t = f["particles/grains/position/time"][()]
    assert (np.diff(t) > 0).all()
    # The checkpoint: complete, its state at the stopping step, its frames a prefix of the output's.
    assert c.attrs["complete"] == 1 and "checkpoint" in c
    ck_time = c["checkpoint"].attrs["time"]
    assert abs(ck_time - t[-1]) < 1e-9, (ck_time, t[-1])
    ct = c["particles/grains/position/time"][()]
    n = len(ct)
    assert n in (frames, frames - 1)  # the output adds the stopping state when it is off the grid
    assert np.array_equal(c["particles/grains/position/value"][()], f["particles/grains/position/value"][:n])
PY
  # Resuming continues the run: the frames so far are kept, bitwise, and new ones follow
  # (to the fourth frame of the grid after the stop: four more frames), each bitwise the frame of
  # a run never interrupted, in every time series (so a resume that lost part of its state fails).
  t_end=$("$py" -c "
import h5py
c = h5py.File('$sig.ck.h5'); p = c['parameters/demrun'].attrs; k = int(p['frame_every'])
print(repr((int(c['checkpoint'].attrs['step']) // k + 4) * k * float(p['dt'])))")
  "$D" --resume "$sig.ck.h5" --t-end "$t_end" --progress none -o "$sig.resumed.h5" 2>"$sig.resume.err" && ok \
    || { bad "SIG$sig: resume failed"; cat "$sig.resume.err"; }
  t_ends="$t_ends $t_end"
done

# One uninterrupted run, to the later of the two ends, for both resumed runs to match.
t_last=$("$py" -c "print(repr(max(float(t) for t in '$t_ends'.split())))")
"$D" --jet long.h5 --wall wall.h5 --t-end "$t_last" --frame-dt 0.5 --progress none -o whole.h5 2>whole.err \
  || { bad "the uninterrupted run failed"; cat whole.err; }
for sig in TERM INT; do
  "$py" - "$sig" <<'PY' && ok || bad "SIG$sig: the resumed run does not continue the interrupted one"
import sys, h5py, numpy as np
sig = sys.argv[1]
with h5py.File(f"{sig}.ck.h5") as c, h5py.File(f"{sig}.resumed.h5") as r, h5py.File("whole.h5") as u:
    assert r.attrs["complete"] == 1 and r.attrs["finished"] == 1
    n = c["particles/grains/position/time"].shape[0]
    rt = r["particles/grains/position/time"][()]
    assert len(rt) == n + 4, (len(rt), n)
    for el in ("position", "velocity", "angular_velocity"):
        assert np.array_equal(r[f"particles/grains/{el}/value"][:n], c[f"particles/grains/{el}/value"][()]), el
    ck_step = int(c["checkpoint"].attrs["step"])
    series = []  # every H5MD time series: /particles and /observables
    r.visititems(lambda n_, o: series.append(n_) if n_.endswith("/value") and n_[:-5] + "step" in r else None)
    assert "particles/grains/position/value" in series and "observables/kinetic_energy/value" in series, series
    for name in series:
        base = name[:-len("value")]
        rs, us = r[base + "step"][()], u[base + "step"][()]
        after = np.flatnonzero(rs > ck_step)
        assert after.size == 4, f"{name}: {after.size} frames after the resume at step {ck_step}"
        for k in after:
            (j,) = np.flatnonzero(us == rs[k])  # the uninterrupted run's frame of that step
            assert r[base + "time"][k] == u[base + "time"][j], f"{name}: time of step {rs[k]}"
            assert np.array_equal(r[name][k], u[name][j]), f"{name}: step {rs[k]} differs after the resume"
    # The earlier frames on the grid are the uninterrupted run's too.
    for k in np.flatnonzero(rs <= ck_step):
        (j,) = np.flatnonzero(us == rs[k])
        assert np.array_equal(r["particles/grains/position/value"][k], u["particles/grains/position/value"][j])
PY
done

# --- kill -9 -----------------------------------------------------------------------------------
start_long kill.h5
kill -KILL "$run_pid"; wait "$run_pid" 2>/dev/null
stale=".kill.h5.tmp.$run_pid"
[ ! -e kill.h5 ] && ok || bad "kill -9 left a file under the output's name"
[ -e "$stale" ] && ok || bad "kill -9: expected the temporary $stale to remain (the writer could not clean up)"
# Make sees no target, so it reruns the step.
printf 'kill.h5: jet.h5 wall.h5\n\t"%s" --jet jet.h5 --wall wall.h5 --t-end 1 --progress none -o $@\n' "$D" > faults.mk
make -q -f faults.mk kill.h5; [ $? = 1 ] && ok || bad "make -q does not see kill.h5 as out of date"
make -s -f faults.mk kill.h5 2>make.err && [ -e kill.h5 ] && ok || { bad "make did not rerun the step"; cat make.err; }
make -q -f faults.mk kill.h5 && ok || bad "make still sees kill.h5 as out of date"
# ... and the rerun removed the dead writer's temporary.
[ ! -e "$stale" ] && ok || bad "the next writer of kill.h5 did not remove the stale $stale"
# A temporary of a live writer is left alone.
sleep 30 & live=$!
touch ".kill.h5.tmp.$live"
rm kill.h5; make -s -f faults.mk kill.h5 2>make.err
[ -e ".kill.h5.tmp.$live" ] && ok || bad "a live writer's temporary was removed"
kill "$live"; wait "$live" 2>/dev/null; rm -f ".kill.h5.tmp.$live"

# --- disk full ---------------------------------------------------------------------------------
# RLIMIT_FSIZE in KiB: a write past it fails with EFBIG (SIGXFSZ ignored), as on a full disk.
full() {  # LIMIT_KIB OUTPUT PATTERN CMD...: exit 1, one line matching PATTERN, nothing under OUTPUT*
  local limit=$1 out=$2 pat=$3; shift 3
  rm -f "${out%.h5}"*
  ( trap '' XFSZ; ulimit -f "$limit"; exec "$@" ) >/dev/null 2>full.err; local st=$?
  local base=${out%.h5}
  if [ "$st" != 1 ]; then bad "disk full (${limit} KiB): exit $st: $*"; cat full.err; return; fi
  # one error line, the last (meshstats says which window it used before it writes)
  [ "$(grep -c -- "$pat" full.err)" = 1 ] && tail -1 full.err | grep -q -- "$pat" \
    || { bad "disk full: not one line '$pat': $*"; cat full.err; return; }
  ! grep -q '\.tmp\.' full.err || { bad "disk full: the message names a temporary: $*"; cat full.err; return; }
  [ -z "$(ls -A | grep -F "$base" | grep -v '\.err$')" ] || { bad "disk full left files: $(ls -A | grep -F "$base")"; return; }
  ok
}
# demrun: the first frame does not fit; a later frame does not fit; a checkpoint does not fit.
full 16 dfull.h5 "File too large" "$D" --jet long.h5 --wall wall.h5 --t-end 2 --progress none -o dfull.h5
full 4096 dfull.h5 "File too large" "$D" --jet long.h5 --wall wall.h5 --t-end 40 --frame-dt 0.5 --progress none -o dfull.h5
# (the limit between the sizes of the trajectory and of its larger checkpoint, from a trial run)
ck_run=("$D" --jet long.h5 --wall wall.h5 --t-end 0.5 --frame-dt 0.5 --checkpoint-dt 0.5 --checkpoint dfull.ck.h5 --progress none -o dfull.h5)
"${ck_run[@]}" 2>/dev/null || bad "the trial run for the checkpoint limit failed"
traj_kib=$(( $(stat -c %s dfull.h5) / 1024 )); ck_kib=$(( $(stat -c %s dfull.ck.h5) / 1024 ))
if [ $((ck_kib - traj_kib)) -gt 16 ]; then
  rm -f dfull*
  ( trap '' XFSZ; ulimit -f $(( (traj_kib + ck_kib) / 2 )); exec "${ck_run[@]}" ) >/dev/null 2>full.err; st=$?
  [ "$st" = 1 ] && [ "$(wc -l <full.err)" = 2 ] && head -1 full.err | grep -q "^demrun: warning: dfull.ck.h5: .*File too large; the run goes on" \
    && tail -1 full.err | grep -q "^demrun: the run finished and dfull.h5 is complete, but the checkpoint failed" \
    && "$py" -c "import h5py; f = h5py.File('dfull.h5'); assert f.attrs['complete'] == 1 and f.attrs['finished'] == 1" \
    && [ ! -e dfull.ck.h5 ] && [ -z "$(ls -A | grep '^\.dfull')" ] && ok \
    || { bad "a checkpoint that does not fit: exit $st, or the trajectory lost"; cat full.err; ls -A | grep dfull; }
else
  bad "the checkpoint ($ck_kib KiB) is not larger than the trajectory ($traj_kib KiB): no limit between them"
fi
# the analysis tools, on a trajectory made with room to spare
"$D" --jet jet.h5 --wall wall.h5 --t-end 12 --virial --progress none -o traj.h5 || bad "demrun failed"
full 8 mfull.h5 "File too large" "$bin/meshstats" traj.h5 --tmin 1 --tmax 12 -o mfull.h5
full 8 sfull.h5 "File too large" "$bin/scatter" traj.h5 -o sfull.h5
full 8 jfull.h5 "File too large" "$bin/jetgen" --diameter 4 --length 12 --fill 0.9 -o jfull.h5

summary "faults cli"
