#!/usr/bin/env bash
# HDF5's own h5dump reads what the tools write: the header of every kind of output (jetgen,
# wallgen, demrun, meshstats, scatter), and wallgen's particles_group reference names
# /particles/wall. Without h5dump (package hdf5-tools) the test is skipped (exit 77), visibly.
# usage: h5dump.sh BIN_DIR WORK_DIR PYTHON   (H5DUMP: the program, default h5dump)
src=$(cd "$(dirname "$0")/../.." && pwd)
source "$(dirname "$0")/common.sh"
h5dump=${H5DUMP:-h5dump}
if ! command -v "$h5dump" >/dev/null; then
  echo "h5dump.sh: $h5dump not installed (Debian: hdf5-tools): skipped"
  exit 77
fi
"$bin/jetgen" --diameter 4 --length 3 --fill 0.8 --seed 7 -o jet.h5 || exit 1
"$bin/wallgen" --diameter 5 -o wall.h5 || exit 1
for f in jet.h5 wall.h5 "$src"/testdata/golden/{traj,mesh,scatter}_tiny.h5; do
  "$h5dump" -H "$f" >dump.txt 2>&1 && grep -q '^HDF5 ".*" {' dump.txt && ok || { bad "h5dump cannot read $f"; head -5 dump.txt; }
done
"$h5dump" -a /connectivity/wall_links/particles_group wall.h5 >ref.txt 2>&1 \
  && grep -q 'GROUP [0-9]* "/particles/wall"' ref.txt && ok || { bad "h5dump: wall_links@particles_group does not name /particles/wall"; cat ref.txt; }
summary "h5dump cli"
