#!/usr/bin/env python3
"""Draw fitkin's outputs against kinetic theory.

usage: plot_fitkin.py KIND FILE [FILE ...] -o out.png

KIND and what it draws (FILE is the HDF5 file fitkin wrote with -o, or for `theory` its TSV):
  psi0       psi0 against X = D_tar/D_jet with its error bars, and the fitted curve; the fitted
             constants C0, C1, C2 with their errors and chi2/dof in the legend
  eos        P/(n T_g) and P_a/(n T_a) (a = r, theta, z) per ring against phi, with the theory
             1 + 2 phi (1 + e) chi(phi) at e (mu = 0) or e_bar (mu > 0)
  viscosity  eta* per ring against phi in both conventions (study: sigma_rz = -eta D_rz;
             Newtonian: sigma_rz = -2 eta D_rz) with the theory's eta*(phi, e); and sigma_rz
             against D_rz with the naive least-squares line
  yield      sigma_Y = sigma_rz + eta_kin D_rz per ring against r, with sigma_rz and -eta_kin D_rz
  theory     the table `fitkin theory` prints (a file, or - for stdin), or a *.theory.tsv fitkin
             wrote beside an output: chi, P/(nT), eta* against phi

examples:
  build/bin/fitkin psi0 scatter-X*.h5 -o fit.h5 && plot_fitkin.py psi0 fit.h5 -o fit.png
  build/bin/fitkin theory --e 0.75 --phi 0.05,0.1,0.2,0.3,0.4,0.5 | plot_fitkin.py theory - --label 'e = 0.75' -o th.png

Error bars are the standard errors fitkin propagated from meshstats' sems over seeds (zero with one
seed); points with NaN (empty rings, zero D_rz) are skipped.
"""
import argparse
import io
import math
import sys

import h5py
import matplotlib
import numpy as np

import h5open  # pipelines/h5open.py

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

GROUP = {"psi0": "fit", "eos": "eos", "viscosity": "viscosity", "yield": "yield"}
MARKERS = "osD^v<>p*h"


TOOL = "plot_fitkin.py"


def fail(msg):
    raise SystemExit(f"{TOOL}: {msg}")


def read_group(path, group):
    """The datasets of /<group> (recursively, as 'sub/name'), the parameter attributes, the attrs."""
    kind = [k for k, v in GROUP.items() if v == group][0]
    with h5open.open_complete(path, group, TOOL, f"not a fitkin {kind} output") as f:
        data = {}

        def grab(name, obj):
            if isinstance(obj, h5py.Dataset):
                data[name] = obj[()]

        f[group].visititems(grab)
        params = {}
        if "parameters" in f:
            for tool in f["parameters"]:
                params[tool] = dict(f["parameters"][tool].attrs)
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f[group].attrs.items()}
    return data, params, attrs


def scalar(x):
    return float(np.asarray(x).reshape(-1)[0])


def pm(v, e):
    """v ± e with a sensible number of digits."""
    if not (np.isfinite(e) and e > 0):
        return f"{v:.4g}"
    digits = max(0, 1 - int(math.floor(math.log10(e))))
    return f"{v:.{digits}f} ± {e:.{digits}f}" if digits < 8 else f"{v:.3g} ± {e:.2g}"


def e_label(e_eff, e=None, mu=None):
    """'e = 0.75' for frictionless runs, 'e_bar = 0.616 (e = 0.75, mu = 0.2)' otherwise."""
    if mu is None or e is None:
        return f"$e_{{\\rm eff}}$ = {e_eff:.4g}"
    if mu == 0:
        return f"$e$ = {e_eff:.4g}"
    return rf"$\bar e$ = {e_eff:.4g} ($e$ = {e:.4g}, $\mu$ = {mu:.4g})"


def sem_note(*arrays):
    """What the error bars are: meshstats' sems are 0 with one seed."""
    vals = np.concatenate([np.ravel(np.asarray(a, float)) for a in arrays])
    vals = vals[np.isfinite(vals)]
    return "error bars: s.e. over seeds" if (vals > 0).any() else "one seed: no error bars"


def file_tag(paths, path):
    return "" if len(paths) == 1 else f" [{path}]"


def run_e_mu(params):
    run = params.get("demrun", {})
    e = run.get("e")
    mu = run.get("mu")
    return (None if e is None else float(e)), (None if mu is None else float(mu))


def theory_curves(ax, data, y, e_mu, label, **kw):
    """Draw /<group>/theory/<y> against phi, one curve per e_eff."""
    if "theory/phi" not in data:
        return
    te, tphi, ty = data["theory/e"], data["theory/phi"], data[f"theory/{y}"]
    for e_eff in np.unique(te):
        k = te == e_eff
        e, mu = e_mu.get(float(e_eff), (None, None))
        ax.plot(tphi[k], ty[k], "-", lw=1.3, label=f"{label}, {e_label(float(e_eff), e, mu)}", **kw)


# --- psi0 -------------------------------------------------------------------------------------------

def plot_psi0(args):
    if args.label and len(args.label) != len(args.files):
        fail(f"--label: give one per file ({len(args.files)}), got {len(args.label)}")
    fig, ax = plt.subplots(figsize=(7.5, 5.2 + (1.2 * (len(args.files) - 1) if args.label else 0)))
    for i, path in enumerate(args.files):
        d, _, _ = read_group(path, "fit")
        tag = f" [{args.label[i]}]" if args.label else file_tag(args.files, path)
        X, y, s = d["data/X"], d["data/psi0"], d["data/psi0_sem"]
        weighted = bool(scalar(d["weighted"]))
        pts = ax.errorbar(X, y, yerr=s, fmt=MARKERS[i % len(MARKERS)], ms=5, capsize=3,
                          label=f"scatter, {len(X)} targets" + ("" if weighted else " (one seed: no error bars)")
                          + tag)
        chi2, dof = scalar(d["chi2"]), int(scalar(d["dof"]))
        what = "$\\chi^2$" if weighted else "sum of squared residuals"
        consts = ", ".join(f"$C_{k}$ = {pm(scalar(d[f'C{k}']), scalar(d[f'C{k}_err']))}" for k in range(3))
        how = "weighted" if weighted else "unweighted, errors scaled by $\\sqrt{\\chi^2/\\nu}$"
        ax.plot(d["curve/X"], d["curve/psi0"], "-", color=pts[0].get_color(),
                label=f"fit ({how}):\n{consts}\n{what} = {chi2:.3g}, $\\nu$ = {dof} degrees of freedom" + tag)
    ax.axhline(math.pi / 2, color="0.75", lw=0.8, ls=":")
    ax.text(ax.get_xlim()[1], math.pi / 2, r"$\pi/2$ ", ha="right", va="bottom", color="0.5", fontsize=8)
    deg = ax.secondary_yaxis("right", functions=(np.degrees, np.radians))
    deg.set_ylabel(r"$\psi_0$ [degrees]")
    ax.set_xlabel(r"$X = D_{\rm tar} / D_{\rm jet}$")
    ax.set_ylabel(r"$\psi_0$ [rad]")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.set_title(r"scattering angle: $\psi_0 = \sqrt{C_0'^2 (1 - e^{-C_1^2 X^2 / C_0'^2})} + C_2$,"
                 r" $C_0' = C_0 - C_2$", fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    return fig


# --- eos --------------------------------------------------------------------------------------------

def plot_eos(args):
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    comps = (("Z", r"$P/(n T_g)$", "k"), ("Z_r", r"$P_r/(n T_r)$", None),
             ("Z_theta", r"$P_\theta/(n T_\theta)$", None), ("Z_z", r"$P_z/(n T_z)$", None))
    for i, path in enumerate(args.files):
        d, _, _ = read_group(path, "eos")
        tag = file_tag(args.files, path)
        e_mu = {float(a): (float(b), float(c)) for a, b, c in zip(d["e_eff"], d["e"], d["mu"])}
        for j, (name, label, colour) in enumerate(comps):
            kw = {"color": colour} if colour else {}
            ax.errorbar(d["phi"], d[name], xerr=d["phi_sem"], yerr=d[f"{name}_sem"],
                        fmt=MARKERS[j], ms=5 if j == 0 else 4, capsize=2, alpha=1 if j == 0 else 0.8,
                        label=label + tag, **kw)
        for k in range(len(d["phi"])):
            ax.annotate(f"{int(d['ring'][k])}", (d["phi"][k], d["Z"][k]), textcoords="offset points",
                        xytext=(5, -9), fontsize=7, color="0.4")
        theory_curves(ax, d, "pressure", e_mu, r"theory $1 + 2\phi(1+e)\chi(\phi)$", color="tab:red")
    finite = np.concatenate([np.atleast_1d(read_group(p, "eos")[0]["phi"]) for p in args.files])
    finite = finite[np.isfinite(finite) & (finite > 0)]
    if finite.size:
        ax.set_xlim(0, min(0.64, finite.max() + 0.1))
        ax.set_ylim(bottom=0)
        # the theory rises steeply near jamming: keep the measured points readable
        ymax = np.nanmax([np.nanmax(np.abs(read_group(p, "eos")[0][c[0]])) for p in args.files for c in comps])
        if np.isfinite(ymax):
            ax.set_ylim(0, 1.3 * ymax)
    ax.set_xlabel(r"packing fraction $\phi$")
    ax.set_ylabel(r"compressibility factor $P / (n T)$")
    d0 = read_group(args.files[0], "eos")[0]
    ax.set_title(f"equation of state, one point per ring (labels: ring; {sem_note(d0['Z_sem'], d0['phi_sem'])})", fontsize=10)
    ax.legend(fontsize=8)
    return fig


# --- viscosity --------------------------------------------------------------------------------------

def plot_viscosity(args):
    fig, (a_eta, a_sd) = plt.subplots(1, 2, figsize=(13, 5.2))
    for i, path in enumerate(args.files):
        d, params, _ = read_group(path, "viscosity")
        tag = file_tag(args.files, path)
        e, mu = run_e_mu(params)
        e_mu = {float(x): (e, mu) for x in np.unique(d["e_eff"])} if len(args.files) == 1 else {}
        a_eta.errorbar(d["phi"], d["eta_star_study"], xerr=d["phi_sem"], yerr=d["eta_star_study_sem"],
                       fmt="o", ms=5, capsize=2, color="k",
                       label=r"measured, study: $\sigma_{rz} = -\eta D_{rz}$" + tag)
        a_eta.errorbar(d["phi"], d["eta_star_newtonian"], xerr=d["phi_sem"], yerr=d["eta_star_newtonian_sem"],
                       fmt="s", ms=4, capsize=2, color="tab:blue", alpha=0.8,
                       label=r"measured, Newtonian: $\sigma_{rz} = -2\eta D_{rz}$" + tag)
        for k in range(len(d["phi"])):
            a_eta.annotate(f"{int(d['ring'][k])}", (d["phi"][k], d["eta_star_study"][k]),
                           textcoords="offset points", xytext=(4, 4), fontsize=7, color="0.4")
        theory_curves(a_eta, d, "eta_star", e_mu, r"theory $\eta^*(\phi, e)$ (study convention)",
                      color="tab:red")

        pts = a_sd.errorbar(d["D_rz"], d["sigma_rz"], xerr=d["D_rz_sem"], yerr=d["sigma_rz_sem"],
                            fmt=MARKERS[i % len(MARKERS)], ms=5, capsize=2, label="rings" + tag)
        for k in range(len(d["D_rz"])):
            a_sd.annotate(f"{int(d['ring'][k])}", (d["D_rz"][k], d["sigma_rz"][k]),
                          textcoords="offset points", xytext=(4, 4), fontsize=7, color="0.4")
        slopes, inters = np.atleast_1d(d["naive/slope"]), np.atleast_1d(d["naive/intercept"])
        x = np.array([np.nanmin(d["D_rz"]), np.nanmax(d["D_rz"])]) if np.isfinite(d["D_rz"]).any() else None
        if x is not None and len(slopes) > 1:
            for f_i, (b, a) in enumerate(zip(slopes, inters)):
                if np.isfinite(b):
                    a_sd.plot(x, a + b * x, "--", lw=0.8, color=pts[0].get_color(),
                              label=f"naive line, file {f_i}: slope {b:.3g}" + tag)
        b_all, a_all = scalar(d["naive/slope_all"]), scalar(d["naive/intercept_all"])
        if x is not None and np.isfinite(b_all):
            span = x[1] - x[0]
            xx = np.array([x[0] - 0.1 * span, x[1] + 0.1 * span])
            a_sd.plot(xx, a_all + b_all * xx, "-", color="tab:red",
                      label=f"naive least squares: slope {b_all:.3g}, intercept {a_all:.3g}\n"
                            rf"(naive $\eta = -$slope = {-b_all:.3g} $m u_0/d^2$)" + tag)
    a_eta.axhline(0, color="0.85", lw=0.8)
    a_eta.set_xlabel(r"packing fraction $\phi$")
    a_eta.set_ylabel(r"$\eta^* = \eta/\eta_0$, $\eta_0 = (5/16 d^2)\sqrt{m T_g/\pi}$")
    d0 = read_group(args.files[0], "viscosity")[0]
    note = sem_note(d0["eta_star_study_sem"], d0["sigma_rz_sem"], d0["D_rz_sem"])
    a_eta.set_title(r"shear viscosity per ring ($0.2 R_{\rm tar} \leq r \leq R_{\rm tar}$; labels: ring; "
                    + note + ")", fontsize=10)
    phis = np.concatenate([np.atleast_1d(read_group(p, "viscosity")[0]["phi"]) for p in args.files])
    phis = phis[np.isfinite(phis)]
    a_eta.set_xlim(0, min(0.64, phis.max() + 0.1) if phis.size else 0.64)
    ys = np.concatenate([np.atleast_1d(read_group(p, "viscosity")[0][c]) for p in args.files
                         for c in ("eta_star_study", "eta_star_newtonian")])
    ys = ys[np.isfinite(ys)]
    if ys.size:
        lo, hi = min(0.0, ys.min()), max(0.0, ys.max())
        a_eta.set_ylim(lo - 0.05 * (hi - lo + 1e-12), hi + 0.3 * (hi - lo + 1e-12))
    a_eta.legend(fontsize=8)
    a_sd.axhline(0, color="0.85", lw=0.8)
    a_sd.axvline(0, color="0.85", lw=0.8)
    a_sd.set_xlabel(r"strain rate $D_{rz} = (\partial_z v_r + \partial_r v_z)/2$ [$u_0/d$]")
    a_sd.set_ylabel(r"shear stress $\sigma_{rz}$ [$m u_0^2/d^3$]")
    a_sd.set_title(r"$\sigma_{rz}$ against $D_{rz}$ (rings of the band)", fontsize=10)
    a_sd.legend(fontsize=8)
    return fig


# --- yield ------------------------------------------------------------------------------------------

def plot_yield(args):
    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    for i, path in enumerate(args.files):
        d, params, _ = read_group(path, "yield")
        tag = file_tag(args.files, path)
        r = 0.5 * (d["r_lo"] + d["r_hi"])
        half = 0.5 * (d["r_hi"] - d["r_lo"])
        ax.errorbar(r, d["sigma_Y"], xerr=half, yerr=d["sigma_Y_sem"], fmt="o", ms=5, capsize=3, color="k",
                    label=r"$\sigma_Y = \sigma_{rz} + \eta_{\rm kin} D_{rz}$" + tag)
        ax.errorbar(r, d["sigma_rz"], yerr=d["sigma_rz_sem"], fmt="s", ms=4, capsize=2, alpha=0.7,
                    color="tab:blue", label=r"$\sigma_{rz}$ (measured)" + tag)
        ax.plot(r, -d["eta_kin"] * d["D_rz"], "v--", ms=4, alpha=0.7, color="tab:green",
                label=r"$-\eta_{\rm kin} D_{rz}$ (kinetic theory)" + tag)
        diameter = params.get("wallgen", {}).get("diameter")
        if diameter is not None:
            ax.axvline(float(diameter) / 2, color="0.6", lw=0.8, ls=":")
            ax.text(float(diameter) / 2, ax.get_ylim()[1], r" $R_{\rm tar}$", va="top", color="0.4", fontsize=8)
        e, mu = run_e_mu(params)
        if i == 0:
            e_eff = np.unique(d["e_eff"])
            ax.set_title("yield stress per ring; theory at " + ", ".join(
                e_label(float(x), e, mu) for x in e_eff) + f"\n({sem_note(d['sigma_Y_sem'])})", fontsize=10)
    ax.axhline(0, color="0.85", lw=0.8)
    ax.set_xlabel(r"ring centre $r$ [$d$] (horizontal bars: ring width)")
    ax.set_ylabel(r"stress [$m u_0^2/d^3$]")
    ax.legend(fontsize=8)
    return fig


# --- theory -----------------------------------------------------------------------------------------

def read_tsv(path):
    try:
        text = sys.stdin.read() if path == "-" else open(path, encoding="utf-8").read()
    except OSError as exc:
        fail(f"{path}: cannot read ({exc.strerror})")
    name = "stdin" if path == "-" else path
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    if not lines:
        fail(f"{name}: empty, expected the table `fitkin theory` prints")
    head = lines[0].split("\t")
    for col in ("phi", "chi", "pressure", "eta_star"):
        if col not in head:
            fail(f"{name}: no column '{col}' in the header; expected the table `fitkin theory` prints")
    try:
        rows = np.loadtxt(io.StringIO("\n".join(lines[1:])), delimiter="\t", ndmin=2)
    except ValueError as exc:
        fail(f"{name}: not a numeric table ({exc})")
    return {h: rows[:, j] for j, h in enumerate(head)}


def plot_theory(args):
    if args.label and len(args.label) != len(args.files):
        fail(f"--label: give one per file ({len(args.files)}), got {len(args.label)}")
    fig, axs = plt.subplots(1, 3, figsize=(14, 4.6))
    for i, path in enumerate(args.files):
        t = read_tsv(path)
        name = args.label[i] if args.label else ("stdin" if path == "-" else path)
        # `fitkin theory` has no e column (give --label); fitkin's *.theory.tsv has one
        groups = [(None, np.ones(len(t["phi"]), bool))] if "e" not in t else \
            [(e, t["e"] == e) for e in np.unique(t["e"])]
        for e, k in groups:
            label = name if e is None else f"{name}: $e_{{\\rm eff}}$ = {e:.4g}"
            order = np.argsort(t["phi"][k])
            style = "o-" if k.sum() < 40 else "-"
            for ax, col in zip(axs, ("chi", "pressure", "eta_star")):
                ax.plot(t["phi"][k][order], t[col][k][order], style, ms=4, label=label)
    ylabels = (r"$\chi(\phi)$", r"$P / (n T) = 1 + 2\phi(1+e)\chi(\phi)$", r"$\eta^* = \eta / \eta_0$")
    titles = ("pair correlation at contact", "equation of state", "shear viscosity (study convention)")
    for ax, yl, ti in zip(axs, ylabels, titles):
        ax.set_xlabel(r"packing fraction $\phi$")
        ax.set_ylabel(yl)
        ax.set_title(ti, fontsize=10)
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.suptitle("kinetic theory (fitkin theory)", fontsize=11)
    return fig


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("kind", choices=("psi0", "eos", "viscosity", "yield", "theory"))
    ap.add_argument("files", nargs="+", help="fitkin outputs of that kind (for theory: TSV files or -)")
    ap.add_argument("--label", action="append",
                    help="theory and psi0: the legend of each file, e.g. 'e = 0.75' (repeat once per file)")
    ap.add_argument("-o", "--output", required=True, help="the PNG to write")
    args = ap.parse_args()
    if args.label and args.kind not in ("theory", "psi0"):
        ap.error("--label applies to KIND theory and psi0 only (the other outputs carry their e)")
    h5open.check_output(args.output, TOOL)
    fig = {"psi0": plot_psi0, "eos": plot_eos, "viscosity": plot_viscosity, "yield": plot_yield,
           "theory": plot_theory}[args.kind](args)
    fig.tight_layout()
    h5open.save_figure(fig, args.output, TOOL, dpi=110)
    print(f"{TOOL}: wrote {args.output}")


if __name__ == "__main__":
    main()
