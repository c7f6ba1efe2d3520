#!/usr/bin/env bash
# --config FILE (lib/cli/config.cpp): a key that names no option is refused with one line naming
# it and the nearest option (exit 1, no output); keys take '_' for '-' (t_end = --t-end); a
# [SUBCOMMAND] section of fitkin sets that subcommand's options, an unknown section is refused;
# and each tool's own /parameters/<tool> record, written out as a config, is accepted and repeats
# the run: the same datasets, bit for bit.
# usage: config.sh BIN_DIR WORK_DIR PYTHON
source "$(dirname "$0")/common.sh"
J="$bin/jetgen"; W="$bin/wallgen"; D="$bin/demrun"; M="$bin/meshstats"; S="$bin/scatter"; F="$bin/fitkin"

# refused CONFIG_TEXT WANT TOOL ARGS...: TOOL ARGS --config c.toml exits 1 with one stderr line
# "tool: --config c.toml: ..." that holds WANT, and leaves no out.h5.
refused() {
  local text=$1 want=$2; shift 2
  printf '%s\n' "$text" > c.toml
  rm -f out.h5
  "$@" --config c.toml >stdout.txt 2>stderr.txt; local st=$?
  local tool; tool=$(basename "$1")
  if [ "$st" != 1 ]; then bad "exit $st, wanted 1: config '$text' for $*"; cat stderr.txt; return; fi
  [ "$(wc -l <stderr.txt)" = 1 ] || { bad "stderr is not one line: config '$text' for $*"; cat stderr.txt; return; }
  grep -q "^$tool: --config c.toml: " stderr.txt || { bad "no '$tool: --config c.toml: ' prefix: $(cat stderr.txt)"; return; }
  grep -qF -- "$want" stderr.txt || { bad "stderr lacks \"$want\": $(cat stderr.txt)"; return; }
  [ ! -e out.h5 ] || { bad "output left behind: config '$text' for $*"; return; }
  ok
}

"$J" --diameter 4 --length 3 --fill 0.8 --seed 7 -o jet.h5 && "$W" --diameter 5 --jitter 0.05 --seed 4 -o wall.h5 \
  || { bad "cannot make the scene"; summary "cli config"; exit 1; }
jet=(--diameter 4 --length 3)
run=(--jet jet.h5 --wall wall.h5 --progress none)

# --- unknown keys and sections -----------------------------------------------------------------
refused 'fil = 0.5' "unknown key 'fil' (did you mean 'fill'?)" "$J" "${jet[@]}" -o out.h5
refused 'colour = "red"' "unknown key 'colour'" "$J" "${jet[@]}" -o out.h5
refused $'[section]\nfill = 0.5' "unknown section [section]" "$J" "${jet[@]}" -o out.h5
refused 'diamter = 5' "(did you mean 'diameter'?)" "$W" -o out.h5
refused 't_ends = 2' "unknown key 't_ends' (did you mean 't_end'?)" "$D" "${run[@]}" -o out.h5
refused 'frame-dtt = 2' "(did you mean 'frame-dt'?)" "$D" "${run[@]}" -o out.h5
refused 'tmn = 1' "(did you mean 'tmin'?)" "$M" jet.h5 -o out.h5
refused 'binz = 4' "(did you mean 'bins'?)" "$S" jet.h5 -o out.h5
refused $'[ebar]\nmuu = 0.2' "unknown key 'ebar.muu' (did you mean 'mu'?)" "$F" ebar --e 0.75 --mu 0.2
refused $'[ebr]\nmu = 0.2' "unknown section [ebr] (did you mean [ebar]?" "$F" ebar --e 0.75
refused 'muu = 0.2' "unknown key 'muu' (did you mean 'mu'?)" "$F" ebar --e 0.75
refused 't_c = 0.1' "unknown key 't_c'" "$J" "${jet[@]}" -o out.h5   # demrun's derived key, not jetgen's

# --- '_' for '-', flags, lists -------------------------------------------------------------------
printf 't_end = 2\nframe_dt = 0.5\nvirial = true\ngravity = [0, 0, -0.5]\n' > c.toml
"$D" "${run[@]}" --config c.toml -o under.h5 2>stderr.txt || { bad "demrun refuses t_end, frame_dt, virial, gravity"; cat stderr.txt; }
"$py" - <<'PY' && ok || bad "t_end = 2 (and frame_dt, virial, gravity) did not set the options"
import h5py
p = h5py.File("under.h5")["parameters/demrun"].attrs
assert p["t_end"] == 2 and p["frame_dt"] == 0.5 and p["virial"] == 1 and list(p["gravity"]) == [0, 0, -0.5], dict(p)
PY
printf 't_end = 2\n' > c.toml
"$D" "${run[@]}" --config c.toml --t-end 1 -o under.h5 2>/dev/null
"$py" -c 'import h5py; assert h5py.File("under.h5")["parameters/demrun"].attrs["t_end"] == 1' && ok \
  || bad "the command line does not override t_end = 2"

# --- fitkin: sections, and keys outside them for the subcommand given ---------------------------
printf 'e = 0.75\nmu = 0.2\n' > flat.toml
[ "$("$F" ebar --config flat.toml 2>&1)" = 0.6158407346410207 ] && ok || bad "fitkin ebar ignores a flat config"
[ "$("$F" --config flat.toml ebar --full 2>&1)" = 0.5670641062348785 ] && ok || bad "fitkin --config before ebar"
printf '[theory]\ne = 0.5\nphi = [0.1, 0.3]\n\n[ebar]\ne = 0.75\nmu = 0.2\n' > all.toml
[ "$("$F" ebar --config all.toml 2>&1)" = 0.6158407346410207 ] && ok || bad "fitkin ebar ignores its [ebar] section"
"$F" theory --config all.toml >theory.txt 2>&1 && [ "$(wc -l <theory.txt)" = 3 ] \
  && [ "$(cut -f1 theory.txt | tail -2 | tr '\n' ' ')" = "0.1 0.3 " ] && ok || bad "fitkin theory ignores its [theory] section"
"$F" theory --e 0.5 --phi 0.1,0.3 >direct.txt && cmp -s theory.txt direct.txt && ok \
  || bad "fitkin theory from [theory] differs from the same options on the command line"

# --- a run repeated from its own record ---------------------------------------------------------
# record FILE TOOL OUT: /parameters/TOOL of FILE written as a config, every attribute as it is.
record() {
  "$py" - "$@" <<'PY'
import sys, h5py, numpy as np
path, tool, out = sys.argv[1:]
def value(v):
    if isinstance(v, bytes):
        v = v.decode()
    if isinstance(v, str):
        return "'" + v + "'" if '"' in v else '"' + v + '"'
    if isinstance(v, np.ndarray):
        return "[" + ", ".join(value(x) for x in v.tolist()) + "]"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return repr(float(v))
with h5py.File(path) as f, open(out, "w") as o:
    for k, v in f["parameters/" + tool].attrs.items():
        o.write(f"{k} = {value(v)}\n")
PY
}
# same A B TOOL: every dataset of A and B equal, bit for bit, and /parameters/TOOL too but for
# the command line (and demrun's dt_rule: "given", since the record gives dt).
same() {
  "$py" - "$@" <<'PY'
import sys, h5py, numpy as np
a, b, tool = sys.argv[1:]
def datasets(f):
    out = {}
    f.visititems(lambda n, o: out.__setitem__(n, o[()]) if isinstance(o, h5py.Dataset) else None)
    return out
with h5py.File(a) as fa, h5py.File(b) as fb:
    da, db = datasets(fa), datasets(fb)
    assert da.keys() == db.keys(), set(da) ^ set(db)
    for k in da:
        x, y = np.asarray(da[k]), np.asarray(db[k])
        eq = np.array_equal(x, y, equal_nan=True) if x.dtype.kind == "f" else np.array_equal(x, y)
        assert eq, k
    pa, pb = (dict(f["parameters/" + tool].attrs) for f in (fa, fb))
    for p in (pa, pb):
        p.pop("command_line"); p.pop("dt_rule", None)
    assert pa.keys() == pb.keys(), set(pa) ^ set(pb)
    for k in pa:
        assert np.array_equal(np.asarray(pa[k]), np.asarray(pb[k])), (k, pa[k], pb[k])
PY
}
# replay FILE TOOL CMD...: CMD --config (FILE's record) -o again.h5 succeeds, names the ignored
# keys in a note, and makes a file the same as FILE.
replay() {
  local file=$1 tool=$2; shift 2
  record "$file" "$tool" rec.toml || { bad "cannot write the record of $file"; return; }
  rm -f again.h5
  "$@" --config rec.toml -o again.h5 >stdout.txt 2>stderr.txt \
    || { bad "$tool does not accept its own record ($file): $(cat stderr.txt)"; return; }
  grep -q "^$tool: note: --config rec.toml: ignored as recorded values that are not options: .*command_line" stderr.txt \
    || { bad "$tool names no ignored keys: $(cat stderr.txt)"; return; }
  same "$file" again.h5 "$tool" && ok || bad "$tool repeated from its record ($file) differs"
}

replay jet.h5 jetgen "$J"
"$J" --area 12 --aspect 2 --count 40 --fill 0.9 --seed 2 --speed 0.5 --gap 2 -o ellipse.h5
replay ellipse.h5 jetgen "$J"
replay wall.h5 wallgen "$W"
"$D" "${run[@]}" --t-end 12 --frame-dt 1 --mu 0.2 --virial -o traj.h5
replay traj.h5 demrun "$D" "${run[@]}"
grep -q "t_c" stderr.txt && grep -q "dt_max" stderr.txt && ok || bad "demrun's note does not name t_c and dt_max"
# --e, --margin-z (recorded as z_min), --zone-radius and friction off: the record repeats them too
"$D" "${run[@]}" --t-end 6 --e 0.6 --margin-z 2 --zone-radius 6.5 --kt 50 --float32 -o traj2.h5
replay traj2.h5 demrun "$D" "${run[@]}"
[ -f again.h5 ] && "$py" -c 'import h5py; assert h5py.File("again.h5")["parameters/demrun"].attrs["z_min"] == -2' && ok \
  || bad "z_min of the record does not set --margin-z"
# no wall and no zone: zone_radius = inf and z_min = -inf are recorded, and ignored
"$D" --jet jet.h5 --progress none --t-end 1 -o free.h5
replay free.h5 demrun "$D" --jet jet.h5 --progress none
"$M" traj.h5 --tmin 1 --tmax 12 --c-max 5 -o mesh.h5 2>/dev/null
replay mesh.h5 meshstats "$M" traj.h5
"$S" traj.h5 --bins 12 -o scat.h5
replay scat.h5 scatter "$S" traj.h5
"$F" eos mesh.h5 -o eos.h5
replay eos.h5 fitkin "$F" eos mesh.h5
"$py" - <<'PY' || bad "cannot write the scatter outputs for fitkin psi0"
import h5py, numpy as np
for i, X in enumerate([0.5, 1.0, 2.0, 3.0]):
    with h5py.File(f"sx{i}.h5", "w") as f:
        f.create_group("h5md").attrs["version"] = [1, 1]
        f["scatter/X"] = X
        f["scatter/psi0"] = np.sqrt(1.25**2 * (1 - np.exp(-0.49 * X * X / 1.25**2))) + 0.05 + 0.01 * (-1) ** i
        f["scatter/psi0_sem"] = 0.01
        f.attrs["complete"] = np.int64(1)
PY
"$F" psi0 sx0.h5 sx1.h5 sx2.h5 sx3.h5 --points 50 -o fit.h5
replay fit.h5 fitkin "$F" psi0 sx0.h5 sx1.h5 sx2.h5 sx3.h5

summary "cli config"
