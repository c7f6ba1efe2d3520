# Sourced by the tests/cli scripts (usage: SCRIPT BIN_DIR WORK_DIR PYTHON): a fresh work folder,
# the tools' folder as an absolute path, Debian's python, and pass/fail counters.
set -u
bin=$(cd "$1" && pwd); work=$2; py=${3:-/usr/bin/python3}
rm -rf "$work"; mkdir -p "$work"; cd "$work" || exit 1
pass=0; fail=0
ok()  { pass=$((pass + 1)); }
bad() { fail=$((fail + 1)); echo "FAIL: $*"; }
# The last line of a script: prints the counts and sets the exit status.
summary() { echo "$1: $pass passed, $fail failed"; [ "$fail" = 0 ]; }

# A refusal: exit STATUS, one stderr line matching PATTERN, no out.h5 and no temporary left.
# (Scripts whose refusals need other checks define their own expect after sourcing this.)
expect() {  # STATUS PATTERN CMD...: exit status, one stderr line matching PATTERN, no out.h5
  local want=$1 pat=$2; shift 2
  rm -f out.h5
  "$@" >/dev/null 2>stderr.txt; local got=$?
  [ "$got" = "$want" ] || { bad "exit $got, wanted $want: $*"; cat stderr.txt; return; }
  [ "$(wc -l <stderr.txt)" = 1 ] || { bad "stderr is not one line: $*"; cat stderr.txt; return; }
  grep -q -- "$pat" stderr.txt || { bad "stderr lacks '$pat': $*"; cat stderr.txt; return; }
  [ ! -e out.h5 ] || { bad "output left behind: $*"; return; }
  [ -z "$(ls -A | grep '\.tmp\.')" ] || { bad "temporary left behind: $*"; return; }
  ok
}
# same A B: every dataset of A and B equal, bit for bit
same() {
  "$py" - "$@" <<'PY'
import sys, h5py, numpy as np
def data(path):
    out = {}
    with h5py.File(path) as f:
        f.visititems(lambda n, o: out.__setitem__(n, o[()]) if isinstance(o, h5py.Dataset) and not n.startswith("parameters") else None)
    return out
a, b = data(sys.argv[1]), data(sys.argv[2])
assert a.keys() == b.keys(), a.keys() ^ b.keys()
for k in a:
    assert np.array_equal(a[k], b[k]), f"{k} differs"
PY
}
