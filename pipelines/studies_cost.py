#!/usr/bin/env python3
"""Estimate what the studies of a profile will cost before they start (printed by studies.mk).

usage: studies_cost.py --profile NAME --dir RUNS/NAME [--study S ...] [--snapshot STUDY/POINT]
                       [--rate-frictional R] [--rate-frictionless R] [--e E] [--jobs N | --make-pid PID]
                       [--workers N] [--changed STUDY/POINT ...] "STUDY POINT SEEDS AREA LENGTH FILL
                       MU T_END ZONE_RADIUS FRAME_DT VIRIAL" ...

The model, per demrun run (documented so that the estimate can be checked against the report's
measured times):
- grains N = fill * sqrt(2) * area * length (fcc with nearest-neighbour distance 1 d has sqrt(2)
  sites per d^3);
- steps = t_end / dt, dt as demrun resolves it for the runs' contact law (--bin DIR --law
  "DEMRUN FLAGS": demrun is asked, on a one-grain scene with a wall, and its recorded dt read
  back; studies.mk passes its BIN and DEMRUN_FLAGS), or without --bin (or before its tools are
  built) 0.02 t_c of Hooke's law with k_n = 498 and e (docs/MODEL.md's defaults);
- a grain at height z above the target (gap 1 d) is in flight from t = 0 until it has hit the
  target (t = z) and left the zone (ZONE_RADIUS more at about u0): the grain-steps are
  N/dt * integral_0^t_end of the fraction still in flight;
- CPU time = grain-steps / rate, the rate (grain-steps per second of one demrun thread) given for
  frictional and frictionless runs (COST_RATE_* in the profile, measured on the project's machine);
- disk = frames * N * bytes per grain and frame (position, velocity, state; spin where mu > 0;
  the virial with --virial; float64 unless the point's frames are float32 - not known here, so
  float64, an upper bound).
Runs whose trajectory exists, and points whose result (scatter.h5 or mesh.h5) exists, cost nothing:
the estimate is of what is still to run. A point given with --changed STUDY/POINT (its options
changed: studies.mk passes those whose point.cfg it rewrote or, under -n, would rewrite) has all
its runs to go, whatever files it holds.
- wall time on W workers (make's -j, from --jobs or read from the command line of make --make-pid
  and MAKEFLAGS; and --workers, e.g. WORKERS=64 for the 64 CPUs of a Slurm allocation,
  docs/CLUSTER.md): the runs' CPU times shared out longest first, each to the least loaded worker
  (a worker is a CPU running one single-threaded run); never less than the longest run.
"""
import argparse
import math
import os
import sys


def contact_time(e, kn=498.0):
    """t_c of Hooke's unclipped spring-dashpot with reduced mass m/2 and restitution e (without --bin)."""
    w0 = math.sqrt(2 * kn)
    le = math.log(e) / math.pi
    return math.pi * math.sqrt(1 + le * le) / w0


def demrun_dt(bin_dir, law, e):
    """The dt demrun resolves for the contact law of the flags `law` (and --e e for Hooke's law):
    asked of demrun itself, so that any law it compiles is priced by its own time step."""
    import shlex
    import subprocess
    import tempfile
    import h5py
    flags = []  # (--opt=value as --opt value, so that the law's and --e's tests see it)
    for f in shlex.split(law):
        flags += f.split("=", 1) if f.startswith("--") and "=" in f else [f]
    hooke = "--normal" not in flags or flags[flags.index("--normal") + 1:][:1] == ["hooke"]
    if hooke and "--e" not in flags and "--eta-n" not in flags:  # (--e is Hooke's own)
        flags += ["--e", repr(e)]
    with tempfile.TemporaryDirectory() as tmp:
        jet, wall, out = (os.path.join(tmp, n) for n in ("jet.h5", "wall.h5", "traj.h5"))
        for cmd in ([f"{bin_dir}/jetgen", "--diameter", "1", "--count", "1", "--fill", "1", "-o", jet],
                    [f"{bin_dir}/wallgen", "--diameter", "3", "-o", wall],
                    [f"{bin_dir}/demrun", "--jet", jet, "--wall", wall, "--t-end", "1e-9", "--progress", "none",
                     *flags, "-o", out]):
            r = subprocess.run(cmd, capture_output=True, text=True)
            if r.returncode:
                raise SystemExit(f"studies_cost: {os.path.basename(cmd[0])} failed: {r.stderr.strip()}")
        with h5py.File(out, "r") as f:
            return float(f["parameters/demrun"].attrs["dt"])


def in_flight_integral(t_end, length, zone, gap=1.0):
    """integral over [0, t_end] of the fraction of the jet still in flight (u0 = 1)."""
    steps = 2000
    h = t_end / steps
    total = 0.0
    for i in range(steps):
        t = (i + 0.5) * h
        # grains with gap + z' + zone > t are in flight, z' uniform on [0, length]
        frac = min(1.0, max(0.0, (gap + length + zone - t) / length))
        total += frac * h
    return total


def human_time(s):
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.1f} h"


def human_bytes(b):
    for unit in ("B", "KB", "MB", "GB", "TB"):
        if b < 1000 or unit == "TB":
            return f"{b:.0f} {unit}" if unit == "B" else f"{b:.1f} {unit}"
        b /= 1000.0


def jobs_of(argv, makeflags=""):
    """make's -j from its arguments (then MAKEFLAGS, as a sub-make gets it): N, 0 for -j without a
    number (no limit), None where neither gives one."""
    def scan(words):
        i = 0
        while i < len(words):
            w = words[i]
            i += 1
            if w == "--":
                break
            if w.startswith("--jobs"):
                v = w[len("--jobs="):] if w.startswith("--jobs=") else (words[i] if i < len(words) and words[i].isdigit() else "")
                return int(v) if v.isdigit() else 0
            if w.startswith("-") and not w.startswith("--"):
                for k, c in enumerate(w[1:], 1):
                    if c in "fCIoW":  # options whose argument follows
                        if k == len(w) - 1:
                            i += 1
                        break
                    if c == "j":
                        v = w[k + 1:]
                        if not v and i < len(words) and words[i].isdigit():
                            v = words[i]
                        return int(v) if v.isdigit() else 0
        return None
    j = scan(argv)
    if j is None:
        flags = makeflags.split()
        if flags and not flags[0].startswith("-"):  # single-letter flags first, without a dash
            flags[0] = "-" + flags[0]
        j = scan(flags)
    return j


def make_jobs(pid):
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as fh:
            argv = [a.decode(errors="replace") for a in fh.read().split(b"\0") if a][1:]
    except OSError:
        argv = []
    j = jobs_of(argv, os.environ.get("MAKEFLAGS", ""))
    return 1 if j is None else j


def makespan(times, workers):
    """wall time of independent tasks on `workers` workers, longest first to the least loaded."""
    load = [0.0] * max(1, min(workers, len(times)))
    for t in sorted(times, reverse=True):
        k = load.index(min(load))
        load[k] += t
    return max(load) if times else 0.0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--profile", required=True)
    ap.add_argument("--dir", required=True)
    ap.add_argument("--study", action="append", default=[])
    ap.add_argument("--snapshot", help="STUDY/POINT whose first seed the snapshot needs")
    ap.add_argument("--rate-frictional", type=float, default=5e6)
    ap.add_argument("--rate-frictionless", type=float, default=7e6)
    ap.add_argument("--e", type=float, default=0.75)
    ap.add_argument("--bin", help="the tools' folder: dt is asked of its demrun (with --law's flags)")
    ap.add_argument("--law", default="", help="the runs' contact-law flags for demrun (e.g. '--normal hertz')")
    ap.add_argument("--float32", action="store_true", help="frames are stored in single precision")
    ap.add_argument("--overhead", type=float, default=1.0,
                    help="CPU seconds per run besides demrun (jetgen, the sidecar, the analysis share)")
    ap.add_argument("--jobs", type=int, help="make's -j (0: no limit); default: read from --make-pid")
    ap.add_argument("--make-pid", type=int, help="the make whose -j the estimate is for (/proc/PID/cmdline)")
    ap.add_argument("--workers", type=int, help="also the wall time on this many workers (WORKERS=N)")
    ap.add_argument("--changed", action="append", default=[], metavar="STUDY/POINT",
                    help="a point whose options changed: its runs are all to go (repeatable)")
    ap.add_argument("points", nargs="*")
    args = ap.parse_args()
    if args.bin and not all(os.access(os.path.join(args.bin, t), os.X_OK) for t in ("jetgen", "wallgen", "demrun")):
        # (a study builds its tools after make has read studies.mk, which prints this estimate)
        print(f"studies_cost: note: no tools in {args.bin} yet: the time step is Hooke's with e = {args.e:g},"
              f" whatever the runs' law", file=sys.stderr)
        args.bin = None
    dt = demrun_dt(args.bin, args.law, args.e) if args.bin else 0.02 * contact_time(args.e)
    wanted = set(args.study)
    snapshot = args.snapshot if "snapshot" in wanted else None
    rows = {}
    run_times = []
    for text in args.points:
        w = text.split()
        if len(w) != 11:
            raise SystemExit(f"studies_cost: bad point descriptor '{text}' (want 11 words)")
        study, point, seeds = w[0], w[1], int(w[2])
        area, length, fill, mu, t_end, zone, frame_dt, virial = map(float, w[3:])
        key = f"{study}/{point}"
        if study not in wanted and key != snapshot:
            continue
        ks = range(1, seeds + 1) if study in wanted else range(1, 2)
        result = os.path.join(args.dir, study, point, "mesh.h5" if virial else "scatter.h5")
        changed = key in args.changed
        done = study in wanted and os.path.exists(result) and not changed
        n = fill * math.sqrt(2) * area * length
        gs = n / dt * in_flight_integral(t_end, length, zone)
        rate = args.rate_frictional if mu > 0 else args.rate_frictionless
        w = 12 if args.float32 else 24
        per_frame = n * (2 * w + 1 + (w if mu > 0 else 0) + (3 * w if virial else 0))
        frames = math.floor(t_end / frame_dt) + 1
        r = rows.setdefault(study if study in wanted else "snapshot", [0, 0, 0.0, 0.0, 0.0, 0, 0])
        for k in ks:
            r[0] += 1
            if done or (not changed and os.path.exists(os.path.join(args.dir, study, point, f"traj-{k}.h5"))):
                continue
            r[1] += 1
            r[2] += gs
            r[3] += gs / rate + args.overhead
            run_times.append(gs / rate + args.overhead)
            r[4] += frames * per_frame
            r[5] = max(r[5], int(n))
    if not rows:
        return
    print(f"studies: PROFILE={args.profile}, estimated cost of what is still to run (pipelines/studies_cost.py):",
          file=sys.stderr)
    tot = [0, 0, 0.0, 0.0, 0.0]
    for study, r in rows.items():
        print(f"  {study:16s} {r[1]:4d} of {r[0]:4d} runs to go, up to {r[5]:6d} grains, {r[2]:9.3g} grain-steps,"
              f" {human_time(r[3]):>8s} CPU, {human_bytes(r[4]):>8s} of trajectories", file=sys.stderr)
        for i in range(5):
            tot[i] += r[i]
    jobs = args.jobs if args.jobs is not None else (make_jobs(args.make_pid) if args.make_pid else 1)
    n_jobs = jobs if jobs > 0 else max(1, len(run_times))
    j_text = f"-j{jobs}" if jobs > 0 else "-j (no limit)"
    wall = f"about {human_time(makespan(run_times, n_jobs))} with {j_text} on {n_jobs} free core{'' if n_jobs == 1 else 's'}"
    if args.workers:
        wall += f", {human_time(makespan(run_times, args.workers))} on {args.workers} workers (WORKERS)"
    longest = max(run_times, default=0.0)
    print(f"  total: {tot[1]} runs, {human_time(tot[3])} CPU: {wall} (the longest run {human_time(longest)};"
          f" a shared machine takes longer); up to {human_bytes(tot[4])} of trajectories (make clean-traj"
          f" frees them). Rates assumed: {args.rate_frictional:.3g} (frictional), {args.rate_frictionless:.3g}"
          f" (frictionless) grain-steps per CPU second (COST_RATE_*)", file=sys.stderr)


if __name__ == "__main__":
    main()
