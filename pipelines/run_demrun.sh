#!/bin/sh
# run_demrun.sh OUT.h5 JET.h5 WALL.h5 [DEMRUN OPTIONS...]: one demrun run of a study (studies.mk).
# - if OUT's checkpoint (OUT.ckpt.h5) is there, an earlier run was interrupted: continue it with
#   demrun --resume (the trajectory is bitwise the one of an uninterrupted run), else start afresh
#   with --checkpoint OUT.ckpt.h5 (written on SIGINT/SIGTERM and every --checkpoint-dt);
# - time it: OUT.time holds "wall_s peak_KiB user_s system_s" (/usr/bin/time), one line per attempt
#   (a resumed run adds its line), read by the report;
# - remove the checkpoint once OUT is complete, and write the XDMF sidecar OUT.xmf (a failed
#   sidecar is a warning: the trajectory stands);
# - a run that fails or is stopped (SIGINT, SIGTERM: Ctrl-C, scancel, a Slurm time limit) leaves no
#   OUT: demrun keeps the frames so far under OUT (finished = 0), which make would then take for a
#   finished run; the checkpoint stays, and the next make resumes from it. The signals are caught
#   here, and ignored by /usr/bin/time (demrun sets its own handlers), so that this script outlives
#   demrun's checkpoint and removes that OUT (Slurm signals every process of a job step at once).
# Environment: BIN (default build/bin), PYTHON (default /usr/bin/python3), RUN_FLAGS (options for
# both a fresh and a resumed run: --progress, --threads, --checkpoint-dt).
set -eu
if [ "$#" -lt 3 ]; then
  echo "run_demrun.sh: usage: run_demrun.sh OUT.h5 JET.h5 WALL.h5 [DEMRUN OPTIONS...]" >&2
  exit 2
fi
out=$1 jet=$2 wall=$3
shift 3
BIN=${BIN:-build/bin}
PYTHON=${PYTHON:-/usr/bin/python3}
RUN_FLAGS=${RUN_FLAGS:-}
ck=${out%.h5}.ckpt.h5
timing=${out%.h5}.time
signal=
trap 'signal=INT' INT
trap 'signal=TERM' TERM
trap 'signal=HUP' HUP
status=0
if [ -f "$ck" ]; then
  echo "run_demrun.sh: resuming $out from $ck" >&2
  # shellcheck disable=SC2086
  (trap '' INT TERM; exec /usr/bin/time -a -o "$timing" -f '%e %M %U %S' "$BIN/demrun" --resume "$ck" --checkpoint "$ck" \
    $RUN_FLAGS -o "$out") || status=$?
else
  rm -f "$timing"
  # shellcheck disable=SC2086
  (trap '' INT TERM; exec /usr/bin/time -a -o "$timing" -f '%e %M %U %S' "$BIN/demrun" --jet "$jet" --wall "$wall" "$@" \
    $RUN_FLAGS --checkpoint "$ck" -o "$out") || status=$?
fi
if [ "$status" != 0 ]; then
  rm -f "$out"
  if [ -n "$signal" ]; then
    [ -f "$ck" ] && echo "run_demrun.sh: $out stopped by SIG$signal; make again resumes it from $ck" >&2
    trap - "$signal"
    kill -s "$signal" $$
  fi
  exit "$status"
fi
rm -f "$ck"
"$PYTHON" pipelines/xdmf.py "$out" || echo "run_demrun.sh: warning: no XDMF sidecar beside $out" >&2
