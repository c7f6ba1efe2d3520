#!/usr/bin/env python3
"""The tables of the studies (pipelines/studies.mk), as TSV and as Markdown beside it.

usage: studies_tables.py KIND FILE [FILE ...] -o TABLE.tsv      (also writes TABLE.md)

KIND      inputs                 one row per
psi0      scatter outputs        point (e, X): psi0 = atan2(<v_r>, <-v_z>) and <psi>, with s.e. over seeds
psi0-fit  fitkin psi0 outputs    e: the fitted C0, C1, C2 with errors, chi2 (or the sum of squared
                                 residuals when unweighted), degrees of freedom
v2        scatter outputs        aspect ratio: eps, v2 and v4 = <cos n phi> (v_0 = 1 normalisation), psi0
flatness  meshstats outputs      (mu, fill): the flatness <c_a^4> of the velocity distributions pooled
                                 over the rings on the target, the sample-weighted phi and T_g there,
                                 and R/T_g where the grains spin
yield     fitkin yield outputs   (mu, fill, ring): sigma_Y = sigma_rz + eta_kin D_rz
viscosity fitkin viscosity       (mu, fill, ring): eta* measured (study convention sigma_rz = -eta D_rz)
          outputs                and Garzo-Dufty's eta* at the same phi and e (or e_bar)

The TSV has one header row and no comments (docs/FORMAT.md); the Markdown shows value ± s.e. Errors are
standard errors over seeds (0 with one seed: the Markdown then shows the value alone).
"""
import argparse
import math
import os

import h5py
import numpy as np

import h5open  # pipelines/h5open.py


def fail(msg):
    raise SystemExit(f"studies_tables: {msg}")


def open_complete(path, group):
    return h5open.open_complete(path, group, "studies_tables", None)


def attr(f, tool, key, default=None):
    a = f[f"parameters/{tool}"].attrs if f"parameters/{tool}" in f else {}
    v = a.get(key, default)
    if isinstance(v, bytes):
        v = v.decode()
    return v


def group_data(f, group):
    out = {}

    def grab(name, obj):
        if isinstance(obj, h5py.Dataset):
            out[name] = obj[()]

    f[group].visititems(grab)
    return out


def inputs_of(f):
    """The input files a fitkin output was made from, in order (its `file` column indexes them)."""
    raw = attr(f, "fitkin", "inputs", "")
    return [p for p in str(raw).replace(",", " ").split() if p]


def mesh_scene(path):
    with open_complete(path, "fields") as f:
        return float(attr(f, "jetgen", "fill")), float(attr(f, "demrun", "mu"))


def pm(v, e):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if not (e is not None and math.isfinite(e) and e > 0):
        return f"{v:.4g}"
    digits = max(0, 1 - int(math.floor(math.log10(e))))
    if digits > 7:
        return f"{v:.3g} ± {e:.2g}"
    return f"{v:.{digits}f} ± {e:.{digits}f}"


class Table:
    """Columns for the TSV, and cells (strings, some merged value ± error) for the Markdown."""

    def __init__(self):
        self.rows = []

    def add(self, row):
        self.rows.append(row)

    def write(self, tsv, md_cols, title):
        if not self.rows:
            fail("no rows")
        names = list(self.rows[0].keys())

        def fmt(v):
            if isinstance(v, (int, np.integer)):
                return str(int(v))
            if isinstance(v, (float, np.floating)):
                return repr(float(v)) if math.isfinite(v) else "nan"
            return str(v)

        lines = ["\t".join(names)] + ["\t".join(fmt(r[n]) for n in names) for r in self.rows]
        md = [f"{title}", "", "| " + " | ".join(h for h, _ in md_cols) + " |",
              "|" + "|".join("---" for _ in md_cols) + "|"]
        for r in self.rows:
            md.append("| " + " | ".join(cell(r) for _, cell in md_cols) + " |")
        base = os.path.splitext(tsv)[0]
        for path, text in ((tsv, "\n".join(lines) + "\n"), (base + ".md", "\n".join(md) + "\n")):
            tmp = os.path.join(os.path.dirname(os.path.abspath(path)), f".{os.path.basename(path)}.tmp.{os.getpid()}")
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write(text)
            os.replace(tmp, path)
        print(f"studies_tables: wrote {tsv} and {base}.md ({len(self.rows)} rows)")


def g(v, spec=".4g"):
    return "–" if not math.isfinite(v) else format(v, spec)


# --- scatter tables ---------------------------------------------------------------------------------

def scatter_rows(files):
    rows = []
    for path in files:
        with open_complete(path, "scatter") as f:
            s = group_data(f, "scatter")
            e = round(float(attr(f, "demrun", "e")), 10)  # demrun's e, from eta_n: 0.49999999999999994
            mu = float(attr(f, "demrun", "mu"))
            aspect = float(attr(f, "jetgen", "aspect", 1.0))
            area = attr(f, "jetgen", "area")
        seeds = len(np.atleast_1d(s["counts"]))
        rows.append(dict(path=path, e=e, mu=mu, aspect=aspect, area=area, s=s, seeds=seeds,
                         grains=int(np.sum(s["counts"]))))
    return rows


def table_psi0(files):
    t = Table()
    for r in sorted(scatter_rows(files), key=lambda r: (r["e"], float(r["s"]["X"]))):
        s = r["s"]
        t.add(dict(e=r["e"], mu=r["mu"], X=float(s["X"]), D_tar=float(s["D_tar"]), D_jet=float(s["D_jet"]),
                   seeds=r["seeds"], grains=r["grains"], psi0=float(s["psi0"]), psi0_sem=float(s["psi0_sem"]),
                   psi0_sem_grains=float(s["psi0_sem_grains"]), psi_mean=float(s["psi_mean"]),
                   psi_mean_sem=float(s["psi_mean_sem"])))
    return t, [("e", lambda r: f"{r['e']:g}"), ("X = D_tar/D_jet", lambda r: f"{r['X']:g}"),
               ("D_tar [d]", lambda r: f"{r['D_tar']:g}"), ("seeds", lambda r: str(r["seeds"])),
               ("grains", lambda r: str(r["grains"])), ("psi0 [rad]", lambda r: pm(r["psi0"], r["psi0_sem"])),
               ("psi0 [deg]", lambda r: f"{math.degrees(r['psi0']):.1f}"),
               ("<psi> [rad]", lambda r: pm(r["psi_mean"], r["psi_mean_sem"]))], \
        "psi0 against X (errors: s.e. over seeds)"


def table_psi0_fit(files):
    t = Table()
    rows = []
    for path in files:
        with open_complete(path, "fit") as f:
            d = group_data(f, "fit")
            e = round(float(attr(f, "demrun", "e")), 10)
        rows.append((e, d))
    for e, d in sorted(rows, key=lambda x: x[0]):
        row = dict(e=e)
        for k in range(3):
            row[f"C{k}"] = float(d[f"C{k}"])
            row[f"C{k}_err"] = float(d[f"C{k}_err"])
        row.update(chi2=float(d["chi2"]), dof=int(d["dof"]), weighted=int(d["weighted"]),
                   points=int(len(np.atleast_1d(d["data/X"]))))
        t.add(row)
    cols = [("e", lambda r: f"{r['e']:g}")] + \
           [(f"C{k}", (lambda k: lambda r: pm(r[f"C{k}"], r[f"C{k}_err"]))(k)) for k in range(3)] + \
           [("chi2 (weighted) / SSR", lambda r: f"{r['chi2']:.3g}" + ("" if r["weighted"] else " (unweighted)")),
            ("dof", lambda r: str(r["dof"])), ("points", lambda r: str(r["points"]))]
    return t, cols, "psi0(X) = sqrt(C0'^2 (1 - exp(-C1^2 X^2 / C0'^2))) + C2, C0' = C0 - C2 (fitkin psi0)"


def table_v2(files):
    t = Table()
    for r in sorted(scatter_rows(files), key=lambda r: float(r["s"]["eps"])):
        s = r["s"]
        v, ve = s["v_n"], s["v_n_sem"]
        t.add(dict(aspect=r["aspect"], eps=float(s["eps"]), area=float(r["area"] or float("nan")), X=float(s["X"]),
                   D_tar=float(s["D_tar"]), seeds=r["seeds"], grains=r["grains"], v2=float(v[2]), v2_sem=float(ve[2]),
                   v2_sem_grains=float(s["v_n_sem_grains"][2]), v4=float(v[4]), v4_sem=float(ve[4]),
                   psi0=float(s["psi0"]), psi0_sem=float(s["psi0_sem"])))
    return t, [("aspect l", lambda r: f"{r['aspect']:g}"), ("eps", lambda r: f"{r['eps']:.3f}"),
               ("seeds", lambda r: str(r["seeds"])), ("grains", lambda r: str(r["grains"])),
               ("v2", lambda r: pm(r["v2"], r["v2_sem"])), ("v4", lambda r: pm(r["v4"], r["v4_sem"])),
               ("psi0 [rad]", lambda r: pm(r["psi0"], r["psi0_sem"]))], \
        "v_n = <cos n phi> against the eccentricity (errors: s.e. over seeds)"


# --- mesh tables -------------------------------------------------------------------------------------

def target_mean(F, sel, name):
    w = F["samples"][sel] if "samples" in F else np.ones(sel.sum())
    y = F[name][sel]
    ok = np.isfinite(y)
    return float(np.sum(w[ok] * y[ok]) / np.sum(w[ok])) if ok.any() else float("nan")


def table_flatness(files):
    t = Table()
    rows = []
    for path in files:
        with open_complete(path, "fields") as f:
            F = {k: f["fields"][k][()] for k in f["fields"]}
            edges = f["mesh/r_edges"][()]
            r_tar = float(f["mesh"].attrs.get("r_tar", edges[-1]))
            v = {k: f["vdf"][k][()] for k in f["vdf"]}
            count = f["fields"].attrs.get("count", [0, 0])
            fill, mu = float(attr(f, "jetgen", "fill")), float(attr(f, "demrun", "mu"))
            tmin, tmax = attr(f, "meshstats", "tmin"), attr(f, "meshstats", "tmax")
        sel = edges[1:] <= r_tar * (1 + 1e-9)
        row = dict(mu=mu, fill=fill, phi0=fill * math.pi / (3 * math.sqrt(2)), phi=target_mean(F, sel, "phi"),
                   T_g=target_mean(F, sel, "T_g"))
        for k, a in enumerate(("r", "theta", "z")):
            row[f"flatness_{a}"] = float(v["flatness"][k])
            row[f"flatness_{a}_sem"] = float(v["flatness_sem"][k])
        if "R" in F:
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = F["R"] / F["T_g"]
            F = dict(F, R_over_T=ratio)
            row["R_over_T_g"] = target_mean(F, sel, "R_over_T")
        else:
            row["R_over_T_g"] = float("nan")
        row.update(frames=int(count[0]), seeds=int(count[1]), tmin=float(tmin if tmin is not None else "nan"),
                   tmax=float(tmax if tmax is not None else "nan"))
        rows.append(row)
    for row in sorted(rows, key=lambda r: (-r["mu"], r["fill"])):
        t.add(row)
    cols = [("mu", lambda r: f"{r['mu']:g}"), ("fill f", lambda r: f"{r['fill']:.2f}"),
            ("phi on target", lambda r: f"{r['phi']:.3f}"), ("T_g [m u0^2]", lambda r: f"{r['T_g']:.4f}")] + \
           [(f"<c_{a}^4>", (lambda a: lambda r: pm(r[f"flatness_{a}"], r[f"flatness_{a}_sem"]))(a))
            for a in ("r", "theta", "z")] + \
           [("R/T_g", lambda r: g(r["R_over_T_g"], ".3f")), ("seeds", lambda r: str(r["seeds"])),
            ("frames", lambda r: str(r["frames"]))]
    return t, cols, ("flatness of the velocity distributions on the target (3: Gaussian, 6: exponential); "
                     "phi, T_g and R/T_g sample-weighted over the rings on the target")


def fitkin_rows(files, group):
    out = []
    for path in files:
        with open_complete(path, group) as f:
            d = group_data(f, group)
            ins = inputs_of(f)
        n = len(np.atleast_1d(d["ring"]))
        scenes = [mesh_scene(p) for p in ins] if ins else []
        for i in range(n):
            fi = int(d["file"][i])
            fill, mu = scenes[fi] if fi < len(scenes) else (float("nan"), float("nan"))
            out.append((mu, fill, {k: (float(np.atleast_1d(v)[i]) if np.ndim(v) and len(v) == n else None)
                                   for k, v in d.items()}))
    return out


def table_yield(files):
    t = Table()
    for mu, fill, d in sorted(fitkin_rows(files, "yield"), key=lambda x: (-x[0], x[1], x[2]["ring"])):
        t.add(dict(mu=mu, fill=fill, ring=int(d["ring"]), r_lo=d["r_lo"], r_hi=d["r_hi"], phi=d["phi"],
                   T_g=d["T_g"], D_rz=d["D_rz"], sigma_rz=d["sigma_rz"], sigma_rz_sem=d["sigma_rz_sem"],
                   e_eff=d["e_eff"], eta_kin=d["eta_kin"], sigma_Y=d["sigma_Y"], sigma_Y_sem=d["sigma_Y_sem"]))
    cols = [("mu", lambda r: f"{r['mu']:g}"), ("fill", lambda r: f"{r['fill']:.2f}"),
            ("ring", lambda r: str(r["ring"])), ("r [d]", lambda r: f"{r['r_lo']:.2f}-{r['r_hi']:.2f}"),
            ("phi", lambda r: g(r["phi"], ".3f")), ("sigma_rz", lambda r: pm(r["sigma_rz"], r["sigma_rz_sem"])),
            ("eta_kin D_rz", lambda r: g(r["eta_kin"] * r["D_rz"], ".3g")),
            ("sigma_Y", lambda r: pm(r["sigma_Y"], r["sigma_Y_sem"])), ("e_eff", lambda r: f"{r['e_eff']:.4f}")]
    return t, cols, ("yield stress sigma_Y = sigma_rz + eta_kin D_rz per ring (fitkin yield; stresses in "
                     "m u0^2/d^3; theory at e for mu = 0, at e_bar otherwise)")


def table_viscosity(files):
    t = Table()
    for mu, fill, d in sorted(fitkin_rows(files, "viscosity"), key=lambda x: (-x[0], x[1], x[2]["ring"])):
        t.add(dict(mu=mu, fill=fill, ring=int(d["ring"]), phi=d["phi"], T_g=d["T_g"], D_rz=d["D_rz"],
                   sigma_rz=d["sigma_rz"], eta_star_study=d["eta_star_study"],
                   eta_star_study_sem=d["eta_star_study_sem"], eta_star_theory=d["eta_star_theory"],
                   e_eff=d["e_eff"]))
    cols = [("mu", lambda r: f"{r['mu']:g}"), ("fill", lambda r: f"{r['fill']:.2f}"),
            ("ring", lambda r: str(r["ring"])), ("phi", lambda r: g(r["phi"], ".3f")),
            ("eta* measured", lambda r: pm(r["eta_star_study"], r["eta_star_study_sem"])),
            ("eta* theory", lambda r: g(r["eta_star_theory"], ".3g")), ("e_eff", lambda r: f"{r['e_eff']:.4f}")]
    return t, cols, ("eta* = -sigma_rz / (D_rz eta_0), study convention sigma_rz = -eta D_rz (the Newtonian "
                     "convention halves it), against Garzo-Dufty at the ring's phi (rings in 0.2 R_tar..R_tar)")


KINDS = {"psi0": table_psi0, "psi0-fit": table_psi0_fit, "v2": table_v2, "flatness": table_flatness,
         "yield": table_yield, "viscosity": table_viscosity}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("kind", choices=KINDS)
    ap.add_argument("files", nargs="+")
    ap.add_argument("-o", "--output", required=True, help="TABLE.tsv (TABLE.md is written beside it)")
    args = ap.parse_args()
    if not args.output.endswith(".tsv"):
        ap.error("-o: give a name ending in .tsv")
    table, md_cols, title = KINDS[args.kind](args.files)
    table.write(args.output, md_cols, title)


if __name__ == "__main__":
    main()
