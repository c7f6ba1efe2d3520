#!/usr/bin/env bash
# scatter and fitkin as a user runs them, checked against docs/FORMAT.md: exit codes (0 ok, 1 bad
# input, 2 bad usage), one stderr line "tool: message", and no output (HDF5 nor TSV, nor a
# temporary) on failure. Inputs are synthetic trajectories and meshstats outputs made with h5py.
# usage: analysis_contract.sh BIN_DIR WORK_DIR PYTHON
source "$(dirname "$0")/common.sh"

expect() {
  local want=$1; shift
  rm -f out.h5 out.tsv out.theory.tsv out.curve.tsv
  "$@" >stdout.txt 2>stderr.txt; local got=$?
  local tool; tool=$(basename "$1")
  if [ "$got" != "$want" ]; then bad "exit $got, wanted $want: $*"; cat stderr.txt; return; fi
  if [ "$want" != 0 ]; then
    [ "$(wc -l <stderr.txt)" = 1 ] || { bad "stderr is not one line: $*"; cat stderr.txt; return; }
    grep -q "^$tool: " stderr.txt || { bad "stderr does not start with '$tool: ': $*"; return; }
    [ ! -e out.h5 ] && [ ! -e out.tsv ] || { bad "output left behind: $*"; return; }
  fi
  [ -z "$(ls -A | grep '\.tmp\.')" ] || { bad "temporary file left behind: $*"; return; }
  ok
}

"$py" - <<'PY' || { echo "FAIL: cannot write the synthetic inputs"; exit 1; }
import h5py, numpy as np
rng = np.random.default_rng(4)
def h5md(f):
    g = f.create_group("h5md"); g.attrs["version"] = np.array([1, 1], dtype=np.int32)
def traj(name, seed=1, mu=0.2, scattered=True, n=400, complete=1, dtar=9.0, cone=None):
    with h5py.File(name, "w") as f:
        h5md(f)
        j = f.create_group("parameters/jetgen").attrs
        j["diameter"] = 4.5; j["equivalent_diameter"] = 4.5; j["eccentricity"] = 0.0
        j["seed"] = seed; j["fill"] = 0.9; j["speed"] = 1.0
        f.create_group("parameters/wallgen").attrs["diameter"] = dtar
        d = f.create_group("parameters/demrun").attrs
        d["mu"] = mu; d["e"] = 0.75; d["kn"] = 498.0; d["integrator"] = "ab2"
        if scattered:
            phi = rng.uniform(-np.pi, np.pi, n); psi = rng.uniform(0.8, 1.4, n)
            if cone is not None: psi = np.full(n, cone)
            v = np.stack([np.sin(psi) * np.sin(phi), np.sin(psi) * np.cos(phi), -np.cos(psi)], 1)
            x = np.stack([9.5 * np.sin(phi), 9.5 * np.cos(phi), np.full(n, 0.5)], 1)
            f["scattered/id"] = np.arange(n, dtype=np.int64)
            f["scattered/time"] = rng.uniform(10, 100, n)
            f["scattered/position"] = x; f["scattered/velocity"] = v
        f.attrs["complete"] = np.int64(complete)
def mesh(name, drz=True, mu=0.0):
    with h5py.File(name, "w") as f:
        h5md(f)
        k = 6
        f["mesh/r_edges"] = np.linspace(0, 13.2, k + 1); f["mesh/z_edges"] = np.array([0.0, 5.0])
        vals = dict(n=np.full(k, 0.9), phi=np.linspace(0.5, 0.2, k), T_r=np.full(k, 0.01),
                    T_theta=np.full(k, 0.01), T_z=np.full(k, 0.01), T_g=np.full(k, 0.01),
                    P=np.full(k, 0.05), v_r=np.zeros(k), v_theta=np.zeros(k), v_z=np.zeros(k))
        if drz: vals["D_rz"] = np.full(k, -0.03)
        for key, v in vals.items():
            f["fields/" + key] = v; f["fields/" + key + "_sem"] = np.zeros(k)
        s = np.zeros((k, 3, 3)); s[:, 0, 0] = s[:, 1, 1] = s[:, 2, 2] = 0.05; s[:, 0, 2] = 0.002
        f["fields/sigma"] = s; f["fields/sigma_sem"] = np.zeros((k, 3, 3))
        f.create_group("parameters/demrun").attrs.update(dict(mu=mu, e=0.75))
        f.create_group("parameters/wallgen").attrs["diameter"] = 22.0
        f.attrs["complete"] = np.int64(1)
traj("t1.h5", seed=1); traj("t2.h5", seed=2); traj("tmu.h5", seed=3, mu=0.0)
traj("tnone.h5", scattered=False); traj("tempty.h5", n=0); traj("tinc.h5", complete=0)
for i, X in enumerate([0.5, 1.0, 1.5, 2.0, 3.0, 4.0]):   # psi0(X) with C0 = 1.3, C1 = 0.7, C2 = 0.05
    a = 1.25; p = np.sqrt(a * a * (1 - np.exp(-0.49 * X * X / (a * a)))) + 0.05
    traj(f"x{i}.h5", dtar=4.5 * X, cone=p + 0.003 * rng.standard_normal())
mesh("m.h5"); mesh("mnod.h5", drz=False); mesh("mstrong.h5", mu=1.0)
PY

S="$bin/scatter"; F="$bin/fitkin"
for t in "$S" "$F"; do
  expect 0 "$t" --help
  grep -q "Example" stdout.txt && ok || bad "$t --help has no example"
  expect 0 "$t" --version
  grep -q "granjet" stdout.txt && ok || bad "$t --version does not name granjet"
done
grep -q "<cos n phi>" <("$S" --help) && ok || bad "scatter --help does not say how v_n is normalised"

# scatter
expect 0 "$S" t1.h5 t2.h5 -o out.h5
[ -f out.h5 ] && [ -f out.tsv ] && ok || bad "scatter wrote no .h5 and .tsv"
[ "$(wc -l <out.tsv)" = 2 ] && head -1 out.tsv | grep -q $'^X\teps\t' && ! grep -q '^#' out.tsv && ok \
  || bad "scatter TSV is not one header row and one row"
"$py" - <<'PY' && ok || bad "scatter output lacks the CONTRACT datasets"
import h5py
g = h5py.File("out.h5")["scatter"]
for k in ["psi", "psi0", "psi0_sem", "v_n", "v_n_sem", "counts"]: assert k in g, k
assert g["v_n"].shape == (5,) and list(g["counts"][()]) == [400, 400] and g["psi0_sem"][()] > 0
assert abs(g["X"][()] - 2.0) < 1e-12
PY
expect 0 "$S" t1.h5 --tmin 20 --tmax 80 --bins 12 -o out.h5
expect 2 "$S" -o out.h5                         # no trajectory
expect 2 "$S" t1.h5                             # no -o
expect 2 "$S" t1.h5 --no-such-option -o out.h5
expect 1 "$S" missing.h5 -o out.h5
expect 1 "$S" tnone.h5 -o out.h5                # no /scattered
expect 1 "$S" tempty.h5 -o out.h5               # nothing scattered
expect 1 "$S" tinc.h5 -o out.h5                 # complete != 1
expect 1 "$S" t1.h5 tmu.h5 -o out.h5            # different scenes
grep -q "not the same scene" stderr.txt && ok || bad "scatter: mixed scenes not named"
expect 1 "$S" t1.h5 t1.h5 -o out.h5             # the same seed twice
expect 1 "$S" t1.h5 --tmin 200 -o out.h5        # empty window
expect 1 "$S" t1.h5 --tmin 50 --tmax 40 -o out.h5
for v in nan inf abc; do expect 1 "$S" t1.h5 --tmin "$v" -o out.h5; done
for v in 0 -3 2.5; do expect 1 "$S" t1.h5 --bins "$v" -o out.h5; done
expect 1 "$S" t1.h5 -o no-such-folder/out.h5
expect 1 "$S" m.h5 -o out.h5                    # a mesh file is not a trajectory

# fitkin
expect 2 "$F"                                   # no subcommand
expect 2 "$F" nosuch
expect 0 "$F" theory --e 0.75 --phi 0.1,0.3,0.5
[ "$(wc -l <stdout.txt)" = 4 ] && head -1 stdout.txt | grep -q $'^phi\tchi\tpressure\teta_star' && ok \
  || bad "fitkin theory table header or rows"
expect 2 "$F" theory --phi 0.1                  # no --e
for v in -0.1 1.5 nan; do expect 1 "$F" theory --e "$v" --phi 0.1; done
for v in 0.7 -0.1 0.64 abc; do expect 1 "$F" theory --e 0.75 --phi "$v"; done
expect 0 "$F" ebar --e 0.75 --mu 0.2
grep -q "^0.61584073" stdout.txt && ok || bad "fitkin ebar: $(cat stdout.txt)"
expect 0 "$F" ebar --e 0.75 --mu 0.2 --full
grep -q "^0.56706410" stdout.txt && ok || bad "fitkin ebar --full: $(cat stdout.txt)"
expect 0 "$F" ebar --e 0.75 --mu 0.2 --full --beta0 -1
[ "$(cat stdout.txt)" = 0.75 ] && ok || bad "fitkin ebar --full --beta0 -1: $(cat stdout.txt)"
expect 1 "$F" ebar --e 0.75 --mu 0.2 --full --beta0 1.5
expect 2 "$F" ebar --e 0.75 --mu 0.2 --beta0 0.5          # --beta0 needs --full
expect 0 "$F" ebar --help
grep -q -- "--full" stdout.txt && grep -q "a2 b1/b2" stdout.txt && grep -q -- "--beta0" stdout.txt \
  && ok || bad "fitkin ebar --help does not explain --full and --beta0"
expect 1 "$F" ebar --e 0.75 --mu -1
expect 0 "$F" eos m.h5 -o out.h5
[ -f out.tsv ] && [ -f out.theory.tsv ] && ok || bad "fitkin eos wrote no TSVs"
expect 0 "$F" viscosity m.h5 -o out.h5
expect 0 "$F" yield m.h5 -o out.h5
expect 1 "$F" viscosity mnod.h5 -o out.h5       # no /fields/D_rz
grep -q "D_rz" stderr.txt && ok || bad "fitkin viscosity: missing D_rz not named"
expect 1 "$F" yield mnod.h5 -o out.h5
expect 1 "$F" eos t1.h5 -o out.h5               # a trajectory is not a mesh
expect 1 "$F" eos mstrong.h5 -o out.h5          # mu = 1: e_bar outside [0, 1]
expect 2 "$F" eos m.h5                          # no -o
expect 1 "$F" psi0 t1.h5 -o out.h5              # not a scatter output
"$S" t1.h5 -o s1.h5 2>/dev/null
expect 1 "$F" psi0 s1.h5 -o out.h5              # one X: too few points

# End to end: scatter at six X (one seed each: psi0_sem = 0, so an unweighted fit), then the fit.
for i in 0 1 2 3 4 5; do "$S" x$i.h5 -o sx$i.h5 || bad "scatter x$i.h5"; done
expect 0 "$F" psi0 sx0.h5 sx1.h5 sx2.h5 sx3.h5 sx4.h5 sx5.h5 -o out.h5
[ -f out.tsv ] && [ -f out.curve.tsv ] && ok || bad "fitkin psi0 wrote no TSVs"
"$py" - <<'PY' && ok || bad "fitkin psi0 did not recover C0, C1, C2"
import h5py
g = h5py.File("out.h5")["fit"]
for k, want in [("C0", 1.3), ("C1", 0.7), ("C2", 0.05)]:
    p, e = g[k][()], g[k + "_err"][()]
    assert 0 < e < 0.3 and abs(p - want) < 4 * e, (k, p, e)
assert g["weighted"][()] == 0 and g["covariance"].shape == (3, 3)
PY

# Several seeds per X: the bootstrap over seeds gives errors of the size the covariance gives
# (both from the same scatter of the per-seed psi0), and --sem grains weighs by the per-grain error.
"$py" - <<'PY' || bad "cannot write the seeded psi0 inputs"
import h5py, numpy as np
rng = np.random.default_rng(7)
for i, X in enumerate([0.5, 1.0, 1.5, 2.0, 3.0, 4.0]):
    a = 1.25; p = np.sqrt(a * a * (1 - np.exp(-0.49 * X * X / (a * a)))) + 0.05
    for s in range(5):
        with h5py.File(f"b{i}-{s}.h5", "w") as f:
            f.create_group("h5md").attrs["version"] = np.array([1, 1], dtype=np.int32)
            j = f.create_group("parameters/jetgen").attrs
            j["diameter"] = 4.5; j["equivalent_diameter"] = 4.5; j["eccentricity"] = 0.0; j["seed"] = s
            f.create_group("parameters/wallgen").attrs["diameter"] = 4.5 * X
            d = f.create_group("parameters/demrun").attrs
            d["mu"] = 0.2; d["e"] = 0.75; d["kn"] = 498.0; d["integrator"] = "ab2"
            n = 2000
            phi = rng.uniform(-np.pi, np.pi, n); psi = p + 0.01 * rng.standard_normal() + 0.1 * rng.standard_normal(n)
            f["scattered/id"] = np.arange(n, dtype=np.int64); f["scattered/time"] = rng.uniform(10, 100, n)
            f["scattered/velocity"] = np.stack([np.sin(psi) * np.sin(phi), np.sin(psi) * np.cos(phi), -np.cos(psi)], 1)
            f["scattered/position"] = np.stack([9.5 * np.sin(phi), 9.5 * np.cos(phi), np.full(n, 0.5)], 1)
            f.attrs["complete"] = np.int64(1)
PY
for i in 0 1 2 3 4 5; do "$S" b$i-*.h5 -o sb$i.h5 2>/dev/null || bad "scatter b$i-*.h5"; done
expect 0 "$F" psi0 sb0.h5 sb1.h5 sb2.h5 sb3.h5 sb4.h5 sb5.h5 --bootstrap 400 -o boot.h5
expect 0 "$F" psi0 sb0.h5 sb1.h5 sb2.h5 sb3.h5 sb4.h5 sb5.h5 --sem grains --bootstrap 0 -o grains.h5
expect 1 "$F" psi0 sb0.h5 sb1.h5 sb2.h5 --sem pooled -o bad.h5
"$py" - <<'PY' && ok || bad "the bootstrap or --sem grains gave errors of the wrong size"
import h5py, numpy as np
b, g = h5py.File("boot.h5"), h5py.File("grains.h5")
fb, fg = b["fit"], g["fit"]
assert b["parameters/fitkin"].attrs["sem"] == "seeds" and g["parameters/fitkin"].attrs["sem"] == "grains"
assert fb["weighted"][()] == 1 and fb["bootstrap_failed"][()] == 0
for k, want in [("C0", 1.3), ("C1", 0.7), ("C2", 0.05)]:
    e, eb = fb[k + "_err"][()], fb[k + "_err_bootstrap"][()]
    lo, hi = fb[k + "_bootstrap_16_84"][()]
    assert 0 < eb and 1 / 3 < eb / e < 3, (k, e, eb)
    assert lo < fb[k][()] < hi, (k, lo, fb[k][()], hi)
    assert abs(fb[k][()] - want) < 5 * eb, (k, fb[k][()], eb)
    assert abs(fg[k][()] - want) < 0.3, (k, fg[k][()])
    assert np.isnan(fg[k + "_err_bootstrap"][()])
assert fb["C0"][()] >= fb["C2"][()]
PY

summary "analysis contract"
