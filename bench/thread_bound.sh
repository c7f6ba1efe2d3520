#!/usr/bin/env bash
# Benchmark: what two threads make of both cores, on the standard scene or a bigger jet.
# Each of REPEAT rounds runs the same demrun job three times, one after the other: on one thread
# pinned to core 0 (t0), on one thread pinned to core 1 (t1), and on two threads (t2). Both cores
# together could at best take 1 / (1/t0 + 1/t1) (the work shared in proportion to the cores'
# speeds, nothing lost to sharing it: docs/PERFORMANCE.md, "Why ratios, not times"), so the
# round's efficiency is that bound over t2. Prints each round and the median efficiency.
# The scene: a jet D_JET wide and LENGTH long (fill 0.9, seed 11) on a target D_TAR wide, dt 0.002,
# to T_END, mu 0.2, no frames but the last. The defaults are the standard scene (10, 200, 22, 250);
# D_JET=32 LENGTH=200 D_TAR=70 T_END=60 is a jet of 204,899 grains at the same X = 2.2.
# T_FROM times the window from T_FROM to T_END only: each run resumes a checkpoint at T_FROM (made
# once per window, on two threads, and kept in WORK), so that the share can be read phase by phase:
#   for w in "0 100" "100 150" "150 175" "175 250"; do set -- $w; T_FROM=$1 T_END=$2 bash bench/thread_bound.sh; done
# SIDE=1 also runs, in each round, two one-thread copies of the job at once, one pinned to each
# core (s0, s1): what each core does while the other is busy too (shared caches and memory). Their
# bound 1 / (1/s0 + 1/s1) over t2 is then the share of what both busy cores deliver; where a job
# slows its neighbour (a big jet), it exceeds the share of the bound from lone runs.
# Not part of ctest. Environment: BIN (build/bin), REPEAT (3), WORK (scratch; its jet, wall and
# checkpoint files are reused), DEMRUN_FLAGS (more options for all the runs and the checkpoint's),
# SIDE (0).
set -euo pipefail
die() { echo "thread_bound: $*" >&2; exit 1; }
BIN=$(cd "${BIN:-build/bin}" 2>/dev/null && pwd) || die "no ${BIN:-build/bin} (build the tools, or set BIN)"
REPEAT=${REPEAT:-3}; D_JET=${D_JET:-10}; LENGTH=${LENGTH:-200}; D_TAR=${D_TAR:-22}; T_END=${T_END:-250}; T_FROM=${T_FROM:-0}
SIDE=${SIDE:-0}
awk -v a="$T_FROM" -v b="$T_END" 'BEGIN {exit !(a >= 0 && b > a)}' || die "needs 0 <= T_FROM < T_END (T_FROM $T_FROM, T_END $T_END)"
[ "$(nproc)" -ge 2 ] || die "needs 2 cores (nproc: $(nproc))"
command -v taskset >/dev/null || die "needs taskset (apt-get install util-linux)"
command -v /usr/bin/time >/dev/null || die "needs /usr/bin/time (apt-get install time)"
WORK=${WORK:-$(mktemp -d)}; WORK=$(mkdir -p "$WORK" && cd "$WORK" && pwd)
cd "$WORK"
jet=jet-$D_JET-$LENGTH.h5 wall=wall-$D_TAR.h5
[ -e "$jet" ] || "$BIN/jetgen" --diameter "$D_JET" --length "$LENGTH" --fill 0.9 --seed 11 -o "$jet" >/dev/null
[ -e "$wall" ] || "$BIN/wallgen" --diameter "$D_TAR" -o "$wall" >/dev/null
# shellcheck disable=SC2206
extra=(${DEMRUN_FLAGS:-})
scene=(--jet "$jet" --wall "$wall" --dt 0.002 --frame-dt "$T_END" --float32)
if [ "$T_FROM" != 0 ]; then  # the window's start, once: later runs resume it (as every run then does)
  ck=ck-$D_JET-$LENGTH-$D_TAR-$T_FROM-$T_END.h5  # (its frame grid is the window's: --frame-dt T_END)
  [ -e "$ck" ] || "$BIN/demrun" "${scene[@]}" --t-end "$T_FROM" --threads 2 --progress none "${extra[@]}" \
    --checkpoint "$ck" -o start.h5 2>err.txt || die "demrun failed making the checkpoint at $T_FROM: $(tail -1 err.txt)"
  scene=(--resume "$ck")
fi
job() {  # TAG THREADS [taskset -c CORE]: one run, its wall time in time-TAG.txt, its log in err-TAG.txt
  local tag=$1 threads=$2; shift 2
  /usr/bin/time -f %e -o "time-$tag.txt" "$@" "$BIN/demrun" "${scene[@]}" --t-end "$T_END" \
    --threads "$threads" --progress none "${extra[@]}" -o "traj-$tag.h5" 2>"err-$tag.txt"
}
run() {  # THREADS [taskset -c CORE]: prints the wall time
  job one "$@" || die "demrun failed: $(tail -1 err-one.txt)"
  tail -1 time-one.txt
}
side() {  # two one-thread runs at once, on core 0 and core 1: prints both wall times
  job side0 1 taskset -c 0 & local a=$!
  job side1 1 taskset -c 1 & local b=$!
  wait "$a" && wait "$b" || die "demrun failed side by side: $(tail -qn1 err-side0.txt err-side1.txt)"
  echo "$(tail -1 time-side0.txt) $(tail -1 time-side1.txt)"
}
grains=$(/usr/bin/python3 -c "import h5py; print(h5py.File('$jet')['parameters/jetgen'].attrs['count'])")
echo "thread_bound: $grains grains (D_jet $D_JET, L $LENGTH, D_tar $D_TAR) from t = $T_FROM to $T_END, $(nproc) cores," \
  "$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(date -u +%F)"
printf "%-6s %10s %10s %10s %12s %11s %11s" round core0_s core1_s 2thr_s bound_s speedup efficiency
[ "$SIDE" = 1 ] && printf " %10s %10s %11s" side0_s side1_s side_eff
echo
effs=() sides=()
for r in $(seq "$REPEAT"); do
  t0=$(run 1 taskset -c 0); t1=$(run 1 taskset -c 1); t2=$(run 2)
  s0=0 s1=0
  [ "$SIDE" = 1 ] && read -r s0 s1 < <(side)
  line=$(/usr/bin/python3 -c "
t0, t1, t2, s0, s1 = $t0, $t1, $t2, $s0, $s1
b = 1 / (1 / t0 + 1 / t1)
out = f'{b:12.2f} {min(t0, t1) / t2:10.2f}x {b / t2:11.3f}'
if s0 > 0: out += f' {s0:10.2f} {s1:10.2f} {1 / (1 / s0 + 1 / s1) / t2:11.3f}'
print(out)")
  printf "%-6s %10s %10s %10s %s\n" "$r" "$t0" "$t1" "$t2" "$line"
  effs+=("$(awk '{print $3}' <<<"$line")")
  [ "$SIDE" = 1 ] && sides+=("$(awk '{print $6}' <<<"$line")")
done
median() { printf "%s\n" "$@" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
awk -v m="$(median "${effs[@]}")" -v n="$REPEAT" \
  'BEGIN {printf "two threads ran at %.0f %% of both cores'"'"' capacity (median of %d rounds)\n", 100 * m, n}'
[ "$SIDE" = 1 ] && awk -v m="$(median "${sides[@]}")" -v n="$REPEAT" \
  'BEGIN {printf "and at %.0f %% of what both cores deliver busy side by side (median of %d rounds)\n", 100 * m, n}'
exit 0
