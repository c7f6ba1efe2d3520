#!/usr/bin/env bash
# Ranges that tools must agree on. jetgen refuses (one line, exit 1, no file) what demrun would
# refuse: positions beyond 1e6 d (gap + length <= 999999, also for the length --count takes),
# and what it accepts at the edges of its ranges demrun accepts. The psi0 fit's minimum counts
# are one rule: scatter --help states them, and fitkin psi0 accepts and refuses exactly there,
# saying the rule when it refuses.
# usage: ranges.sh BIN_DIR WORK_DIR PYTHON
source "$(dirname "$0")/common.sh"
J="$bin/jetgen"; D="$bin/demrun"; S="$bin/scatter"; F="$bin/fitkin"

refused() {  # PATTERN CMD...: exit 1, one stderr line "tool: ..." matching PATTERN, no out.h5
  local pat=$1; shift
  rm -f out.h5
  "$@" >/dev/null 2>stderr.txt; local st=$?
  local tool; tool=$(basename "$1")
  [ "$st" = 1 ] && [ "$(wc -l <stderr.txt)" = 1 ] && grep -q "^$tool: .*$pat" stderr.txt && [ ! -e out.h5 ] \
    && [ -z "$(ls -A | grep '\.tmp\.')" ] && ok || { bad "not refused with '$pat' (exit $st): $*"; cat stderr.txt; }
}
# accepted NAME JETGEN-ARGS...: jetgen writes NAME.h5 and demrun runs it (no target, one short step).
accepted() {
  local name=$1; shift
  "$J" "$@" -o "$name.h5" 2>stderr.txt || { bad "jetgen refused $*"; cat stderr.txt; return; }
  "$D" --jet "$name.h5" --t-end 0.01 --progress none -o "$name.run.h5" 2>stderr.txt && ok \
    || { bad "demrun refused what jetgen made with $*"; cat stderr.txt; }
}

# --- jetgen vs demrun's bound on positions (1e6 d) ----------------------------------------------
refused "--gap"    "$J" --diameter 4 --length 3 --gap 1e6 -o out.h5
refused "--gap 999999 with --length 3 is out of range: gap + length must be at most 999999 d" \
                   "$J" --diameter 4 --length 3 --gap 999999 -o out.h5
refused "--length" "$J" --diameter 1 --length 1e6 -o out.h5
refused "gap + length = 999999 d" "$J" --diameter 1.5 --count 35 --gap 999990 --fill 1 -o out.h5
refused "--gap"    "$J" --diameter 4 --length 3 --gap 1e7 -o out.h5
accepted far   --diameter 1 --length 9 --gap 999990          # the highest jet jetgen makes
accepted tall  --diameter 1 --length 999999 --gap 0          # the longest
accepted count --diameter 1.5 --count 30 --gap 999990 --fill 1
accepted fast  --diameter 4 --length 3 --speed 1000          # the fastest
"$py" - <<'PY' && ok || bad "the accepted jets do not reach where the test needs them"
import h5py
z = lambda f: h5py.File(f)["particles/grains/position/value"][0][:, 2].max()
assert 999997 < z("far.h5") <= 1e6 and 999998 < z("tall.h5") <= 1e6 and 999998 < z("count.h5") <= 1e6
PY
"$J" --help >help.txt
grep -q -- "--gap FLOAT:in \[0, 999999\]" help.txt && grep -q "gap + length <= 999999" help.txt && ok \
  || bad "jetgen --help does not state the gap + length bound"

# --- the psi0 fit's minimum counts ----------------------------------------------------------------
# Synthetic trajectories at six X, two seeds each, on the curve psi0(X) with C0 = 1.3, C1 = 0.7,
# C2 = 0.05 (as in analysis_contract.sh); scatter of one seed (psi0_sem = 0) and of two.
"$py" - <<'PY' || { echo "FAIL: cannot write the synthetic trajectories"; exit 1; }
import h5py, numpy as np
rng = np.random.default_rng(4)
def traj(name, seed, dtar, cone, n=200):
    with h5py.File(name, "w") as f:
        f.create_group("h5md").attrs["version"] = np.array([1, 1], dtype=np.int32)
        j = f.create_group("parameters/jetgen").attrs
        j["diameter"] = 4.5; j["equivalent_diameter"] = 4.5; j["eccentricity"] = 0.0
        j["seed"] = seed; j["fill"] = 0.9; j["speed"] = 1.0
        f.create_group("parameters/wallgen").attrs["diameter"] = dtar
        d = f.create_group("parameters/demrun").attrs
        d["mu"] = 0.2; d["e"] = 0.75; d["kn"] = 498.0; d["integrator"] = "ab2"
        phi = rng.uniform(-np.pi, np.pi, n); psi = np.full(n, cone)
        f["scattered/id"] = np.arange(n, dtype=np.int64)
        f["scattered/time"] = rng.uniform(10, 100, n)
        f["scattered/position"] = np.stack([9.5 * np.sin(phi), 9.5 * np.cos(phi), np.full(n, 0.5)], 1)
        f["scattered/velocity"] = np.stack([np.sin(psi) * np.sin(phi), np.sin(psi) * np.cos(phi), -np.cos(psi)], 1)
        f.attrs["complete"] = np.int64(1)
for i, X in enumerate([0.5, 1.0, 1.5, 2.0, 3.0, 4.0]):
    a = 1.25; p = np.sqrt(a * a * (1 - np.exp(-0.49 * X * X / (a * a)))) + 0.05
    for seed in (1, 2):
        traj(f"x{i}s{seed}.h5", seed, 4.5 * X, p + 0.003 * rng.standard_normal())
PY
for i in 0 1 2 3 4 5; do
  "$S" "x${i}s1.h5" -o "one$i.h5" 2>/dev/null || bad "scatter x${i}s1.h5"
  "$S" "x${i}s1.h5" "x${i}s2.h5" -o "two$i.h5" 2>/dev/null || bad "scatter x${i}s1.h5 x${i}s2.h5"
done
# The counts scatter --help states ...
help=$("$S" --help | tr '\n' ' ')
distinct=$(sed -n 's/.*fitkin psi0 fits psi0(X) to scatter outputs at \([0-9]*\) or more distinct X.*/\1/p' <<<"$help")
weighted=$(sed -n 's/.*distinct X, \([0-9]*\) or more in all where each pools 2 or more seeds.*/\1/p' <<<"$help")
single=$(sed -n 's/.*weighted fit), \([0-9]*\) where one has a single seed.*/\1/p' <<<"$help")
[ "$distinct" = 3 ] && [ "$weighted" = 4 ] && [ "$single" = 5 ] && ok \
  || bad "scatter --help does not state the psi0 fit's counts 3, 4, 5 (got '$distinct' '$weighted' '$single')"
files() { local p=$1 n=$2 k; for ((k = 0; k < n; k++)); do printf '%s ' "$p$k.h5"; done; }
# ... are where fitkin psi0 starts to accept (4 outputs of two seeds each, a weighted fit; 5 of
# one seed), and its refusal says the rule.
refused "3 or more distinct X, 4 or more in all (4 where every psi0_sem > 0, .*; 5 where one is 0, .*) (got 3 at 3 X)" \
  "$F" psi0 $(files two 3) -o out.h5
rm -f out.h5; "$F" psi0 $(files two 4) -o out.h5 2>stderr.txt && [ -e out.h5 ] && ok \
  || { bad "fitkin psi0 refuses 4 outputs of two seeds"; cat stderr.txt; }
"$py" -c "import h5py; assert h5py.File('out.h5')['fit/weighted'][()] == 1" && ok || bad "the fit of two-seed outputs is not weighted"
refused "3 or more distinct X, 5 or more in all .* (got 4 at 4 X)" "$F" psi0 $(files one 4) -o out.h5
refused "3 or more distinct X, 5 or more in all .* (got 4 at 4 X)" "$F" psi0 $(files two 3) one3.h5 -o out.h5
rm -f out.h5; "$F" psi0 $(files one 5) -o out.h5 2>stderr.txt && [ -e out.h5 ] && ok \
  || { bad "fitkin psi0 refuses 5 outputs of one seed"; cat stderr.txt; }
# enough outputs, but at too few distinct X
cp two0.h5 dup0.h5; cp two1.h5 dup1.h5
refused "3 or more distinct X, 4 or more in all .* (got 4 at 2 X)" "$F" psi0 two0.h5 two1.h5 dup0.h5 dup1.h5 -o out.h5

summary "ranges"
