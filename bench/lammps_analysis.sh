#!/usr/bin/env bash
# The analysis of one scene run by two engines: demrun and LAMMPS (docs/LAMMPS_CROSSCHECK.md).
# For SEEDS jet seeds of the standard scene (docs/MODEL.md: D_jet = 10 d, L = 200 d, fill 0.9,
# D_tar = 22 d, mu = 0.2, e = 0.75; seeds SEED0, SEED0 + 1, ...), one run at a time:
#   jetgen and wallgen make the jet and the wall;
#   demrun runs them with --integrator vv --dt 0.002 --virial, a frame every 1 d/u0, to T_END;
#   LAMMPS runs the same grains and wall (bench/lammps/h5_to_data.py, then bench/lammps/in.analysis,
#   which includes the benchmark's bench/lammps/in.standard: gran/hooke/history, velocity Verlet,
#   dt = 0.002) with frames every 1 d/u0 from FRAME_START and a record of every grain leaving the
#   zone; bench/lammps/dump_to_h5md.py turns its dumps into a trajectory that meshstats and
#   scatter read as they read demrun's;
# then meshstats (over the seeds, each seed alone for the flatness's errors, and each seed over
# each of BLOCKS consecutive parts of the window) and scatter (over the seeds, and per seed and
# block), over the window [TMIN, TMAX], for each engine, and bench/lammps/compare.py prints the
# table of the differences in units of their combined standard error (over seeds, and over the
# blocks) and draws both engines' profiles.
# First, bench/lammps/contact_check.py runs a few oblique spinning contacts in both engines and
# checks the conversion of LAMMPS's per-atom virial against demrun's, step by step; then again
# with the normal force clipped and the wall undamped in both, where nothing in the scene differs
# and every particle must agree at every step.
#
# Both engines integrate with velocity Verlet, so the integrator is not among the differences;
# what differs in the scene is what in.standard documents (the wall links have no dashpot in
# LAMMPS; LAMMPS bounds friction by mu |F_n|, demrun by mu max(F_n, 0)) and demrun's dormant
# crystal (--wake-tol 1e-4, docs/MODEL.md), which LAMMPS does not have. CLIP=1 clips the normal
# force at zero in both (demrun --clip, LAMMPS limit_damping), which gives them the same Coulomb
# bound, mu max(F_n, 0): the scene is then the clipped one, and the wall links' dashpot and the
# dormant crystal are what differs. LAW=hertz runs both with Hertz-Mindlin instead (demrun
# --normal hertz --tangential mindlin, LAMMPS gran/hertz/history, the same coefficients).
#
# Environment: BIN (build/bin), LMP (lmp; installed with apt-get when missing), SEEDS (3), SEED0
# (11), CLIP (0), WORK (runs/lammps-crosscheck, or runs/lammps-crosscheck-clip with CLIP=1: runs
# there are reused, delete the folder to start over), BLOCKS (4),
# LENGTH (200), TMIN / TMAX (the default steady window t_imp + 50 .. t_imp + L/u0 - 30, the end
# rounded down to a frame), T_END (TMAX), FRAME_START (TMIN - 1), DEMRUN_FLAGS (more demrun
# options), KEEP_DUMPS (0: the LAMMPS text dumps are removed once converted), OUT (WORK/compare:
# the prefix of the .tsv, .md, .png and .diff.png that compare.py writes). Not part of ctest: about 1.5 min
# of CPU per seed and engine pair at the defaults on this machine.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
die() { echo "lammps_analysis: $*" >&2; exit 1; }
BIN=$(cd "${BIN:-build/bin}" 2>/dev/null && pwd) || die "no ${BIN:-build/bin} (build the tools, or set BIN)"
LMP=${LMP:-lmp}; SEEDS=${SEEDS:-3}; SEED0=${SEED0:-11}; LENGTH=${LENGTH:-200}
CLIP=${CLIP:-0}; BLOCKS=${BLOCKS:-4}
LAW=${LAW:-hooke}
case "$LAW" in hooke) law_flag=(); law_var=0; law_dir= ;;
               hertz) law_flag=(--normal hertz --tangential mindlin); law_var=1; law_dir=-hertz ;;
               *) die "LAW is hooke or hertz, not '$LAW'" ;; esac
case "$CLIP" in 0) clip_flag=(); WORK=${WORK:-runs/lammps-crosscheck$law_dir} ;;
                1) clip_flag=(--clip); WORK=${WORK:-runs/lammps-crosscheck$law_dir-clip} ;;
                *) die "CLIP is 0 or 1, not '$CLIP'" ;; esac
WORK=$(mkdir -p "$WORK" && cd "$WORK" && pwd)
OUT=${OUT:-$WORK/compare}
KEEP_DUMPS=${KEEP_DUMPS:-0}
PY=/usr/bin/python3
DT=0.002
command -v /usr/bin/time >/dev/null || die "needs /usr/bin/time (apt-get install time)"

source "$here/lammps/need_lammps.sh"
need_lammps
$PY -c "import h5py, numpy, matplotlib" 2>/dev/null || die "$PY needs h5py, numpy and matplotlib (apt-get install python3-h5py python3-matplotlib)"

cd "$WORK"
echo "== the contact check: the per-atom virial of LAMMPS against demrun's =="
$PY "$here/lammps/contact_check.py" "$BIN" "$WORK/contact" "$LMP" "${clip_flag[@]}"
echo "== the contact check with nothing in the scene different (--clip, no wall dashpots) =="
$PY "$here/lammps/contact_check.py" "$BIN" "$WORK/contact-same" "$LMP" --clip --undamped-wall | tail -2

# The scene: one wall, SEEDS jets; the window from the first jet (docs/MODEL.md's steady window).
[ -e wall.h5 ] || "$BIN/wallgen" --diameter 22 -o wall.h5
seeds=$(seq "$SEED0" $((SEED0 + SEEDS - 1)))
for s in $seeds; do
  [ -e "jet-s$s.h5" ] || "$BIN/jetgen" --diameter 10 --length "$LENGTH" --fill 0.9 --seed "$s" -o "jet-s$s.h5"
done
read -r tmin tmax < <($PY - "jet-s$SEED0.h5" <<'PY'
import math, sys, h5py
p = h5py.File(sys.argv[1])["parameters/jetgen"].attrs
t_imp = p["gap"] / p["speed"]
print(f"{t_imp + 50:g} {math.floor(t_imp + p['length'] / p['speed'] - 30):g}")
PY
)
TMIN=${TMIN:-$tmin}; TMAX=${TMAX:-$tmax}
T_END=${T_END:-$TMAX}
FRAME_START=${FRAME_START:-$($PY -c "print(max(0, int($TMIN) - 1))")}
echo "== $SEEDS seeds ($(echo $seeds | tr ' ' ',')), L = $LENGTH d; runs to t = $T_END; window [$TMIN, $TMAX] =="

cpu() { awk '{print $1 + $2}' "$1"; }  # user + system seconds from /usr/bin/time -f "%U %S"
for s in $seeds; do
  if [ ! -e "demrun-s$s.h5" ]; then
    # shellcheck disable=SC2086
    /usr/bin/time -f "%U %S" -o "demrun-s$s.cpu" "$BIN/demrun" --jet "jet-s$s.h5" --wall wall.h5 \
      --dt "$DT" --integrator vv --virial --frame-dt 1 --t-end "$T_END" --progress none "${clip_flag[@]}" "${law_flag[@]}" ${DEMRUN_FLAGS:-} \
      -o "demrun-s$s.h5" || die "demrun failed on seed $s"
  fi
  echo "seed $s: demrun $(cpu "demrun-s$s.cpu") s CPU"
  if [ ! -e "lammps-s$s.h5" ]; then
    read -r _ _ _ r_tar < <($PY "$here/lammps/h5_to_data.py" "jet-s$s.h5" wall.h5 -o "lammps-s$s.data")
    exit_r=$($PY -c "print($r_tar + 5)")
    /usr/bin/time -f "%U %S" -o "lammps-s$s.cpu" "$LMP" -in "$here/lammps/in.analysis" \
      -log "lammps-s$s.log" -screen none -var dir "$here/lammps" -var data "lammps-s$s.data" \
      -var t_end "$T_END" -var frame_start "$FRAME_START" -var exit_r "$exit_r" \
      -var frames "lammps-s$s.frames" -var exits "lammps-s$s.exits" -var clip "$CLIP" -var hertz "$law_var" || die "LAMMPS failed on seed $s (lammps-s$s.log)"
    /usr/bin/time -f "%U %S" -o "convert-s$s.cpu" $PY "$here/lammps/dump_to_h5md.py" --jet "jet-s$s.h5" \
      --wall wall.h5 --frames "lammps-s$s.frames" --exits "lammps-s$s.exits" --log "lammps-s$s.log" \
      -o "lammps-s$s.h5" || die "converting seed $s failed"
    [ "$KEEP_DUMPS" = 1 ] || rm -f "lammps-s$s.frames" "lammps-s$s.exits"
  fi
  echo "seed $s: LAMMPS $(cpu "lammps-s$s.cpu") s CPU, conversion $(cpu "convert-s$s.cpu") s"
done

# The blocks: BLOCKS consecutive windows of whole frames (meshstats, inclusive) covering
# [TMIN, TMAX]; scatter's end at the next block's start less half a step.
mapfile -t blocks < <($PY - "$TMIN" "$TMAX" "$BLOCKS" "$DT" <<'PY'
import math, sys
lo, hi, n, dt = float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
edges = [lo + (hi - lo) * k / n for k in range(n + 1)]
for k in range(n):
    a, b = math.ceil(edges[k]), edges[k + 1]
    last = k == n - 1
    print(f"{a:g} {b if last else math.ceil(b) - 1:g} {b if last else math.ceil(b) - dt / 2:g}")
PY
)
win=(--tmin "$TMIN" --tmax "$TMAX")
for e in demrun lammps; do
  files=(); for s in $seeds; do files+=("$e-s$s.h5"); done
  "$BIN/meshstats" "${files[@]}" "${win[@]}" -o "$e.mesh.h5" 2> "$e.mesh.log" || { cat "$e.mesh.log" >&2; die "meshstats ($e) failed"; }
  sed "s/^/$e: /" "$e.mesh.log"
  "$BIN/scatter" "${files[@]}" "${win[@]}" -o "$e.scatter.h5" || die "scatter ($e) failed"
  for s in $seeds; do
    "$BIN/meshstats" "$e-s$s.h5" "${win[@]}" -o "$e-s$s.mesh.h5" 2>/dev/null || die "meshstats ($e, seed $s) failed"
    for b in "${blocks[@]}"; do
      read -r b0 b1 b2 <<< "$b"
      "$BIN/meshstats" "$e-s$s.h5" --tmin "$b0" --tmax "$b1" -o "$e-s$s-b$b0.mesh.h5" 2>/dev/null \
        || die "meshstats ($e, seed $s, block [$b0, $b1]) failed"
      "$BIN/scatter" "$e-s$s.h5" --tmin "$b0" --tmax "$b2" -o "$e-s$s-b$b0.scatter.h5" \
        || die "scatter ($e, seed $s, block [$b0, $b2]) failed"
    done
  done
done
echo "blocks: $(printf "[%s] " "${blocks[@]}" | sed 's/ \([^ ]*\) [^ ]*]/, \1]/g')"

echo
echo "== demrun (velocity Verlet$([ "$CLIP" = 1 ] && echo ", --clip")$([ "$LAW" = hertz ] && echo ", Hertz-Mindlin")) against LAMMPS =="
seedfiles() { for s in $seeds; do printf "%s " "$1-s$s.mesh.h5"; done; }
blockfiles() { for s in $seeds; do for b in "${blocks[@]}"; do printf "%s " "$1-s$s-b${b%% *}.$2.h5"; done; done; }
# shellcheck disable=SC2046
$PY "$here/lammps/compare.py" --a-name demrun --a-mesh demrun.mesh.h5 --a-seeds $(seedfiles demrun) \
  --a-scatter demrun.scatter.h5 --a-blocks $(blockfiles demrun mesh) --a-block-scatter $(blockfiles demrun scatter) \
  --b-name LAMMPS --b-mesh lammps.mesh.h5 --b-seeds $(seedfiles lammps) --b-scatter lammps.scatter.h5 \
  --b-blocks $(blockfiles lammps mesh) --b-block-scatter $(blockfiles lammps scatter) -o "$OUT"
echo "written: $OUT.tsv, $OUT.md, $OUT.png, $OUT.diff.png"
