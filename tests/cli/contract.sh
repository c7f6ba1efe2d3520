#!/usr/bin/env bash
# The tools run as a new user runs them, checked against docs/FORMAT.md: exit codes (0 ok, 1 bad
# input, 2 bad usage), one stderr line "tool: message", and no output file (nor temporary) on failure.
# usage: contract.sh BIN_DIR WORK_DIR PYTHON
source "$(dirname "$0")/common.sh"

# expect STATUS CMD...: the exit status, one stderr line "tool: ..." on failure, and no out.h5
# or leftover temporary in the folder unless STATUS is 0.
expect() {
  local want=$1; shift
  rm -f out.h5
  "$@" >stdout.txt 2>stderr.txt; local got=$?
  local tool; tool=$(basename "$1")
  if [ "$got" != "$want" ]; then bad "exit $got, wanted $want: $*"; cat stderr.txt; return; fi
  if [ "$want" != 0 ]; then
    [ "$(wc -l <stderr.txt)" = 1 ] || { bad "stderr is not one line: $*"; cat stderr.txt; return; }
    grep -q "^$tool: " stderr.txt || { bad "stderr does not start with '$tool: ': $*"; return; }
    [ ! -e out.h5 ] || { bad "output left behind: $*"; return; }
  fi
  [ -z "$(ls -A | grep '\.tmp\.')" ] || { bad "temporary file left behind: $*"; return; }
  ok
}

J="$bin/jetgen"; W="$bin/wallgen"
for t in "$J" "$W"; do
  ok_args=(--diameter 5); [ "$t" = "$J" ] && ok_args+=(--length 3)
  expect 0 "$t" --help
  grep -q "Example" stdout.txt && ok || bad "$t --help has no example"
  expect 0 "$t" --version
  grep -q "granjet" stdout.txt && ok || bad "$t --version does not name granjet"
  expect 2 "$t" --no-such-option -o out.h5
  expect 2 "$t" --diameter 5              # no -o
  expect 1 "$t" "${ok_args[@]}" -o no-such-folder/out.h5
  expect 1 "$t" "${ok_args[@]}" --config missing.toml -o out.h5
done

# jetgen: every option with bad values.
base=(--diameter 6 --length 5)
expect 0 "$J" "${base[@]}" -o out.h5
[ -f out.h5 ] && ok || bad "jetgen wrote no file"
for v in 1.5 0 -0.1 nan inf abc; do expect 1 "$J" "${base[@]}" --fill "$v" -o out.h5; done
for v in -1 0 nan inf; do expect 1 "$J" --diameter "$v" --length 5 -o out.h5; done
for v in -1 0 nan; do expect 1 "$J" --diameter 6 --length "$v" -o out.h5; done
for v in -1 0 2.5; do expect 1 "$J" --diameter 6 --count "$v" -o out.h5; done
for v in -1 nan 1e9; do expect 1 "$J" "${base[@]}" --speed "$v" -o out.h5; done
for v in -1 nan; do expect 1 "$J" "${base[@]}" --gap "$v" -o out.h5; done
for v in 0.5 nan; do expect 1 "$J" --area 10 --aspect "$v" --length 5 -o out.h5; done
for v in -3 nan; do expect 1 "$J" --area "$v" --length 5 -o out.h5; done
expect 1 "$J" "${base[@]}" --seed -4 -o out.h5
expect 2 "$J" --length 5 -o out.h5                         # no cross-section
expect 2 "$J" --diameter 6 -o out.h5                       # no extent
expect 2 "$J" --diameter 6 --area 3 --length 5 -o out.h5   # both cross-sections
expect 2 "$J" --diameter 6 --length 5 --count 9 -o out.h5  # both extents
expect 2 "$J" --diameter 6 --aspect 2 --length 5 -o out.h5 # aspect without area

# wallgen: every option with bad values.
for v in -1 0 nan; do expect 1 "$W" --diameter "$v" -o out.h5; done
for v in 0 3 nan; do expect 1 "$W" --spacing "$v" -o out.h5; done
for v in -0.1 0.9 nan; do expect 1 "$W" --jitter "$v" -o out.h5; done

# A config file sets options; the command line overrides it; values land in /parameters.
printf 'diameter = 6\nlength = 5\nfill = 0.5\nseed = 9\n' > jet.toml
expect 0 "$J" --config jet.toml --fill 0.7 -o out.h5
"$py" - <<'PY' && ok || bad "config values not in /parameters/jetgen"
import h5py
p = h5py.File("out.h5")["parameters/jetgen"].attrs
assert p["fill"] == 0.7 and p["seed"] == 9 and p["diameter"] == 6, dict(p)
PY
printf 'fill = 7\n' > badfill.toml
expect 1 "$J" --config badfill.toml --diameter 6 --length 5 -o out.h5

# Determinism: the same seed gives the same particles; another seed other vacancies.
"$J" --diameter 8 --length 8 --fill 0.8 --seed 5 -o a.h5 && "$J" --diameter 8 --length 8 --fill 0.8 --seed 5 -o b.h5 \
  && "$J" --diameter 8 --length 8 --fill 0.8 --seed 6 -o c.h5
"$py" - <<'PY' && ok || bad "jetgen is not deterministic in its seed"
import h5py, numpy as np
a, b, c = (h5py.File(f)["particles/grains/position/value"][...] for f in ("a.h5", "b.h5", "c.h5"))
assert np.array_equal(a, b) and a.shape == c.shape and not np.array_equal(a, c)
PY

# The acceptance examples of the foundation issue, read back with h5py.
"$J" --diameter 10 --length 40 --fill 0.9 --seed 3 --speed 1 -o jet.h5 && "$W" --diameter 22 -o wall.h5
"$py" - <<'PY' && ok || bad "jet.h5 / wall.h5 do not read back as H5MD with the expected content"
import h5py, numpy as np
f = h5py.File("jet.h5")
assert list(f["h5md"].attrs["version"]) == [1, 1] and f.attrs["complete"] == 1
x = f["particles/grains/position/value"][0]; v = f["particles/grains/velocity/value"][0]
n = len(x); expected = 0.9 * 2**0.5 * np.pi * 25 * 40
assert abs(n / expected - 1) < 0.06, (n, expected)
assert np.all(np.hypot(x[:, 0], x[:, 1]) <= 5 + 1e-9)
assert np.all(v == [0, 0, -1])
assert list(f["particles/grains/box"].attrs["boundary"]) == ["none"] * 3
w = h5py.File("wall.h5")
y = w["particles/wall/position/value"][0]
assert abs(len(y) / (np.pi * 121 / (3**0.5 / 2)) - 1) < 0.05 and np.all(y[:, 2] == -0.5)
links = w["connectivity/wall_links"][...]
r = np.linalg.norm(y[links[:, 0]] - y[links[:, 1]], axis=1)
assert np.allclose(r, 1) and np.allclose(w["connectivity/wall_rest_length"][...], r)
assert w[w["connectivity/wall_links"].attrs["particles_group"]].name == "/particles/wall"
PY
# (HDF5's h5dump reading every tool's output: tests/cli/h5dump.sh, skipped where it is missing)

# meshstats: usage, bad values, refused inputs, and a run on a trajectory written by h5py.
M="$bin/meshstats"
expect 0 "$M" --help
grep -q "Example" stdout.txt && ok || bad "meshstats --help has no example"
expect 0 "$M" --version
expect 2 "$M" -o out.h5                                   # no trajectory
expect 2 "$M" jet.h5                                      # no -o
expect 1 "$M" missing.h5 -o out.h5
expect 1 "$M" jet.h5 --tmin 0 --tmax 1 -o out.h5          # no virial: needs demrun --virial
grep -q -- "--virial" stderr.txt && ok || bad "meshstats does not ask for demrun --virial"
for v in nan abc; do expect 1 "$M" jet.h5 --tmin "$v" -o out.h5; done
for v in -1 0 nan; do expect 1 "$M" jet.h5 --dz "$v" -o out.h5; done
for v in 0 -2 1.5; do expect 1 "$M" jet.h5 --rings "$v" -o out.h5; done
for v in -5 nan; do expect 1 "$M" jet.h5 --r-tar "$v" -o out.h5; done
"$py" - <<'PY' && ok || bad "could not write the synthetic trajectory"
import h5py, numpy as np
rng = np.random.default_rng(1)
with h5py.File("traj.h5", "w") as f:
    f.create_group("h5md").attrs["version"] = [1, 1]
    for tool, attrs in (("jetgen", dict(diameter=10.0, length=200.0, fill=0.9, seed=3, speed=1.0, gap=1.0)),
                        ("wallgen", dict(diameter=10.0)), ("demrun", dict(mu=0.2, e=0.75))):
        g = f.create_group(f"parameters/{tool}")
        g.attrs.update(attrs)
    n, frames = 500, 4
    x = np.empty((frames, n, 3)); r = 6 * np.sqrt(rng.random((frames, n))); th = 6.283 * rng.random((frames, n))
    x[..., 0], x[..., 1], x[..., 2] = r * np.cos(th), r * np.sin(th), 5 * rng.random((frames, n))
    values = dict(position=x, velocity=rng.normal(size=(frames, n, 3)),
                  virial=np.broadcast_to(np.eye(3), (frames, n, 3, 3)))
    for name, v in values.items():
        g = f.create_group(f"particles/grains/{name}")
        g["value"] = v; g["step"] = np.arange(frames, dtype=np.int64); g["time"] = 60.0 + np.arange(frames)
    f.attrs["complete"] = 1
PY
expect 0 "$M" traj.h5 traj.h5 --tmin 60 --tmax 70 -o out.h5
grep -q "window \[60, 70\]" stderr.txt && ok || bad "meshstats does not print the window"
"$py" - <<'PY' && ok || bad "meshstats output does not follow docs/FORMAT.md"
import h5py, numpy as np
f = h5py.File("out.h5")
assert f.attrs["complete"] == 1
assert np.allclose(f["mesh/r_edges"][...], np.arange(7)) and np.allclose(f["mesh/z_edges"][...], [0, 5])
for k in "n phi v_r v_theta v_z T_r T_theta T_z T_g P D_rz sigma".split():
    assert f[f"fields/{k}"].shape == f[f"fields/{k}_sem"].shape == ((6, 3, 3) if k == "sigma" else (6,)), k
    assert list(f[f"fields/{k}"].attrs["count"]) == [8, 2], k
assert "R" not in f["fields"]
# virial = identity: the contact stress is n I in every ring, whatever the azimuths
assert np.allclose(f["fields/sigma_contact"][...], f["fields/n"][...][:, None, None] * np.eye(3))
assert f["vdf/flatness"].shape == (3,) and f["vdf/f_r"].shape == f["vdf/bins"].shape
assert f["parameters/meshstats"].attrs["tmin"] == 60 and "jetgen" in f["parameters"]
rows = open("out.tsv").read().splitlines()
assert len(rows) == 7 and not any(r.startswith("#") for r in rows)
assert len({len(r.split("\t")) for r in rows}) == 1 and rows[0].split("\t")[:2] == ["ring", "r_in"]
PY
src=$(cd "$(dirname "$0")/../.." && pwd)
"$py" "$src/pipelines/plot_mesh.py" out.h5 -o profiles.png >/dev/null && [ -s profiles.png ] && ok \
  || bad "pipelines/plot_mesh.py cannot draw a meshstats file"

summary "cli contract"
