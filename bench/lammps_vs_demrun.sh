#!/usr/bin/env bash
# Side-by-side benchmark: demrun against LAMMPS on the standard scene of docs/MODEL.md (D_jet = 10 d,
# L = 200 d, fill 0.9, jet seed 11, about 20,500 grains, D_tar = 22 d, mu = 0.2, e = 0.75,
# dt = 0.002, STEPS steps, grains deleted once they leave the zone r > R_tar + 5 d or z < -5 d).
# LAMMPS runs the project's own input, bench/lammps/in.standard (pair gran/hooke/history with the
# same k_n, k_t, damping and mu, velocity Verlet, skin 0.2 d), on the same grains and wall:
# bench/lammps/h5_to_data.py converts jetgen's and wallgen's files to a LAMMPS data file.
# demrun runs through bench/demrun_standard.sh (with --dt 0.002, so both make exactly STEPS steps).
#
# The programs take turns: REPEAT rounds, each running demrun (every THREADS) and then LAMMPS
# (every RANKS) once, so that a slow spell of this shared machine hits both, and every ratio is
# also taken within a round. Prints one table: median wall time over the rounds (of the whole
# process, for both programs), grain-steps per second (grains in flight summed over steps:
# demrun's from /scattered, LAMMPS's from its thermo output), the speed ratio against LAMMPS on
# one core (the median of the ratios within rounds), threads or MPI ranks, peak memory (max RSS;
# the sum over MPI ranks) and per grain; then the speed and memory targets, and the scene check:
# grains scattered by each program at common times (LAMMPS: fix evaporate's count; demrun: /scattered) and the kinetic energy in
# flight, so a LAMMPS input that drifted from the scene shows.
#
# Installs LAMMPS (apt-get install lammps; openmpi-bin for mpirun) when `lmp` is missing.
# Not part of ctest. Environment: BIN (build/bin), STEPS (125000; CI may run 2000), REPEAT (3),
# THREADS ("1 2", demrun; "" runs none and keeps WORK's traj.h5 for the scene check), RANKS ("1 2",
# LAMMPS; more than 1 needs MPI), LMP (lmp), WORK (scratch folder),
# FRAME_DT (demrun's frames, default 25: LAMMPS writes no trajectory, so demrun writes few),
# CORE_CHECK (1: time the one-thread run alone on each core per round, see core_check),
# PIN1 (0: the core that both programs' one-thread runs are pinned to, so that each ratio against
# LAMMPS on one core compares runs on the same core; "" leaves them to the scheduler).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
die() { echo "lammps_vs_demrun: $*" >&2; exit 1; }
BIN=$(cd "${BIN:-build/bin}" 2>/dev/null && pwd) || die "no ${BIN:-build/bin} (build the tools, or set BIN)"
STEPS=${STEPS:-125000}; REPEAT=${REPEAT:-3}; THREADS=${THREADS-"1 2"}; RANKS=${RANKS-"1 2"}
LMP=${LMP:-lmp}; FRAME_DT=${FRAME_DT:-25}
WORK=${WORK:-$(mktemp -d)}  # (a fresh folder unless given: the runs leave their files there)
WORK=$(mkdir -p "$WORK" && cd "$WORK" && pwd)
DT=0.002
PY=/usr/bin/python3
T_END=$($PY -c "print($STEPS * $DT)")
PIN1=${PIN1-0}
if [ -n "$PIN1" ] && { [ "$(nproc)" -lt 2 ] || ! command -v taskset >/dev/null; }; then PIN1=""; fi
pin1=(); [ -n "$PIN1" ] && pin1=(taskset -c "$PIN1")
command -v /usr/bin/time >/dev/null || die "needs /usr/bin/time (apt-get install time)"

# --- LAMMPS, installed if missing --------------------------------------------------------------------
source "$here/lammps/need_lammps.sh"
need_lammps
mpi=""
lmp_help=$("$LMP" -h 2>/dev/null || true)  # (not piped into grep -q: pipefail would see lmp's SIGPIPE)
if grep -q "MPI v" <<<"$lmp_help"; then
  if ! command -v mpirun >/dev/null && [ "$(id -u)" = 0 ]; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq openmpi-bin >/dev/null || true
  fi
  command -v mpirun >/dev/null && mpi=mpirun
fi
lmp_version=$(grep -m1 "Large-scale Atomic" <<<"$lmp_help" | sed 's/^.*Simulator - /LAMMPS /' || true)
lmp_version=${lmp_version:-LAMMPS}

# The two cores of this machine can differ in speed for memory-heavy work (docs/PERFORMANCE.md),
# and a two-thread run can be no faster than both cores' capacity together. So each round also
# runs demrun's one-thread job alone on core 0, then alone on core 1 (taskset), and the table
# gives that bound: with t0 and t1 the two times, both cores together would take 1 / (1/t0 + 1/t1)
# (the work shared in proportion to their speeds, nothing lost to sharing it), which bounds the
# speed-up of two threads over one thread on the faster core by 1 + fast/slow. CORE_CHECK=0
# skips it (it adds two one-thread runs to each round; the last of them leaves WORK's traj.h5,
# the same scene on one thread, for the scene check). It also times what handing work between
# the cores costs (bench/fork_join.sh: an empty OpenMP region, a flag's round trip), which on
# this machine changes from hour to hour with where the two cores lie, and two threads pay it
# in every step.
core_check() {  # ROUND: one row "round core0_s core1_s region_cycles round_trip_cycles" in cores.tsv
  [ "${CORE_CHECK:-1}" = 1 ] && [ "$(nproc)" -ge 2 ] && command -v taskset >/dev/null || return 0
  local c t=()
  for c in 0 1; do  # (the very job of the one-thread row: bench/demrun_standard.sh, pinned)
    : > "core$c.tsv"
    WORK=$WORK BIN=$BIN T_END=$T_END DT=$DT REPEAT=1 THREADS=1 FRAME_DT=$FRAME_DT PIN1=$c \
      TSV=$WORK/core$c.tsv bash "$here/demrun_standard.sh" >/dev/null || die "the one-thread run on core $c failed"
    t+=("$(cut -f2 "core$c.tsv")")
  done
  local fj region trip
  fj=$(REPEAT=3 bash "$here/fork_join.sh") || die "bench/fork_join.sh failed"
  region=$(awk '/empty OpenMP/ {print $NF}' <<< "$fj"); trip=$(awk '/round trip/ {print $NF}' <<< "$fj")
  printf "%s\t%s\t%s\t%s\t%s\n" "$1" "${t[0]}" "${t[1]}" "$region" "$trip" >> cores.tsv
  echo "cores (the one-thread run alone on each): core 0 ${t[0]} s, core 1 ${t[1]} s;" \
    "hand-offs: an empty OpenMP region $region TSC cycles, a flag's round trip $trip"
}

# --- the rounds: demrun (bench/demrun_standard.sh, which also makes jet.h5 and wall.h5 in WORK),
# then LAMMPS on the same grains and wall ------------------------------------------------------------
run_lammps() {  # ROUND RANKS: one LAMMPS run, one row "round ranks wall_s grain_steps_per_s peak_KiB" in lammps.tsv
  local round=$1 np=$2 wall gsteps cmd
  rm -f mem.*
  cmd=("$LMP" -in "$here/lammps/in.standard" -log "lammps-$np.log" -screen none
       -var data standard.data -var steps "$STEPS" -var rzone "$rzone")
  # the whole process's wall time, as for demrun (LAMMPS's own "Loop time" leaves out reading
  # the data file and setting up); each rank under its own /usr/bin/time for its max RSS
  if [ "$np" = 1 ]; then
    /usr/bin/time -f "%e" -o wall.txt "${pin1[@]}" /usr/bin/time -f "%M" -o mem.0 "${cmd[@]}" >/dev/null
  else
    OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1 \
      /usr/bin/time -f "%e" -o wall.txt \
      mpirun -np "$np" sh -c '/usr/bin/time -f "%M" -o mem.${OMPI_COMM_WORLD_RANK:-$$} "$@"' sh "${cmd[@]}" >/dev/null
  fi
  wall=$(cat wall.txt)
  # grain-steps from the thermo rows of the log (grains in flight every thermo_every steps)
  read -r gsteps < <(PYTHONPATH="$here/lammps" $PY - "lammps-$np.log" <<'PY'
import sys, thermo
rows = [(int(f[0]), float(f[2])) for f in thermo.rows(sys.argv[1])]
print(sum((s1 - s0) * n1 for (s0, _), (s1, n1) in zip(rows, rows[1:])))
PY
)
  printf "%s\t%s\t%s\t%s\t%s\n" "$round" "$np" "$wall" "$($PY -c "print($gsteps / $wall)")" \
    "$(cat mem.* | awk '{s+=$1} END {print s}')" >> lammps.tsv
  echo "LAMMPS, $np rank(s): $wall s"
}
: > "$WORK/demrun.tsv"; : > "$WORK/lammps.tsv"; : > "$WORK/cores.tsv"
for round in $(seq "$REPEAT"); do
  echo "== round $round of $REPEAT: demrun (bench/demrun_standard.sh, --dt $DT, $STEPS steps), then LAMMPS =="
  : > "$WORK/round.tsv"
  WORK=$WORK BIN=$BIN T_END=$T_END DT=$DT REPEAT=1 THREADS=$THREADS FRAME_DT=$FRAME_DT PIN1=$PIN1 \
    TSV=$WORK/round.tsv bash "$here/demrun_standard.sh"
  sed "s/^/$round\t/" "$WORK/round.tsv" >> "$WORK/demrun.tsv"
  cd "$WORK"
  core_check "$round"
  if [ "$round" = 1 ]; then
    read -r n_grains n_wall n_links r_tar < <($PY "$here/lammps/h5_to_data.py" jet.h5 wall.h5 -o standard.data)
    rzone=$($PY -c "print($r_tar + 5)")
    echo "$lmp_version: $n_grains grains, $n_wall wall particles, $n_links links, zone r < $rzone"
  fi
  for np in $RANKS; do
    if [ "$np" != 1 ] && [ -z "$mpi" ]; then echo "LAMMPS: no MPI (lmp -h shows none, or no mpirun): skip $np ranks"; continue; fi
    run_lammps "$round" "$np"
  done
done

# --- the table ----------------------------------------------------------------------------------------
echo
echo "standard scene, $STEPS steps (dt = $DT, t_end = $T_END), $n_grains grains; $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs); medians of $REPEAT rounds"
[ -z "$PIN1" ] || echo "(one thread and one rank both pinned to core $PIN1)"
$PY - "$n_grains" <<'PY'
import sys
from statistics import median
n = int(sys.argv[1])
runs = {}  # (program, parallel) -> {round: (wall, rate, mem)}
for line in open("lammps.tsv"):
    rnd, np_, wall, rate, mem = line.split()
    runs.setdefault(("LAMMPS", f"{np_} rank" + ("s" if np_ != "1" else "")), {})[rnd] = (float(wall), float(rate), float(mem))
for line in open("demrun.tsv"):
    rnd, t, wall, rate, mem, _ = line.split()
    runs.setdefault(("demrun", f"{t} thread" + ("s" if t != "1" else "")), {})[rnd] = (float(wall), float(rate), float(mem))
def ratio(num, den):  # the median over rounds of num's wall time / den's, both from the same round
    a, b = runs.get(num, {}), runs.get(den, {})
    both = [a[r][0] / b[r][0] for r in a if r in b]
    return median(both) if both else None
l1 = ("LAMMPS", "1 rank")
print(f"{'program':<8} {'parallel':<10} {'wall_s':>9} {'grain_steps/s':>14} {'x_vs_LAMMPS_1':>14} {'peak_MiB':>9} {'KiB/grain':>10}")
for key, by_round in runs.items():
    wall = median(v[0] for v in by_round.values()); rate = median(v[1] for v in by_round.values())
    mem = max(v[2] for v in by_round.values())
    x = ratio(l1, key)
    print(f"{key[0]:<8} {key[1]:<10} {wall:>9.2f} {rate:>14.4g} {f'{x:.2f}' if x else '-':>14} {mem / 1024:>9.1f} {mem / n:>10.2f}")
d1, d2 = ("demrun", "1 thread"), ("demrun", "2 threads")
print()
x = ratio(l1, d1)
if x:
    print(f"target: demrun 1 thread >= 3x LAMMPS 1 core: {x:.2f}x ({'met' if x >= 3 else 'NOT met'})")
    print(f"target: demrun 1 thread >= 5x LAMMPS 1 core: {x:.2f}x ({'met' if x >= 5 else 'NOT met'})")
x = ratio(d1, d2)
if x:
    print(f"target: demrun 2 threads >= 1.8x 1 thread: {x:.2f}x ({'met' if x >= 1.8 else 'NOT met'})")
# The cores' bound (core_check): per round, both cores' capacity and what two threads made of it
cores, handoff = {}, []
for line in open("cores.tsv"):
    rnd, c0, c1, region, trip = line.split()
    cores[rnd] = (float(c0), float(c1))
    handoff.append((float(region), float(trip)))
if cores:
    bound = median(1 + min(c) / max(c) for c in cores.values())
    print(f"the cores: one thread alone took {', '.join(f'{c[0]:.2f} / {c[1]:.2f} s' for c in cores.values())} "
          f"on core 0 / core 1 (the faster {median(max(c) / min(c) for c in cores.values()):.2f}x as fast, median)")
    print(f"  two threads over one thread on the faster core can reach at most 1 + fast/slow = {bound:.2f}x")
    if d2 in runs:
        eff = [1 / (1 / c[0] + 1 / c[1]) / runs[d2][r][0] for r, c in cores.items() if r in runs[d2]]
        if eff:
            print(f"  two threads ran at {100 * median(eff):.0f} % of both cores' capacity, 1 / (1/t0 + 1/t1) "
                  f"(median over rounds)")
            print(f"target: two threads >= 85 % of both cores' capacity: {100 * median(eff):.0f} % "
                  f"({'met' if median(eff) >= 0.85 else 'NOT met'})")
    print(f"  hand-offs between the cores (bench/fork_join.cpp, TSC cycles, median over rounds): an empty "
          f"OpenMP region {median(h[0] for h in handoff):.0f}, a flag's round trip {median(h[1] for h in handoff):.0f}")
if d1 in runs and l1 in runs:
    m1, ml = max(v[2] for v in runs[d1].values()), max(v[2] for v in runs[l1].values())
    print(f"target: peak memory per grain no worse than LAMMPS: demrun {m1 / n:.2f} KiB, LAMMPS {ml / n:.2f} KiB "
          f"({'met' if m1 <= ml else 'NOT met'})")
PY

# --- the scene check: scattered grains and kinetic energy in flight over time ----------------------------
echo
echo "scene check (LAMMPS 1 rank against demrun's last run): grains scattered, kinetic energy in flight"
PYTHONPATH="$here/lammps" $PY - lammps-1.log traj.h5 "$n_grains" <<'PY' || echo "scene check: no serial LAMMPS log"
import sys
import h5py, numpy as np
import thermo
lam = [(float(f[1]), float(f[3]), float(f[4]) + float(f[5])) for f in thermo.rows(sys.argv[1])]
with h5py.File(sys.argv[2]) as f:
    ts = np.sort(f["scattered/time"][()])
    ke_t = f["observables/kinetic_energy/time"][()]; ke = f["observables/kinetic_energy/value"][()]
n = int(sys.argv[3])
t_end = lam[-1][0]
picks = sorted({min(range(len(lam)), key=lambda k: abs(lam[k][0] - x * t_end)) for x in (0.1, 0.2, 0.4, 0.6, 0.8, 1.0)})
print(f"{'t':>8} {'LAMMPS_scattered':>17} {'demrun_scattered':>17} {'LAMMPS_KE':>11} {'demrun_KE':>11}")
for k in picks:
    t, ns, e = lam[k]
    nd = int(np.searchsorted(ts, t + 1e-9))
    j = int(np.argmin(abs(ke_t - t)))
    ked = f"{ke[j]:.1f}" if abs(ke_t[j] - t) < 1e-6 else "-"
    print(f"{t:>8.2f} {int(ns):>17d} {nd:>17d} {e:>11.1f} {ked:>11}")
nd = int(np.searchsorted(ts, t_end + 1e-9)); ns = lam[-1][1]
if max(ns, nd) > 0:
    print(f"at t = {t_end:g}: {int(ns)} (LAMMPS) and {nd} (demrun) of {n} grains scattered, "
          f"difference {100 * (ns - nd) / max(ns, nd):+.1f} %")
PY
