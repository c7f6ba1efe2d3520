#!/usr/bin/env python3
"""Compare the near-target fields and the scattering angle of two engines, ring by ring.

Reads, for each engine (demrun and LAMMPS), meshstats over all its seeds (pooled values with
their standard errors over seeds), meshstats of each seed alone (for the errors of the per-ring
flatness, which meshstats pools without one) and scatter over all its seeds. For each quantity
and ring: both values with their errors, the difference and z = difference / combined error
sqrt(sem_a^2 + sem_b^2). With S seeds per engine each error rests on S - 1 degrees of freedom,
so z is not Gaussian: under the hypothesis of equal means it follows roughly Student's t with
2 (S - 1) degrees of freedom (Welch, equal spreads), whose expected share beyond |z| = 2 and 3
is printed beside the measured one.

With --X-blocks (meshstats of each seed over each of several consecutive parts of the window)
and --X-block-scatter (scatter likewise), a second z per entry, z_blocks, compares the means over
those blocks with their errors over blocks: B blocks per engine, 2 (B - 1) degrees of freedom,
and so a sharper test where the blocks are independent. Whether they are shows in the ratio of
the errors over blocks to those over seeds, which is near 1 for independent blocks (printed: its
median over the entries) and below 1 where neighbouring blocks are correlated.

Writes PREFIX.tsv (one row per quantity and ring), PREFIX.md (the tables in Markdown),
PREFIX.png (the profiles of both engines with error bars) and PREFIX.diff.png (their relative
differences per ring, in per cent of the first engine's magnitude, with the combined errors over
blocks where given, else over seeds), and prints the Markdown.

Usage: compare.py --a-name demrun --a-mesh A.h5 --a-seeds A-s*.h5 --a-scatter A.scatter.h5
                  --b-name LAMMPS --b-mesh B.h5 --b-seeds B-s*.h5 --b-scatter B.scatter.h5
                  -o PREFIX
"""
import argparse
import math

import h5py
import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

AX = {"r": 0, "theta": 1, "z": 2}
# (label, how to read it from a meshstats file: field name, tensor entry or flatness axis)
MAIN = [("sigma_zz", ("sigma", 2, 2)), ("sigma_rz", ("sigma", 0, 2)), ("sigma_zr", ("sigma", 2, 0)),
        ("T_r", ("T_r",)), ("T_theta", ("T_theta",)), ("T_z", ("T_z",)),
        ("flatness_r", ("flat", 0)), ("flatness_theta", ("flat", 1)), ("flatness_z", ("flat", 2))]
MORE = [("phi", ("phi",)), ("v_r", ("v_r",)), ("v_z", ("v_z",)), ("P", ("P",)),
        ("sigma_rr", ("sigma", 0, 0)), ("sigma_tt", ("sigma", 1, 1)), ("T_g", ("T_g",)),
        ("D_rz", ("D_rz",)), ("R", ("R",))]


def student_tail(z, dof):
    """P(|t| > z) for Student's t with dof degrees of freedom (numerical integration)."""
    x = np.linspace(z, 200.0, 400001)
    c = math.gamma((dof + 1) / 2) / (math.sqrt(dof * math.pi) * math.gamma(dof / 2))
    pdf = c * (1 + x * x / dof) ** (-(dof + 1) / 2)
    return 2 * float(np.sum((pdf[1:] + pdf[:-1]) / 2 * np.diff(x)))


def sem(values):
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    return float(np.std(v, ddof=1) / math.sqrt(len(v))) if len(v) > 1 else 0.0


def read_mesh(path):
    with h5py.File(path, "r") as f:
        if f.attrs.get("complete") != 1:
            raise SystemExit(f"compare: {path}: incomplete file")
        d = {k: f[f"fields/{k}"][()] for k in f["fields"] if k != "samples"}
        d["flatness_rings"] = f["vdf/flatness_rings"][()]
    return d


def value_of(d, how):
    """The per-ring values of one quantity in one meshstats file (read_mesh), or None."""
    if how[0] == "flat":
        return d["flatness_rings"][:, how[1]]
    if how[0] == "sigma":
        return d["sigma"][:, how[1], how[2]]
    return d.get(how[0])


class Engine:
    def __init__(self, name, mesh, seeds, scatter, blocks=None, block_scatter=None):
        self.name = name
        with h5py.File(mesh, "r") as f:
            if f.attrs.get("complete") != 1:
                raise SystemExit(f"compare: {mesh}: incomplete file")
            self.r = f["mesh/r_centres"][()]
            self.fields = {k: f[f"fields/{k}"][()] for k in f["fields"] if k != "samples"}
            self.flat = f["vdf/flatness_rings"][()]
            self.flat_pooled = f["vdf/flatness"][()]
            self.flat_pooled_sem = f["vdf/flatness_sem"][()]
            self.window = (f["parameters/meshstats"].attrs["tmin"], f["parameters/meshstats"].attrs["tmax"])
            self.nseeds = int(f["parameters/meshstats"].attrs["seeds"])
        per_seed = []
        for p in seeds:
            with h5py.File(p, "r") as f:
                per_seed.append(f["vdf/flatness_rings"][()])
        self.flat_sem = np.array([[sem([s[k, a] for s in per_seed]) for a in range(3)]
                                  for k in range(len(self.r))])
        with h5py.File(scatter, "r") as f:
            g = f["scatter"]
            self.psi0, self.psi0_sem = float(g["psi0"][()]), float(g["psi0_sem"][()])
            self.psi0_grains = float(g["psi0_sem_grains"][()])
            self.psi0_seed = g["psi0_seed"][()]
            self.psi_mean, self.psi_mean_sem = float(g["psi_mean"][()]), float(g["psi_mean_sem"][()])
            self.scattered = int(np.sum(g["counts"][()]))
        self.blocks = [read_mesh(p) for p in blocks or []]
        self.block_psi0 = []
        for p in block_scatter or []:
            with h5py.File(p, "r") as f:
                self.block_psi0.append(float(f["scatter/psi0"][()]))

    def block_stat(self, how):
        """Mean and standard error over the blocks of one quantity per ring (None without blocks)."""
        if not self.blocks:
            return None
        vals = [value_of(b, how) for b in self.blocks]
        if any(v is None for v in vals):
            return None
        v = np.array(vals, float)
        return v.mean(axis=0), v.std(axis=0, ddof=1) / math.sqrt(len(v))

    def get(self, how):
        if how[0] == "flat":
            return self.flat[:, how[1]], self.flat_sem[:, how[1]]
        if how[0] == "sigma":
            v, s = self.fields["sigma"], self.fields["sigma_sem"]
            return v[:, how[1], how[2]], s[:, how[1], how[2]]
        if how[0] not in self.fields:
            return None
        return self.fields[how[0]], self.fields[how[0] + "_sem"]


def fmt(x, s):
    if not np.isfinite(x):
        return "-"
    digits = max(1, 1 - int(math.floor(math.log10(abs(s))))) if s > 0 else 4
    digits = min(digits, 6)
    return f"{x:.{digits}f} ± {s:.{digits}f}" if s > 0 else f"{x:.4g}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    for e in ("a", "b"):
        ap.add_argument(f"--{e}-name", required=True)
        ap.add_argument(f"--{e}-mesh", required=True)
        ap.add_argument(f"--{e}-seeds", nargs="+", required=True)
        ap.add_argument(f"--{e}-scatter", required=True)
        ap.add_argument(f"--{e}-blocks", nargs="+", default=[])
        ap.add_argument(f"--{e}-block-scatter", nargs="+", default=[])
    ap.add_argument("-o", "--output", required=True, help="prefix of the .tsv, .md and .png files")
    a = ap.parse_args()
    A = Engine(a.a_name, a.a_mesh, a.a_seeds, a.a_scatter, a.a_blocks, a.a_block_scatter)
    B = Engine(a.b_name, a.b_mesh, a.b_seeds, a.b_scatter, a.b_blocks, a.b_block_scatter)
    if not np.allclose(A.r, B.r):
        raise SystemExit("compare: the two meshes differ")
    S = min(A.nseeds, B.nseeds)
    dof = 2 * (S - 1)
    nb = min(len(A.blocks), len(B.blocks))
    dof_b = 2 * (nb - 1)

    def zval(va, sa, vb, sb):
        se = math.hypot(sa, sb)
        return (vb - va) / se if se > 0 and np.isfinite(vb - va) else float("nan")

    nan = float("nan")
    rows = []  # (quantity, ring, r, a, a_sem, b, b_sem, diff, z, z_blocks, sem ratios a, b)
    for label, how in MAIN + MORE:
        ga, gb = A.get(how), B.get(how)
        if ga is None or gb is None:
            continue
        ba, bb = A.block_stat(how), B.block_stat(how)
        for k in range(len(A.r)):
            va, sa, vb, sb = ga[0][k], ga[1][k], gb[0][k], gb[1][k]
            zb, qa, qb = nan, nan, nan
            if ba is not None and bb is not None:
                zb = zval(ba[0][k], ba[1][k], bb[0][k], bb[1][k])
                qa = ba[1][k] / sa if sa > 0 else nan
                qb = bb[1][k] / sb if sb > 0 else nan
            rows.append((label, k, A.r[k], va, sa, vb, sb, vb - va, zval(va, sa, vb, sb), zb, qa, qb))
    for axis, k in AX.items():
        va, sa = A.flat_pooled[k], A.flat_pooled_sem[k]
        vb, sb = B.flat_pooled[k], B.flat_pooled_sem[k]
        rows.append((f"flatness_{axis}", "target", nan, va, sa, vb, sb, vb - va, zval(va, sa, vb, sb), nan, nan, nan))
    zb, qa, qb = nan, nan, nan
    if A.block_psi0 and B.block_psi0:
        pa, pb = np.array(A.block_psi0), np.array(B.block_psi0)
        ea, eb = np.std(pa, ddof=1) / math.sqrt(len(pa)), np.std(pb, ddof=1) / math.sqrt(len(pb))
        zb = zval(pa.mean(), ea, pb.mean(), eb)
        qa, qb = (ea / A.psi0_sem if A.psi0_sem > 0 else nan), (eb / B.psi0_sem if B.psi0_sem > 0 else nan)
    rows.append(("psi0", "-", nan, A.psi0, A.psi0_sem, B.psi0, B.psi0_sem, B.psi0 - A.psi0,
                 zval(A.psi0, A.psi0_sem, B.psi0, B.psi0_sem), zb, qa, qb))
    rows.append(("psi_mean", "-", nan, A.psi_mean, A.psi_mean_sem, B.psi_mean, B.psi_mean_sem,
                 B.psi_mean - A.psi_mean, zval(A.psi_mean, A.psi_mean_sem, B.psi_mean, B.psi_mean_sem), nan, nan, nan))

    with open(a.output + ".tsv", "w") as f:
        f.write("\t".join(["quantity", "ring", "r_mid", A.name, f"{A.name}_sem", B.name, f"{B.name}_sem",
                           "difference", "z", "z_blocks", f"{A.name}_sem_blocks_over_seeds",
                           f"{B.name}_sem_blocks_over_seeds"]) + "\n")
        for r in rows:
            f.write("\t".join(str(x) for x in r) + "\n")

    main_labels = {m[0] for m in MAIN} | {"psi0", "psi_mean"}
    md = []
    md.append(f"Window [{A.window[0]:g}, {A.window[1]:g}] d/u0, {A.nseeds} seeds ({A.name}) and {B.nseeds} "
              f"({B.name}); errors are standard errors over seeds; z = ({B.name} - {A.name}) / "
              f"sqrt(sem_{A.name}^2 + sem_{B.name}^2).")
    md.append("")
    md.append(f"| quantity | ring | r | {A.name} | {B.name} | difference | z | z_blocks |")
    md.append("|---|---|---|---|---|---|---|---|")
    for r in rows:
        if r[0] in main_labels:
            ring = r[1] if r[1] != "-" else ""
            rr = f"{r[2]:.1f}" if np.isfinite(r[2]) else ""
            zb = f"{r[9]:+.2f}" if np.isfinite(r[9]) else ""
            md.append(f"| {r[0]} | {ring} | {rr} | {fmt(r[3], r[4])} | {fmt(r[5], r[6])} | {r[7]:+.3g} | "
                      f"{r[8]:+.2f} | {zb} |")
    md.append("")
    md.append(f"Further fields, z per ring (ring 0 at r = {A.r[0]:.1f} to ring {len(A.r) - 1} at "
              f"r = {A.r[-1]:.1f}):")
    md.append("")
    md.append("| quantity | " + " | ".join(f"ring {k}" for k in range(len(A.r))) + " |")
    md.append("|---|" + "---|" * len(A.r))
    for label, _ in MORE:
        sel = [r for r in rows if r[0] == label and r[1] != "target"]
        if sel:
            md.append(f"| {label} | " + " | ".join(
                f"{r[8]:+.2f}" + (f" ({r[9]:+.2f})" if np.isfinite(r[9]) else "") for r in sel) + " |")
    if nb:
        md.append("")
        md.append("(in brackets: z_blocks)")

    def summary(name, z, d):
        z = np.asarray([x for x in z if np.isfinite(x)])
        if not len(z) or d < 1:
            return
        md.append(f"- {name}: {len(z)} entries, |z| > 2: {np.sum(abs(z) > 2)} "
                  f"({100 * np.mean(abs(z) > 2):.0f} %; expected {100 * student_tail(2, d):.0f} % for t "
                  f"with {d} degrees of freedom), |z| > 3: {np.sum(abs(z) > 3)} ({100 * np.mean(abs(z) > 3):.0f} "
                  f"%; expected {100 * student_tail(3, d):.0f} %), mean z^2 {np.mean(z * z):.2f} "
                  f"(expected {d / (d - 2) if d > 2 else float('inf'):.2f}).")
    md.append("")
    per_ring = [r for r in rows if r[1] != "target"]
    summary("z over the main table (per ring, and psi0)", [r[8] for r in per_ring if r[0] in main_labels], dof)
    summary("z over every entry", [r[8] for r in rows], dof)
    if nb:
        summary("z_blocks over the main table", [r[9] for r in per_ring if r[0] in main_labels], dof_b)
        summary("z_blocks over every entry", [r[9] for r in rows], dof_b)
        q = [x for r in rows for x in r[10:12] if np.isfinite(x)]
        # for independent blocks the ratio is about sigma / s_seeds, s_seeds^2 ~ sigma^2 chi2_{S-1} / (S-1)
        chi = np.random.default_rng(1).chisquare(S - 1, 400000) / (S - 1)
        expect = 1 / np.sqrt(chi)
        md.append(f"- errors over {len(A.blocks)} and {len(B.blocks)} blocks against those over seeds: median "
                  f"ratio {np.median(q):.2f} (quartiles {np.percentile(q, 25):.2f}, {np.percentile(q, 75):.2f}) "
                  f"over {len(q)} entries; for independent blocks, with the errors over {S} seeds resting on "
                  f"{S - 1} degrees of freedom, {np.median(expect):.2f} ({np.percentile(expect, 25):.2f}, "
                  f"{np.percentile(expect, 75):.2f}).")
    md.append("")
    md.append(f"Scattered grains in the window: {A.scattered} ({A.name}), {B.scattered} ({B.name}); psi0 per seed: "
              f"{A.name} {', '.join(f'{x:.4f}' for x in A.psi0_seed)}; {B.name} "
              f"{', '.join(f'{x:.4f}' for x in B.psi0_seed)}; grain-level errors of the pooled psi0 "
              f"{A.psi0_grains:.4f} and {B.psi0_grains:.4f}.")
    text = "\n".join(md) + "\n"
    open(a.output + ".md", "w").write(text)
    print(text)

    panels = [("v_r", ("v_r",), "v_r [u0]"), ("v_z", ("v_z",), "v_z [u0]"), ("phi", ("phi",), "phi"),
              ("sigma_zz", ("sigma", 2, 2), "sigma_zz [m u0²/d³]"),
              ("sigma_rz", ("sigma", 0, 2), "sigma_rz [m u0²/d³]"), ("P", ("P",), "P [m u0²/d³]"),
              ("T_r", ("T_r",), "T_r [m u0²]"), ("T_theta", ("T_theta",), "T_theta [m u0²]"),
              ("T_z", ("T_z",), "T_z [m u0²]"), ("flatness_r", ("flat", 0), "flatness <c_r⁴>"),
              ("flatness_theta", ("flat", 1), "flatness <c_theta⁴>"), ("flatness_z", ("flat", 2), "flatness <c_z⁴>")]
    fig, axes = plt.subplots(4, 3, figsize=(9, 9.5), sharex=True)
    for ax, (label, how, ylab) in zip(axes.flat, panels):
        for eng, off, mk in ((A, -0.12, "o"), (B, 0.12, "s")):
            v, s = eng.get(how)
            ax.errorbar(eng.r + off, v, yerr=s, fmt=mk, ms=4, capsize=2, label=eng.name)
        ax.set_ylabel(ylab, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("r [d] (ring centre)", fontsize=8)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"near-target fields, 0 < z < 5 d, t in [{A.window[0]:g}, {A.window[1]:g}]: "
                 f"{A.name} vs {B.name}, {S} seeds each (± sem)\n"
                 f"psi0: {A.name} {A.psi0:.4f} ± {A.psi0_sem:.4f}, {B.name} {B.psi0:.4f} ± {B.psi0_sem:.4f}",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(a.output + ".png", dpi=72)
    plt.close(fig)

    diff_panels = [("sigma_zz", ("sigma", 2, 2)), ("sigma_rz", ("sigma", 0, 2)), ("sigma_zr", ("sigma", 2, 0)),
                   ("T_r", ("T_r",)), ("T_theta", ("T_theta",)), ("T_z", ("T_z",)),
                   ("flatness_r", ("flat", 0)), ("flatness_theta", ("flat", 1)), ("flatness_z", ("flat", 2)),
                   ("phi", ("phi",)), ("v_r", ("v_r",)), ("P", ("P",))]
    by_blocks = bool(A.blocks and B.blocks)
    fig, axes = plt.subplots(4, 3, figsize=(9, 8.5), sharex=True)
    for ax, (label, how) in zip(axes.flat, diff_panels):
        if by_blocks:
            (va, sa), (vb, sb) = A.block_stat(how), B.block_stat(how)
        else:
            (va, sa), (vb, sb) = A.get(how), B.get(how)
        scale = np.abs(va)
        ax.errorbar(A.r, 100 * (vb - va) / scale, yerr=100 * np.hypot(sa, sb) / scale, fmt="o", ms=4, capsize=2)
        ax.axhline(0, color="k", lw=0.8)
        ax.set_ylabel(f"{label}: diff. [%]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("r [d] (ring centre)", fontsize=8)
    errs = f"over {len(A.blocks)} + {len(B.blocks)} blocks" if by_blocks else f"over {S} + {S} seeds"
    fig.suptitle(f"({B.name} - {A.name}) / |{A.name}| per ring, ± the combined standard error ({errs}), "
                 f"t in [{A.window[0]:g}, {A.window[1]:g}]", fontsize=9)
    fig.tight_layout()
    fig.savefig(a.output + ".diff.png", dpi=72)


if __name__ == "__main__":
    main()
