#!/usr/bin/env bash
# golden.py compares what it reads: an object reference by the path it points to, a string by
# its text. A golden file whose particles_group reference points elsewhere, is NULL, or whose
# string attribute differs fails the check; the unchanged file passes.
# usage: golden_refs.sh BIN_DIR WORK_DIR PYTHON
here=$(cd "$(dirname "$0")/.." && pwd)
source "$(dirname "$0")/common.sh"
# One entry of the real manifest (wall_tiny holds two references and string attributes).
mkdir -p td/golden
cp "$here/../testdata/golden/wall_tiny.h5" td/golden/
"$py" - "$here/../testdata/golden/golden.toml" td/golden/golden.toml <<'PY'
import sys, tomllib
entry = tomllib.loads(open(sys.argv[1]).read())["wall_tiny"]
with open(sys.argv[2], "w") as f:
    f.write("[wall_tiny]\n" + "".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in entry.items()))
PY
check() { "$py" "$here/golden/golden.py" check --bin "$bin" --testdata td --work gw >golden.out 2>&1; }
check && grep -q "1 passed, 0 failed" golden.out && ok || { bad "golden.py fails the unchanged golden"; cat golden.out; }
# edit CODE: run CODE on a copy of the golden file (f: the file), expect a failure naming WHAT.
edit() {
  cp "$here/../testdata/golden/wall_tiny.h5" td/golden/wall_tiny.h5
  "$py" -c "import h5py; f = h5py.File('td/golden/wall_tiny.h5', 'r+'); $1"
  check; st=$?
  [ "$st" = 1 ] && grep -qF -- "$2" golden.out && ok || { bad "golden.py passed a golden with $3 (exit $st)"; cat golden.out; }
}
edit "f['connectivity/wall_links'].attrs.create('particles_group', f['connectivity'].ref, dtype=h5py.ref_dtype)" \
  "/connectivity/wall_links@particles_group: '/particles/wall' != '/connectivity'" "a reference to another object"
edit "f['connectivity/wall_rest_length'].attrs.create('particles_group', h5py.Reference(), dtype=h5py.ref_dtype)" \
  "/connectivity/wall_rest_length@particles_group: '/particles/wall' != '<NULL reference>'" "a NULL reference"
# A string attribute that is not provenance, changed.
edit "f['parameters/wallgen'].attrs['lattice'] = 'square'" \
  "/parameters/wallgen@lattice: 'triangular' != 'square'" "a changed string attribute"
summary "golden refs cli"
