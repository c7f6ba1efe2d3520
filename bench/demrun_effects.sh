#!/usr/bin/env bash
# Benchmark: what each effect costs in demrun, and how the cost scales with N
# (docs/PERFORMANCE.md has the latest figures).
#   1. "only the effects a scene calls for": the standard scene (D_jet = 10 d, L = 200 d, fill 0.9,
#      D_tar = 22 d) to T_EFFECTS (default 60), frictional (mu = 0.2) against frictionless (mu = 0),
#      with and without --virial (frames every 1), and with the dormant crystal off (--wake-tol 0);
#   2. scaling: jets of 2,000 to 200,000 grains (longer and wider: D_jet x L = 10 x 20, 10 x 200,
#      20 x 200, 32 x 200) on a 22 d target to T_SCALE (default 4: the impact and the crystal),
#      every grain computed (--wake-tol 0) so that the cost per grain-step is the engine's own,
#      and with the defaults;
#   3. the same jets in free flight (--gap 50: no grain reaches the target), every grain
#      computed: the same work per grain whatever N (the crystal's pairs, the integration, the
#      list builds), so any change of the cost per grain-step is the implementation's.
# Prints medians of REPEAT (default 3) runs, one thread (THREADS), and the peak memory per grain.
# Not part of ctest. Environment: BIN (build/bin), REPEAT, THREADS, T_EFFECTS, T_SCALE, WORK,
# SIZES (e.g. "10x20 10x200" for a short version).
set -euo pipefail
BIN=$(cd "${BIN:-build/bin}" && pwd)
REPEAT=${REPEAT:-3}; THREADS=${THREADS:-1}; T_EFFECTS=${T_EFFECTS:-60}; T_SCALE=${T_SCALE:-4}
SIZES=${SIZES:-"10x20 10x200 20x200 32x200"}
WORK=${WORK:-$(mktemp -d)}; mkdir -p "$WORK"
PY=/usr/bin/python3
command -v /usr/bin/time >/dev/null || { echo "bench: needs /usr/bin/time (apt-get install time)"; exit 1; }
cd "$WORK"
echo "demrun effects and scaling: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $THREADS thread(s), medians of $REPEAT"
"$BIN/wallgen" --diameter 22 -o wall.h5

median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }

# run LABEL JET ARGS...: prints LABEL, median wall time, grain-steps/s (grains in flight), peak MiB, bytes/grain
run() {
  local label=$1 jet=$2; shift 2
  local walls=() mems=() steps n
  for _ in $(seq "$REPEAT"); do
    /usr/bin/time -f "%e %M" -o time.txt "$BIN/demrun" --jet "$jet" --wall wall.h5 --threads "$THREADS" \
      --progress none -o traj.h5 "$@" 2>/dev/null
    read -r wall mem < time.txt
    walls+=("$wall"); mems+=("$mem")
  done
  steps=$($PY -c "
import h5py, numpy as np
f = h5py.File('traj.h5'); s = f['observables/in_flight/step'][()]; v = f['observables/in_flight/value'][()]
print(float(np.sum(np.diff(s) * v[1:])))")
  n=$($PY -c "import h5py; print(h5py.File('$jet')['parameters/jetgen'].attrs['count'])")
  local m mem
  m=$(printf "%s\n" "${walls[@]}" | median)
  mem=$(printf "%s\n" "${mems[@]}" | sort -g | tail -1)
  printf "%-34s %8s %9.3g %12.4g %9.1f %9.0f\n" "$label" "$n" "$m" "$($PY -c "print($steps / $m)")" \
    "$($PY -c "print($mem / 1024)")" "$($PY -c "print($mem * 1024 / $n)")"
}

header() { printf "%-34s %8s %9s %12s %9s %9s\n" case grains wall_s grain-steps/s peak_MiB B/grain; }

"$BIN/jetgen" --diameter 10 --length 200 --fill 0.9 --seed 11 -o std.h5
echo
echo "1. effects, standard scene to t = $T_EFFECTS"
header
run "mu 0.2 (frictional)" std.h5 --mu 0.2 --t-end "$T_EFFECTS"
run "mu 0 (frictionless)" std.h5 --mu 0 --t-end "$T_EFFECTS"
run "mu 0.2 --virial" std.h5 --mu 0.2 --virial --t-end "$T_EFFECTS"
run "mu 0.2 --wake-tol 0 (all computed)" std.h5 --mu 0.2 --wake-tol 0 --t-end "$T_EFFECTS"

echo
echo "2. scaling, jets on a 22 d target to t = $T_SCALE (mu 0.2)"
header
for s in $SIZES; do
  d=${s%x*}; l=${s#*x}
  "$BIN/jetgen" --diameter "$d" --length "$l" --fill 0.9 --seed 11 -o "jet_$s.h5"
  run "D $d x L $l, all computed" "jet_$s.h5" --mu 0.2 --wake-tol 0 --t-end "$T_SCALE"
  run "D $d x L $l, defaults" "jet_$s.h5" --mu 0.2 --t-end "$T_SCALE"
done

echo
echo "3. scaling in free flight (--gap 50, nothing touches), every grain computed, to t = $T_SCALE"
header
for s in $SIZES; do
  d=${s%x*}; l=${s#*x}
  "$BIN/jetgen" --diameter "$d" --length "$l" --fill 0.9 --seed 11 --gap 50 -o "free_$s.h5"
  run "D $d x L $l, free flight" "free_$s.h5" --mu 0.2 --wake-tol 0 --t-end "$T_SCALE"
done
