#!/usr/bin/env bash
# Benchmark: what demrun's one-thread steps would gain from its awake grains lying together in
# memory. In a run the grains keep the jetgen order, so the awake ones lie among the scattered
# ones (at t = 100 in the standard scene, 6,539 awake grains in 511 runs of consecutive
# indices): each run costs the integration a loop's set-up, and each step reads the awake
# grains' data from many short stretches of memory. This measures the gain before demrun is
# built to keep them together: bench/awake_together.py renumbers the grains of the window's
# checkpoint (awake, dormant, inactive, each in its old order), then
#   - both checkpoints run the window on one thread, and the two runs must agree bit for bit
#     once the grains are numbered back (they add every force in the same order);
#   - valgrind's callgrind counts both windows' instructions (when it is installed);
#   - both windows and their start-ups (one step) run REPEAT times in turn, pinned to core 0:
#     the median time per step of each, and the median of the ratios within each turn.
# demrun renumbers its grains at builds itself (docs/PERFORMANCE.md, "The awake grains
# together"), so both windows soon run renumbered and their times differ only over the first
# builds; the figures in PERFORMANCE.md come from a build of demrun that did not (BIN). With
# any build the script checks that a checkpoint renumbered from outside resumes bit for bit.
# Not part of ctest; about a minute.
#
#   bash bench/awake_together.sh
#
# Environment: BIN (build/bin), WORK (scratch folder: jet.h5, wall.h5 and the checkpoint are
# made there once and reused), T_FROM (100), WINDOW (5, in d/u0), REPEAT (7). Needs python3-h5py
# and python3-numpy (pipelines/install-deps.sh) and taskset.
set -euo pipefail
die() { echo "awake_together: $*" >&2; exit 1; }
HERE=$(cd "$(dirname "$0")" && pwd)
BIN=${BIN:-build/bin}; BIN=$(realpath "$BIN")
T_FROM=${T_FROM:-100}; WINDOW=${WINDOW:-5}; REPEAT=${REPEAT:-7}
PYTHON=${PYTHON:-/usr/bin/python3}
for t in demrun jetgen wallgen; do [ -x "$BIN/$t" ] || die "no $BIN/$t (build first, or set BIN)"; done
"$PYTHON" -c "import h5py, numpy" 2>/dev/null || die "needs python3-h5py and python3-numpy (bash pipelines/install-deps.sh)"
command -v taskset >/dev/null || die "needs taskset (apt-get install util-linux)"
WORK=${WORK:-$(mktemp -d)}; mkdir -p "$WORK"; cd "$WORK"
# shellcheck source=bench/standard_window.sh
. "$HERE/standard_window.sh"
standard_window "$BIN" "$T_FROM"
"$PYTHON" "$HERE/awake_together.py" write "$ck" together.h5 order.npy
t_end=$("$PYTHON" -c "print($T_FROM + $WINDOW)")
t_one=$("$PYTHON" -c "print($T_FROM + $DT)")
steps=$("$PYTHON" -c "print(round($WINDOW / $DT) - 1)")  # (the start-up run takes one step)
run() { taskset -c 0 "$BIN/demrun" --resume "$1" --t-end "$2" --threads 1 --progress none -o "$3" >/dev/null; }

echo "the window t = $T_FROM to $t_end from both checkpoints, the grains then numbered back:"
run "$ck" "$t_end" as-is.h5
run together.h5 "$t_end" together-out.h5
"$PYTHON" "$HERE/awake_together.py" compare as-is.h5 together-out.h5 order.npy || die "the runs differ"

if command -v valgrind >/dev/null; then
  for c in "$ck" together.h5; do
    valgrind --tool=callgrind --callgrind-out-file="cg-$c.out" -- "$BIN/demrun" --resume "$c" --t-end "$t_end" \
      --threads 1 --progress none -o cg.h5 2>"cg-$c.log" || die "callgrind failed: $(tail -1 "cg-$c.log")"
  done
  ia=$(grep -m1 '^summary:' "cg-$ck.out" | cut -d' ' -f2); ib=$(grep -m1 '^summary:' cg-together.h5.out | cut -d' ' -f2)
  "$PYTHON" -c "print(f'instructions of the window (start-up included): {$ia:,} as it is, {$ib:,} with the awake grains together ({$ib / $ia:.4f}x)')"
fi

rm -f times.txt
for r in $(seq "$REPEAT"); do
  for c in "$ck" together.h5; do
    for end in "window $t_end" "start $t_one"; do
      t0=$(date +%s%N)
      run "$c" "${end#* }" t.h5
      echo "$c ${end% *} $(( $(date +%s%N) - t0 ))" >>times.txt
    done
  done
done
"$PYTHON" - "$ck" "$steps" "$REPEAT" <<'EOF'
import statistics, sys
ck, steps, repeat = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
t = {}
for line in open("times.txt"):
    c, kind, ns = line.split()
    t.setdefault((c, kind), []).append(1e-9 * int(ns))
per = {c: [(w - s) / steps for w, s in zip(t[(c, "window")], t[(c, "start")])] for c in (ck, "together.h5")}
ratios = [b / a for a, b in zip(per[ck], per["together.h5"])]
print(f"time per step (window less start-up, one thread on core 0, medians of {repeat} turns): "
      f"{1e6 * statistics.median(per[ck]):.1f} us as it is, {1e6 * statistics.median(per['together.h5']):.1f} us "
      f"with the awake grains together")
print("ratio per turn: " + " ".join(f"{r:.3f}" for r in ratios) + f"; median {statistics.median(ratios):.3f}x")
EOF
