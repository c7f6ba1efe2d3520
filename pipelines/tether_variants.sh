#!/bin/bash
# tether_variants.sh POINT_DIR OUT_DIR [SEEDS]: the near-target flow of one rheology point (POINT_DIR,
# e.g. runs/paper/rheology/mu0.2-f0.90, with its jet-K.h5, wall.h5 and traj-K.h5) rerun on the
# same jets with the target's tethers and links changed, the paper giving k_p and eta_p but not
# saying whether its small target moves:
#   etap0    demrun --eta-p 0   (tethers and links without dashpots)
#   kp1000   demrun --kp 1000   (100 times stiffer: a target that hardly moves)
# meshstats of each seed alone (window [51, 171]) gives, ring by ring, abs(sigma_rz/sigma_zz) with
# its standard error over the seeds, sigma_zz and T_z/T_r: OUT_DIR/tether_variants.tsv, with the
# point's own runs as "base". Runs that exist are kept. Environment: BIN (default build/bin).
set -euo pipefail
if [ "$#" -lt 2 ]; then
  echo "tether_variants.sh: usage: tether_variants.sh POINT_DIR OUT_DIR [SEEDS]" >&2
  exit 2
fi
src=$1 out=$2 seeds=${3:-3}
BIN=${BIN:-build/bin}
PYTHON=${PYTHON:-/usr/bin/python3}
[ -f "$src/wall.h5" ] || { echo "tether_variants.sh: $src/wall.h5 is missing (run the rheology study first)" >&2; exit 1; }
mu=$("$PYTHON" -c "import h5py,sys; print(h5py.File(sys.argv[1])['parameters/demrun'].attrs['mu'])" "$src/traj-1.h5")
for v in "base|" "etap0|--eta-p 0" "kp1000|--kp 1000"; do
  IFS='|' read -r name flags <<< "$v"
  mkdir -p "$out/$name"
  for k in $(seq 1 "$seeds"); do
    t=$out/$name/traj-$k.h5
    if [ "$name" = base ]; then
      t=$src/traj-$k.h5
    elif [ ! -f "$t" ]; then
      # shellcheck disable=SC2086
      "$BIN/demrun" --jet "$src/jet-$k.h5" --wall "$src/wall.h5" --mu "$mu" --e 0.75 --t-end 171 --frame-dt 1 \
        --virial --float32 --progress none --threads 1 $flags -o "$t"
    fi
    [ -f "$out/$name/mesh-$k.h5" ] || "$BIN/meshstats" "$t" --tmin 51 --tmax 171 -o "$out/$name/mesh-$k.h5" 2>/dev/null
  done
done
"$PYTHON" - "$out" "$seeds" <<'EOF'
import sys, h5py, numpy as np
out, seeds = sys.argv[1], int(sys.argv[2])
opts = {"base": "(the point's own runs)", "etap0": "--eta-p 0", "kp1000": "--kp 1000"}
lines = ["variant\tdemrun_options\tring\tratio_rz_zz\tratio_sem\tsigma_zz\tT_z_over_T_r"]
for v in opts:
    r, zz, tz = [], [], []
    for k in range(1, seeds + 1):
        F = h5py.File(f"{out}/{v}/mesh-{k}.h5", "r")["fields"]
        s = F["sigma"][()]
        r.append(np.abs(s[:5, 0, 2] / s[:5, 2, 2])); zz.append(s[:5, 2, 2]); tz.append(F["T_z"][:5] / F["T_r"][:5])
    r, zz, tz = map(np.array, (r, zz, tz))
    for ring in range(5):
        sem = r[:, ring].std(ddof=1) / np.sqrt(seeds) if seeds > 1 else 0.0
        lines.append(f"{v}\t{opts[v]}\t{ring}\t{r[:, ring].mean():.4f}\t{sem:.4f}\t{zz[:, ring].mean():.4f}\t{tz[:, ring].mean():.3f}")
open(f"{out}/tether_variants.tsv", "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
EOF
