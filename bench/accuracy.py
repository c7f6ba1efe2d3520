#!/usr/bin/env python3
"""The accuracy-cost study: what the time step and the integrator cost, and buy.

Sweeps dt from 0.005 t_c up to 0.99 of demrun's stability bound, for each integrator (ab2, vv),
and measures against a fine-step reference (ab2 at a much smaller step):
  collision  e and t_c of a head-on binary collision (e = 0.75, the jet's k_n and e)
  elastic    the relative energy drift (kinetic + elastic) of a dense elastic gas (e = 1, mu = 0)
  jet        psi0 (scatter), sigma_zz and T_g on the inner rings near the target (meshstats) of a
             small frictional jet (D_jet = 6 d, L = 60 d, D_tar = 13 d, e = 0.75, mu = 0.2, to
             t = 75, the mesh over 10 < t < 58)
Every run is the real demrun binary, one thread, one run at a time. Its cost is the CPU time
(user + system) of the demrun process: on this shared machine the wall time of a one-thread run
carries other people's load, the CPU time much less (the wall time is in the table too).
Writes OUT/meta.tsv (the references, bounds, timings) and OUT/accuracy.tsv (one row per
observable, integrator and step; status "guard" where demrun's overlap guard stopped the run);
pipelines/plot_accuracy.py draws it and writes the summary. Reduced units (d, m, u0).

The jet is chaotic: a step changed in its 13th digit gives another realisation, and psi0 moves
by ~0.5 %. So a jet observable's error against the reference has a noise floor: REALISATIONS
runs at 0.02 t_c with the step changed by k 1e-9 (k = 1..8) give its standard deviation, and
noise = sqrt(2) x that (the spread of the difference of two runs).

The binary collision is measured from demrun runs, not from a C++ program on lib/dem: that is the
code a user runs (the same options, the same dt guard), it does not depend on lib/dem's internal
API, and it needs no frames during the contact. Each run holds K
independent pairs (50 d apart) whose contacts start at K phases spread over one step, so the
step-grid phase (which makes single-collision errors jump around) is averaged out. For a pair,
the approach and the rebound are free flights, so the contact start t_in follows from the
initial gap and the separation time from the final frame: t_sep = t - (r - d)/g_out, with g_out
the relative speed after the contact; t_c = t_sep - t_in and e = g_out/g_in.

The elastic energy drift uses a cluster of about 900 grains (an fcc jet of D = 8 d, L = 14 d,
fill 0.9, spread by 1.1 to phi ~ 0.5) with Gaussian velocities (T = 0.25, zero total momentum)
that collides and expands freely (no wall, no zone) to t = 10; the energy is
sum m v^2/2 + sum_contacts k_n delta^2/2 at t = 0 (no contact) and at the end.

Usage: accuracy.py [--bin build/bin] [--out runs/accuracy] [--quick]
"""
import argparse
import math
import os
import resource
import subprocess
import sys
import time

import h5py
import numpy as np
from scipy.spatial import cKDTree

GRID = [0.005, 0.01, 0.02, 0.03, 0.05, 0.07, 0.1, 0.15, 0.2, 0.25, 0.3]
INTEGRATORS = ["ab2", "vv"]
# references: ab2 (second order for the dashpot too) at these fractions of t_c
REF_COLLISION, REF_ELASTIC, REF_JET = 1e-4, 1e-3, 0.0025

JET = dict(diameter=6, length=60, fill=0.9, seed=11, target=13, t_end=75, tmin=10, tmax=58,
           frame_dt=0.5, mu=0.2, e=0.75)  # frames as the standard scene's: float32
REALISATIONS = 8            # jet runs at 0.02 t_c, the step changed by k 1e-9, for the noise
INNER_RINGS = (0, 1, 2)     # r < 0.6 R_tar
PAIRS = 8                   # collisions per run, at PAIRS phases of the step grid
GAS = dict(diameter=8, length=14, fill=0.9, seed=5, spread=1.1, T=0.25, t_end=10.0)


def log(msg):
    print(f"accuracy: {msg}", flush=True)


class Guard(Exception):
    """demrun stopped the run by its overlap or NaN guard (exit 1, "overlap ... above the limit")."""


class Runner:
    def __init__(self, bindir, work):
        self.bin, self.work = bindir, work

    def tool(self, name, *args):
        cmd = [os.path.join(self.bin, name), *map(str, args)]
        t0, r0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
        res = subprocess.run(cmd, cwd=self.work, capture_output=True, text=True)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        self.last_wall = time.perf_counter() - t0
        cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
        if res.returncode == 1 and name == "demrun" and "above the limit" in res.stderr:
            out = self.path(str(args[args.index("-o") + 1]))
            if os.path.exists(out):  # the frames so far, which demrun keeps: not needed here
                os.remove(out)
            raise Guard(res.stderr.strip().removeprefix("demrun: "))
        if res.returncode != 0:
            sys.exit(f"accuracy: {' '.join(cmd)} failed ({res.returncode}): {res.stderr.strip()}")
        return cpu

    def path(self, name):
        return os.path.join(self.work, name)


def demrun_params(path):
    with h5py.File(path) as f:
        return dict(f["parameters/demrun"].attrs)


def bound(run, integ, scene_args):
    """t_c and demrun's stability bound for a scene, read from a one-step run."""
    out = f"probe-{integ}.h5"
    run.tool("demrun", *scene_args, "--integrator", integ, "--t-end", 1e-3, "--progress", "none",
             "-o", out)
    p = demrun_params(run.path(out))
    os.remove(run.path(out))
    return p["t_c"], p["dt_max"], p["e"]


def sweep(t_c, dt_max):
    """dt/t_c values: the grid up to 0.99 of the bound, and 0.99 of the bound itself."""
    top = 0.99 * dt_max / t_c
    xs = [x for x in GRID if x <= top]
    if xs[-1] < 0.95 * top:
        xs.append(round(top, 4))
    return xs


def set_particles(path, pos, vel, note):
    """Replace the grains of a jetgen file (same count) and say so in /parameters/accuracy."""
    with h5py.File(path, "r+") as f:
        g = f["particles/grains"]
        g["position/value"][0] = pos
        g["velocity/value"][0] = vel
        if "angular_velocity" in g:
            g["angular_velocity/value"][0] = 0
        p = f.require_group("parameters/accuracy")
        p.attrs["note"] = note
        p.attrs["command_line"] = " ".join(sys.argv)
        p.attrs["version"] = "bench/accuracy.py"


# --- the binary collision -------------------------------------------------------------------------
def pairs_file(run, dt):
    """PAIRS head-on pairs: grain A at rest at z = 0, grain B at z = d + gap_k moving at -u0,
    gap_k = 0.25 + (k/PAIRS) dt, so the contacts start at PAIRS phases of the step grid."""
    name = f"pairs-{dt:.6g}.h5"
    if not os.path.exists(run.path(name)):
        run.tool("jetgen", "--diameter", 3, "--count", 2 * PAIRS, "--fill", 1, "-o", name)
        pos = np.zeros((2 * PAIRS, 3)); vel = np.zeros((2 * PAIRS, 3))
        for k in range(PAIRS):
            pos[2 * k] = (50.0 * k, 0, 0)
            pos[2 * k + 1] = (50.0 * k, 0, 1 + 0.25 + k / PAIRS * dt)
            vel[2 * k + 1] = (0, 0, -1)
        set_particles(run.path(name), pos, vel, f"{PAIRS} head-on pairs, phases over dt = {dt:g}")
    return name


def collision(run, integ, dt, t_end=1.0):
    name = pairs_file(run, dt)
    out = f"collision-{integ}-{dt:.6g}.h5"
    wall = run.tool("demrun", "--jet", name, "--mu", 0, "--e", JET["e"], "--integrator", integ, "--dt", dt,
                    "--t-end", t_end, "--frame-dt", t_end, "--progress", "none", "-o", out)
    with h5py.File(run.path(out)) as f:
        x0 = f["particles/grains/position/value"][0]
        x = f["particles/grains/position/value"][-1]
        v = f["particles/grains/velocity/value"][-1]
        t = f["particles/grains/position/time"][-1]
    os.remove(run.path(out))
    es, tcs = [], []
    for k in range(PAIRS):
        a, b = 2 * k, 2 * k + 1
        g_in = 1.0
        t_in = (np.linalg.norm(x0[b] - x0[a]) - 1) / g_in
        r = x[b] - x[a]
        n = r / np.linalg.norm(r)
        g_out = float((v[b] - v[a]) @ n)
        t_sep = t - (np.linalg.norm(r) - 1) / g_out
        es.append(g_out / g_in)
        tcs.append(t_sep - t_in)
    return float(np.mean(es)), float(np.mean(tcs)), wall


# --- the elastic energy drift ---------------------------------------------------------------------
def gas_file(run):
    name = "gas.h5"
    if not os.path.exists(run.path(name)):
        g = GAS
        run.tool("jetgen", "--diameter", g["diameter"], "--length", g["length"], "--fill", g["fill"],
                 "--seed", g["seed"], "-o", name)
        with h5py.File(run.path(name)) as f:
            pos = f["particles/grains/position/value"][0]
        pos = (pos - pos.mean(axis=0)) * g["spread"]
        rng = np.random.default_rng(g["seed"])
        vel = rng.normal(0, math.sqrt(g["T"]), pos.shape)
        vel -= vel.mean(axis=0)
        set_particles(run.path(name), pos, vel,
                      f"dense elastic gas: jetgen positions spread by {g['spread']}, Gaussian velocities "
                      f"T = {g['T']}, seed {g['seed']}")
    return name


def energy(x, v, kn):
    pairs = cKDTree(x).query_pairs(1.0, output_type="ndarray")
    delta = 1 - np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    return 0.5 * float(np.sum(v * v)) + 0.5 * kn * float(np.sum(delta[delta > 0] ** 2))


def elastic(run, integ, dt):
    name = gas_file(run)
    out = f"elastic-{integ}-{dt:.6g}.h5"
    wall = run.tool("demrun", "--jet", name, "--mu", 0, "--e", 1, "--integrator", integ, "--dt", dt,
                    "--t-end", GAS["t_end"], "--frame-dt", GAS["t_end"], "--progress", "none",
                    "-o", out)
    with h5py.File(run.path(out)) as f:
        kn = f["parameters/demrun"].attrs["kn"]
        x = f["particles/grains/position/value"]; v = f["particles/grains/velocity/value"]
        e0, e1 = energy(x[0], v[0], kn), energy(x[-1], v[-1], kn)
        steps = int(f["particles/grains/position/step"][-1]); n = x.shape[1]
    os.remove(run.path(out))
    return e1 / e0 - 1, wall, steps * n


# --- the small jet --------------------------------------------------------------------------------
def jet_scene(run):
    j = JET
    if not os.path.exists(run.path("jet.h5")):
        run.tool("jetgen", "--diameter", j["diameter"], "--length", j["length"], "--fill", j["fill"],
                 "--seed", j["seed"], "-o", "jet.h5")
        run.tool("wallgen", "--diameter", j["target"], "-o", "wall.h5")
    return ["--jet", "jet.h5", "--wall", "wall.h5", "--mu", j["mu"], "--e", j["e"]]


def mesh_inner(run, traj, tmin, tmax):
    """sigma_zz (volume-weighted) and T_g (grain-weighted) over the inner rings."""
    run.tool("meshstats", traj, "--tmin", tmin, "--tmax", tmax, "-o", "mesh.h5")
    with open(run.path("mesh.tsv")) as f:
        head = f.readline().rstrip("\n").split("\t")
        rows = [dict(zip(head, map(float, line.split("\t")))) for line in f]
    rows = [r for r in rows if int(r["ring"]) in INNER_RINGS]
    vol = [r["r_out"] ** 2 - r["r_in"] ** 2 for r in rows]
    szz = sum(v * r["sigma_zz"] for v, r in zip(vol, rows)) / sum(vol)
    ng = [v * r["n"] for v, r in zip(vol, rows)]
    tg = sum(w * r["T_g"] for w, r in zip(ng, rows)) / sum(ng)
    return szz, tg


def psi0(run, traj):
    run.tool("scatter", traj, "-o", "scatter.h5")
    with h5py.File(run.path("scatter.h5")) as f:
        return float(f["scatter/psi0"][()])


def jet(run, integ, dt):
    out = f"jet-{integ}-{dt:.6g}.h5"
    wall = run.tool("demrun", *jet_scene(run), "--integrator", integ, "--dt", dt, "--t-end",
                    JET["t_end"], "--frame-dt", JET["frame_dt"], "--virial", "--float32",
                    "--progress", "none", "-o", out)
    run.jet_wall = run.last_wall
    with h5py.File(run.path(out)) as f:
        s = f["observables/in_flight/step"][()]; n = f["observables/in_flight/value"][()]
        grain_steps = float(np.sum(np.diff(s) * n[1:]))
    szz, tg = mesh_inner(run, out, JET["tmin"], JET["tmax"])
    res = dict(psi0=psi0(run, out), sigma_zz=szz, T_g=tg)
    os.remove(run.path(out))
    return res, wall, grain_steps, out


def jet_noise(run, tc):
    """The realisation noise of the jet observables (see the module's notes): sqrt(2) x the
    standard deviation over REALISATIONS runs whose steps differ by parts in 1e9."""
    vals = {}
    for k in range(1, REALISATIONS + 1):
        res, _, _, _ = jet(run, "ab2", 0.02 * tc * (1 + k * 1e-9))
        for o, v in res.items():
            vals.setdefault(o, []).append(v)
    return {o: float(math.sqrt(2) * np.std(v, ddof=1)) for o, v in vals.items()}, vals


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--out", default="runs/accuracy")
    ap.add_argument("--quick", action="store_true", help="three steps per integrator (a smoke run)")
    a = ap.parse_args()
    bindir = os.path.abspath(a.bin)
    os.makedirs(a.out, exist_ok=True)
    work = os.path.join(a.out, "work")
    os.makedirs(work, exist_ok=True)
    run = Runner(bindir, work)
    t_start = time.perf_counter()

    scene = jet_scene(run)
    tc_jet, _, e_model = bound(run, "ab2", scene)
    tc_gas, _, _ = bound(run, "ab2", ["--jet", gas_file(run), "--mu", 0, "--e", 1])
    grids = {}
    for integ in INTEGRATORS:
        _, b_jet, _ = bound(run, integ, scene)
        _, b_gas, _ = bound(run, integ, ["--jet", gas_file(run), "--mu", 0, "--e", 1])
        grids[integ] = (sweep(tc_jet, b_jet), sweep(tc_gas, b_gas), b_jet / tc_jet, b_gas / tc_gas)
        if a.quick:
            grids[integ] = tuple([g[0], g[len(g) // 2], g[-1]] for g in grids[integ][:2]) + grids[integ][2:]
        log(f"{integ}: bound {grids[integ][2]:.4f} t_c (jet, e = 0.75), {grids[integ][3]:.4f} t_c "
            f"(elastic gas); jet steps {grids[integ][0]}, gas steps {grids[integ][1]} (x t_c)")

    log(f"references (ab2): collision at {REF_COLLISION} t_c, gas at {REF_ELASTIC} t_c, jet at {REF_JET} t_c")
    ref_e, ref_tc, _ = collision(run, "ab2", REF_COLLISION * tc_jet)
    ref_drift, ref_gas_wall, _ = elastic(run, "ab2", REF_ELASTIC * tc_gas)
    ref_jet, ref_jet_wall, _, _ = jet(run, "ab2", REF_JET * tc_jet)
    with h5py.File(run.path("jet.h5")) as f:
        n_jet = int(f["parameters/jetgen"].attrs["count"])
    log(f"reference: e = {ref_e:.6f}, t_c = {ref_tc:.6f} (model {e_model:.6f}, {tc_jet:.6f}), drift = "
        f"{ref_drift:.2e}, psi0 = {ref_jet['psi0']:.4f}, sigma_zz = {ref_jet['sigma_zz']:.4f}, T_g = "
        f"{ref_jet['T_g']:.5f} (jet of {n_jet} grains, {ref_jet_wall:.1f} s CPU)")

    # cost_s: demrun's CPU time (the jet's for the collision, which costs nothing itself);
    # run_wall_s: the wall time of that run; grain_steps_per_s: per CPU second
    cols = ["case", "observable", "integrator", "dt_over_tc", "dt", "status", "value", "reference",
            "error", "noise", "cost_s", "run_wall_s", "grain_steps_per_s"]
    rows = []
    nan = float("nan")
    for integ in INTEGRATORS:
        jet_xs, gas_xs = grids[integ][:2]
        for x in jet_xs:
            dt = x * tc_jet
            e, tc, _ = collision(run, integ, dt)
            try:
                res, wall, gs, _ = jet(run, integ, dt)
                status = "ok"
                log(f"{integ} dt = {x:g} t_c: jet {wall:.1f} s CPU, psi0 {res['psi0']:.4f}, sigma_zz "
                    f"{res['sigma_zz']:.4f}, T_g {res['T_g']:.5f}; collision e {e:.5f}, t_c {tc:.5f}")
            except Guard as g:
                res, wall, gs, status = {k: nan for k in ref_jet}, nan, nan, "guard"
                log(f"{integ} dt = {x:g} t_c: jet stopped by demrun's guard ({g}); collision e {e:.5f}, t_c {tc:.5f}")
            for obs in ("psi0", "sigma_zz", "T_g"):
                ref = ref_jet[obs]
                rows.append(["jet", obs, integ, x, dt, status, res[obs], ref, abs(res[obs] - ref) / abs(ref),
                             None, wall, run.jet_wall if status == "ok" else nan, gs / wall])
            rows.append(["collision", "e", integ, x, dt, "ok", e, ref_e, abs(e - ref_e) / ref_e, 0.0,
                         wall, nan, nan])
            rows.append(["collision", "t_c", integ, x, dt, "ok", tc, ref_tc, abs(tc - ref_tc) / ref_tc, 0.0,
                         wall, nan, nan])
        for x in gas_xs:
            dt = x * tc_gas
            try:
                drift, wall, gs = elastic(run, integ, dt)
                status = "ok"
                log(f"{integ} dt = {x:g} t_c: elastic gas {wall:.1f} s CPU, energy drift {drift:+.3e}")
            except Guard as g:
                drift, wall, gs, status = nan, nan, nan, "guard"
                log(f"{integ} dt = {x:g} t_c: elastic gas stopped by demrun's guard ({g})")
            rows.append(["elastic", "energy_drift", integ, x, dt, status, drift, ref_drift,
                         abs(drift - ref_drift), 0.0, wall, run.last_wall if status == "ok" else nan, gs / wall])
    noise, real = jet_noise(run, tc_jet)
    for r in rows:
        if r[9] is None:
            r[9] = noise[r[1]] / abs(r[7])
    log(f"jet noise (sqrt 2 x the standard deviation of {REALISATIONS} realisations at 0.02 t_c): "
        + ", ".join(f"{k} {v:.4g} ({100 * v / abs(ref_jet[k]):.2g} %; runs {', '.join(f'{x:.4g}' for x in real[k])})"
                    for k, v in noise.items()))

    with open(os.path.join(a.out, "meta.tsv.tmp"), "w") as f:
        f.write("key\tvalue\n")
        meta = dict(jet_grains=n_jet, t_c=tc_jet, t_c_elastic=tc_gas,
                    bound_ab2=grids["ab2"][2], bound_vv=grids["vv"][2],
                    bound_elastic_ab2=grids["ab2"][3], bound_elastic_vv=grids["vv"][3],
                    ref_jet_cpu_s=ref_jet_wall, ref_gas_cpu_s=ref_gas_wall,
                    model_e=e_model, model_t_c=tc_jet, ref_e=ref_e, ref_t_c=ref_tc, ref_drift=ref_drift,
                    noise_psi0=noise["psi0"], noise_sigma_zz=noise["sigma_zz"], noise_T_g=noise["T_g"],
                    ref_psi0=ref_jet["psi0"], ref_sigma_zz=ref_jet["sigma_zz"], ref_T_g=ref_jet["T_g"],
                    total_s=time.perf_counter() - t_start)
        for k, v in meta.items():
            f.write(f"{k}\t{v:.9g}\n")
    os.replace(os.path.join(a.out, "meta.tsv.tmp"), os.path.join(a.out, "meta.tsv"))
    tsv = os.path.join(a.out, "accuracy.tsv")
    with open(tsv + ".tmp", "w") as f:
        f.write("\t".join(cols) + "\n")
        for r in rows:
            f.write("\t".join(v if isinstance(v, str) else ("nan" if v != v else f"{v:.9g}") for v in r) + "\n")
    os.replace(tsv + ".tmp", tsv)
    log(f"wrote {tsv} ({len(rows)} rows) in {time.perf_counter() - t_start:.0f} s")


if __name__ == "__main__":
    main()
