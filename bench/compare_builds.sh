#!/usr/bin/env bash
# Compare two demrun builds on one thread, on a machine whose cores differ in speed from minute to
# minute (docs/PERFORMANCE.md, "Why ratios, not times"): A and B run at the same time, one per
# core (taskset), then again with the cores swapped; the geometric mean of the two time ratios
# B/A cancels the cores' factors.
# Prints one line per pair of runs and the median over PAIRS pairs. Not part of ctest.
#
#   bench/compare_builds.sh BIN_A BIN_B            # two demrun binaries (copies: the build changes)
#
# Environment: PAIRS (3), T_END (20), DEMRUN_FLAGS (extra demrun options), WORK (scratch folder,
# where the standard scene's jet.h5 and wall.h5 are made if missing), JETGEN, WALLGEN (default:
# build/bin's). Needs two cores, taskset (util-linux) and /usr/bin/time.
set -euo pipefail
die() { echo "compare_builds: $*" >&2; exit 1; }
[ $# -eq 2 ] || die "usage: bench/compare_builds.sh BIN_A BIN_B (two demrun binaries)"
A=$(realpath "$1") B=$(realpath "$2")
for b in "$A" "$B"; do [ -x "$b" ] || die "not an executable: $b"; done
command -v taskset >/dev/null || die "needs taskset (apt-get install util-linux)"
[ -x /usr/bin/time ] || die "needs /usr/bin/time (apt-get install time)"
[ "$(nproc)" -ge 2 ] || die "needs two cores"
PAIRS=${PAIRS:-3}; T_END=${T_END:-20}
JETGEN=${JETGEN:-build/bin/jetgen}; WALLGEN=${WALLGEN:-build/bin/wallgen}
WORK=${WORK:-$(mktemp -d)}; WORK=$(mkdir -p "$WORK" && cd "$WORK" && pwd)
[ -e "$WORK/jet.h5" ] || "$JETGEN" --diameter 10 --length 200 --fill 0.9 --seed 11 -o "$WORK/jet.h5"
[ -e "$WORK/wall.h5" ] || "$WALLGEN" --diameter 22 -o "$WORK/wall.h5"
run() {  # CORE BIN TAG: one run, its wall time in $WORK/TAG.time
  taskset -c "$1" /usr/bin/time -f "%e" -o "$WORK/$3.time" "$2" --jet "$WORK/jet.h5" --wall "$WORK/wall.h5" \
    --t-end "$T_END" --threads 1 --frame-dt 25 --dt 0.002 --progress none ${DEMRUN_FLAGS:-} \
    -o "$WORK/$3.h5" >/dev/null 2>"$WORK/$3.log" || die "$2 failed: $(tail -1 "$WORK/$3.log")"
}
ratios=()
for p in $(seq "$PAIRS"); do
  line="pair $p:"; prod=1
  for ca in 0 1; do
    cb=$((1 - ca))
    run "$ca" "$A" a & pa=$!
    run "$cb" "$B" b & pb=$!
    wait "$pa" && wait "$pb"
    ta=$(tail -1 "$WORK/a.time"); tb=$(tail -1 "$WORK/b.time")
    prod=$(awk -v p="$prod" -v a="$ta" -v b="$tb" 'BEGIN {print p * b / a}')
    line+=" A@$ca $ta s, B@$cb $tb s;"
  done
  r=$(awk -v p="$prod" 'BEGIN {printf "%.4f", sqrt(p)}'); ratios+=("$r")
  echo "$line B/A = $r"
done
echo "B/A over $PAIRS pairs (t_end = $T_END, one thread each): ${ratios[*]}; median $(printf "%s\n" "${ratios[@]}" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}')"
