#!/usr/bin/env python3
"""granjet's numbers beside those printed in Sano & Hayakawa, Phys. Rev. E 86, 041308 (2012).

usage: reproduction.py RESULTS [-o TABLE.md]

RESULTS is a studies folder of the paper profile (runs/paper, or its published copy
results/paper). Every granjet value is read from the files there (the per-point mesh.h5 and
scatter.h5, the fitkin outputs); the paper's values are written below with the place in the
paper that prints them. Errors are standard errors over seeds. A row "agrees" when the two differ
by less than two standard errors (three where stated) or, for the paper's qualitative claims,
when the claim holds; otherwise it "differs". The table is Markdown, one row per number or claim,
with an id that docs/REPRODUCTION.md uses to explain each difference.
"""
import argparse
import math
import os
import sys

import h5py
import numpy as np

TOOL = "reproduction.py"


def fail(msg):
    print(f"{TOOL}: {msg}", file=sys.stderr)
    sys.exit(1)


def need(path):
    if not os.path.isfile(path):
        fail(f"{path}: missing (run the paper profile first: make -f Makefile.runs -j2 PROFILE=paper all)")
    return path


def pm(v, e, spec=".3g"):
    if not math.isfinite(v):
        return "–"
    return f"{v:{spec}} ± {e:.2g}" if e and math.isfinite(e) and e > 0 else f"{v:{spec}}"


def ratio_err(a, sa, b, sb):
    r = a / b
    return r, abs(r) * math.sqrt((sa / a) ** 2 + (sb / b) ** 2) if a and b else float("nan")


def verdict(v, e, want, tol_sigma=2.0, rel=None):
    """agrees when |v - want| < tol_sigma e (or < rel |want| when given)."""
    if not (math.isfinite(v) and math.isfinite(want)):
        return "–"
    bound = rel * abs(want) if rel is not None else tol_sigma * (e if math.isfinite(e) else 0)
    return "agrees" if abs(v - want) <= bound else "differs"


class Mesh:
    """One meshstats output: fields per ring, sigma as [ring][3][3] in (r, theta, z)."""

    def __init__(self, path):
        with h5py.File(need(path)) as f:
            self.F = {k: f["fields"][k][()] for k in f["fields"]}
            self.vdf = {k: f["vdf"][k][()] for k in f["vdf"]}
            self.edges = f["mesh/r_edges"][()]
            self.r_tar = float(f["mesh"].attrs.get("r_tar", self.edges[-2]))

    def ring(self, r_over_rtar):
        mid = (self.edges[:-1] + self.edges[1:]) / 2 / self.r_tar
        return int(np.argmin(abs(mid - r_over_rtar)))

    def s(self, k, a, b):
        return float(self.F["sigma"][k, a, b]), float(self.F["sigma_sem"][k, a, b])

    def f(self, name, k):
        return float(self.F[name][k]), float(self.F[name + "_sem"][k])


R, TH, Z = 0, 1, 2


def rows(res):
    out = []

    def add(rid, what, paper, where, ours, verdict_):
        out.append((rid, what, paper, where, ours, verdict_))

    # --- psi0(X) ----------------------------------------------------------------------------
    fit = os.path.join(res, "psi0", "fit-e0.75.psi0.h5")
    with h5py.File(need(fit)) as f:
        g = f["fit"]
        C = [float(g[f"C{k}"][()]) for k in range(3)]
        Ce = [float(g[f"C{k}_err"][()]) for k in range(3)]
        Cb = [float(g[f"C{k}_err_bootstrap"][()]) if f"C{k}_err_bootstrap" in g else float("nan") for k in range(3)]
        chi2, dof = float(g["chi2"][()]), int(g["dof"][()])
    paper_C = (1.68, 0.563, 0.554)
    for k in range(3):
        e = Cb[k] if math.isfinite(Cb[k]) else Ce[k]
        add(f"psi0-C{k}", f"psi0 fit C{k} (e = 0.75, f = 0.9, D_jet = 4.5 d)", f"{paper_C[k]}", "Sec. III A",
            pm(C[k], e) + (f" (chi2 = {chi2:.3g} on {dof} dof)" if k == 0 else ""), verdict(C[k], e, paper_C[k], 3))

    def paper_psi0(x):
        a = paper_C[0] - paper_C[2]
        return math.sqrt(a * a * (1 - math.exp(-paper_C[1] ** 2 * x * x / (a * a)))) + paper_C[2]

    for X in (0.5, 1, 2, 4):
        path = os.path.join(res, "psi0", f"e0.75-X{X:g}", "scatter.h5")
        if not os.path.isfile(path):
            continue
        with h5py.File(path) as f:
            p, pe = float(f["scatter/psi0"][()]), float(f["scatter/psi0_sem"][()])
        add(f"psi0-X{X:g}", f"psi0 at X = {X:g} [rad]", f"{paper_psi0(X):.3f} (its fitted curve)", "Sec. III A, Fig. 2",
            pm(p, pe), verdict(p, pe, paper_psi0(X), 3))
    # psi0 independent of e: the largest spread between the three e at one X, relative to psi0
    worst, at = 0.0, None
    for X in (0.5, 0.75, 1, 1.5, 2, 3, 4, 6):
        vals = []
        for e in (0.5, 0.75, 0.95):
            path = os.path.join(res, "psi0", f"e{e:g}-X{X:g}", "scatter.h5")
            if os.path.isfile(path):
                with h5py.File(path) as f:
                    vals.append(float(f["scatter/psi0"][()]))
        if len(vals) > 1 and (max(vals) - min(vals)) / np.mean(vals) > worst:
            worst, at = (max(vals) - min(vals)) / np.mean(vals), X
    add("psi0-e", "psi0 independent of e (0.5, 0.75, 0.95)", "almost independent", "Sec. III A",
        f"largest spread between the three e at one X: {100 * worst:.1f} % (X = {at:g}; e = 0.95 highest)",
        "agrees" if worst < 0.1 else "differs")

    # --- v2(eps) ----------------------------------------------------------------------------
    v2 = []
    for l in (1, 1.25, 1.5, 2, 2.5, 3):
        path = os.path.join(res, "v2", f"l{l:g}", "scatter.h5")
        if os.path.isfile(path):
            with h5py.File(path) as f:
                v2.append((float(f["scatter/eps"][()]), float(f["scatter/v_n"][2]), float(f["scatter/v_n_sem"][2])))
    if v2:
        grows = all(b[1] >= a[1] - 2 * math.hypot(a[2], b[2]) for a, b in zip(v2, v2[1:]))
        per = [v / e for e, v, _ in v2 if e > 0]
        text = ", ".join(f"{v:.3f}" for _, v, _ in v2)
        add("v2-grows", "v2 grows with eps", "grows", "Sec. III B, Fig. 3", f"v2 = {text} at eps = " +
            ", ".join(f"{e:.2f}" for e, _, _ in v2), "agrees" if grows else "differs")
        add("v2-linear", "v2 not proportional to eps", "not proportional", "Sec. III B",
            "v2/eps = " + ", ".join(f"{p:.3f}" for p in per),
            "agrees" if per and (max(per) - min(per)) > 0.2 * np.mean(per) else "differs")
        near = min(v2, key=lambda t: abs(t[0] - 0.615))
        add("v2-exp", "v2 far below the experiment's 0.16 at eps = 0.615", "much smaller", "Sec. III B",
            f"{pm(near[1], near[2])} at eps = {near[0]:.2f}", "agrees" if near[1] < 0.08 else "differs")

    # --- the flow near the target --------------------------------------------------------------
    rheo = os.path.join(res, "rheology")
    fric, smooth = Mesh(os.path.join(rheo, "mu0.2-f0.90", "mesh.h5")), Mesh(os.path.join(rheo, "mu0-f0.90", "mesh.h5"))
    for rid, m, want, case in (("stress-ratio-fric", fric, 1.7e-2, "mu = 0.2"), ("stress-ratio-smooth", smooth, 3.0e-2, "mu = 0")):
        k = m.ring(0.1)
        rz, srz = m.s(k, R, Z)
        zz, szz = m.s(k, Z, Z)
        r, sr = ratio_err(abs(rz), srz, zz, szz)
        add(rid, f"abs(sigma_rz/sigma_zz) at r/R_tar = 0.1, f = 0.9, {case}", f"{want:.1e}", "Sec. IV A", pm(r, sr),
            verdict(r, sr, want, 2))
    k = fric.ring(0.1)
    zz, szz = fric.s(k, Z, Z)
    rr, srr = fric.s(k, R, R)
    tt, stt = fric.s(k, TH, TH)
    q, sq = ratio_err(zz, szz, rr, srr)
    add("normal-stress", "sigma_zz / sigma_rr at r/R_tar = 0.1 (mu = 0.2, f = 0.9)", "about 2", "Sec. V",
        pm(q, sq) + f"; sigma_tt/sigma_rr = {tt / rr:.2f}", verdict(q, sq, 2.0, rel=0.25))
    Tz, sTz = fric.f("T_z", k)
    Tr, sTr = fric.f("T_r", k)
    Tt, sTt = fric.f("T_theta", k)
    a, sa = ratio_err(Tz, sTz, Tr, sTr)
    b, sb = ratio_err(Tz, sTz, Tt, sTt)
    add("T-z-r", "T_z / T_r at r/R_tar = 0.1 (mu = 0.2, f = 0.9)", "about 2", "Sec. V", pm(a, sa), verdict(a, sa, 2.0, rel=0.25))
    add("T-z-theta", "T_z / T_theta at r/R_tar = 0.1 (mu = 0.2, f = 0.9)", "about 2", "Sec. V", pm(b, sb),
        verdict(b, sb, 2.0, rel=0.25))
    # strain rate D_rz d / sqrt(T_g / m) on the target, all fills and both mu
    lo, hi = float("inf"), 0.0
    for name in sorted(os.listdir(rheo)):
        path = os.path.join(rheo, name, "mesh.h5")
        if os.path.isfile(path):
            m = Mesh(path)
            for kk in range(len(m.edges) - 1):
                if m.edges[kk + 1] <= m.r_tar * (1 + 1e-9):
                    x = abs(m.F["D_rz"][kk]) / math.sqrt(m.F["T_g"][kk])
                    if math.isfinite(x):
                        lo, hi = min(lo, x), max(hi, x)
    add("strain-rate", "range of abs(D_rz) d / sqrt(T_g/m) on the target", "0.01 to 0.4", "Sec. IV C",
        f"{lo:.3g} to {hi:.3g}", "agrees" if 0.003 < lo and hi < 1.2 else "differs")

    # flatness (Table I and Sec. V) and R/T_g
    def flat(m):
        return [(float(m.vdf["flatness"][i]), float(m.vdf["flatness_sem"][i])) for i in range(3)]  # r, theta, z

    strong = Mesh(os.path.join(res, "strong-friction", "mu1-f0.90", "mesh.h5")) \
        if os.path.isfile(os.path.join(res, "strong-friction", "mu1-f0.90", "mesh.h5")) else \
        Mesh(os.path.join(res, "strong-friction", "mu1.0-f0.90", "mesh.h5"))
    for case, m, paper in (("mu = 0", smooth, {"z": 2.87, "r": 2.86, "theta": 3.41}),
                           ("mu = 0.2", fric, {"z": 2.70, "r": 2.98, "theta": 3.71}),
                           ("mu = 1", strong, {"z": 3.09, "r": 3.84, "theta": 4.90})):
        fl = flat(m)
        for i, a in enumerate(("r", "theta", "z")):
            v, e = fl[i]
            add(f"flatness-{case.split()[-1]}-{a}", f"flatness <c_{a}^4>, f = 0.9, {case}", f"{paper[a]}",
                "Table I" if case != "mu = 1" else "Sec. V", pm(v, e), verdict(v, e, paper[a], 3))

    def r_over_tg(m):
        sel = m.edges[1:] <= m.r_tar * (1 + 1e-9)
        if "R" not in m.F:
            return float("nan")
        w = m.F["samples"][sel]
        x = m.F["R"][sel] / m.F["T_g"][sel]
        ok = np.isfinite(x)
        return float(np.sum(w[ok] * x[ok]) / np.sum(w[ok]))

    add("R-Tg-fric", "R/T_g on the target, mu = 0.2, f = 0.9", "at most about 0.2", "Sec. V",
        f"{r_over_tg(fric):.3f}", "agrees" if r_over_tg(fric) <= 0.25 else "differs")
    add("R-Tg-strong", "R/T_g on the target, mu = 1, f = 0.9", "of the order of 1", "Sec. V",
        f"{r_over_tg(strong):.3f}", "agrees" if 0.3 <= r_over_tg(strong) <= 3 else "differs")

    # --- fitkin: eos, viscosity, yield ---------------------------------------------------------
    def table(path, group):
        with h5py.File(need(path)) as f:
            g = f[group]
            d = {k: g[k][()] for k in g if isinstance(g[k], h5py.Dataset)}
            ins = str(f["parameters/fitkin"].attrs.get("inputs", ""))
        fills = [os.path.basename(os.path.dirname(p)).split("-f")[-1] for p in ins.split()]
        return d, fills

    for mu in ("0", "0.2"):
        d, fills = table(os.path.join(rheo, f"mu{mu}.eos.h5"), "eos")
        ok = np.isfinite(d["Z"]) & (d["phi"] < 0.5) & (d["r_hi"] <= fric.r_tar * (1 + 1e-9))
        dev = np.abs(d["Z"][ok] / d["Z_theory"][ok] - 1)
        add(f"eos-{mu}", f"P/(n T_g) against 1 + 2 phi (1+e) chi for phi < 0.5, mu = {mu}", "reproduced",
            "Sec. IV B, Fig. 5", f"median deviation {np.median(dev) * 100:.1f} %, largest {dev.max() * 100:.0f} % "
            f"({ok.sum()} rings)", "agrees" if np.median(dev) < 0.1 else "differs")
        if mu == "0.2":
            for a in ("r", "z", "theta"):
                z = d[f"Z_{a}"][ok] / d["Z_theory"][ok]
                add(f"eos-aniso-{a}", f"P_{a}/(n T_{a}) over the theory, mu = 0.2, phi < 0.5",
                    "on the curve" if a != "theta" else "systematically above", "Sec. IV B, Fig. 6",
                    f"median {np.median(z):.2f}", ("agrees" if abs(np.median(z) - 1) < 0.15 else "differs")
                    if a != "theta" else ("agrees" if np.median(z) > 1.05 else "differs"))
        dv, fills = table(os.path.join(rheo, f"mu{mu}.viscosity.h5"), "viscosity")
        ratio = dv["eta_star_study"] / dv["eta_star_theory"]
        ok = np.isfinite(ratio)
        add(f"eta-{mu}", f"eta* against Garzo-Dufty, 0.2 < r/R_tar < 1, mu = {mu}", "same order, close",
            "Sec. IV C, Fig. 8", f"measured/theory: median {np.median(ratio[ok]):.2f}, "
            f"{np.min(ratio[ok]):.2f} to {np.max(ratio[ok]):.2f}",
            "agrees" if 0.5 < np.median(ratio[ok]) < 2 else "differs")
        with h5py.File(os.path.join(rheo, f"mu{mu}.viscosity.h5")) as f:
            slope = float(f["viscosity/naive/slope_all"][()])
        add(f"naive-slope-{mu}", f"slope of sigma_rz against D_rz over all meshes, mu = {mu}", "positive (a negative viscosity)",
            "Sec. IV C", f"{slope:.3g}", "agrees" if slope > 0 else "differs")

    # Table II: -sigma_Y x 1e3, frictional, six fills, r/R_tar = 0.3, 0.5, 0.7, 0.9
    table2 = {"0.30": (6.41, 0.701, 0.434, 0.447), "0.40": (7.54, -0.159, 0.538, 0.364),
              "0.45": (8.79, 0.800, 0.440, 0.783), "0.50": (6.79, -0.574, 0.632, 0.608),
              "0.80": (7.00, 2.19, -0.953, 0.392), "0.90": (5.21, -0.540, -0.396, 0.243)}
    table2_err = {"0.30": (3.3, 1.5, 0.66, 0.26), "0.40": (5.8, 3.2, 1.1, 0.52), "0.45": (2.3, 2.1, 0.94, 0.44),
                  "0.50": (2.8, 1.9, 0.94, 0.32), "0.80": (4.8, 1.7, 1.3, 0.50), "0.90": (2.7, 2.9, 1.2, 0.83)}
    dy, fills = table(os.path.join(rheo, "mu0.2.yield.h5"), "yield")
    for i in range(len(dy["ring"])):
        fi = int(dy["file"][i])
        fill = fills[fi] if fi < len(fills) else "?"
        ring = int(dy["ring"][i])
        if fill not in table2 or not 1 <= ring <= 4:
            continue
        paper, perr = table2[fill][ring - 1], table2_err[fill][ring - 1]
        v, e = -1e3 * float(dy["sigma_Y"][i]), 1e3 * float(dy["sigma_Y_sem"][i])
        comb = math.hypot(e, perr)
        add(f"yield-f{fill}-r{0.1 + 0.2 * ring:.1f}", f"-sigma_Y x 1e3, f = {fill}, r/R_tar = {0.1 + 0.2 * ring:.1f}",
            f"{paper} ± {perr}", "Table II", pm(v, e), "agrees" if abs(v - paper) <= 2 * comb else "differs")
    return out


def main():
    ap = argparse.ArgumentParser(prog=TOOL, description=__doc__.split("\n")[0])
    ap.add_argument("results", help="the paper profile's studies folder (runs/paper or results/paper)")
    ap.add_argument("-o", "--output", help="write the Markdown table here (default: stdout)")
    a = ap.parse_args()
    if not os.path.isdir(a.results):
        fail(f"{a.results}: no such folder")
    lines = ["| id | quantity | paper | where in the paper | granjet | verdict |", "|---|---|---|---|---|---|"]
    for r in rows(a.results):
        lines.append("| " + " | ".join(r) + " |")
    text = "\n".join(lines) + "\n"
    if a.output:
        tmp = a.output + ".tmp"
        with open(tmp, "w") as f:
            f.write(text)
        os.replace(tmp, a.output)
    else:
        sys.stdout.write(text)


if __name__ == "__main__":
    main()
