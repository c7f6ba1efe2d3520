#!/usr/bin/env bash
# Usage a user meets before any run: seeds outside what /parameters records exactly are refused
# with the range in plain digits; fitkin ebar refuses an e_bar outside [0, 1], each subcommand's
# --help shows its own example, an unknown subcommand is named with the valid ones, --phi's
# range is the same in the validator and in the theory; the pipelines' plot scripts answer a
# missing file, a missing output folder or the wrong kind of file with one line and exit 1.
# usage: usage.sh BIN_DIR WORK_DIR PYTHON
src=$(cd "$(dirname "$0")/../.." && pwd)
source "$(dirname "$0")/common.sh"
J="$bin/jetgen"; W="$bin/wallgen"; D="$bin/demrun"; M="$bin/meshstats"; S="$bin/scatter"; F="$bin/fitkin"

# expect STATUS WANT CMD...: the exit status, and on failure one stderr line "name: ..." (name:
# the command's file name, or the script's for "$py SCRIPT") holding WANT; no out.h5 / out.png.
expect() {
  local want=$1 text=$2; shift 2
  rm -f out.h5 out.png
  "$@" >stdout.txt 2>stderr.txt; local got=$?
  local tool; tool=$(basename "$1"); [ "$1" = "$py" ] && tool=$(basename "$2")
  if [ "$got" != "$want" ]; then bad "exit $got, wanted $want: $*"; head -c 600 stderr.txt; return; fi
  if [ "$want" != 0 ]; then
    [ "$(wc -l <stderr.txt)" = 1 ] || { bad "stderr is not one line: $*"; head -c 600 stderr.txt; return; }
    grep -q "^$tool: " stderr.txt || { bad "stderr does not start with '$tool: ': $*: $(cat stderr.txt)"; return; }
    grep -qF -- "$text" stderr.txt || { bad "stderr lacks \"$text\": $*: $(cat stderr.txt)"; return; }
    [ ! -e out.h5 ] && [ ! -e out.png ] || { bad "output left behind: $*"; return; }
  fi
  [ -z "$(ls -A | grep '\.tmp')" ] || { bad "temporary file left behind: $*"; return; }
  ok
}

# --- seeds: [0, 2^63 - 1], recorded as given ---------------------------------------------------
max=9223372036854775807
for t in "$J" "$W"; do
  args=(--diameter 4); [ "$t" = "$J" ] && args+=(--length 3)
  expect 1 "out of range [0, $max]" "$t" "${args[@]}" --seed 99999999999999999999999 -o out.h5
  expect 1 "out of range [0, $max]" "$t" "${args[@]}" --seed 9223372036854775808 -o out.h5
  expect 1 "out of range [0, $max]" "$t" "${args[@]}" --seed -1 -o out.h5
  [ "$(wc -c <stderr.txt)" -lt 120 ] && ok || bad "the --seed -1 message is not short: $(cat stderr.txt)"
  expect 1 "not an integer in [0, $max]" "$t" "${args[@]}" --seed 1.5 -o out.h5
  printf 'seed = 99999999999999999999999\n' > seed.toml
  expect 1 "out of range [0, $max]" "$t" "${args[@]}" --config seed.toml -o out.h5
  expect 0 "" "$t" "${args[@]}" --seed "$max" -o big.h5
  expect 0 "" "$t" "${args[@]}" --seed 0 -o zero.h5
  "$py" - "$(basename "$t")" "$max" <<'PY' && ok || bad "$t does not record the seed given"
import sys, h5py
tool, big = sys.argv[1], int(sys.argv[2])
assert int(h5py.File("big.h5")[f"parameters/{tool}"].attrs["seed"]) == big
assert int(h5py.File("zero.h5")[f"parameters/{tool}"].attrs["seed"]) == 0
PY
done
expect 0 "" "$t" --help
grep -qF "[0, $max]" stdout.txt && ok || bad "--help does not give the seed's range"

# --- fitkin ebar: e_bar outside [0, 1] is refused -----------------------------------------------
expect 1 "outside [0, 1]" "$F" ebar --e 0.75 --mu 5
grep -q "e_bar" stderr.txt && grep -q "105.396" stderr.txt && ok || bad "the ebar refusal does not give the value"
expect 1 "outside [0, 1]" "$F" ebar --e 0.75 --mu 0.5         # 1.08: past the expansion's range
expect 1 "outside [0, 1]" "$F" ebar --e 0.1 --mu 0.2          # -0.034
expect 0 "" "$F" ebar --e 0.75 --mu 0.2
[ "$(cat stdout.txt)" = 0.6158407346410207 ] && ok || bad "fitkin ebar --e 0.75 --mu 0.2 is not 0.6158407346410207"
expect 0 "" "$F" ebar --e 0.75 --mu 0.46                      # 0.982, inside
expect 0 "" "$F" ebar --e 0.75 --mu 5 --full                  # the full value holds at any mu
"$py" -c "import sys; v = float(open('stdout.txt').read()); assert 0 <= v <= 0.75, v" && ok \
  || bad "fitkin ebar --full --mu 5 is not in [0, e]"

# --- fitkin: each subcommand's --help shows its own example, which runs -------------------------
for sub in theory ebar psi0 eos viscosity yield; do
  "$F" "$sub" --help >help.txt 2>&1 || bad "fitkin $sub --help failed"
  ex=$(grep -A1 '^Example:' help.txt | tail -1 | sed 's/^ *//')
  case "$ex" in "fitkin $sub "*) ok ;; *) bad "fitkin $sub --help shows the example '$ex'" ;; esac
  if [ "$sub" = theory ] || [ "$sub" = ebar ]; then
    read -ra words <<<"$ex"
    "$bin/${words[0]}" "${words[@]:1}" >/dev/null 2>&1 && ok || bad "the example of fitkin $sub fails: $ex"
  fi
done
"$F" --help | grep -q '^Example:' && ok || bad "fitkin --help has no example"

# --- fitkin: an unknown subcommand ---------------------------------------------------------------
expect 2 "unknown subcommand 'fly'" "$F" fly
grep -q "theory, ebar, psi0, eos, viscosity, yield" stderr.txt && ok || bad "fitkin fly does not list the subcommands"
expect 2 "unknown subcommand 'ebr' (did you mean 'ebar'?)" "$F" ebr --e 0.75 --mu 0.2
expect 2 "a subcommand is required: one of theory, ebar" "$F"
expect 2 "not expected" "$F" ebar --e 0.75 --mu 0.2 fly   # after a subcommand: an extra argument

# --- fitkin theory --phi: the range [0, 0.64) everywhere ----------------------------------------
expect 1 "0.65 is out of range [0, 0.64)" "$F" theory --e 0.5 --phi 0.65
expect 1 "[0, 0.64)" "$F" theory --e 0.5 --phi 0.64
expect 1 "[0, 0.64)" "$F" theory --e 0.5 --phi -0.1
expect 0 "" "$F" theory --e 0.5 --phi 0,0.6399
"$F" theory --help >help.txt; grep -qF '0.64]' help.txt && bad "fitkin theory --help gives --phi a closed range" || ok

# --- pipelines/plot_*.py: one line and exit 1 on a missing file, folder, or kind of file --------
"$J" --diameter 4 --length 3 --fill 0.8 --seed 7 -o jet.h5 && "$W" --diameter 5 --seed 4 -o wall.h5 \
  && "$D" --jet jet.h5 --wall wall.h5 --t-end 12 --frame-dt 1 --mu 0.2 --virial --progress none -o traj.h5 \
  && "$M" traj.h5 --tmin 1 --tmax 12 -o mesh.h5 2>/dev/null && "$S" traj.h5 -o scat.h5 \
  && "$F" eos mesh.h5 -o eos.h5 && "$F" theory --e 0.75 --phi 0.1,0.3 > theory.tsv \
  || { bad "cannot make the files to draw"; summary "cli usage"; exit 1; }
"$py" - <<'PY' || bad "cannot write the accuracy table"
cols = "case observable integrator dt_over_tc dt status value reference error noise cost_s run_wall_s".split()
with open("accuracy.tsv", "w") as f:
    f.write("\t".join(cols) + "\n")
    for integ in ("ab2", "vv"):
        for case, obs in (("collision", "e"), ("collision", "t_c"), ("elastic", "energy_drift"),
                          ("jet", "psi0"), ("jet", "sigma_zz"), ("jet", "T_g")):
            for x in (0.01, 0.02, 0.05):
                f.write("\t".join(map(str, [case, obs, integ, x, x / 10, "ok", 1, 1, x * x, 1e-3, 10 / x, 10 / x])) + "\n")
PY
P="$src/pipelines"
# script + the arguments of a good run (the input files first)
declare -A good=(
  [plot_mesh.py]="mesh.h5"
  [plot_scene.py]="traj.h5"
  [plot_scatter.py]="scat.h5"
  [plot_fitkin.py]="eos eos.h5"
  [plot_studies.py]="fields mesh.h5"
  [plot_accuracy.py]="accuracy.tsv"
)
for script in "${!good[@]}"; do
  read -ra args <<<"${good[$script]}"
  expect 0 "" "$py" "$P/$script" "${args[@]}" -o out.png
  [ -s out.png ] && ok || bad "$script drew nothing"
  expect 1 "no such folder" "$py" "$P/$script" "${args[@]}" -o no-such-folder/out.png
  missing=("${args[@]}"); missing[${#missing[@]}-1]=missing.h5
  expect 1 "missing.h5" "$py" "$P/$script" "${missing[@]}" -o out.png
done
expect 1 "cannot write" "$py" "$P/plot_mesh.py" mesh.h5 -o out.nosuchformat
expect 1 "not a trajectory" "$py" "$P/plot_scene.py" mesh.h5 -o out.png
expect 1 "not a trajectory" "$py" "$P/plot_scene.py" eos.h5 -o out.png
expect 0 "" "$py" "$P/plot_scene.py" jet.h5 wall.h5 -o out.png
expect 1 "not a meshstats output" "$py" "$P/plot_mesh.py" traj.h5 -o out.png
expect 1 "not a scatter output" "$py" "$P/plot_scatter.py" mesh.h5 -o out.png
expect 1 "not a fitkin eos output" "$py" "$P/plot_fitkin.py" eos mesh.h5 -o out.png
expect 1 "theory.tsv" "$py" "$P/plot_accuracy.py" theory.tsv -o out.png

summary "cli usage"
