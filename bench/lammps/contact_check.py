#!/usr/bin/env python3
"""The same few oblique, spinning contacts in demrun and in LAMMPS, compared step by step.

Four grains and a small target (wallgen --diameter 4): grain 1 strikes the wall obliquely with
spin, grains 2 and 3 strike each other off-centre with spin, grain 4 flies alone. Both engines
integrate with velocity Verlet at dt = 0.002 and write a frame every step; LAMMPS runs
bench/lammps/in.analysis and its dumps go through bench/lammps/dump_to_h5md.py, demrun writes
--virial. While a contact is compressed the two engines compute the same forces, so at the steps where
a grain's velocity and spin still agree to 1e-9 its virial W_i = (1/2) sum_j F^ij (x) r^ij must
agree too: the six entries that come straight from compute stress/atom to round-off (1e-6 of
|W| is asserted), the three rebuilt from the torque within the contact's overlap (5 %), while the
transpose and minus W, the slips of an index or a sign, are off by more (10 %, 100 %). Printed
per grain: those differences, relative to the grain's largest |W|, and the largest differences
in position, velocity and spin over all steps (the engines part where a contact ends, where
LAMMPS bounds friction by mu |F_n| and demrun by mu max(F_n, 0), and when the wall moves, whose
links have no dashpot in LAMMPS).

With --clip both engines clip the normal force at zero (demrun --clip, LAMMPS limit_damping):
their Coulomb bounds are then the same, and two grains stay in step through the whole contact.
With --undamped-wall too (demrun --eta-p 0, LAMMPS without its tether dashpot) nothing in the
scene differs, and every grain and wall particle must agree at every step, positions and
velocities to 1e-8, spins to 1e-7: the scene's conversion (h5_to_data.py, in.standard's
constants) and the dump's are then checked exactly.

Usage: contact_check.py BIN_DIR WORK_DIR [LMP] [--clip] [--undamped-wall]
       (exit status 1 when an assertion fails)
"""
import os
import subprocess
import sys

import h5py
import numpy as np

here = os.path.dirname(os.path.abspath(__file__))

# x, v, spin of the four grains; the wall's centres lie at z = -0.5
GRAINS = np.array([
    [[0.30, 0.10, 0.56], [0.40, 0.20, -1.00], [1.0, -2.0, 0.5]],
    [[0.00, 0.00, 3.00], [0.50, 0.00, -0.30], [0.0, 3.0, 1.0]],
    [[1.05, 0.30, 3.20], [-0.50, 0.10, -0.40], [-1.0, 0.0, 2.0]],
    [[-2.0, -2.0, 8.00], [0.00, 0.00, -1.00], [0.0, 0.0, 0.0]],
])
T_END, DT = 0.3, 0.002


def run(cmd, **kw):
    r = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if r.returncode:
        sys.exit(f"contact_check: {' '.join(cmd[:2])} failed: {(r.stderr or r.stdout).strip()[-400:]}")
    return r.stdout


def main():
    args = [x for x in sys.argv[1:] if x not in ("--clip", "--undamped-wall")]
    clip = "--clip" in sys.argv[1:]
    undamped = "--undamped-wall" in sys.argv[1:]
    bin_dir, work = os.path.abspath(args[0]), args[1]
    lmp = args[2] if len(args) > 2 else "lmp"
    os.makedirs(work, exist_ok=True)
    os.chdir(work)
    run([f"{bin_dir}/jetgen", "--diameter", "2", "--count", "4", "--fill", "1", "-o", "jet.h5"])
    run([f"{bin_dir}/wallgen", "--diameter", "4", "-o", "wall.h5"])
    with h5py.File("jet.h5", "r+") as f:  # the grains placed and spun by hand
        g = f["particles/grains"]
        g["position/value"][0] = GRAINS[:, 0]
        g["velocity/value"][0] = GRAINS[:, 1]
        s = g.create_group("angular_velocity")
        for k in ("step", "time"):
            g.copy(g[f"position/{k}"], s, k)
        s.create_dataset("value", data=GRAINS[None, :, 2])
    run([f"{bin_dir}/demrun", "--jet", "jet.h5", "--wall", "wall.h5", "--dt", str(DT), "--integrator",
         "vv", "--virial", "--frame-dt", str(DT), "--t-end", str(T_END), "--wake-tol", "0",
         "--progress", "none", "-o", "demrun.h5"] + (["--clip"] if clip else [])
        + (["--eta-p", "0"] if undamped else []))
    run([sys.executable, f"{here}/h5_to_data.py", "jet.h5", "wall.h5", "-o", "scene.data"])
    lines = open("scene.data").read().split("\n")  # h5_to_data writes no spin: add it
    k = lines.index("Velocities") + 2
    for i, w in enumerate(GRAINS[:, 2]):
        f = lines[k + i].split()
        assert f[0] == str(i + 1)
        lines[k + i] = " ".join(f[:4] + [repr(float(c)) for c in w])
    open("scene.data", "w").write("\n".join(lines))
    run([lmp, "-in", f"{here}/in.analysis", "-log", "lammps.log", "-screen", "none", "-var", "dir", here,
         "-var", "data", "scene.data", "-var", "t_end", str(T_END), "-var", "frame_start", "0",
         "-var", "frame_every", "1", "-var", "exit_r", "7", "-var", "clip", str(int(clip)),
         "-var", "wall_dashpot", str(int(not undamped))])
    run([sys.executable, f"{here}/dump_to_h5md.py", "--jet", "jet.h5", "--wall", "wall.h5", "--frames",
         "frames.dump", "--exits", "exits.dump", "--log", "lammps.log", "-o", "lammps.h5"])

    def load(path):
        with h5py.File(path, "r") as f:
            g = f["particles/grains"]
            steps = g["position/step"][()]
            w = f["particles/wall"]
            return {int(s): k for k, s in enumerate(steps)}, {
                **{e: g[f"{e}/value"][()] for e in ("position", "velocity", "angular_velocity", "virial")},
                **{f"wall_{e}": w[f"{e}/value"][()] for e in ("position", "velocity")}}
    sd, d = load("demrun.h5")
    sl, lm = load("lammps.h5")
    common = sorted(set(sd) & set(sl))
    ia, ib = [sd[s] for s in common], [sl[s] for s in common]
    print(f"contact check: {len(common)} common steps (dt = {DT}, t = 0 to {T_END}), velocity Verlet in both"
          + (", normal force clipped at zero in both" if clip else "")
          + (", no wall dashpots in either" if undamped else ""))
    print("  in step: the steps where a grain's velocity and spin agree to 1e-9 between the engines")
    print("  exact: W's diagonal and W_yx, W_zx, W_zy (from stress/atom); torque: W_xy, W_xz, W_yz")
    print("  (from the torque); slips: the transpose, minus W; all relative to the grain's max |W|")
    print(f"{'grain':>5} {'contact':>7} {'in_step':>7} {'max|W|':>8} {'exact':>9} {'torque':>9} "
          f"{'transpose':>9} {'minus':>9} {'dx_all':>9} {'dv_all':>9} {'dw_all':>9}")
    lower = [(0, 0), (1, 1), (2, 2), (1, 0), (2, 0), (2, 1)]
    upper = [(0, 1), (0, 2), (1, 2)]
    ok = True
    for i in range(len(GRAINS)):
        Wd, Wl = d["virial"][ia, i], lm["virial"][ib, i]
        dv = np.abs(d["velocity"][ia, i] - lm["velocity"][ib, i]).max(axis=1)
        dw = np.abs(d["angular_velocity"][ia, i] - lm["angular_velocity"][ib, i]).max(axis=1)
        touch = np.abs(Wd).reshape(len(ia), 9).max(axis=1) > 0
        k = touch & (dv < 1e-9) & (dw < 1e-9)
        every = [np.abs(d[e][ia, i] - lm[e][ib, i]).max() for e in ("position", "velocity", "angular_velocity")]
        q = [float("nan")] * 4
        scale = np.abs(Wd[k]).max() if k.any() else 0.0
        if scale > 0:
            a, b = Wd[k], Wl[k]
            q = [max(np.abs(a[:, p, r] - b[:, p, r]).max() for p, r in lower) / scale,
                 max(np.abs(a[:, p, r] - b[:, p, r]).max() for p, r in upper) / scale,
                 np.abs(a - np.swapaxes(b, 1, 2)).max() / scale, np.abs(a + b).max() / scale]
            ok &= q[0] < 1e-6 and q[1] < 0.05 and q[2] > 0.1 and q[3] > 1
        print(f"{i + 1:>5} {int(touch.sum()):>7} {int(k.sum()):>7} {scale:>8.3g} "
              + " ".join(f"{x:>9.2e}" for x in q + every))
    print("(the engines part where a contact ends, by their Coulomb bounds, and when the wall moves,")
    print(" by the wall links' dashpot that LAMMPS lacks: dx_all, dv_all, dw_all over every step)")
    if clip and undamped:  # the same scene in both: every particle, every step
        dev = {e: np.abs(d[e][ia] - lm[e][ib]).max() for e in
               ("position", "velocity", "angular_velocity", "wall_position", "wall_velocity")}
        print("the same scene in both, largest differences over all steps: " +
              ", ".join(f"{e} {v:.1e}" for e, v in dev.items()))
        ok &= max(dev[e] for e in dev if e != "angular_velocity") < 1e-8 and dev["angular_velocity"] < 1e-7
    if not ok:
        sys.exit("contact_check: the engines or the converted virial do not match")
    print("contact check: passed")


if __name__ == "__main__":
    main()
