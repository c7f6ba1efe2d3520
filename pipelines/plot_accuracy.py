#!/usr/bin/env python3
"""Draw the accuracy-cost study (bench/accuracy.py's accuracy.tsv) and write its summary.

One panel per observable: relative error against cost (log-log), one curve per integrator, each
point labelled with its dt/t_c; the cost of a point is demrun's CPU time on the small jet at that
step (for the binary collision too, which itself costs nothing), and on the elastic gas for the
energy drift. The default 0.02 t_c is circled, each integrator's knee starred. A seventh panel
shows the cost against the step.

The knee: the largest step (the cheapest run) up to which e and t_c of the binary collision (the
observables that resolve the step's error) are within --tol (1 %) of the reference and the jet
runs (a run stopped by demrun's overlap guard, status "guard", is past it). The jet's chaotic
observables are checked against twice their realisation noise (the spread of the difference of
two realisations), and for a trend with the step (a straight-line fit, in the summary). Past the knee the error grows faster than the time
saved; below it more time buys no measurable accuracy. Also printed per observable.

Usage: plot_accuracy.py accuracy.tsv [--meta meta.tsv] -o accuracy.png [--summary summary.md] [--tol 0.01]
"""
import argparse
import csv
import math

import matplotlib
import numpy as np

import h5open  # pipelines/h5open.py

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TOOL = "plot_accuracy.py"
COLUMNS = ("case", "integrator", "observable", "status", "dt_over_tc", "dt", "value", "reference", "error",
           "noise", "cost_s", "run_wall_s")

LABEL = {"e": "e (collision)", "t_c": "t_c (collision)", "energy_drift": "energy drift (elastic gas)",
         "psi0": "psi0 (jet)", "sigma_zz": "sigma_zz inner rings (jet)", "T_g": "T_g inner rings (jet)"}
INTEG_COLOUR = {"ab2": "C0", "vv": "C1"}
STYLE = {"ab2": dict(ls="-", marker="o"), "vv": dict(ls="--", marker="s")}
FLOOR = 1e-7  # errors drawn no lower than this (an exact zero has no place on a log axis)


def read_tsv(path, columns):
    """The rows of a TSV with a header holding `columns`; fails with one line otherwise."""
    try:
        with open(path, encoding="utf-8") as f:
            rows = list(csv.DictReader(f, delimiter="\t"))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise SystemExit(f"{TOOL}: {path}: cannot read ({getattr(exc, 'strerror', None) or exc})")
    missing = [c for c in columns if not rows or c not in rows[0]]
    if missing:
        raise SystemExit(f"{TOOL}: {path}: no rows, or no column {', '.join(missing)}")
    return rows


def read(path):
    rows = read_tsv(path, COLUMNS)
    try:
        for r in rows:
            for k in ("dt_over_tc", "dt", "value", "reference", "error", "noise", "cost_s", "run_wall_s"):
                r[k] = float(r[k])
            if r["status"] != "ok":
                r["error"] = float("inf")
    except (TypeError, ValueError) as exc:
        raise SystemExit(f"{TOOL}: {path}: not a numeric table ({exc})")
    return rows


def allowed(r, tol):
    return max(tol, 2 * r["noise"])  # noise is already relative


KNEE_OBS = ("e", "t_c")  # deterministic: they resolve the step's error (the jet's are noise-limited)


def knees(rows, tol):
    """Per integrator: the knee, the largest dt/t_c such that at every step up to it e and t_c of
    the collision are within tol and the jet ran (was not stopped by the guard); and per
    observable the largest step before its first failure (jet observables: error above twice
    their noise; the elastic gas, e = 1, has its own steps and bound)."""
    out = {}
    for integ in sorted({r["integrator"] for r in rows}):
        rs = [r for r in rows if r["integrator"] == integ]
        per_obs = {}
        for obs in sorted({r["observable"] for r in rs}):
            pts = sorted((r["dt_over_tc"], r["error"] <= allowed(r, tol)) for r in rs if r["observable"] == obs)
            good = None
            for x, ok in pts:
                if not ok:
                    break
                good = x
            per_obs[obs] = good
        best = None
        for x in sorted({r["dt_over_tc"] for r in rs if r["case"] != "elastic"}):
            pts = [r for r in rs if r["dt_over_tc"] == x and r["case"] != "elastic"]
            if not all(p["status"] == "ok" and (p["observable"] not in KNEE_OBS or p["error"] <= tol) for p in pts):
                break
            best = x
        out[integ] = (best, per_obs)
    return out


def trends(rows):
    """The jet observables' change over the sweep: a straight line value/reference = a + b dt/t_c
    fitted to the runs that finished; returns b (x_max - x_min) and its standard error, per
    integrator and observable. A step error shows as a change beyond its error bar."""
    out = {}
    for integ in ("ab2", "vv"):
        for obs in ("psi0", "sigma_zz", "T_g"):
            pts = [(r["dt_over_tc"], r["value"] / r["reference"]) for r in rows
                   if r["integrator"] == integ and r["observable"] == obs and r["status"] == "ok"]
            if len(pts) < 4:
                continue
            x, y = map(np.array, zip(*pts))
            coef, cov = np.polyfit(x, y, 1, cov=True)
            span = x.max() - x.min()
            out[(integ, obs)] = (coef[0] * span, math.sqrt(cov[0, 0]) * span, x.min(), x.max())
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("table")
    ap.add_argument("--meta")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--summary")
    ap.add_argument("--tol", type=float, default=0.01)
    a = ap.parse_args()
    for out in (a.output, a.summary):
        if out:
            h5open.check_output(out, TOOL)
    rows = read(a.table)
    meta = {}
    if a.meta:
        try:
            meta = {r["key"]: float(r["value"]) for r in read_tsv(a.meta, ("key", "value"))}
        except (TypeError, ValueError) as exc:
            raise SystemExit(f"{TOOL}: {a.meta}: not a key/value table ({exc})")
    kn = knees(rows, a.tol)

    fig, axes = plt.subplots(2, 4, figsize=(17, 8))
    panels = list(LABEL)  # six observables, then the cost against the step, then the legend
    for ax, obs in zip(axes.flat, panels):
        knee_obs = obs != "energy_drift"
        for integ in ("ab2", "vv"):
            rs = sorted((r for r in rows if r["integrator"] == integ and r["observable"] == obs),
                        key=lambda r: r["dt_over_tc"])
            ok = [r for r in rs if r["status"] == "ok"]
            kw = dict(color=INTEG_COLOUR[integ], ms=4, lw=1.2, **STYLE[integ])
            ax.plot([r["cost_s"] for r in ok], [max(r["error"], FLOOR) for r in ok], label=integ, **kw)
            for r in ok:  # each point says its step
                ax.annotate(f"{r['dt_over_tc']:g}", (r["cost_s"], max(r["error"], FLOOR)), fontsize=6,
                            color=INTEG_COLOUR[integ], xytext=(3, 2), textcoords="offset points")
            x = kn.get(integ, (None,))[0]
            for r in ok:
                if knee_obs and x is not None and r["dt_over_tc"] == x:
                    ax.plot(r["cost_s"], max(r["error"], FLOOR), marker="*", ms=14, mfc="none",
                            mec="k", mew=1.2, ls="")
                if r["dt_over_tc"] == 0.02:
                    ax.plot(r["cost_s"], max(r["error"], FLOOR), marker="o", ms=10, mfc="none",
                            mec="0.4", ls="")
            stopped = [r for r in rs if r["status"] != "ok"]
            if stopped:
                ax.text(0.98, 0.03 if integ == "vv" else 0.09, f"{integ}: stopped by the overlap guard at "
                        + ", ".join(f"{r['dt_over_tc']:g}" for r in stopped) + " t_c",
                        transform=ax.transAxes, ha="right", va="bottom", fontsize=7, color=INTEG_COLOUR[integ])
        nz = [r["noise"] for r in rows if r["observable"] == obs]
        if nz and nz[0] > 0:
            ax.axhline(2 * nz[0], color="C3", ls=":", lw=1.2, label="2 x realisation noise")
        ax.axhline(a.tol, color="0.5", lw=0.8, label=f"tolerance {a.tol:g}")
        ax.set_xscale("log"); ax.set_yscale("log")
        ax.set_title(LABEL[obs], fontsize=10)
        ax.set_xlabel("CPU time of the " + ("gas run" if obs == "energy_drift" else "jet run") + " [s]", fontsize=8)
        ax.set_ylabel("relative error" if obs != "energy_drift" else "|relative energy change|", fontsize=8)
        ax.grid(True, which="major", alpha=0.3)
        ax.tick_params(labelsize=7)
    ax = axes.flat[6]
    for integ in ("ab2", "vv"):
        rs = sorted({(r["dt_over_tc"], r["cost_s"]) for r in rows if r["integrator"] == integ
                     and r["case"] == "jet" and r["status"] == "ok"})
        if rs:
            ax.plot(*zip(*rs), color=INTEG_COLOUR[integ], ms=4, **STYLE[integ], label=f"{integ}, jet")
    ax.axvline(0.02, color="0.4", lw=0.8, ls="-.")
    ax.set_xscale("log"); ax.set_yscale("log")
    ax.set_xlabel("dt / t_c", fontsize=8); ax.set_ylabel("CPU time [s]", fontsize=8)
    ax.set_title("cost of the jet run against the step", fontsize=10)
    ax.grid(True, which="major", alpha=0.3); ax.tick_params(labelsize=7); ax.legend(fontsize=7)
    ax = axes.flat[7]
    ax.axis("off")
    handles, labels = axes.flat[3].get_legend_handles_labels()
    handles += [plt.Line2D([], [], marker="*", ms=14, mfc="none", mec="k", ls=""),
                plt.Line2D([], [], marker="o", ms=10, mfc="none", mec="0.4", ls="")]
    labels += ["knee (e and t_c within tolerance and the jet runs, up to it)", "the default 0.02 t_c"]
    ax.legend(handles, labels, loc="upper left", fontsize=8, frameon=False)
    text = [f"knee {i}: {x:g} t_c" if x is not None else f"knee {i}: none" for i, (x, _) in kn.items()]
    ax.text(0.0, 0.35, "\n".join(text) + "\nnumbers at the points: dt / t_c", transform=ax.transAxes,
            fontsize=9, va="top")
    fig.tight_layout()
    h5open.save_figure(fig, a.output, TOOL, dpi=90)

    if a.summary:
        write_summary(a, rows, meta, kn)


def fmt(r):
    if r is None:
        return "-"
    if r["status"] != "ok":
        return "**stopped**"
    e = r["error"]
    s = f"{100 * e:.2g} %" if e >= 1e-4 else f"{e:.1e}"
    return f"**{s}**" if r["error"] > allowed(r, 0.01) else s


def write_summary(a, rows, meta, kn):
    L = ["# Accuracy-cost study", ""]
    if meta:
        L += [f"Small jet: {int(meta['jet_grains'])} grains (D_jet = 6 d, L = 60 d, fill 0.9, D_tar = 13 d, "
              f"e = 0.75, mu = 0.2, to t = 75, mesh over 10 < t < 58); t_c = {meta['t_c']:.5f}; stability bound "
              f"{meta['bound_ab2']:.4f} t_c (ab2), {meta['bound_vv']:.4f} t_c (vv); elastic gas "
              f"(e = 1): {meta['bound_elastic_ab2']:.4f} t_c (ab2), {meta['bound_elastic_vv']:.4f} t_c (vv).",
              f"References (ab2, fine steps): e = {meta['ref_e']:.6f} (model {meta['model_e']:.6f}), "
              f"t_c = {meta['ref_t_c']:.6f} (model {meta['model_t_c']:.6f}), energy drift "
              f"{meta['ref_drift']:.1e}, psi0 = {meta['ref_psi0']:.4f}, sigma_zz = {meta['ref_sigma_zz']:.4f}, "
              f"T_g = {meta['ref_T_g']:.5f} (sigma_zz and T_g over the rings r < 0.6 R_tar); the jet reference took "
              f"{meta['ref_jet_cpu_s']:.0f} s CPU. "
              f"Whole study: {meta['total_s']:.0f} s.", ""]
    L += [f"Knee (the largest step up to which e and t_c of the collision are within {100 * a.tol:g} % of "
          "the reference and the jet runs; per observable, the largest step before the first one out of "
          "tolerance, the jet's observables against twice their realisation noise, the energy drift "
          "(e = 1) on its own steps):", ""]
    for integ, (x, per) in kn.items():
        cost = {r["dt_over_tc"]: r["cost_s"] for r in rows if r["integrator"] == integ and r["case"] == "jet"}
        per_s = ", ".join(f"{o} {v:g}" if v is not None else f"{o} none" for o, v in per.items())
        L.append(f"- {integ}: **{x:g} t_c**" + (f" ({cost[x]:.1f} s CPU for the jet)" if x in cost else "")
                 + f"; per observable: {per_s}")
    L += ["", "Relative errors (bold: out of tolerance); cost = demrun's CPU time on the jet at that step "
          "(on the gas for the drift):", ""]
    obs_jet = ["e", "t_c", "psi0", "sigma_zz", "T_g"]
    L.append("| integrator | dt/t_c | jet CPU s | " + " | ".join(obs_jet) + " |")
    L.append("|---|---|---|" + "---|" * len(obs_jet))
    for integ in ("ab2", "vv"):
        for x in sorted({r["dt_over_tc"] for r in rows if r["integrator"] == integ and r["case"] == "jet"}):
            by = {r["observable"]: r for r in rows if r["integrator"] == integ and r["dt_over_tc"] == x
                  and r["case"] != "elastic"}
            cost = by["psi0"]["cost_s"]
            L.append(f"| {integ} | {x:g} | {'-' if cost != cost else f'{cost:.1f}'} | "
                     + " | ".join(fmt(by.get(o)) for o in obs_jet) + " |")
    L += ["", "| integrator | dt/t_c (e = 1) | gas CPU s | energy drift | relative error |", "|---|---|---|---|---|"]
    for r in sorted((r for r in rows if r["case"] == "elastic"), key=lambda r: (r["integrator"], r["dt_over_tc"])):
        L.append(f"| {r['integrator']} | {r['dt_over_tc']:g} | {r['cost_s']:.1f} | {r['value']:+.2e} | {fmt(r)} |")
    L += ["", "Apparent order of convergence (slope of log error against log dt, steps <= 0.05 t_c):", ""]
    for integ in ("ab2", "vv"):
        parts = []
        for obs in ("e", "t_c", "energy_drift"):
            pts = [(r["dt_over_tc"], r["error"]) for r in rows if r["integrator"] == integ
                   and r["observable"] == obs and r["status"] == "ok" and 0 < r["error"] and r["dt_over_tc"] <= 0.05]
            if len(pts) >= 2:
                xs, ys = zip(*pts)
                parts.append(f"{obs} {np.polyfit(np.log(xs), np.log(ys), 1)[0]:.2f}")
        L.append(f"- {integ}: " + ", ".join(parts))
    L += ["", "Cost model of the jet run, CPU = a + b (t_c/dt) fitted (least squares) over the steps that ran:", ""]
    for integ in ("ab2", "vv"):
        pts = sorted({(r["dt_over_tc"], r["cost_s"]) for r in rows if r["integrator"] == integ
                      and r["case"] == "jet" and r["status"] == "ok"})
        if len(pts) >= 3:
            x, c = map(np.array, zip(*pts))
            (b, a0) = np.polyfit(1 / x, c, 1)
            L.append(f"- {integ}: a = {a0:.2f} s (per run, whatever the step), b = {b:.4f} s "
                     f"({b / 0.02:.2f} s of steps at 0.02 t_c)")
    L += ["", "The jet's observables against the step: a straight line value/reference = a + b dt/t_c "
          "fitted over the sweep; the change from its smallest to its largest step that finished "
          "(+- standard error):", ""]
    for (integ, obs), (d, se, x0, x1) in trends(rows).items():
        L.append(f"- {integ}, {obs}: {100 * d:+.2f} % +- {100 * se:.2f} % from {x0:g} to {x1:g} t_c")
    noise = {r["observable"]: r["noise"] for r in rows if r["case"] == "jet"}
    L += ["", "Realisation noise of the jet's errors (sqrt 2 x the standard deviation of 8 runs at "
          "0.02 t_c whose steps differ by parts in 1e9, relative): " + ", ".join(f"{o} {100 * v:.2g} %" for o, v in noise.items()) + "."]
    def write(tmp):
        with open(tmp, "w", encoding="utf-8") as f:
            f.write("\n".join(L) + "\n")
    h5open.write_atomic(a.summary, TOOL, write)


if __name__ == "__main__":
    main()
