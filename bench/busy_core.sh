#!/usr/bin/env bash
# Benchmark: does a second thread ever make demrun slower? The standard scene (bench/
# demrun_standard.sh's, to T_END) on a machine where another program keeps one core busy: a
# spinning loop pinned to core BUSY (taskset) runs throughout. Each round runs, in turn,
# --threads 1, --threads 2 with --thread-policy adaptive (the default) and --threads 2 with
# --thread-policy fixed; then the same three with no loop (a quiet machine, QUIET=1). Prints the
# median wall time of each over REPEAT rounds, and the median over rounds of each speed against
# --threads 1 in the same round, and each round's figures; the target is that two threads
# (adaptive) are at least 0.95x as fast as one on the busy machine, and as fast as before (fixed)
# on the quiet one. Seven rounds by default: on the busy machine single rounds spread over
# 0.83-1.06x (docs/PERFORMANCE.md, "A busy machine"), which the median of three follows too closely.
# The runs write a frame every FRAME_DT (demrun's default, 1), so that the work between steps
# (each frame's copy, the dormant grains brought up to date) is timed as a user's run meets it.
# Not part of ctest. Environment: BIN (build/bin), T_END (100), REPEAT (7), BUSY (1), QUIET (1),
# WORK (scratch folder; jet.h5 and wall.h5 there are reused), DT (--dt, default demrun's),
# FRAME_DT (1).
set -euo pipefail
die() { echo "busy_core: $*" >&2; exit 1; }
BIN=$(cd "${BIN:-build/bin}" 2>/dev/null && pwd) || die "no ${BIN:-build/bin} (build the tools, or set BIN)"
T_END=${T_END:-100}; REPEAT=${REPEAT:-7}; BUSY=${BUSY:-1}; QUIET=${QUIET:-1}; FRAME_DT=${FRAME_DT:-1}
WORK=${WORK:-$(mktemp -d)}; WORK=$(mkdir -p "$WORK" && cd "$WORK" && pwd)
[ "$(nproc)" -ge 2 ] || die "needs two cores (nproc: $(nproc))"
command -v taskset >/dev/null || die "needs taskset (util-linux)"
extra=(); [ -n "${DT:-}" ] && extra+=(--dt "$DT")
cd "$WORK"
[ -e jet.h5 ] || "$BIN/jetgen" --diameter 10 --length 200 --fill 0.9 --seed 11 -o jet.h5 >/dev/null
[ -e wall.h5 ] || "$BIN/wallgen" --diameter 22 -o wall.h5 >/dev/null
spinner=""
stop_spinner() { [ -z "$spinner" ] || { kill "$spinner" 2>/dev/null || true; wait "$spinner" 2>/dev/null || true; spinner=""; }; }
trap stop_spinner EXIT
run() {  # THREADS POLICY: prints the wall time, and demrun's summary line of steps on one thread
  /usr/bin/time -f "%e" -o time.txt "$BIN/demrun" --jet jet.h5 --wall wall.h5 --t-end "$T_END" --threads "$1" \
    --thread-policy "$2" --progress log --frame-dt "$FRAME_DT" "${extra[@]}" -o traj.h5 2> log.txt \
    || die "demrun failed: $(tail -1 log.txt)"
  local alone; alone=$(grep -o '[0-9]* steps on one thread, which' log.txt | cut -d' ' -f1 || true)
  echo "$(cat time.txt) ${alone:-0}"
}
cases=("1 fixed" "2 adaptive" "2 fixed")
median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
echo "busy_core: standard scene to t = $T_END, a frame every $FRAME_DT, $REPEAT rounds, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
for machine in busy quiet; do
  [ "$machine" = quiet ] && [ "$QUIET" != 1 ] && continue
  declare -A times=() ratios=() alone=()
  for r in $(seq "$REPEAT"); do
    if [ "$machine" = busy ]; then taskset -c "$BUSY" sh -c 'while :; do :; done' & spinner=$!; fi
    t1=""
    for c in "${cases[@]}"; do
      read -r t a < <(run $c)
      times[$c]+="$t "; alone[$c]+="$a "
      [ -n "$t1" ] || t1=$t
      ratios[$c]+="$(/usr/bin/python3 -c "print($t1 / $t)") "
    done
    stop_spinner
  done
  echo
  echo "$machine machine$([ "$machine" = busy ] && echo " (a spinning loop on core $BUSY)"):"
  printf "  %-22s %-10s %-22s %s\n" case wall_s "speed vs 1 thread" "steps on one thread (each round)"
  for c in "${cases[@]}"; do
    m=$(tr ' ' '\n' <<< "${times[$c]}" | grep . | median)
    q=$(tr ' ' '\n' <<< "${ratios[$c]}" | grep . | median)
    printf "  %-22s %-10s %-22s %s\n" "--threads ${c% *} ${c#* }" "$m" "$(printf %.2fx "$q")" "${alone[$c]}"
    [ "$c" = "2 adaptive" ] && [ "$machine" = busy ] && target=$q
  done
  # (each round's figures, for the spread behind the medians)
  for c in "${cases[@]}"; do
    printf "  %-22s wall_s: %s; speed: %s\n" "--threads ${c% *} ${c#* }" "${times[$c]% }" \
      "$(for q in ${ratios[$c]}; do printf "%.2fx " "$q"; done | sed 's/ $//')"
  done
done
echo
echo "target: on the busy machine two threads (adaptive) at least 0.95x one thread: $(printf %.2fx "$target")" \
  "$(/usr/bin/python3 -c "print('met' if $target >= 0.95 else 'NOT met')")"
