#!/usr/bin/env python3
"""Write RUNS/PROFILE/report.md: every figure and table of the studies that exist, with the values
and the tool versions that made them (run by studies.mk after each study).

usage: studies_report.py RUNS/PROFILE [--bin build/bin]

Reads RUNS/PROFILE/settings.txt (the profile's values, written by make), the /parameters of the
analysis files (every tool's options, command line and version, copied down the chain), the
jet files (the seeds), the traj-K.time files (measured run times) and the tables' Markdown.
A study not run yet is listed as such. Written under a temporary name and renamed.
"""
import argparse
import glob
import os
import platform
import subprocess
import sys
import time

import h5py
import numpy as np


TOOLS = ("jetgen", "wallgen", "demrun", "meshstats", "scatter", "fitkin")

STUDIES = [
    ("psi0", "1. Scattering angle psi0 against X = D_tar/D_jet",
     "docs/MODEL.md study 1: frictional jets (f = PSI0_FILL, D_jet = PSI0_JET d) on targets X = PSI0_X, for "
     "e = PSI0_E; psi0 = atan2(<v_r>, <-v_z>) of the grains scattered in the window, fitted with "
     "psi0 = sqrt(C0'^2 (1 - exp(-C1^2 X^2/C0'^2))) + C2 per e (fitkin psi0: weighted by 1/sem^2).",
     ["psi0.png"] + ["scatter-e*.png"], ["psi0.md", "psi0-fit.md"], "scatter.h5"),
    ("v2", "2. Elliptic flow v2 against the eccentricity",
     "docs/MODEL.md study 2: elliptical jets of area V2_AREA d^2, aspect l = V2_ASPECT (long axis x), "
     "eps = (l^2-1)/(l^2+1), on a target of V2_TARGET d; v_n = <cos n phi> of the velocity azimuth "
     "from the short axis y, over the grains scattered in the window (v_0 = 1 normalisation).",
     ["v2.png", "dNdphi.png"], ["v2.md"], "scatter.h5"),
    ("rheology", "3. The flow near the target",
     "docs/MODEL.md study 3: D_jet = RHEO_JET d, D_tar = RHEO_TARGET d, L = RHEO_LENGTH d, e = RHEO_E, fills "
     "RHEO_FILLS, mu = RHEO_MUS; meshstats over the window on rings of R_tar/5 at 0 < z < 5 d; fitkin "
     "compares with kinetic theory at e (mu = 0) or e_bar = e - (pi/2) mu + (9/2) mu^2 (mu > 0).",
     ["stress.png", "ratio.png", "mu*.eos.png", "vdf.png", "mu*.viscosity.png", "mu*.yield.png", "fields.png"],
     ["flatness.md", "viscosity.md", "yield.md"], "mesh.h5"),
    ("strong-friction", "4. Strong friction (mu = STRONG_MU)",
     "docs/MODEL.md study 4: the scene of study 3 at mu = STRONG_MU, fills STRONG_FILLS: flatness and the "
     "rotational temperature R/T_g. (fitkin's e_bar expansion is not valid at mu = 1: no theory here.)",
     ["strong.png", "../friction.png"], ["strong.md"], "mesh.h5"),
]


def read_settings(P):
    out = {}
    path = os.path.join(P, "settings.txt")
    if os.path.exists(path):
        for line in open(path, encoding="utf-8"):
            if " = " in line:
                k, v = line.rstrip("\n").split(" = ", 1)
                out[k.strip()] = v.strip()
            elif line.strip().endswith("="):
                out[line.strip()[:-1].strip()] = ""
    return out


def fill_in(text, S):
    for k in sorted(S, key=len, reverse=True):
        text = text.replace(k, S[k] or "(none)")
    return text


def attrs(f, tool):
    if f"parameters/{tool}" not in f:
        return {}
    out = {}
    for k, v in f[f"parameters/{tool}"].attrs.items():
        if isinstance(v, bytes):
            v = v.decode()
        elif isinstance(v, np.ndarray):
            v = " ".join(f"{x:.15g}" if isinstance(x, (float, np.floating)) else str(x) for x in v.ravel())
        elif isinstance(v, (float, np.floating)):
            v = f"{float(v):.6g}"
        out[k] = str(v)
    return out


def versions_of(path):
    with h5py.File(path, "r") as f:
        if "parameters" not in f:
            return {}
        return {t: attrs(f, t).get("version", "?") for t in f["parameters"] if "version" in f[f"parameters/{t}"].attrs}


def tool_versions(bindir):
    out = {}
    for t in TOOLS:
        try:
            r = subprocess.run([os.path.join(bindir, t), "--version"], capture_output=True, text=True, timeout=30)
            out[t] = (r.stdout or r.stderr).strip().splitlines()[0] if (r.stdout or r.stderr).strip() else "?"
        except OSError:
            out[t] = "(not built)"
    return out


def git_revision():
    try:
        r = subprocess.run(["git", "describe", "--always", "--dirty"], capture_output=True, text=True, timeout=10)
        return r.stdout.strip() or "?"
    except OSError:
        return "?"


def times_of(paths):
    """(runs, wall seconds, cpu seconds, peak KiB) from traj-K.time files (a line per attempt)."""
    n, wall, cpu, peak = 0, 0.0, 0.0, 0
    for p in paths:
        try:
            lines = [ln.split() for ln in open(p, encoding="utf-8") if ln.strip()]
        except OSError:
            continue
        n += 1
        for w in lines:
            try:
                wall += float(w[0])
                peak = max(peak, int(w[1]))
                if len(w) >= 4:
                    cpu += float(w[2]) + float(w[3])
            except (ValueError, IndexError):
                continue
    return n, wall, cpu, peak


def seeds_of(point_dir):
    seeds = []
    for jet in sorted(glob.glob(os.path.join(point_dir, "jet-*.h5")),
                      key=lambda p: int(os.path.basename(p)[4:-3])):
        with h5py.File(jet, "r") as f:
            seeds.append(attrs(f, "jetgen").get("seed", "?"))
    return seeds


def parameter_block(path, tools, skip=("command_line", "output", "jet", "wall", "checkpoint", "config", "version")):
    """The parameters of one representative file, as Markdown lines."""
    lines = []
    with h5py.File(path, "r") as f:
        for t in tools:
            a = attrs(f, t)
            if not a:
                continue
            kv = ", ".join(f"`{k}` = {v}" for k, v in sorted(a.items()) if k not in skip)
            lines.append(f"- **{t}** ({a.get('version', '?')}): {kv}")
            if "command_line" in a:
                lines.append(f"  - command line: `{a['command_line']}`")
    return lines


def images(sdir, patterns):
    out = []
    for pat in patterns:
        out += sorted(glob.glob(os.path.join(sdir, pat)))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("--bin", default="build/bin")
    args = ap.parse_args()
    P = args.dir
    S = read_settings(P)
    profile = S.get("PROFILE", os.path.basename(os.path.normpath(P)))
    tv = tool_versions(args.bin)
    L = [f"# granjet studies: PROFILE={profile}", "",
         f"Written {time.strftime('%Y-%m-%d %H:%M:%S %Z')} by `pipelines/studies_report.py` from the files under "
         f"`{P}/` (make -f Makefile.runs PROFILE={profile} all). Source revision {git_revision()}; machine: "
         f"{platform.machine()}, {os.cpu_count()} cores, {platform.platform()}. Paths below are relative to this file.",
         "", "## Tools", "", "| tool | `--version` |", "|---|---|"]
    L += [f"| {t} | `{v}` |" for t, v in tv.items()]
    L += ["", "Every analysis file carries `/parameters/<tool>` (options, `command_line`, `version`) for itself "
          "and each tool upstream; the versions recorded in this profile's files are listed per study below.", ""]

    L += ["## Settings", "", "The profile's values (`pipelines/profile-" + profile + ".mk`; [command line] marks "
          "one given there) in the make run that wrote this report. What made each result is in its file's "
          "`/parameters`, shown per study below.", "", "| name | value |", "|---|---|"]
    L += [f"| `{k}` | {v or '(none)'} |" for k, v in sorted(S.items())]
    L += ["", "Choices docs/MODEL.md leaves open, as used here:",
          f"- scattering window (psi0): grains scattered at `PSI0_TMIN = {S.get('PSI0_TMIN')}` <= t <= "
          f"`PSI0_TMAX = {S.get('PSI0_TMAX')}` (d/u0; first impact at t = 1, the gap); runs end at "
          f"`PSI0_T_END = {S.get('PSI0_T_END')}`; v2 the same with `V2_TMIN/V2_TMAX = {S.get('V2_TMIN')}/{S.get('V2_TMAX')}`;",
          f"- rheology window: `RHEO_TMIN = {S.get('RHEO_TMIN')}` to `RHEO_TMAX = {S.get('RHEO_TMAX')}` (meshstats "
          f"--tmin/--tmax), frames every `RHEO_FRAME_DT = {S.get('RHEO_FRAME_DT')}`;",
          "- scattering margins: demrun's defaults, 5 d beyond the rim (`zone_radius` below) and 5 d below the "
          "target (`z_min`); mesh: rings of R_tar/5, five on the target and one outside, 0 < z < 5 d (meshstats defaults);",
          f"- seeds: PSI0_SEEDS = {S.get('PSI0_SEEDS')}, V2_SEEDS = {S.get('V2_SEEDS')}, RHEO_SEEDS = "
          f"{S.get('RHEO_SEEDS')}, STRONG_SEEDS = {S.get('STRONG_SEEDS')} per point; the jet seed of realisation K "
          f"of a point is `sh pipelines/seed.sh MASTER_SEED STUDY POINT K` (sha256, 48 bits), MASTER_SEED = "
          f"{S.get('MASTER_SEED')}; the target has no randomness (wallgen without --jitter), demrun none;",
          f"- v2: the target diameter `V2_TARGET = {S.get('V2_TARGET')}` d; the snapshot: fill "
          f"{S.get('SNAP_FILL')}, mu {S.get('SNAP_MU')}, seed 1, the frame nearest t = {S.get('SNAP_TIME')}.", ""]

    # cost: measured vs estimated
    L += ["## Cost", "", "Measured demrun runs (`traj-K.time`, /usr/bin/time, summed over a resumed run's "
          "attempts; on a shared machine wall times are noisy, CPU times less so). The estimate printed before a "
          "study starts comes from `pipelines/studies_cost.py` (its model is in its header).", "",
          "| study | runs | wall time, sum over runs | CPU time | peak memory of one run |", "|---|---|---|---|---|"]
    total = [0, 0.0, 0.0]
    for study, *_ in STUDIES:
        n, wall, cpu, peak = times_of(glob.glob(os.path.join(P, study, "*", "traj-*.time")))
        if n:
            L.append(f"| {study} | {n} | {wall:.0f} s | {cpu:.0f} s | {peak / 1024:.0f} MiB |")
            total = [total[0] + n, total[1] + wall, total[2] + cpu]
    L.append(f"| all | {total[0]} | {total[1]:.0f} s ({total[1] / 60:.1f} min) | {total[2]:.0f} s | |")
    L.append("")

    for study, title, text, figs, tables, result in STUDIES:
        sdir = os.path.join(P, study)
        L += [f"## {fill_in(title, S)}", "", fill_in(text, S), ""]
        points = sorted(d for d in glob.glob(os.path.join(sdir, "*")) if os.path.isdir(d))
        done = [d for d in points if os.path.exists(os.path.join(d, result))]
        if not done:
            L += [f"Not run yet in this profile: `make -f Makefile.runs PROFILE={profile} {study}`.", ""]
            continue
        L.append(f"{len(done)} of {len(points)} points analysed.")
        L.append("")
        for fig in images(sdir, figs):
            rel = os.path.relpath(fig, P)
            L += [f"![{rel}]({rel})", "", f"*{rel}*", ""]
        for tab in tables:
            path = os.path.join(sdir, tab)
            if os.path.exists(path):
                md = open(path, encoding="utf-8").read().rstrip("\n").split("\n")
                L += [f"**{md[0]}** (`{os.path.relpath(path[:-3] + '.tsv', P)}`)", ""] + md[1:] + [""]
        rep = os.path.join(done[0], result)
        with h5py.File(rep, "r") as f:
            tools = [t for t in ("jetgen", "wallgen", "demrun", "meshstats", "scatter") if f"parameters/{t}" in f]
        L += [f"Parameters of one point (`{os.path.relpath(rep, P)}`; the points differ only in the values "
              "named in the text above):", ""] + parameter_block(rep, tools) + [""]
        vs = {}
        for d in done:
            for t, v in versions_of(os.path.join(d, result)).items():
                vs.setdefault(t, set()).add(v)
        L.append("Versions recorded in this study's files: " +
                 "; ".join(f"{t} {', '.join(sorted(v))}" for t, v in sorted(vs.items())) + ".")
        L.append("")
        L.append("<details><summary>Seeds per point</summary>")
        L.append("")
        for d in done:
            L.append(f"- `{os.path.basename(d)}`: {', '.join(seeds_of(d))}")
        L += ["", "</details>", ""]

    snap = os.path.join(P, "snapshot.png")
    L += ["## 5. Snapshot", ""]
    if os.path.exists(snap):
        L += ["![snapshot.png](snapshot.png)", "",
              f"*snapshot.png*: side and top view of the grains in flight, coloured by speed, and the target "
              f"(red), frame nearest t = {S.get('SNAP_TIME')} of the rheology run at f = {S.get('SNAP_FILL')}, "
              f"mu = {S.get('SNAP_MU')}, seed 1.", ""]
    else:
        L += [f"Not made yet: `make -f Makefile.runs PROFILE={profile} snapshot`.", ""]
    L += ["## Looking at the particles", "",
          "Each trajectory `STUDY/POINT/traj-K.h5` has an XDMF sidecar `traj-K.xmf` beside it: open it in "
          "ParaView with the *Xdmf3ReaderS* (\"Xdmf3 Reader (Top Level Partition)\") or the *XDMF Reader*; "
          "`make clean-traj` removes trajectories and sidecars and keeps every result above. "
          "docs/VIEWING.md has the MDAnalysis recipe.", ""]
    out = os.path.join(P, "report.md")
    tmp = os.path.join(P, f".report.md.tmp.{os.getpid()}")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write("\n".join(L))
    os.replace(tmp, out)
    print(f"studies_report: wrote {out}")


if __name__ == "__main__":
    main()
