#!/usr/bin/env bash
# Benchmark: a jet of a million grains through the whole impact, against the standard scene.
# The jet is the standard scene's scaled up at the same X = D_tar / D_jet = 2.2: D_jet = 50 d,
# L = 400 d, fill 0.9, jet seed 11 (1,002,754 grains), D_tar = 110 d, mu = 0.2, e = 0.75, dt =
# 0.002, run to T_END (500: the jet's tail reaches the target at t = 400, so by 500 the whole jet
# has hit it; what is still in flight then is the slow layer on the target, 8 % of the grains,
# which drains for long after), a frame every FRAME_DT in single precision. The standard scene (D_jet = 10 d,
# L = 200 d, D_tar = 22 d, to t = 250) runs the same way, with the same threads, just before.
# Prints, for both: grains, wall time, grain-steps per second (grains in flight summed over
# steps, from /scattered), peak memory (max RSS) in all and per grain, and the million's cost per
# grain-step against the standard scene's, with the targets (memory at most 1.5 KiB per grain,
# cost within 25 %); then each scene's work per step (demrun's closing line: awake grains,
# listed pairs, pairs in contact) and the wall time per step over each, which tells a scene that
# does more work per grain from one that does the same work more slowly.
# Each run keeps a checkpoint (written on SIGINT or SIGTERM): the script run again with the same
# WORK resumes the interrupted run, adding the wall times of its parts (its peak memory is theirs;
# its work per step, the last part's).
# Not part of ctest (the million takes about 1.5 h on two cores of a 2-core EPYC). Environment: BIN (build/bin), THREADS (1),
# T_END (500), FRAME_DT (50), WORK (scratch folder: jet and wall files there are reused; each
# run's log stays there), STANDARD (1: also run the standard scene; 0 skips it), D_JET, LENGTH,
# D_TAR (50, 400, 110: a smaller jet for a trial of the script).
set -euo pipefail
die() { echo "million: $*" >&2; exit 1; }
BIN=$(cd "${BIN:-build/bin}" 2>/dev/null && pwd) || die "no ${BIN:-build/bin} (build the tools, or set BIN)"
THREADS=${THREADS:-1}; T_END=${T_END:-500}; FRAME_DT=${FRAME_DT:-50}; STANDARD=${STANDARD:-1}
D_JET=${D_JET:-50}; LENGTH=${LENGTH:-400}; D_TAR=${D_TAR:-110}
WORK=${WORK:-$(mktemp -d)}; WORK=$(mkdir -p "$WORK" && cd "$WORK" && pwd)
PY=/usr/bin/python3
command -v /usr/bin/time >/dev/null || die "needs /usr/bin/time (apt-get install time)"
cd "$WORK"
scene() {  # NAME D_JET LENGTH D_TAR
  [ -e "$1-jet.h5" ] || "$BIN/jetgen" --diameter "$2" --length "$3" --fill 0.9 --seed 11 -o "$1-jet.h5" >/dev/null
  [ -e "$1-wall.h5" ] || "$BIN/wallgen" --diameter "$4" -o "$1-wall.h5" >/dev/null
}
declare -A rate
run() {  # NAME T_END: one row of the table
  local name=$1 ck="$1-traj.ckpt.h5" status=0 start
  if [ -f "$ck" ]; then  # an interrupted run: its parts' wall times add up, its peak is theirs
    echo "million: resuming $name from $ck" >&2
    start=(--resume "$ck")
  else
    rm -f "$name-time.txt" "$name-log.txt"
    start=(--jet "$name-jet.h5" --wall "$name-wall.h5" --dt 0.002 --t-end "$2" --frame-dt "$FRAME_DT" --float32)
  fi
  /usr/bin/time -a -f "%e %M" -o "$name-time.txt" "$BIN/demrun" "${start[@]}" --checkpoint "$ck" \
    --threads "$THREADS" --progress log -o "$name-traj.h5" 2>> "$name-log.txt" || status=$?
  if [ "$status" != 0 ]; then
    [ -f "$ck" ] && die "the $name run stopped, checkpoint in $WORK/$ck: WORK=$WORK bash $0 resumes it"
    die "demrun ($name) failed: $(tail -1 "$name-log.txt")"
  fi
  rm -f "$ck"
  local wall mem
  read -r wall mem < <(awk '/^[0-9.]+ [0-9]+$/ { w += $1; if ($2 > m) m = $2 } END { print w, m }' "$name-time.txt")
  $PY - "$name" "$wall" "$mem" <<'PY'
import sys, h5py, numpy as np
name, wall, mem = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])  # s, KiB
f = h5py.File(f"{name}-traj.h5")
p = f["parameters/demrun"].attrs
n = f["particles/grains/position/value"].shape[1]
steps = int(f["particles/grains/position/step"][-1])
t = f["scattered/time"][()]
gs = float(np.sum(np.minimum(np.ceil(t / p["dt"] - 1e-9), steps)) + (n - len(t)) * steps)
print(f"{name:<10} {n:>10,d} {steps:>8d} {wall:>9.1f} {gs / wall:>13.4g} {mem / 1024:>10.1f} {mem / n:>10.3f}"
      f"  {len(t) / n:>8.4f}")
with open(f"{name}-rate.txt", "w") as out:
    out.write(f"{gs / wall} {mem / n} {wall / steps}\n")
PY
}
echo "million: $THREADS thread(s), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(date -u +%F)"
printf "%-10s %10s %8s %9s %13s %10s %10s  %8s\n" scene grains steps wall_s grain-steps/s peak_MiB KiB/grain scattered
if [ "$STANDARD" = 1 ]; then
  scene standard 10 200 22
  run standard 250
fi
scene million "$D_JET" "$LENGTH" "$D_TAR"
run million "$T_END"
# What a step computed (demrun's "work per step" line) and the wall time per unit of that work.
echo "work per step, and the wall time per step over it:"
for name in standard million; do
  [ -e "$name-rate.txt" ] || continue
  $PY - "$name" "$(cut -d' ' -f3 "$name-rate.txt")" "$(grep -o "work per step: .*" "$name-log.txt" | tail -1)" \
    "$(grep -c "work per step: " "$name-log.txt")" <<'PY'
import re, sys
name, per_step, line, parts = sys.argv[1], float(sys.argv[2]), sys.argv[3], int(sys.argv[4])
g, l, c = map(float, re.search(r"(\d+) awake grains, (\d+) listed pairs, (\d+) pairs in contact", line).groups())
print(f"{name:<10} {g:>9.0f} awake grains {l:>10.0f} listed pairs {c:>9.0f} in contact ({c / g:.2f} per grain);"
      f" ns per awake grain {1e9 * per_step / g:.1f}, per listed pair {1e9 * per_step / l:.1f}, per contact {1e9 * per_step / c:.1f}"
      + (f" (resumed: the work of the last of its {parts} parts, the time of all)" if parts > 1 else ""))
PY
done
read -r r_m kib_m _ < million-rate.txt
$PY - "$r_m" "$kib_m" "$([ -e standard-rate.txt ] && cut -d' ' -f1 standard-rate.txt || echo 0)" <<'PY'
import sys
r_m, kib, r_s = map(float, sys.argv[1:])
print(f"target: peak memory at most 1.5 KiB per grain: {kib:.3f} KiB, {'met' if kib <= 1.5 else 'NOT met'}")
if r_s > 0:
    c = r_s / r_m
    print(f"target: cost per grain-step within 25 % of the standard scene's: {c:.3f}x, {'met' if abs(c - 1) <= 0.25 else 'NOT met'}")
PY
