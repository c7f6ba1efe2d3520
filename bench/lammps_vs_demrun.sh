#!/usr/bin/env bash
# Side-by-side benchmark of issue 7: demrun against LAMMPS on MODEL.md's standard scene (D_jet = 10 d,
# L = 200 d, fill 0.9, jet seed 11, about 20,500 grains, D_tar = 22 d, mu = 0.2, e = 0.75,
# dt = 0.002, STEPS steps, grains deleted once they leave the zone r > R_tar + 5 d or z < -5 d).
# LAMMPS runs the project's own input, bench/lammps/in.standard (pair gran/hooke/history with the
# same k_n, k_t, damping and mu, velocity Verlet, skin 0.2 d), on the same grains and wall:
# bench/lammps/h5_to_data.py converts jetgen's and wallgen's files to a LAMMPS data file.
# demrun runs through bench/demrun_standard.sh (with --dt 0.002, so both make exactly STEPS steps).
#
# Prints one table: median wall time over REPEAT runs (of the whole process, for both programs), grain-steps per second (grains in flight
# summed over steps: demrun's from /scattered, LAMMPS's from its thermo output), the speed ratio
# against LAMMPS on one core, threads or MPI ranks, peak memory (max RSS; the sum over MPI ranks)
# and per grain; then the issue's targets, and the scene check: grains scattered by each program
# at common times (LAMMPS: fix evaporate's count; demrun: /scattered) and the kinetic energy in
# flight, so a LAMMPS input that drifted from the scene shows.
#
# Installs LAMMPS (apt-get install lammps; openmpi-bin for mpirun) when `lmp` is missing.
# Not part of ctest. Environment: BIN (build/bin), STEPS (125000; CI may run 2000), REPEAT (3),
# THREADS ("1 2", demrun; "" runs none and keeps WORK's traj.h5 for the scene check), RANKS ("1 2",
# LAMMPS; more than 1 needs MPI), LMP (lmp), WORK (scratch folder),
# FRAME_DT (demrun's frames, default 25: LAMMPS writes no trajectory, so demrun writes few).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
die() { echo "lammps_vs_demrun: $*" >&2; exit 1; }
BIN=$(cd "${BIN:-build/bin}" 2>/dev/null && pwd) || die "no ${BIN:-build/bin} (build the tools, or set BIN)"
STEPS=${STEPS:-125000}; REPEAT=${REPEAT:-3}; THREADS=${THREADS-"1 2"}; RANKS=${RANKS-"1 2"}
LMP=${LMP:-lmp}; FRAME_DT=${FRAME_DT:-25}
WORK=$(mkdir -p "${WORK:-$(mktemp -d)}" && cd "${WORK:-.}" && pwd)
DT=0.002
PY=/usr/bin/python3
T_END=$($PY -c "print($STEPS * $DT)")
command -v /usr/bin/time >/dev/null || die "needs /usr/bin/time (apt-get install time)"
median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }

# --- LAMMPS, installed if missing --------------------------------------------------------------------
if ! command -v "$LMP" >/dev/null; then
  [ "$(id -u)" = 0 ] || die "'$LMP' not found and not root: install Debian's lammps (apt-get install lammps)"
  echo "installing LAMMPS (apt-get install lammps)"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq lammps >/dev/null || die "apt-get install lammps failed"
  LMP=lmp
  command -v "$LMP" >/dev/null || die "lammps installed but no 'lmp' on PATH"
fi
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

# --- demrun (bench/demrun_standard.sh, which also makes jet.h5 and wall.h5 in WORK) ----------------
rm -f "$WORK/demrun.tsv"; touch "$WORK/demrun.tsv"
echo "== demrun (bench/demrun_standard.sh, --dt $DT, $STEPS steps) =="
WORK=$WORK BIN=$BIN T_END=$T_END DT=$DT REPEAT=$REPEAT THREADS=$THREADS FRAME_DT=$FRAME_DT \
  TSV=$WORK/demrun.tsv bash "$here/demrun_standard.sh"
cd "$WORK"
read -r n_grains n_wall n_links r_tar < <($PY "$here/lammps/h5_to_data.py" jet.h5 wall.h5 -o standard.data)
rzone=$($PY -c "print($r_tar + 5)")

# --- LAMMPS --------------------------------------------------------------------------------------------
echo "== $lmp_version: $n_grains grains, $n_wall wall particles, $n_links links, zone r < $rzone =="
: > lammps.tsv
for np in $RANKS; do
  if [ "$np" != 1 ] && [ -z "$mpi" ]; then echo "LAMMPS: no MPI (lmp -h shows none, or no mpirun): skip $np ranks"; continue; fi
  walls=(); mems=(); rates=()
  for r in $(seq "$REPEAT"); do
    rm -f mem.*
    cmd=("$LMP" -in "$here/lammps/in.standard" -log "lammps-$np.log" -screen none
         -var data standard.data -var steps "$STEPS" -var rzone "$rzone")
    # the whole process's wall time, as for demrun (LAMMPS's own "Loop time" leaves out reading
    # the data file and setting up); each rank under its own /usr/bin/time for its max RSS
    if [ "$np" = 1 ]; then
      /usr/bin/time -f "%e" -o wall.txt /usr/bin/time -f "%M" -o mem.0 "${cmd[@]}" >/dev/null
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
    walls+=("$wall"); mems+=("$(cat mem.* | awk '{s+=$1} END {print s}')")
    rates+=("$($PY -c "print($gsteps / $wall)")")
  done
  printf "%s\t%s\t%s\t%s\n" "$np" "$(printf "%s\n" "${walls[@]}" | median)" \
    "$(printf "%s\n" "${rates[@]}" | median)" "$(printf "%s\n" "${mems[@]}" | sort -g | tail -1)" >> lammps.tsv
done

# --- the table ----------------------------------------------------------------------------------------
echo
echo "standard scene, $STEPS steps (dt = $DT, t_end = $T_END), $n_grains grains; $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs); medians of $REPEAT"
$PY - "$n_grains" <<'PY'
import sys
n = int(sys.argv[1])
rows = []
for line in open("lammps.tsv"):
    np_, wall, rate, mem = line.split()
    rows.append(("LAMMPS", f"{np_} rank" + ("s" if np_ != "1" else ""), float(wall), float(rate), float(mem)))
for line in open("demrun.tsv"):
    t, wall, rate, mem, _ = line.split()
    rows.append(("demrun", f"{t} thread" + ("s" if t != "1" else ""), float(wall), float(rate), float(mem)))
ref = next((r[2] for r in rows if r[0] == "LAMMPS" and r[1] == "1 rank"), None)
print(f"{'program':<8} {'parallel':<10} {'wall_s':>9} {'grain_steps/s':>14} {'x_vs_LAMMPS_1':>14} {'peak_MiB':>9} {'KiB/grain':>10}")
for prog, par, wall, rate, mem in rows:
    ratio = f"{ref / wall:.2f}" if ref else "-"
    print(f"{prog:<8} {par:<10} {wall:>9.2f} {rate:>14.4g} {ratio:>14} {mem / 1024:>9.1f} {mem / n:>10.2f}")
d = {(r[0], r[1]): r for r in rows}
d1, d2, l1 = d.get(("demrun", "1 thread")), d.get(("demrun", "2 threads")), d.get(("LAMMPS", "1 rank"))
print()
if d1 and l1:
    x = l1[2] / d1[2]
    print(f"target: demrun 1 thread >= 3x LAMMPS 1 core: {x:.2f}x ({'met' if x >= 3 else 'NOT met'})")
if d1 and d2:
    x = d1[2] / d2[2]
    print(f"target: demrun 2 threads >= 1.8x 1 thread: {x:.2f}x ({'met' if x >= 1.8 else 'NOT met'})")
if d1 and l1:
    print(f"target: peak memory per grain no worse than LAMMPS: demrun {d1[4] / n:.2f} KiB, LAMMPS {l1[4] / n:.2f} KiB "
          f"({'met' if d1[4] <= l1[4] else 'NOT met'})")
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
