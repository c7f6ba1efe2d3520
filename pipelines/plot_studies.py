#!/usr/bin/env python3
"""The figures of the studies (pipelines/studies.mk) that the per-tool scripts do not draw.

usage: plot_studies.py KIND FILE [FILE ...] -o out.png

KIND and what it draws:
  v2       scatter outputs at several eccentricities: v_2 and v_4 = <cos n phi> against eps
  stress   meshstats outputs (one per fill and mu): P, sigma_rr, sigma_zz and sigma_rz (solid),
           sigma_zr (dashed) against r, one row per mu, one colour per fill
  ratio    meshstats outputs: |sigma_rz / sigma_zz| against r, one panel per mu
  vdf      meshstats outputs: the distributions of c_a = u_a / sqrt(T_a/m) (a = r, theta, z), pooled
           over the rings on the target, with the Gaussian and the unit-variance exponential; the
           flatness <c_a^4> in the legend
  fields   meshstats outputs: T_g and phi against r
  strong   meshstats outputs (any mu): the flatness against the packing fraction on the target, and
           R/T_g (rotational over granular temperature) per ring against phi, one marker per mu

Error bars are standard errors over seeds (meshstats' *_sem; none with one seed). Each file is
labelled by its fill f (/parameters/jetgen) and mu (/parameters/demrun).
"""
import argparse
import math

import h5py
import matplotlib
import numpy as np

import h5open  # pipelines/h5open.py

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

MARKERS = "osD^v<>p*h"
COMP = ("r", "theta", "z")
TEX = {"r": "r", "theta": r"\theta", "z": "z"}


TOOL = "plot_studies.py"


def fail(msg):
    raise SystemExit(f"{TOOL}: {msg}")


def open_complete(path, group):
    return h5open.open_complete(path, group, TOOL, "not the kind of file this figure needs")


def load_mesh(path):
    with open_complete(path, "fields") as f:
        m = {"path": path}
        m["fields"] = {k: f["fields"][k][()] for k in f["fields"]}
        m["count"] = f["fields"].attrs.get("count", [0, 0])
        m["edges"] = f["mesh/r_edges"][()]
        m["r_tar"] = float(f["mesh"].attrs.get("r_tar", m["edges"][-1]))
        m["vdf"] = {k: f["vdf"][k][()] for k in f["vdf"]} if "vdf" in f else {}
        m["fill"] = float(f["parameters/jetgen"].attrs["fill"])
        m["mu"] = float(f["parameters/demrun"].attrs["mu"])
    m["r"] = 0.5 * (m["edges"][:-1] + m["edges"][1:])
    m["on_target"] = m["edges"][1:] <= m["r_tar"] * (1 + 1e-9)
    return m


def by_mu(meshes):
    mus = sorted({m["mu"] for m in meshes}, reverse=True)
    return mus, {mu: sorted([m for m in meshes if m["mu"] == mu], key=lambda m: m["fill"]) for mu in mus}


def seeds_note(meshes):
    s = sorted({int(m["count"][1]) for m in meshes})
    n = "/".join(str(x) for x in s)
    return f"{n} seed{'s' if s != [1] else ''} per point; error bars: s.e. over seeds" if s != [1] else \
        "one seed per point: no error bars"


def colours(n):
    cmap = plt.get_cmap("viridis")
    return [cmap(0.05 + 0.85 * i / max(1, n - 1)) for i in range(n)]


def rtar_line(ax, m):
    ax.axvline(m["r_tar"], color="0.7", lw=0.8, ls=":")


# --- v2 ---------------------------------------------------------------------------------------------

def plot_v2(args):
    rows = []
    for path in args.files:
        with open_complete(path, "scatter") as f:
            s = {k: f["scatter"][k][()] for k in f["scatter"] if isinstance(f["scatter"][k], h5py.Dataset)}
        seeds = len(np.atleast_1d(s["counts"]))
        err = s["v_n_sem"] if seeds > 1 else s["v_n_sem_grains"]
        rows.append((float(s["eps"]), s["v_n"], err, seeds, int(np.sum(s["counts"])), float(s["X"])))
    rows.sort(key=lambda r: r[0])
    eps = np.array([r[0] for r in rows])
    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    for n, mk in ((2, "o"), (4, "s")):
        ax.errorbar(eps, [r[1][n] for r in rows], yerr=[r[2][n] for r in rows], fmt=mk + "-", ms=5, capsize=3,
                    label=rf"$v_{n} = \langle\cos {n}\phi\rangle$")
    ax.axhline(0, color="0.8", lw=0.8)
    ax.set_xlabel(r"eccentricity $\epsilon = (l^2 - 1)/(l^2 + 1)$ of the jet's cross-section")
    ax.set_ylabel(r"$v_n$ (azimuth $\phi$ of the velocity from the short axis $y$)")
    seeds = sorted({r[3] for r in rows})
    how = "s.e. over seeds" if seeds != [1] else "grain-level s.e. (one seed)"
    ax.set_title(f"anisotropic flow of the scattered grains ({'/'.join(map(str, seeds))} seeds per point, "
                 f"{min(r[4] for r in rows)}-{max(r[4] for r in rows)} grains; errors: {how})", fontsize=9)
    ax.legend(fontsize=9)
    return fig


# --- stress, ratio, fields -----------------------------------------------------------------------------

def plot_stress(args):
    meshes = [load_mesh(p) for p in args.files]
    mus, groups = by_mu(meshes)
    panels = (("P", r"pressure $P$"), ((0, 0), r"$\sigma_{rr}$"), ((2, 2), r"$\sigma_{zz}$"),
              ((0, 2), r"$\sigma_{rz}$ (solid), $\sigma_{zr}$ (dashed)"))
    fig, axs = plt.subplots(len(mus), 4, figsize=(17, 4.2 * len(mus)), squeeze=False)
    for row, mu in enumerate(mus):
        ms = groups[mu]
        for m, c in zip(ms, colours(len(ms))):
            F = m["fields"]
            for ax, (key, _) in zip(axs[row], panels):
                if key == "P":
                    y, e = F["P"], F["P_sem"]
                else:
                    y, e = F["sigma"][:, key[0], key[1]], F["sigma_sem"][:, key[0], key[1]]
                ax.errorbar(m["r"], y, yerr=e, fmt="o-", ms=3, capsize=2, color=c, label=f"f = {m['fill']:.2f}")
                if key == (0, 2):
                    ax.errorbar(m["r"], F["sigma"][:, 2, 0], yerr=F["sigma_sem"][:, 2, 0], fmt="s--", ms=3,
                                capsize=2, color=c, alpha=0.7)
        for ax, (_, title) in zip(axs[row], panels):
            rtar_line(ax, ms[0])
            ax.axhline(0, color="0.85", lw=0.8)
            ax.set_title(f"{title}, $\\mu$ = {mu:g}", fontsize=10)
            ax.set_xlabel(r"ring centre $r$ [$d$]")
            ax.set_ylabel(r"stress [$m u_0^2/d^3$] (compression > 0)")
        axs[row][0].legend(fontsize=8)
    fig.suptitle(f"stress near the target, $0 < z < dz$ ({seeds_note(meshes)}; dotted: $R_{{\\rm tar}}$)", fontsize=11)
    return fig


def plot_ratio(args):
    meshes = [load_mesh(p) for p in args.files]
    mus, groups = by_mu(meshes)
    fig, axs = plt.subplots(1, len(mus), figsize=(6.5 * len(mus), 4.8), squeeze=False)
    for ax, mu in zip(axs[0], mus):
        ms = groups[mu]
        for m, c in zip(ms, colours(len(ms))):
            s, se = m["fields"]["sigma"], m["fields"]["sigma_sem"]
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.abs(s[:, 0, 2] / s[:, 2, 2])
                err = ratio * np.sqrt((se[:, 0, 2] / s[:, 0, 2]) ** 2 + (se[:, 2, 2] / s[:, 2, 2]) ** 2)
            ax.errorbar(m["r"], ratio, yerr=err, fmt="o-", ms=4, capsize=2, color=c, label=f"f = {m['fill']:.2f}")
        rtar_line(ax, ms[0])
        ax.set_xlabel(r"ring centre $r$ [$d$]")
        ax.set_ylabel(r"$|\sigma_{rz} / \sigma_{zz}|$")
        ax.set_title(f"shear over normal stress, $\\mu$ = {mu:g}", fontsize=10)
        ax.set_ylim(bottom=0)
        ax.legend(fontsize=8)
    fig.suptitle(f"stress ratio near the target ({seeds_note(meshes)}; errors propagated to first order)",
                 fontsize=11)
    return fig


def plot_fields(args):
    meshes = [load_mesh(p) for p in args.files]
    mus, groups = by_mu(meshes)
    fig, axs = plt.subplots(len(mus), 2, figsize=(12, 4.2 * len(mus)), squeeze=False)
    for row, mu in enumerate(mus):
        ms = groups[mu]
        for m, c in zip(ms, colours(len(ms))):
            F = m["fields"]
            axs[row][0].errorbar(m["r"], F["T_g"], yerr=F["T_g_sem"], fmt="o-", ms=3, capsize=2, color=c,
                                 label=f"f = {m['fill']:.2f}")
            axs[row][1].errorbar(m["r"], F["phi"], yerr=F["phi_sem"], fmt="o-", ms=3, capsize=2, color=c,
                                 label=f"f = {m['fill']:.2f} ($\\phi_0$ = {m['fill'] * math.pi / (3 * math.sqrt(2)):.3f})")
        for ax, (title, unit) in zip(axs[row], (("granular temperature $T_g$", r"$T_g$ [$m u_0^2$]"),
                                                ("packing fraction $\\phi$", r"$\phi$"))):
            rtar_line(ax, ms[0])
            ax.set_xlabel(r"ring centre $r$ [$d$]")
            ax.set_ylabel(unit)
            ax.set_title(f"{title}, $\\mu$ = {mu:g}", fontsize=10)
            ax.set_ylim(bottom=0)
            ax.legend(fontsize=8)
    fig.suptitle(f"temperature and density near the target ({seeds_note(meshes)})", fontsize=11)
    return fig


# --- vdf ----------------------------------------------------------------------------------------------

def plot_vdf(args):
    meshes = [load_mesh(p) for p in args.files]
    mus, groups = by_mu(meshes)
    fig, axs = plt.subplots(len(mus), 3, figsize=(16, 4.4 * len(mus)), squeeze=False)
    c = np.linspace(-6, 6, 400)
    for row, mu in enumerate(mus):
        ms = groups[mu]
        for m, col in zip(ms, colours(len(ms))):
            v = m["vdf"]
            if not v:
                fail(f"{m['path']}: no /vdf")
            edges = v["bin_edges"]
            for k, a in enumerate(COMP):
                fl, fe = float(v["flatness"][k]), float(v["flatness_sem"][k])
                lab = f"f = {m['fill']:.2f}: flatness {fl:.2f}" + (f" ± {fe:.2f}" if fe > 0 else "")
                axs[row][k].stairs(v[f"f_{a}"], edges, color=col, lw=1.3, label=lab)
        for k, a in enumerate(COMP):
            ax = axs[row][k]
            ax.plot(c, np.exp(-c * c / 2) / math.sqrt(2 * math.pi), "k--", lw=1, label="Gaussian (flatness 3)")
            ax.plot(c, np.exp(-math.sqrt(2) * np.abs(c)) / math.sqrt(2), "k:", lw=1,
                    label="exponential (flatness 6)")
            ax.set_yscale("log")
            ax.set_ylim(1e-5, 1)
            ax.set_xlabel(f"$c_{{{TEX[a]}}} = u_{{{TEX[a]}}} / \\sqrt{{T_{{{TEX[a]}}}/m}}$")
            ax.set_ylabel(f"$f(c_{{{TEX[a]}}})$ (unit area)")
            ax.set_title(f"{a} component, $\\mu$ = {mu:g}", fontsize=10)
            ax.legend(fontsize=7, loc="lower center")
    fig.suptitle(f"velocity distributions pooled over the rings on the target ({seeds_note(meshes)})", fontsize=11)
    return fig


# --- strong friction ------------------------------------------------------------------------------------

def target_mean(m, name):
    """The sample-weighted mean of a field over the rings on the target."""
    F = m["fields"]
    w = F["samples"][m["on_target"]] if "samples" in F else np.ones(m["on_target"].sum())
    y = F[name][m["on_target"]]
    ok = np.isfinite(y)
    return float(np.sum(w[ok] * y[ok]) / np.sum(w[ok])) if ok.any() else float("nan")


def plot_strong(args):
    meshes = [load_mesh(p) for p in args.files]
    mus = sorted({m["mu"] for m in meshes})
    fig, (a_fl, a_R) = plt.subplots(1, 2, figsize=(14, 5.2))
    palette = plt.get_cmap("tab10")
    for i, mu in enumerate(mus):
        ms = sorted([m for m in meshes if m["mu"] == mu], key=lambda m: m["fill"])
        phi = np.array([target_mean(m, "phi") for m in ms])
        for k, a in enumerate(COMP):
            fl = np.array([float(m["vdf"]["flatness"][k]) for m in ms])
            fe = np.array([float(m["vdf"]["flatness_sem"][k]) for m in ms])
            a_fl.errorbar(phi, fl, yerr=fe, fmt=MARKERS[k] + "-", ms=5, capsize=2, color=palette(i),
                          alpha=1 if k == 0 else 0.75,
                          label=f"$\\mu$ = {mu:g}, $\\langle c_{{{TEX[a]}}}^4\\rangle$")
        if all("R" in m["fields"] for m in ms):
            for j, m in enumerate(ms):
                F = m["fields"]
                sel = m["on_target"]
                with np.errstate(divide="ignore", invalid="ignore"):
                    ratio = F["R"][sel] / F["T_g"][sel]
                    err = ratio * np.sqrt((F["R_sem"][sel] / F["R"][sel]) ** 2 + (F["T_g_sem"][sel] / F["T_g"][sel]) ** 2)
                a_R.errorbar(F["phi"][sel], ratio, xerr=F["phi_sem"][sel], yerr=err, fmt=MARKERS[i], ms=5,
                             capsize=2, color=palette(i), label=f"$\\mu$ = {mu:g}" if j == 0 else None)
    a_fl.axhline(3, color="k", ls="--", lw=0.9)
    a_fl.text(a_fl.get_xlim()[0], 3, " Gaussian", va="bottom", fontsize=8)
    a_fl.set_xlabel(r"packing fraction $\phi$ on the target (sample-weighted over its rings)")
    a_fl.set_ylabel(r"flatness $\langle c_a^4 \rangle$")
    a_fl.set_title("flatness of the velocity distributions (one point per fill)", fontsize=10)
    a_fl.legend(fontsize=7, ncol=2)
    a_R.set_xlabel(r"packing fraction $\phi$ of the ring")
    a_R.set_ylabel(r"$R / T_g$, $R = (I/3N)\sum_i |\omega_i - \bar\omega|^2$")
    a_R.set_title("rotational over granular temperature (one point per ring on the target)", fontsize=10)
    a_R.set_ylim(bottom=0)
    a_R.legend(fontsize=8)
    fig.suptitle(f"friction: mu = {', '.join(f'{mu:g}' for mu in mus)} ({seeds_note(meshes)})", fontsize=11)
    return fig


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("kind", choices=("v2", "stress", "ratio", "vdf", "fields", "strong"))
    ap.add_argument("files", nargs="+")
    ap.add_argument("-o", "--output", required=True, help="the PNG to write")
    args = ap.parse_args()
    h5open.check_output(args.output, TOOL)
    fig = {"v2": plot_v2, "stress": plot_stress, "ratio": plot_ratio, "vdf": plot_vdf, "fields": plot_fields,
           "strong": plot_strong}[args.kind](args)
    fig.tight_layout()
    h5open.save_figure(fig, args.output, TOOL, dpi=100)
    print(f"{TOOL}: wrote {args.output}")


if __name__ == "__main__":
    main()
