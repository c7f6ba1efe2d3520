#!/usr/bin/env bash
# demrun --normal hertz against LAMMPS's pair gran/hertz/history (tests/cli/lammps/in.hertz_pair):
# two grains colliding head-on, at relative speeds 1 and 2 u0, unclipped and clipped (demrun
# --clip, LAMMPS limit_damping), both integrated by velocity Verlet at dt = 1e-4. Their
# restitution coefficient e (the relative speed after over before) and contact time (the steps
# with the centres closer than d) agree within 0.5 %, and so do demrun's recorded e and t_c,
# which it integrates for a collision at relative speed u0 (contact_speed = 1). Hertz's e
# falls with the speed: the two speeds give different e. Without LAMMPS (lmp) the test is
# skipped (exit 77), visibly.
# usage: hertz_lammps.sh BIN_DIR WORK_DIR PYTHON   (LMP: the program, default lmp)
src=$(cd "$(dirname "$0")/../.." && pwd)
source "$(dirname "$0")/common.sh"
LMP=${LMP:-lmp}
if ! command -v "$LMP" >/dev/null; then
  echo "hertz_lammps.sh: $LMP not installed (Debian: lammps): skipped"
  exit 77
fi
"$py" - "$bin" "$src/tests/cli/lammps/in.hertz_pair" "$LMP" <<'PY' && ok || bad "demrun's Hertz collision differs from LAMMPS's"
import subprocess, sys
import h5py, numpy as np
bin_dir, lmp_in, lmp = sys.argv[1:4]
DT, GAP, KN, ETA = 1e-4, 0.05, 498.0, 2.88

def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode:
        sys.exit(f"{cmd[0]} failed: {(r.stderr or r.stdout).strip()[-400:]}")

def measured(r, vr):  # e and the contact time of a series of distances and relative velocities
    return -vr[-1] / vr[0], float((r < 1).sum()) * DT

def lammps(speed, clip, steps):
    log = f"lammps_{speed}_{clip}.log"
    run([lmp, "-in", lmp_in, "-log", log, "-screen", "none", "-var", "dt", str(DT), "-var", "steps", str(steps),
         "-var", "speed", str(speed), "-var", "gap", str(GAP), "-var", "kn", str(KN), "-var", "eta_n", str(ETA),
         "-var", "clip", str(clip)])
    rows, on = [], False
    for line in open(log):
        if line.startswith("Step"):
            on = True
        elif on and line.startswith("Loop"):
            break
        elif on:
            rows.append([float(x) for x in line.split()])
    a = np.array(rows)
    return measured(a[:, 1], a[:, 2])

run([f"{bin_dir}/jetgen", "--diameter", "2", "--count", "2", "--fill", "1", "-o", "jet.h5"])
failed = []
e_speed = {}
for speed in (1.0, 2.0):
    for clip in (0, 1):
        steps = int(round((GAP / speed + 0.4) / DT))
        jet = f"jet_{speed}_{clip}.h5"
        run(["cp", "jet.h5", jet])
        with h5py.File(jet, "r+") as f:
            g = f["particles/grains"]
            g["position/value"][0] = [[0, 0, 0], [0, 0, 1 + GAP]]
            g["velocity/value"][0] = [[0, 0, speed / 2], [0, 0, -speed / 2]]
        out = f"demrun_{speed}_{clip}.h5"
        run([f"{bin_dir}/demrun", "--jet", jet, "--normal", "hertz", "--kn", str(KN), "--eta-n", str(ETA), "--mu", "0",
             "--dt", str(DT), "--integrator", "vv", "--frame-dt", str(DT), "--t-end", str(steps * DT),
             "--wake-tol", "0", "--progress", "none", "-o", out] + (["--clip"] if clip else []))
        with h5py.File(out, "r") as f:
            x = f["particles/grains/position/value"][()]
            v = f["particles/grains/velocity/value"][()]
            p = f["parameters/demrun"].attrs
            rec = (float(p["e"]), float(p["t_c"]), p["normal"], float(p["contact_speed"]))
        r = np.linalg.norm(x[:, 1] - x[:, 0], axis=1)
        d = measured(r, v[:, 1, 2] - v[:, 0, 2])
        l = lammps(speed, clip, steps)
        e_speed[(speed, clip)] = l[0]
        print(f"speed {speed} clip {clip}: demrun e {d[0]:.6f} t_c {d[1]:.6f}; LAMMPS e {l[0]:.6f} t_c {l[1]:.6f}"
              + (f"; recorded e {rec[0]:.6f} t_c {rec[1]:.6f}" if speed == 1.0 else ""))
        for name, a, b in (("e", d[0], l[0]), ("contact time", d[1], l[1])):
            if not abs(a - b) <= 5e-3 * abs(b):
                failed.append(f"speed {speed} clip {clip}: {name} {a} vs LAMMPS {b}")
        if rec[2] != "hertz" or rec[3] != 1.0:
            failed.append(f"record: normal {rec[2]}, contact_speed {rec[3]}")
        if speed == 1.0:
            for name, a, b in (("recorded e", rec[0], l[0]), ("recorded t_c", rec[1], l[1])):
                if not abs(a - b) <= 5e-3 * abs(b):
                    failed.append(f"clip {clip}: {name} {a} vs LAMMPS {b}")
for clip in (0, 1):
    if not e_speed[(2.0, clip)] < e_speed[(1.0, clip)] - 1e-3:
        failed.append(f"clip {clip}: e does not fall with the speed ({e_speed})")
if failed:
    sys.exit("\n".join(failed))
PY
summary "hertz lammps cli"
