#!/usr/bin/env bash
# Benchmark: what demrun's steps cost in instructions, counted exactly, and how fast the core
# issues them. On a machine whose run times vary by several per cent from minute to minute
# (docs/PERFORMANCE.md, "Why ratios, not times"), a change of a per cent or two is lost in the
# noise of wall times; the instructions a window of the run issues repeat exactly from run to
# run. One thread, a window of the standard scene from its checkpoint at T_FROM:
#   - valgrind's callgrind counts the instructions of the window and of its start-up alone (the
#     same command to one step), so their difference over the window's steps is what a step
#     issues; the same per part of a step (the contacts, the distance tests and closing sums,
#     the integration, the list builds, the wall, the rest), by the functions that issue them;
#   - the window runs REPEAT times pinned to core 0, and so does its start-up: the median time
#     per step, the instructions per nanosecond, and with the core's clock (a loop of dependent
#     additions, one per cycle, timed on the same core) the instructions per cycle.
# Prints one table. Not part of ctest; takes about a minute.
#
#   bash bench/instructions.sh
#   BIN=/tmp/old/bin bash bench/instructions.sh     # another build, to set beside this one
#
# Environment: BIN (build/bin), WORK (scratch folder: jet.h5, wall.h5 and the checkpoint are
# made there once and reused), T_FROM (100), WINDOW (5, in d/u0: 2,500 steps), REPEAT (5),
# CC (cc, for the clock's loop). Needs valgrind and taskset.
set -euo pipefail
die() { echo "instructions: $*" >&2; exit 1; }
HERE=$(cd "$(dirname "$0")" && pwd)
BIN=${BIN:-build/bin}; BIN=$(realpath "$BIN")
T_FROM=${T_FROM:-100}; WINDOW=${WINDOW:-5}; REPEAT=${REPEAT:-5}; CC=${CC:-cc}
PYTHON=${PYTHON:-/usr/bin/python3}
for t in demrun jetgen wallgen; do [ -x "$BIN/$t" ] || die "no $BIN/$t (build first, or set BIN)"; done
command -v valgrind >/dev/null || die "needs valgrind (apt-get install valgrind)"
command -v callgrind_annotate >/dev/null || die "needs callgrind_annotate (apt-get install valgrind)"
command -v taskset >/dev/null || die "needs taskset (apt-get install util-linux)"
command -v "$CC" >/dev/null || die "needs a C compiler for the clock's loop (CC, default cc)"
WORK=${WORK:-$(mktemp -d)}; mkdir -p "$WORK"; cd "$WORK"
# shellcheck source=bench/standard_window.sh
. "$HERE/standard_window.sh"
standard_window "$BIN" "$T_FROM"
t_end=$("$PYTHON" -c "print($T_FROM + $WINDOW)")
t_one=$("$PYTHON" -c "print($T_FROM + $DT)")
steps=$("$PYTHON" -c "print(round($WINDOW / $DT) - 1)")  # (the start-up run takes one step)

# The instructions: callgrind on the window and on its start-up.
valgrind --tool=callgrind --callgrind-out-file=cg-window.out -- \
  "$BIN/demrun" --resume "$ck" --t-end "$t_end" --threads 1 --progress none -o w.h5 2>cg-window.log ||
  die "callgrind failed: $(tail -1 cg-window.log)"
valgrind --tool=callgrind --callgrind-out-file=cg-start.out -- \
  "$BIN/demrun" --resume "$ck" --t-end "$t_one" --threads 1 --progress none -o s.h5 2>cg-start.log ||
  die "callgrind failed: $(tail -1 cg-start.log)"
callgrind_annotate --inclusive=no --threshold=100 cg-window.out >window.txt
callgrind_annotate --inclusive=no --threshold=100 cg-start.out >start.txt

# The times: the window and the start-up in turn, pinned to core 0.
rm -f window.times start.times
for r in $(seq "$REPEAT"); do
  for end in "window $t_end" "start $t_one"; do
    t0=$(date +%s%N)
    taskset -c 0 "$BIN/demrun" --resume "$ck" --t-end "${end#* }" --threads 1 --progress none -o t.h5 >/dev/null
    echo "$(( $(date +%s%N) - t0 ))" >>"${end% *}.times"
  done
done
# The clock: 2e9 dependent additions, one per cycle.
cat >clock.c <<'EOF'
#include <stdio.h>
#include <time.h>
int main(void) {
  struct timespec a, b;
  long n = 2000000000, x = 0;
  clock_gettime(CLOCK_MONOTONIC, &a);
  __asm__ volatile("1: add $1, %0\n dec %1\n jnz 1b" : "+r"(x), "+r"(n));
  clock_gettime(CLOCK_MONOTONIC, &b);
  printf("%.4f\n", 2.0 / ((b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec)));  /* GHz */
  return 0;
}
EOF
"$CC" -O1 clock.c -o clock || die "the clock's loop did not compile"
ghz=$(taskset -c 0 ./clock)

"$PYTHON" - "$steps" "$ghz" "$(basename "$BIN")" <<'EOF'
import re, statistics, sys
steps, ghz = int(sys.argv[1]), float(sys.argv[2])
# the parts of a step, by the functions that issue their instructions (first match wins; libc's
# fills and copies count with the builds, whose arrays are most of them: 0.9 of the window's fills
# by callgrind's callers)
parts = [
    ("contacts (four-contact law, gathers, sums)", r"slot_contacts4|pair_contact|contact4"),
    ("distance tests and closing sums", r"SerialPairs<.*>::run|list_near"),
    ("integration", r"IntegrationWork|Integrate::|verlet"),
    ("list builds", r"build_cell_list|list_of_pairs|fill_reverse|carry_contacts|SlotRows::update|Runs::update|rebuild_list|memset|memmove|memcpy"),
    ("wall", r"WallForces"),
]
def counts(path):
    total, by = 0, {name: 0 for name, _ in parts}
    by["the rest"] = 0
    for line in open(path):
        m = re.match(r"\s*([\d,]+) \([ \d.]+%\)\s+(.*)", line)
        if not m: continue
        n, fn = int(m.group(1).replace(",", "")), m.group(2)
        if "PROGRAM TOTALS" in fn:
            total = n
            continue
        for name, pat in parts:
            if re.search(pat, fn):
                by[name] += n
                break
        else:
            by["the rest"] += n
    return total, by
tw, bw = counts("window.txt")
ts, bs = counts("start.txt")
per_step = (tw - ts) / steps
med = lambda f: statistics.median(1e-9 * int(x) for x in open(f).read().split())
sec = (med("window.times") - med("start.times")) / steps
print(f"instructions: {steps} steps of the standard scene from its checkpoint, one thread ({sys.argv[3]})")
print(f"  {'part':44s} {'instructions per step':>22s} {'share':>7s}")
for name in [p for p, _ in parts] + ["the rest"]:
    n = (bw[name] - bs[name]) / steps
    print(f"  {name:44s} {n:22,.0f} {100 * n / per_step:6.1f}%")
print(f"  {'a step':44s} {per_step:22,.0f}")
print(f"time per step {1e6 * sec:.1f} us (medians of the window and of its start-up); "
      f"{per_step / sec / 1e9:.2f} instructions per ns; core clock {ghz:.2f} GHz: "
      f"{per_step / sec / 1e9 / ghz:.2f} instructions per cycle")
EOF
