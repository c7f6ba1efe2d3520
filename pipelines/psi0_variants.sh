#!/bin/bash
# psi0_variants.sh PSI0_DIR OUT_DIR [SEEDS]: the psi0(X) study's scene with what the paper leaves
# open changed one thing at a time, on the jets of a finished psi0 study (PSI0_DIR, e.g.
# runs/paper/psi0: its e0.75-X<X>/jet-K.h5), so each variant is paired with the published runs
# seed by seed. docs/REPRODUCTION.md quotes its table.
#   hollow    wallgen --centre hollow: the disc centred between three particles, so the small
#             targets of different D_tar differ (at X = 0.5 three particles, at 0.75 twelve)
#   fine      wallgen --spacing 0.5: a denser, smoother target of the same D_tar
#   margin15  demrun --margin-r 15 (grains collected 15 d beyond the rim instead of 5 d), X = 0.5, 2
#   margin45  demrun --margin-r 45, X = 0.5, 2 (the floor stays 5 d below the target)
#   far15     demrun --margin-r 15 --margin-z 15, X = 0.5, 1, 2, 4
#   far45     demrun --margin-r 45 --margin-z 45, X = 0.5, 1, 2, 4
# Each variant point gets OUT_DIR/<variant>/X<X>/{wall.h5,traj-K.h5,scatter.h5,scatter-position.h5};
# OUT_DIR/psi0_variants.tsv has one row per point (psi0 from velocities and from positions, both
# X), and OUT_DIR/fit-<variant>-{nominal,built}.psi0.h5 the fits of the complete variants.
# Runs that exist are kept (rerun to resume). Environment: BIN (default build/bin), JOBS (2).
set -euo pipefail
if [ "$#" -lt 2 ]; then
  echo "psi0_variants.sh: usage: psi0_variants.sh PSI0_DIR OUT_DIR [SEEDS]" >&2
  exit 2
fi
src=$1 out=$2 seeds=${3:-10}
BIN=${BIN:-build/bin}
JOBS=${JOBS:-2}
PYTHON=${PYTHON:-/usr/bin/python3}
X_ALL="0.5 0.75 1 1.5 2 3 4 6"
D_JET=4.5
E=0.75
DEMRUN_ARGS="--mu 0.2 --e $E --t-end 171 --frame-dt 5 --float32 --progress none --threads 1"
[ -d "$src" ] || { echo "psi0_variants.sh: $src is not a folder" >&2; exit 1; }
mkdir -p "$out"

# variant name, X list, wallgen options, demrun options
variants=(
  "hollow|$X_ALL|--centre hollow|"
  "fine|$X_ALL|--spacing 0.5|"
  "margin15|0.5 2||--margin-r 15"
  "margin45|0.5 2||--margin-r 45"
  "far15|0.5 1 2 4||--margin-r 15 --margin-z 15"
  "far45|0.5 1 2 4||--margin-r 45 --margin-z 45"
)

jobs_file=$out/jobs.txt
: > "$jobs_file"
for v in "${variants[@]}"; do
  IFS='|' read -r name xs wflags dflags <<< "$v"
  for x in $xs; do
    d=$out/$name/X$x
    mkdir -p "$d"
    dtar=$(awk -v x="$x" -v j="$D_JET" 'BEGIN { printf "%.6g", x * j }')
    # shellcheck disable=SC2086
    [ -f "$d/wall.h5" ] || "$BIN/wallgen" --diameter "$dtar" $wflags -o "$d/wall.h5"
    for k in $(seq 1 "$seeds"); do
      jet=$src/e$E-X$x/jet-$k.h5
      [ -f "$jet" ] || { echo "psi0_variants.sh: $jet is missing (run the psi0 study first)" >&2; exit 1; }
      [ -f "$d/traj-$k.h5" ] || echo "$BIN/demrun --jet $jet --wall $d/wall.h5 $DEMRUN_ARGS $dflags -o $d/traj-$k.h5" >> "$jobs_file"
    done
  done
done
echo "psi0_variants.sh: $(wc -l < "$jobs_file") runs to do, $JOBS at a time" >&2
xargs -P "$JOBS" -I{} sh -c '{}' < "$jobs_file"

# the published runs themselves, scattered from positions too (the baseline of every variant)
base=$out/published
for x in $X_ALL; do
  mkdir -p "$base/X$x"
  trajs=$(for k in $(seq 1 "$seeds"); do printf '%s ' "$src/e$E-X$x/traj-$k.h5"; done)
  # shellcheck disable=SC2086
  [ -f "$base/X$x/scatter.h5" ] || "$BIN/scatter" $trajs --tmin 51 --tmax 171 -o "$base/X$x/scatter.h5"
  # shellcheck disable=SC2086
  [ -f "$base/X$x/scatter-position.h5" ] || "$BIN/scatter" $trajs --tmin 51 --tmax 171 --direction position -o "$base/X$x/scatter-position.h5"
done
for v in "${variants[@]}"; do
  IFS='|' read -r name xs _ _ <<< "$v"
  for x in $xs; do
    d=$out/$name/X$x
    trajs=$(for k in $(seq 1 "$seeds"); do printf '%s ' "$d/traj-$k.h5"; done)
    # shellcheck disable=SC2086
    [ -f "$d/scatter.h5" ] || "$BIN/scatter" $trajs --tmin 51 --tmax 171 -o "$d/scatter.h5"
    # shellcheck disable=SC2086
    [ -f "$d/scatter-position.h5" ] || "$BIN/scatter" $trajs --tmin 51 --tmax 171 --direction position -o "$d/scatter-position.h5"
  done
done
for name in published hollow fine; do
  files=$(for x in $X_ALL; do printf '%s ' "$out/$name/X$x/scatter.h5"; done)
  for xm in nominal built; do
    # shellcheck disable=SC2086
    "$BIN/fitkin" psi0 $files --x $xm -o "$out/fit-$name-$xm.psi0.h5" > /dev/null
  done
done
# psi0 from positions, at the zone of the published runs (5 d) and at 15 d and 45 d
files=$(for x in $X_ALL; do printf '%s ' "$out/published/X$x/scatter-position.h5"; done)
# shellcheck disable=SC2086
"$BIN/fitkin" psi0 $files -o "$out/fit-published-position.psi0.h5" > /dev/null
for name in far15 far45; do
  files=$(for x in 0.5 1 2 4; do printf '%s ' "$out/$name/X$x/scatter-position.h5"; done)
  # shellcheck disable=SC2086
  "$BIN/fitkin" psi0 $files -o "$out/fit-$name-position.psi0.h5" > /dev/null
done

"$PYTHON" - "$out" <<'EOF'
import sys, glob, os, h5py
out = sys.argv[1]
rows = []
for d in sorted(glob.glob(os.path.join(out, "*", "X*"))):
    name, xdir = d.split(os.sep)[-2:]
    with h5py.File(os.path.join(d, "scatter.h5"), "r") as f, h5py.File(os.path.join(d, "scatter-position.h5"), "r") as g:
        s, p = f["scatter"], g["scatter"]
        rows.append((name, float(s["X"][()]), float(s["X_built"][()]), int(f["parameters/wallgen"].attrs["count"]),
                     float(s["psi0"][()]), float(s["psi0_sem"][()]), float(p["psi0"][()]), float(p["psi0_sem"][()]),
                     int(s["counts"][()].sum())))
rows.sort(key=lambda r: (r[0], r[1]))
with open(os.path.join(out, "psi0_variants.tsv"), "w") as t:
    t.write("variant\tX\tX_built\twall_particles\tpsi0\tpsi0_sem\tpsi0_position\tpsi0_position_sem\tgrains\n")
    for r in rows:
        t.write("%s\t%g\t%.4f\t%d\t%.4f\t%.4f\t%.4f\t%.4f\t%d\n" % r)
print(open(os.path.join(out, "psi0_variants.tsv")).read(), end="")
for fn in sorted(glob.glob(os.path.join(out, "fit-*.psi0.h5"))):
    with h5py.File(fn, "r") as f:
        c = [float(f["fit"][k][()]) for k in ("C0", "C1", "C2")]
        e = [float(f["fit"][k + "_err_bootstrap"][()]) for k in ("C0", "C1", "C2")]
        print("%s\tC0 %.3f +- %.3f\tC1 %.3f +- %.3f\tC2 %.3f +- %.3f\tchi2 %.0f" % (
            os.path.basename(fn), c[0], e[0], c[1], e[1], c[2], e[2], float(f["fit"]["chi2"][()])))
EOF
