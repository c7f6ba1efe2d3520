#!/usr/bin/env python3
"""How a contact's virial is shared between meshes, measured on frictionless runs.

    virial_split.py TRAJ... [--tmin 51] [--tmax 171] [--r-tar R] [--rings 6] [--dz 5] [-o out.tsv]

demrun --virial stores W_i = 1/2 sum_j F^ij (x) r^ij per grain, so a pair whose grains lie in two
meshes gives half of its virial to each (the "half" rule, what meshstats sums). The alternative
puts a pair's whole virial in the mesh of its midpoint. The pair forces are not in a trajectory,
but without friction (demrun --mu 0) they follow from the frame alone: F_n = k_n delta - eta_n
(g . n) along n (docs/MODEL.md), k_n and eta_n from /parameters/demrun. This script rebuilds every
contact of every frame in the window, checks the rebuilt half rule against the stored virial
(they must agree to the precision of the stored positions), and writes, ring by ring, the stress
sigma = (m sum u u + sum W) / (F V) (u = v - the mesh mean over the window and runs, as meshstats)
under each rule, and |sigma_rz / sigma_zz| per seed with its standard error:

    stored      the half rule, demrun's stored virial (meshstats's sigma)
    half        the half rule, rebuilt
    mid         the midpoint rule for grain pairs; a grain-wall pair keeps the grain's half
    mid_wall    the midpoint rule for every pair (grain-wall midpoints lie near z = 0)

Needs python3-h5py, python3-numpy and python3-scipy (its cKDTree finds the contacts).
"""
import argparse
import sys

import numpy as np

try:
    import h5py
    from scipy.spatial import cKDTree
except ImportError as exc:  # one line, not a traceback
    sys.exit(f"virial_split.py: {exc.name} is missing (apt-get install python3-h5py python3-scipy)")

RULES = ("stored", "half", "mid", "mid_wall")


def rotation(x, y):
    """Rows: the unit vectors r, theta, z at the azimuth of (x, y), one 3x3 per point."""
    phi = np.arctan2(y, x)
    c, s = np.cos(phi), np.sin(phi)
    R = np.zeros((len(phi), 3, 3))
    R[:, 0, 0], R[:, 0, 1] = c, s
    R[:, 1, 0], R[:, 1, 1] = -s, c
    R[:, 2, 2] = 1
    return R


def rotate(R, T):
    return np.einsum("nab,nbc,ndc->nad", R, T, R)


def mesh_index(x, dr, rings, dz):
    r = np.hypot(x[:, 0], x[:, 1])
    k = np.floor(r / dr).astype(int)
    inside = (x[:, 2] > 0) & (x[:, 2] < dz) & (k < rings)
    return np.where(inside, k, -1)


def one_run(path, a):
    f = h5py.File(path, "r")
    p = f["parameters/demrun"].attrs
    if float(p["mu"]) != 0:
        sys.exit(f"virial_split.py: {path} has mu = {float(p['mu']):g}; the pair forces follow from a frame only without friction")
    kn, eta = float(p["kn"]), float(p["eta_n"])
    r_tar = a.r_tar if a.r_tar else float(f["parameters/wallgen"].attrs["diameter"]) / 2
    dr = r_tar / 5
    g = f["particles/grains"]
    if "virial" not in g:
        sys.exit(f"virial_split.py: {path} has no /particles/grains/virial (demrun --virial)")
    t = g["position/time"][()]
    frames = np.nonzero((t >= a.tmin) & (t <= a.tmax))[0]
    if len(frames) == 0:
        sys.exit(f"virial_split.py: {path} has no frame in [{a.tmin:g}, {a.tmax:g}]")
    W = {r: np.zeros((a.rings, 3, 3)) for r in RULES}
    S1, S2, N = np.zeros((a.rings, 3)), np.zeros((a.rings, 3, 3)), np.zeros(a.rings)
    check = [0.0, 0.0]  # |stored - rebuilt| and |stored| summed over the ring's grains
    lim = a.rings * dr + 1.5
    for fr in frames:
        x = g["position/value"][fr].astype(float)
        v = g["velocity/value"][fr].astype(float)
        st = g["state/value"][fr]
        wv = g["virial/value"][fr].astype(float)
        xw = f["particles/wall/position/value"][fr].astype(float)
        vw = f["particles/wall/velocity/value"][fr].astype(float)
        near = np.nonzero((st == 0) & (x[:, 2] > -2) & (x[:, 2] < a.dz + 2)
                          & (np.hypot(x[:, 0], x[:, 1]) < lim))[0]
        xg, vg = x[near], v[near]
        ng = len(near)
        X = np.vstack([xg, xw])
        V = np.vstack([vg, vw])
        pairs = cKDTree(X).query_pairs(1.0, output_type="ndarray")
        pairs = pairs[pairs[:, 0] < ng]  # a grain first (wall particles do not touch each other)
        i, j = pairs[:, 0], pairs[:, 1]
        rij = X[i] - X[j]
        dist = np.linalg.norm(rij, axis=1)
        nrm = rij / dist[:, None]
        delta = 1.0 - dist
        gn = np.einsum("ka,ka->k", V[i] - V[j], nrm)
        Fn = kn * delta - eta * gn
        Wp = (Fn[:, None] * nrm)[:, :, None] * rij[:, None, :]  # F^ij (x) r^ij, row = force
        wall = j >= ng
        # half: each grain of a pair gets half; a grain-wall pair gives its grain half
        Wg = np.zeros((ng, 3, 3))
        np.add.at(Wg, i, 0.5 * Wp)
        np.add.at(Wg, j[~wall], 0.5 * Wp[~wall])
        kg = mesh_index(xg, dr, a.rings, a.dz)
        Rg = rotation(xg[:, 0], xg[:, 1])
        sel = kg >= 0
        stored = wv[near]
        check[0] += np.abs(stored[sel] - Wg[sel]).sum()
        check[1] += np.abs(stored[sel]).sum()
        for rule, Wgr in (("stored", stored), ("half", Wg)):
            np.add.at(W[rule], kg[sel], rotate(Rg[sel], Wgr[sel]))
        # midpoint: the whole pair at its midpoint, rotated at the midpoint's azimuth
        mid = 0.5 * (X[i] + X[j])
        km = mesh_index(mid, dr, a.rings, a.dz)
        Rm = rotation(mid[:, 0], mid[:, 1])
        for rule, use in (("mid", ~wall), ("mid_wall", np.ones(len(i), bool))):
            s = use & (km >= 0)
            np.add.at(W[rule], km[s], rotate(Rm[s], Wp[s]))
        # mid keeps the grain's half of each grain-wall pair, where the grain is
        s = wall & (kg[i] >= 0)
        np.add.at(W["mid"], kg[i][s], rotate(Rg[i][s], 0.5 * Wp[s]))
        # kinetic sums, velocities in (r, theta, z)
        u = np.einsum("nab,nb->na", Rg[sel], vg[sel])
        np.add.at(S1, kg[sel], u)
        np.add.at(S2, kg[sel], u[:, :, None] * u[:, None, :])
        np.add.at(N, kg[sel], 1)
    vol = np.pi * dr * dr * ((np.arange(a.rings) + 1) ** 2 - np.arange(a.rings) ** 2) * a.dz
    return dict(W=W, S1=S1, S2=S2, N=N, F=len(frames), vol=vol, check=check, dr=dr)


def stresses(runs):
    """sigma[rule] per ring from the pooled sums (the mesh mean over all runs, as meshstats)."""
    S1 = sum(r["S1"] for r in runs)
    N = sum(r["N"] for r in runs)
    vbar = S1 / np.maximum(N, 1)[:, None]
    out = {}
    for r in runs:
        # sum (v - vbar)(v - vbar)^T = S2 - S1 vbar^T - vbar S1^T + N vbar vbar^T
        kin = (r["S2"] - np.einsum("ka,kb->kab", r["S1"], vbar) - np.einsum("ka,kb->kab", vbar, r["S1"])
               + r["N"][:, None, None] * np.einsum("ka,kb->kab", vbar, vbar))
        r["kin"] = kin
    for rule in RULES:
        out[rule] = [(r["kin"] + r["W"][rule]) / (r["F"] * r["vol"][:, None, None]) for r in runs]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    ap.add_argument("trajectories", nargs="+")
    ap.add_argument("--tmin", type=float, default=51)
    ap.add_argument("--tmax", type=float, default=171)
    ap.add_argument("--r-tar", type=float, default=None, help="R_tar (default: wallgen's diameter / 2)")
    ap.add_argument("--rings", type=int, default=6)
    ap.add_argument("--dz", type=float, default=5)
    ap.add_argument("-o", "--output", default=None, help="TSV (default: stdout)")
    a = ap.parse_args()
    runs = []
    for path in a.trajectories:
        try:
            runs.append(one_run(path, a))
        except (OSError, KeyError) as exc:
            sys.exit(f"virial_split.py: {path}: {exc}")
        c = runs[-1]["check"]
        print(f"virial_split.py: {path}: rebuilt half rule against the stored virial: "
              f"relative difference {c[0] / max(c[1], 1e-300):.2e}", file=sys.stderr)
    sig = stresses(runs)
    lines = ["ring\tr_over_R\trule\tsigma_rz\tsigma_zz\tsigma_rr\tratio_rz_zz\tratio_sem"]
    for k in range(a.rings):
        for rule in RULES:
            per = np.array([s[k] for s in sig[rule]])
            pooled = sum(s[k] * r["F"] for s, r in zip(sig[rule], runs)) / sum(r["F"] for r in runs)
            ratio = np.abs(per[:, 0, 2] / per[:, 2, 2])
            sem = ratio.std(ddof=1) / np.sqrt(len(ratio)) if len(ratio) > 1 else 0.0
            lines.append(f"{k}\t{(k + 0.5) / 5:.2f}\t{rule}\t{pooled[0, 2]:.6g}\t{pooled[2, 2]:.6g}\t"
                         f"{pooled[0, 0]:.6g}\t{abs(pooled[0, 2] / pooled[2, 2]):.4f}\t{sem:.4f}")
    text = "\n".join(lines) + "\n"
    if a.output:
        with open(a.output, "w") as fh:
            fh.write(text)
    sys.stdout.write(text)


if __name__ == "__main__":
    main()
