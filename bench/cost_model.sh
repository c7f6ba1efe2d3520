#!/usr/bin/env bash
# Benchmark: what a step of demrun costs per unit of work, fitted over scenes of different mixes,
# and the time per step that the fit predicts for other runs (the million-grain jet's log of
# bench/million.sh, say): whether a big run is slow for its size or does more work per grain.
# A step's wall time is modelled as t = c0 + c_g G + c_l L + c_c C: a fixed cost per step and the
# costs per awake grain (integration, the end-of-step scan), per listed pair (the distance test,
# the list builds) and per pair in contact (the contact law), where G, L and C are the run's work
# per step as demrun's closing summary gives it ("work per step: ...").
# The calibration runs (dt 0.002, mu 0.2, THREADS threads), chosen for their different mixes:
#   standard      the standard scene (D_jet 10 d, L 200 d, D_tar 22 d) to t = 250
#   standard-20   the same to t = 20 (the impact's start)
#   awake-20      the same with every grain computed (--wake-tol 0): the crystal's pairs, apart
#   flight-20     its jet in free flight (--gap 50, --wake-tol 0): no contact at all
#   wide-10       a jet 30 d wide and 40 d long on a 66 d target to t = 10: a crystal in contact
#   wide-30       the same to t = 30
# Prints each run's work, measured and fitted time per step, the fitted costs, and for each LOG
# given (a demrun log of --progress log or bar: its "done:" or "stopped:" line and its summary)
# the measured and predicted time per step.
# Not part of ctest (about 2 minutes). Environment: BIN (build/bin), THREADS (2), WORK (scratch).
# usage: bench/cost_model.sh [LOG...]
set -euo pipefail
die() { echo "cost_model: $*" >&2; exit 1; }
BIN=$(cd "${BIN:-build/bin}" 2>/dev/null && pwd) || die "no ${BIN:-build/bin} (build the tools, or set BIN)"
THREADS=${THREADS:-2}
logs=()
for f in "$@"; do logs+=("$(cd "$(dirname "$f")" && pwd)/$(basename "$f")"); done
WORK=${WORK:-$(mktemp -d)}; WORK=$(mkdir -p "$WORK" && cd "$WORK" && pwd)
PY=/usr/bin/python3
command -v /usr/bin/time >/dev/null || die "needs /usr/bin/time (apt-get install time)"
cd "$WORK"
"$BIN/jetgen" --diameter 10 --length 200 --fill 0.9 --seed 11 -o standard-jet.h5 >/dev/null
"$BIN/jetgen" --diameter 10 --length 200 --fill 0.9 --seed 11 --gap 50 -o flight-jet.h5 >/dev/null
"$BIN/jetgen" --diameter 30 --length 40 --fill 0.9 --seed 11 -o wide-jet.h5 >/dev/null
"$BIN/wallgen" --diameter 22 -o standard-wall.h5 >/dev/null
"$BIN/wallgen" --diameter 66 -o wide-wall.h5 >/dev/null
run() {  # NAME JET WALL T_END ARGS...
  local name=$1 jet=$2 wall=$3 t_end=$4; shift 4
  /usr/bin/time -f %e -o "$name.time" "$BIN/demrun" --jet "$jet-jet.h5" --wall "$wall-wall.h5" --dt 0.002 --t-end "$t_end" --threads "$THREADS" \
    --frame-dt 1000 --float32 --progress log -o "$name.h5" "$@" 2> "$name.log" || die "demrun ($name) failed: $(tail -1 "$name.log")"
}
run standard standard standard 250
run standard-20 standard standard 20
run awake-20 standard standard 20 --wake-tol 0
run flight-20 flight standard 20 --wake-tol 0
run wide-10 wide wide 10
run wide-30 wide wide 30
echo "cost_model: $THREADS thread(s), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(date -u +%F)"
$PY - "${logs[@]}" <<'PY'
import re, sys
import numpy as np

def read(path):
    """(steps, wall seconds, G, L, C) from a demrun log's last lines."""
    text = open(path).read()
    done = re.findall(r"(?:done|stopped): (\d+) steps to t=\S+ in ([\d:]+)", text)
    work = re.findall(r"work per step: (\d+) awake grains, (\d+) listed pairs, (\d+) pairs in contact", text)
    if not done or not work:
        sys.exit(f"cost_model: {path}: no closing summary with the work per step (demrun --progress log)")
    seconds = 0
    for part in done[-1][1].split(":"):
        seconds = 60 * seconds + int(part)
    return (int(done[-1][0]), float(seconds), *map(float, work[-1]))

names = ["standard", "standard-20", "awake-20", "flight-20", "wide-10", "wide-30"]
rows = [read(f"{n}.log") for n in names]
# The calibration runs are short: their wall time is /usr/bin/time's, not the log's seconds.
walls = [float(open(f"{n}.time").read().split()[-1]) for n in names]
A = np.array([[1, g, l, c] for (_, _, g, l, c) in rows])
t = np.array([w / r[0] for w, r in zip(walls, rows)])
# Least squares on the relative error: each run counts alike, whatever its time per step.
coef, *_ = np.linalg.lstsq(A / t[:, None], np.ones(len(t)), rcond=None)
print(f"{'run':<12} {'grains':>9} {'listed':>10} {'contact':>9} {'us/step':>10} {'fitted':>10} {'error':>7}")
for n, row, tm, fit in zip(names, A, t, A @ coef):
    print(f"{n:<12} {row[1]:>9.0f} {row[2]:>10.0f} {row[3]:>9.0f} {1e6 * tm:>10.2f} {1e6 * fit:>10.2f} {fit / tm - 1:>+7.1%}")
print(f"fitted costs: {1e6 * coef[0]:.2f} us per step, {1e9 * coef[1]:.2f} ns per awake grain, "
      f"{1e9 * coef[2]:.2f} ns per listed pair, {1e9 * coef[3]:.2f} ns per pair in contact")
for path in sys.argv[1:]:
    steps, wall, g, l, c = read(path)
    fit = coef @ [1, g, l, c]
    print(f"{path}: {steps} steps in {wall:.0f} s, {1e3 * wall / steps:.3f} ms per step "
          f"(work {g:.0f} awake grains, {l:.0f} listed pairs, {c:.0f} in contact); predicted {1e3 * fit:.3f} ms, "
          f"measured/predicted {wall / steps / fit:.3f}")
PY
