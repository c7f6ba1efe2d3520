#!/usr/bin/env python3
"""Draw scatter's distributions: the scattering angle psi (normalised pdf, with psi0 and <psi>)
and the azimuth dN/dphi (normalised, with the series (1/2pi)(1 + 2 sum v_n cos n phi) from the
measured v_n, which are listed in the legend with their errors).

usage: plot_scatter.py SCATTER.h5 [more.h5 ...] -o out.png

Several files (e.g. one per X or per eccentricity) are drawn on the same axes, labelled by X and
eps. Errors are over seeds (*_sem) when there are several seeds, else the grain-level ones
(*_sem_grains), as the legend says.
"""
import argparse
import math

import h5py
import matplotlib
import numpy as np

import h5open  # pipelines/h5open.py

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


TOOL = "plot_scatter.py"


def load(path):
    with h5open.open_complete(path, "scatter", TOOL, "not a scatter output") as f:
        return {k: f["scatter"][k][()] for k in f["scatter"] if isinstance(f["scatter"][k], h5py.Dataset)}


def err(s, name):
    """The error of `name`: over seeds with more than one seed, else grain-level; and which."""
    seeds = len(np.atleast_1d(s["counts"]))
    if seeds > 1:
        return s[f"{name}_sem"], f"s.e. over {seeds} seeds"
    return s[f"{name}_sem_grains"], "grain-level s.e. (one seed)"


def pm(v, e, sign="+"):
    if not (np.isfinite(e) and e > 0):
        return f"{v:{sign}.3f}"
    digits = min(6, max(0, 1 - int(math.floor(math.log10(e)))))
    return f"{v:{sign}.{digits}f} ± {e:.{digits}f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("files", nargs="+", help="scatter outputs")
    ap.add_argument("-o", "--output", required=True, help="the PNG to write")
    args = ap.parse_args()
    h5open.check_output(args.output, TOOL)

    loaded = sorted(((path, load(path)) for path in args.files),
                    key=lambda ps: (float(ps[1]["X"]), float(ps[1]["eps"])))
    tags = [f"X = {float(s['X']):.3g}" + (f", $\\epsilon$ = {float(s['eps']):.3g}" if float(s["eps"]) else "")
            for _, s in loaded]
    if len(set(tags)) < len(tags):  # the same scene twice: tell the files apart
        tags = [f"{t} [{p}]" for t, (p, _) in zip(tags, loaded)]
    many = len(loaded) > 1
    fig, (a_psi, a_phi) = plt.subplots(1, 2, figsize=(13, 5.6 + (0.45 * len(loaded) if many else 0)))
    hows = set()
    for tag, (path, s) in zip(tags, loaded):
        grains = int(np.sum(s["counts"]))
        seeds = len(np.atleast_1d(s["counts"]))
        # psi
        psi0, (psi0_e, how) = float(s["psi0"]), err(s, "psi0")
        pmean, (pmean_e, _) = float(s["psi_mean"]), err(s, "psi_mean")
        hows.add(how)
        line = a_psi.stairs(s["psi_pdf"], s["psi_edges"], lw=1.5,
                            label=f"{tag}: {grains} grains, {seeds} seed{'s' if seeds > 1 else ''}; "
                                  + rf"$\psi_0$ = {pm(psi0, float(psi0_e), '')} rad ({math.degrees(psi0):.1f}°), "
                                  + rf"$\langle\psi\rangle$ = {pm(pmean, float(pmean_e), '')}")
        c = line.get_edgecolor()
        a_psi.axvline(psi0, color=c, ls="--", lw=1)
        # phi
        v, (v_e, how) = s["v_n"], err(s, "v_n")
        a_phi.stairs(s["dN_dphi"], s["phi_edges"], lw=1.2, color=c, baseline=None, alpha=0.9)
        phi = np.linspace(-math.pi, math.pi, 400)
        series = 1 + 2 * sum(v[n] * np.cos(n * phi) for n in range(1, len(v)))
        vs = ", ".join(f"$v_{n}$ = {pm(float(v[n]), float(v_e[n]))}" for n in range(1, len(v)))
        a_phi.plot(phi, series / (2 * math.pi), "--", color=c, lw=1.2, label=f"{tag}: {vs}")
    a_psi.set_xlim(0, math.pi)
    a_psi.set_xticks([0, math.pi / 4, math.pi / 2, 3 * math.pi / 4, math.pi],
                     ["0", r"$\pi/4$", r"$\pi/2$", r"$3\pi/4$", r"$\pi$"])
    a_psi.set_xlabel(r"scattering angle $\psi = \arccos(-v_z/|v|)$ [rad]")
    a_psi.set_ylabel(r"$(1/N)\, dN/d\psi$ [1/rad]")
    a_psi.set_title(r"scattering angle (dashed: $\psi_0 = $ atan2$(\langle v_r\rangle, \langle -v_z\rangle)$)",
                    fontsize=10)
    a_psi.set_ylim(bottom=0)
    below = {"fontsize": 8, "loc": "upper center", "bbox_to_anchor": (0.5, -0.13), "frameon": False}
    a_psi.legend(**below)
    a_phi.set_xlim(-math.pi, math.pi)
    a_phi.set_xticks([-math.pi, -math.pi / 2, 0, math.pi / 2, math.pi],
                     [r"$-\pi$", r"$-\pi/2$", "0", r"$\pi/2$", r"$\pi$"])
    a_phi.axhline(1 / (2 * math.pi), color="0.8", lw=0.8, ls=":")
    a_phi.set_xlabel(r"azimuth of the velocity $\phi = $ atan2$(v_x, v_y)$, from the $y$ axis [rad]")
    a_phi.set_ylabel(r"$(1/N)\, dN/d\phi$ [1/rad]")
    a_phi.set_title(r"azimuth (solid: histogram; dashed: $\frac{1}{2\pi}(1 + 2\sum_n v_n \cos n\phi)$, "
                    r"$v_n = \langle\cos n\phi\rangle$)", fontsize=10)
    a_phi.set_ylim(bottom=0)
    a_phi.legend(**below)
    fig.suptitle("scatter: the grains thrown off the target; errors: " + "; ".join(sorted(hows)), fontsize=11)
    fig.tight_layout()
    h5open.save_figure(fig, args.output, TOOL, dpi=110)
    print(f"{TOOL}: wrote {args.output}")


if __name__ == "__main__":
    main()
