#!/usr/bin/env bash
# Benchmark: demrun on the standard scene of docs/MODEL.md (D_jet = 10 d, L = 200 d, fill 0.9, about
# 20,500 grains, D_tar = 22 d, mu = 0.2, e = 0.75, dt = 0.02 t_c, to t = 250, jet seed 11),
# on 1 and 2 threads. Prints one table: median wall time over REPEAT runs, grain-steps per second
# (grains in flight summed over steps), the 2-thread speed-up measured in the same run, peak memory.
# Not part of ctest. Environment: BIN (default build/bin), T_END (250), REPEAT (3), THREADS ("1 2"),
# WORK (a scratch folder; jet.h5 and wall.h5 there are reused, the last run stays as traj.h5),
# DT (--dt; default demrun's 0.02 t_c), FRAME_DT (--frame-dt, default 1), DEMRUN_FLAGS (more
# options), TSV (also append one row per thread count, "threads wall_s grain_steps_per_s
# peak_KiB grains", for bench/lammps_vs_demrun.sh), PIN1 (a core for the one-thread runs, taskset -c;
# default none: the scheduler's choice).
set -euo pipefail
BIN=$(cd "${BIN:-build/bin}" && pwd)
T_END=${T_END:-250}; REPEAT=${REPEAT:-3}; THREADS=${THREADS-"1 2"}
WORK=${WORK:-$(mktemp -d)}; FRAME_DT=${FRAME_DT:-1}; TSV=${TSV:-}
extra=(--frame-dt "$FRAME_DT"); [ -n "${DT:-}" ] && extra+=(--dt "$DT")
# shellcheck disable=SC2206
[ -n "${DEMRUN_FLAGS:-}" ] && extra+=($DEMRUN_FLAGS)
command -v /usr/bin/time >/dev/null || { echo "bench: needs /usr/bin/time (apt-get install time)"; exit 1; }
cd "$WORK"
[ -e jet.h5 ] || "$BIN/jetgen" --diameter 10 --length 200 --fill 0.9 --seed 11 -o jet.h5
[ -e wall.h5 ] || "$BIN/wallgen" --diameter 22 -o wall.h5
n=$(/usr/bin/python3 -c "import h5py; print(h5py.File('jet.h5')['parameters/jetgen'].attrs['count'])")
echo "standard scene: $n grains, t_end = $T_END, $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
printf "%-8s %-10s %-14s %-16s %-14s\n" threads wall_s grain_steps/s speedup_vs_1 peak_MiB
declare -A med
for t in $THREADS; do
  walls=(); rates=(); mems=()
  for r in $(seq "$REPEAT"); do
    pin=(); [ "$t" = 1 ] && [ -n "${PIN1:-}" ] && pin=(taskset -c "$PIN1")
    /usr/bin/time -f "%e %M" -o time.txt "${pin[@]}" "$BIN/demrun" --jet jet.h5 --wall wall.h5 --t-end "$T_END" \
      --threads "$t" --progress none "${extra[@]}" -o traj.h5 2>/dev/null
    read -r wall mem < time.txt
    # grain-steps: each grain's steps until it scattered (its /scattered time), or all of them
    steps=$(/usr/bin/python3 -c "
import h5py, numpy as np
f = h5py.File('traj.h5'); p = f['parameters/demrun'].attrs; n = f['particles/grains/position/value'].shape[1]
steps = int(f['particles/grains/position/step'][-1]); t = f['scattered/time'][()]
print(float(np.sum(np.minimum(np.ceil(t / p['dt'] - 1e-9), steps)) + (n - len(t)) * steps))")
    walls+=("$wall"); mems+=("$mem"); rates+=("$(/usr/bin/python3 -c "print($steps / $wall)")")
  done
  m=$(printf "%s\n" "${walls[@]}" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}')
  rate=$(printf "%s\n" "${rates[@]}" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}')
  mem=$(printf "%s\n" "${mems[@]}" | sort -g | tail -1)
  med[$t]=$m
  sp=$(/usr/bin/python3 -c "print(f'{${med[1]:-$m} / $m:.2f}')")
  printf "%-8s %-10s %-14.4g %-16s %-14.1f\n" "$t" "$m" "$rate" "$sp" "$(/usr/bin/python3 -c "print($mem / 1024)")"
  [ -z "$TSV" ] || printf "%s\t%s\t%s\t%s\t%s\n" "$t" "$m" "$rate" "$mem" "$n" >> "$TSV"
done
