#!/usr/bin/env bash
# A real full disk under the checkpoint alone (a 2 MiB tmpfs), and a read-only checkpoint
# folder. A checkpoint that does not fit must not cost the run: demrun goes on, keeps a
# complete trajectory, says so in one warning line when it happens, and fails at the end with
# one line naming the checkpoint; nothing is left in either folder but the trajectory, however
# often it is tried. A read-only folder is refused before the first step.
# Needs root (mount); elsewhere it exits 77, which ctest counts as skipped.
# usage: fulldisk.sh BIN_DIR WORK_DIR PYTHON
source "$(dirname "$0")/common.sh"
D="$bin/demrun"
mkdir -p full ro
if ! mount -t tmpfs -o size=2m tmpfs full 2>/dev/null; then
  echo "fulldisk cli: skipped (mounting a tmpfs needs root)"
  exit 77
fi
cleanup() { umount "$work/full" 2>/dev/null; umount "$work/ro" 2>/dev/null; }
trap cleanup EXIT
mount -t tmpfs -o size=1m,ro tmpfs ro || { bad "could not mount a read-only tmpfs"; }
"$bin/jetgen" --diameter 6 --length 60 --fill 0.9 --seed 1 -o jet.h5 || exit 1
"$bin/wallgen" --diameter 9 -o wall.h5 || exit 1

for try in 1 2 3; do
  rm -f out.h5 full/c.h5
  "$D" --jet jet.h5 --wall wall.h5 --t-end 40 --frame-dt 0.5 --checkpoint-dt 2 --checkpoint full/c.h5 \
    --progress none -o out.h5 2>full.err; st=$?
  [ "$st" = 1 ] && ok || { bad "try $try: exit $st (wanted 1)"; cat full.err; }
  grep -q "^demrun: warning: full/c.h5: No space left on device.*; the run goes on" full.err && ok \
    || { bad "try $try: no warning when the checkpoint failed"; cat full.err; }
  [ "$(wc -l <full.err)" = 2 ] && tail -1 full.err | grep -q "^demrun: the run finished and out.h5 is complete, but the checkpoint failed" \
    && ok || { bad "try $try: not a warning and one closing error line"; cat full.err; }
  "$py" - <<'PY' && ok || bad "try $try: the trajectory is not complete"
import h5py
with h5py.File("out.h5") as f:
    assert f.attrs["complete"] == 1 and f.attrs["finished"] == 1, dict(f.attrs)
    assert "No space left" in f.attrs["checkpoint_error"]
    t = f["particles/grains/position/time"][()]
    assert abs(t[-1] - 40) < 0.01 or f.attrs["stop_reason"] == "no grain in flight", t[-1]
PY
  # the folder holds at most the last checkpoint that fitted, complete, and no temporary
  [ -z "$(ls -A full | grep -v '^c\.h5$')" ] && ok || bad "try $try: the full folder holds $(ls -A full)"
  [ ! -e full/c.h5 ] || "$py" -c "
import h5py
with h5py.File('full/c.h5') as c: assert c.attrs['complete'] == 1 and 'checkpoint' in c" && ok \
    || bad "try $try: full/c.h5 is not a complete checkpoint"
  [ -z "$(ls -A | grep '\.tmp\.')" ] && ok || bad "try $try: temporaries left: $(ls -A | grep '\.tmp\.')"
done

# A read-only folder: refused at once, before any step.
rm -f out.h5
timeout 20 "$D" --jet jet.h5 --wall wall.h5 --t-end 400 --checkpoint ro/c.h5 --progress none -o out.h5 2>ro.err; st=$?
[ "$st" = 1 ] && [ "$(wc -l <ro.err)" = 1 ] && grep -q "cannot write in the folder 'ro': Read-only file system" ro.err \
  && [ ! -e out.h5 ] && ok || { bad "read-only checkpoint folder: exit $st"; cat ro.err; }

summary "fulldisk cli"
