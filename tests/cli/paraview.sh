#!/usr/bin/env bash
# ParaView's XDMF Reader reads the sidecar pipelines/xdmf.py writes: its frame 1 is the
# trajectory's frame 1 (positions and velocities). Without a working pvbatch (Debian:
# python3-paraview) the test is skipped (exit 77), visibly.
# usage: paraview.sh BIN_DIR WORK_DIR PYTHON   (PVBATCH: the program, default pvbatch)
src=$(cd "$(dirname "$0")/../.." && pwd)
source "$(dirname "$0")/common.sh"
pvbatch=${PVBATCH:-pvbatch}
if ! command -v "$pvbatch" >/dev/null || ! "$pvbatch" --version >/dev/null 2>&1; then
  echo "paraview.sh: $pvbatch not installed (Debian: python3-paraview): skipped"
  exit 77
fi
cp "$src/testdata/golden/traj_tiny.h5" traj.h5
"$py" "$src/pipelines/xdmf.py" traj.h5 2>/dev/null && ok || bad "xdmf.py traj_tiny.h5 failed"
cat >pv.py <<'PY'
import sys
import h5py, numpy as np
from paraview.simple import XDMFReader
from paraview import servermanager
from vtk.util.numpy_support import vtk_to_numpy
r = XDMFReader(FileNames=["traj.xmf"])
t = list(r.TimestepValues)
r.UpdatePipeline(time=t[1])
d = servermanager.Fetch(r)
grains = d.GetBlock(0)
x = vtk_to_numpy(grains.GetPoints().GetData())
v = vtk_to_numpy(grains.GetPointData().GetArray("velocity"))
f = h5py.File("traj.h5", "r")
ok = np.allclose(x, f["particles/grains/position/value"][1]) and np.allclose(v, f["particles/grains/velocity/value"][1])
print("paraview: frame 1 matches" if ok else "paraview: frame 1 DIFFERS")
sys.exit(0 if ok else 1)
PY
timeout 300 "$pvbatch" pv.py >pv.txt 2>&1 && grep -q "frame 1 matches" pv.txt && ok || { bad "ParaView's XDMF Reader"; tail -5 pv.txt; }
summary "paraview cli"
