#!/usr/bin/env bash
# The test drivers refuse to pass on nothing: golden.py with an empty manifest and
# fuzz_readers.py with no mutant fail, so a suite that ran nothing cannot look green.
# usage: drivers.sh BIN_DIR WORK_DIR PYTHON
here=$(cd "$(dirname "$0")/.." && pwd)
source "$(dirname "$0")/common.sh"
mkdir -p empty/golden && : > empty/golden/golden.toml
"$py" "$here/golden/golden.py" check --bin "$bin" --testdata empty --work gw >golden.out 2>&1; st=$?
[ "$st" = 1 ] && grep -q "lists no golden file" golden.out && ok || { bad "golden.py passed an empty manifest (exit $st)"; cat golden.out; }
"$py" "$here/fuzz/fuzz_readers.py" --bin "$bin" --work fw --mutants 0 >fuzz.out 2>&1; st=$?
[ "$st" != 0 ] && grep -q -- "--mutants 0: give at least 1" fuzz.out && ok || { bad "fuzz_readers.py passed with no mutant (exit $st)"; cat fuzz.out; }
summary "drivers cli"
