#!/usr/bin/env bash
# demrun's contact laws (--normal, --tangential; lib/dem/laws.cpp): the defaults are the runs of
# before the options, bit for bit and record for record; a combination that is not compiled and
# --e with Hertz are refused (exit 2, one line, no file); a Hertz-Mindlin run records its law,
# resumes bitwise, gives the same bits on 2 threads, refuses a changed law on --resume (exit 2)
# and is repeated bitwise from its record through --config; the studies' cost model prices a
# run by demrun's own dt for its law.
# usage: laws.sh BIN_DIR WORK_DIR PYTHON
src=$(cd "$(dirname "$0")/../.." && pwd)
source "$(dirname "$0")/common.sh"
# attrs FILE: /parameters/demrun as KEY=VALUE lines
attrs() {
  "$py" -c 'import sys, h5py
for k, v in h5py.File(sys.argv[1])["parameters/demrun"].attrs.items():
    print(f"{k}={v.decode() if isinstance(v, bytes) else v}")' "$1"
}
D="$bin/demrun"
"$bin/jetgen" --diameter 4 --length 40 --fill 0.9 --seed 4 -o jet.h5 || exit 1
"$bin/wallgen" --diameter 9 -o wall.h5 || exit 1
run=(--jet jet.h5 --wall wall.h5 --progress none)

# The defaults: Hooke with Cundall-Strack friction, or none at --mu 0, recorded as before.
"$D" "${run[@]}" --t-end 3 -o default.h5 && "$D" "${run[@]}" --t-end 3 --normal hooke --tangential cundall-strack -o named.h5 \
  || bad "hooke runs failed"
same default.h5 named.h5 && ok || bad "--normal hooke --tangential cundall-strack differs from the default"
attrs default.h5 >default.txt
grep -qE '^(normal|tangential|contact_speed|dt_overlap)=' default.txt && bad "a default run records keys of its own" || ok
grep -qx 'dt_rule=0.02 t_c' default.txt && ok || bad "the default dt rule changed: $(grep dt_rule default.txt)"
"$D" "${run[@]}" --t-end 1 --mu 0 --tangential cundall-strack -o mu0.h5 && "$D" "${run[@]}" --t-end 1 --mu 0 -o mu0b.h5 \
  && same mu0.h5 mu0b.h5 && ok || bad "--mu 0 with --tangential cundall-strack is not the frictionless run"
"$D" "${run[@]}" --t-end 1 --tangential none -o none.h5 && attrs none.h5 >none.txt && grep -qx 'tangential=none' none.txt \
  && "$py" -c 'import sys, h5py; sys.exit("angular_velocity" in h5py.File("none.h5")["particles/grains"])' \
  && ok || bad "--tangential none: recorded or spin-free as it should be"

# Refusals.
expect 2 "not a compiled contact law" "$D" "${run[@]}" --normal hooke --tangential mindlin -o out.h5
expect 2 "not a compiled contact law" "$D" "${run[@]}" --normal hertz --tangential cundall-strack -o out.h5
expect 2 "--e sets eta_n for --normal hooke only" "$D" "${run[@]}" --normal hertz --e 0.7 -o out.h5
expect 1 "stable limit" "$D" "${run[@]}" --normal hertz --dt 0.02 -o out.h5

# Hertz-Mindlin: its record, restart and threads bitwise.
"$D" "${run[@]}" --normal hertz --t-end 6 --virial -o full.h5 && \
"$D" "${run[@]}" --normal hertz --t-end 3 --virial --checkpoint ck.h5 -o half.h5 && \
"$D" --resume ck.h5 --t-end 6 --progress none -o resumed.h5 && \
"$D" "${run[@]}" --normal hertz --t-end 6 --virial --threads 2 -o threads.h5 || bad "hertz runs failed"
attrs full.h5 >hertz.txt
for kv in normal=hertz tangential=mindlin contact_speed=1.0 dt_overlap=0.2 'dt_rule=0.02 t_mode'; do
  grep -qx "$kv" hertz.txt && ok || bad "the Hertz record lacks $kv"
done
"$py" -c 'import h5py, sys
p = h5py.File("full.h5")["parameters/demrun"].attrs
sys.exit(not (0.5 < p["e"] < 1 and 0.1 < p["t_c"] < 1 and p["dt"] < p["dt_max"]))' && ok || bad "Hertz e, t_c or dt out of place"
"$py" -c 'import h5py, sys; sys.exit(not h5py.File("ck.h5")["checkpoint/dormant"][()].sum() > 50)' \
  && ok || bad "no dormant crystal at the checkpoint"
same full.h5 resumed.h5 && ok || bad "the resumed Hertz run differs from the uninterrupted one"
same full.h5 threads.h5 && ok || bad "the 2-thread Hertz run differs from the 1-thread one"
expect 2 "--normal cannot change on --resume" "$D" --resume ck.h5 --normal hooke -o out.h5
expect 2 "--tangential cannot change on --resume" "$D" --resume ck.h5 --tangential none -o out.h5
# A checkpoint whose law is not compiled is bad input (exit 1), named.
cp ck.h5 bad_ck.h5 && "$py" -c 'import h5py
with h5py.File("bad_ck.h5", "r+") as f: f["parameters/demrun"].attrs["normal"] = "stokes"' \
  && expect 1 "bad_ck.h5: /parameters/demrun: --normal stokes with --tangential mindlin is not a compiled contact law" \
       "$D" --resume bad_ck.h5 --progress none -o out.h5
# The guard's limit is the reference overlap of the default dt (here the wall's mode sets dt_max).
"$D" "${run[@]}" --normal hertz --t-end 0.5 --overlap-limit 0.3 -o wide.h5 && attrs wide.h5 >wide.txt \
  && grep -qx 'dt_overlap=0.3' wide.txt && "$py" -c 'import h5py, sys
a, b = (h5py.File(f)["parameters/demrun"].attrs for f in ("full.h5", "wide.h5"))
sys.exit(not b["dt"] < a["dt"])' && ok || bad "--overlap-limit 0.3 does not set dt_overlap and a shorter dt"
# --config with the record repeats the run.
"$py" - full.h5 rec.toml <<'PY'
import sys, h5py, numpy as np
with h5py.File(sys.argv[1]) as f, open(sys.argv[2], "w") as o:
    for k, v in f["parameters/demrun"].attrs.items():
        if isinstance(v, bytes): v = v.decode()
        if isinstance(v, str): o.write(f'{k} = "{v}"\n')
        elif isinstance(v, np.ndarray): o.write(f"{k} = [{', '.join(repr(float(x)) for x in v)}]\n")
        elif isinstance(v, (int, np.integer)): o.write(f"{k} = {int(v)}\n")
        else: o.write(f"{k} = {float(v)!r}\n")
PY
"$D" --jet jet.h5 --wall wall.h5 --progress none --config rec.toml -o again.h5 2>stderr.txt \
  && same full.h5 again.h5 && ok || { bad "the Hertz record through --config does not repeat the run"; cat stderr.txt; }
# The studies' cost model asks demrun for the dt of the runs' law (pipelines/studies_cost.py --bin).
here=$PWD
(cd "$src/pipelines" && "$py" - "$bin" "$here/full.h5" <<'PY') && ok || bad "studies_cost.py's dt is not demrun's"
import sys, h5py, studies_cost as c
bin_dir, hertz_run = sys.argv[1:]
assert c.demrun_dt(bin_dir, "", 0.75) == 0.02 * c.contact_time(0.75)
assert c.demrun_dt(bin_dir, "--normal hertz", 0.75) == h5py.File(hertz_run)["parameters/demrun"].attrs["dt"]
PY
summary "laws cli"
