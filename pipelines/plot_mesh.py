#!/usr/bin/env python3
"""Draw the ring profiles of a meshstats file against r: phi, the temperatures T_a, the pressure
and the stress components, the mean velocities and D_rz, each with its standard error over seeds.

usage: plot_mesh.py mesh.h5 [more.h5 ...] -o profiles.png
"""
import argparse

import matplotlib

import h5open  # pipelines/h5open.py

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TOOL = "plot_mesh.py"
AXES = ("r", "theta", "z")
TEX = {"r": "r", "theta": r"\theta ", "z": "z"}


def load(path):
    with h5open.open_complete(path, "fields", TOOL, "not a meshstats output") as f:
        if "mesh" not in f:
            raise SystemExit(f"{TOOL}: {path}: not a meshstats output (no /mesh)")
        fields = {k: f["fields"][k][()] for k in f["fields"]}
        edges = f["mesh/r_edges"][()]
        r_tar = f["mesh"].attrs.get("r_tar", None)
        count = f["fields"].attrs.get("count", [0, 0])
    return fields, edges, r_tar, count


def band(ax, r, y, e, label, **kw):
    ax.errorbar(r, y, yerr=e, marker="o", ms=3, capsize=2, label=label, **kw)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("files", nargs="+", help="meshstats outputs")
    ap.add_argument("-o", "--output", required=True, help="the PNG to write")
    args = ap.parse_args()
    h5open.check_output(args.output, TOOL)
    loaded = [(path, load(path)) for path in args.files]  # every file checked before drawing

    fig, axs = plt.subplots(2, 3, figsize=(14, 8))
    (a_phi, a_T, a_P), (a_sig, a_v, a_D) = axs
    for path, (F, edges, r_tar, count) in loaded:
        r = 0.5 * (edges[:-1] + edges[1:])
        tag = "" if len(args.files) == 1 else f" {path}"
        band(a_phi, r, F["phi"], F["phi_sem"], r"$\phi$" + tag)
        for a in AXES:
            band(a_T, r, F[f"T_{a}"], F[f"T_{a}_sem"], f"$T_{{{TEX[a]}}}$" + tag)
        band(a_T, r, F["T_g"], F["T_g_sem"], "$T_g$" + tag, color="k")
        band(a_P, r, F["P"], F["P_sem"], "$P$" + tag, color="k")
        for a in AXES:
            if f"P_{a}" in F:
                band(a_P, r, F[f"P_{a}"], F[f"P_{a}_sem"], f"$P_{{{TEX[a]}}}$" + tag)
        s, se = F["sigma"], F["sigma_sem"]
        for i, j in ((0, 2), (2, 0), (0, 1), (1, 2)):
            name = rf"$\sigma_{{{TEX[AXES[i]]}{TEX[AXES[j]]}}}$"
            band(a_sig, r, s[:, i, j], se[:, i, j], name + tag)
        for a in AXES:
            band(a_v, r, F[f"v_{a}"], F[f"v_{a}_sem"], f"$v_{{{TEX[a]}}}$" + tag)
        band(a_D, r, F["D_rz"], F["D_rz_sem"], "$D_{rz}$" + tag, color="k")
        if "dvr_dz" in F:
            a_D.plot(r, F["dvr_dz"], "v--", ms=3, label=r"$\partial v_r/\partial z$" + tag)
            a_D.plot(r, F["dvz_dr"], "^--", ms=3, label=r"$\partial v_z/\partial r$" + tag)
        if r_tar is not None:
            for ax in axs.flat:
                ax.axvline(r_tar, color="0.7", lw=0.8, ls=":")
    titles = ("packing fraction", "temperatures [m u0^2]", "pressure, normal stresses [m u0^2/d^3]",
              "shear stresses [m u0^2/d^3]", "mean velocity [u0]", "strain rate [u0/d]")
    for ax, title in zip(axs.flat, titles):
        ax.set_title(title)
        ax.set_xlabel("r [d]")
        ax.axhline(0, color="0.85", lw=0.8)
        ax.legend(fontsize=8)
    frames, seeds = (int(count[0]), int(count[1])) if len(count) == 2 else (0, 0)
    fig.suptitle(f"meshstats profiles ({frames} frames, {seeds} seeds; error bars: s.e. over seeds)")
    fig.tight_layout()
    h5open.save_figure(fig, args.output, TOOL, dpi=110)
    print(f"{TOOL}: wrote {args.output}")


if __name__ == "__main__":
    main()
