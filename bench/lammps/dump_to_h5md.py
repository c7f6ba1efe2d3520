#!/usr/bin/env python3
"""Write an H5MD trajectory, as demrun would, from a LAMMPS run of bench/lammps/in.analysis.

meshstats and scatter read it like a demrun trajectory (docs/FORMAT.md): /particles/grains
{position, velocity, angular_velocity, virial, state} and /particles/wall {position, velocity,
anchor} as time elements at the frames of the dump, /scattered {id, time, position, velocity},
/connectivity, /observables/in_flight, /parameters/{jetgen, wallgen, units} copied from the jet
and wall files, and /parameters/demrun holding the values of the LAMMPS run read back from its
log (contact law, wall, time step, zone), with engine = "LAMMPS ..." there and on the root.

Per-grain virial. granjet's W_i = (1/2) sum_j F^ij (x) r^ij (row = force component, r^ij = r_i -
r_j, half of each contact to each grain, grain-wall contacts included: docs/MODEL.md). LAMMPS's
compute stress/atom NULL pair dumps S_ab = -(1/2) sum_j r^ij_a F^ij_b in the order xx yy zz xy
xz yz, i.e. minus the transpose of W with only the terms r_x F_y, r_x F_z, r_y F_z off the
diagonal. The other three follow from the contact torque tau_i = sum_j -(d/2) n x F_t (dumped
as tqx tqy tqz): for a contact (1/2) r^ij x F^ij = -(|r^ij|/d) tau^ij, which is -tau^ij at
|r^ij| = d, so
    W_xx = -S_xx, W_yy = -S_yy, W_zz = -S_zz,
    W_yx = -S_xy, W_zx = -S_xz, W_zy = -S_yz,
    W_xy = -S_xy + tau_z, W_xz = -S_xz - tau_y, W_yz = -S_yz + tau_x.
The antisymmetric part is thereby too large by the overlap: by sum_j delta_ij tau^ij / d, a
relative error of the mean overlap of the grain's rubbing contacts (bench/lammps/contact_check.py
measures it against demrun).

Scattering. The dump of the grains outside the zone, every step, lists a grain from the end of
the step that took it out until fix evaporate deletes it; its first row is its /scattered
record (time, position and velocity at the end of that step, as demrun's). In the frames from
then on the grain has state = 1 and keeps that position and velocity (demrun's convention); a
grain missing from a frame without such a record is an error.

Usage: dump_to_h5md.py --jet JET.h5 --wall WALL.h5 --frames frames.dump --exits exits.dump
                       --log lammps.log -o traj.h5
"""
import argparse
import math
import os
import re
import sys

import h5py
import numpy as np

FRAME_COLS = ["id", "type", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz",
              "c_vir[1]", "c_vir[2]", "c_vir[3]", "c_vir[4]", "c_vir[5]", "c_vir[6]",
              "tqx", "tqy", "tqz"]
EXIT_COLS = ["id", "x", "y", "z", "vx", "vy", "vz"]


class Bad(Exception):
    pass


def dump_frames(path, want):
    """Yield (step, array[n][len(want)]) of each frame of a LAMMPS text dump with columns `want`."""
    with open(path, "rb") as f:
        while True:
            line = f.readline()
            if not line:
                return
            if not line.startswith(b"ITEM: TIMESTEP"):
                raise Bad(f"{path}: expected 'ITEM: TIMESTEP', found {line[:40]!r}")
            try:
                step = int(f.readline())
                if not f.readline().startswith(b"ITEM: NUMBER OF ATOMS"):
                    raise ValueError
                n = int(f.readline())
                if not f.readline().startswith(b"ITEM: BOX BOUNDS"):
                    raise ValueError
                for _ in range(3):
                    f.readline()
                head = f.readline().split()
            except ValueError:
                raise Bad(f"{path}: damaged frame header") from None
            cols = [c.decode() for c in head[2:]]
            if head[:2] != [b"ITEM:", b"ATOMS"] or cols != want:
                raise Bad(f"{path}: step {step}: columns {' '.join(cols)}, expected {' '.join(want)}")
            lines = [f.readline() for _ in range(n)]
            if n and not lines[-1].endswith(b"\n"):
                raise Bad(f"{path}: step {step}: truncated (the run was stopped?)")
            data = np.array(b"".join(lines).split(), dtype=float)
            if data.size != n * len(want):
                raise Bad(f"{path}: step {step}: {data.size} values, expected {n} x {len(want)}")
            yield step, data.reshape(n, len(want))


def last_command(log, name):
    """The fields of the last echo of command `name` in a LAMMPS log, its variables substituted."""
    out = None
    for line in log.splitlines():
        f = line.split()
        if f and f[0] == name and "$" not in line:
            out = f[1:]
    if out is None:
        raise Bad(f"the LAMMPS log has no '{name}' command")
    return out


def run_parameters(log_path):
    log = open(log_path).read()
    m = re.search(r"^LAMMPS \((.*)\)$", log, re.M)
    version = f"LAMMPS ({m.group(1)})" if m else "LAMMPS"
    pair = last_command(log, "pair_style")
    if pair[0] not in ("gran/hooke/history", "gran/hertz/history"):
        raise Bad(f"{log_path}: pair_style {pair[0]}, expected gran/hooke/history or gran/hertz/history")
    hertz = pair[0] == "gran/hertz/history"
    kn, kt, gamman, gammat, mu = map(float, pair[1:6])
    dampflag = int(pair[6])
    clip = int("limit_damping" in pair[7:])  # F_n = max(F_n, 0), as demrun --clip
    dt = float(last_command(log, "timestep")[0])
    fixes = {}
    for line in log.splitlines():
        f = line.split()
        if len(f) >= 4 and f[0] == "fix" and "$" not in line:
            fixes[f[1]] = f[3:]
    kp = float(fixes["tether"][1])
    unfixed = {line.split()[1] for line in log.splitlines() if line.startswith("unfix ")}
    eta_p = 0.0 if "tether_damp" in unfixed else float(fixes["tether_damp"][1])
    evap = fixes["evap"]
    bond = last_command(log, "bond_coeff")
    regions = {}
    for line in log.splitlines():
        f = line.split()
        if len(f) >= 9 and f[0] == "region" and f[2] == "cylinder" and "$" not in line:
            regions[f[1]] = f
    zone = regions["exit_zone"]
    evap_zone = regions["zone"]
    steps = int(last_command(log, "run")[0])
    # demrun's names: F_n = k_n delta - eta_n (g . n); LAMMPS's gamma is per effective mass m/2
    m = 1.0
    eta_n, eta_t = gamman * m / 2, gammat * m / 2 if dampflag else 0.0
    gamma = eta_n / m
    t_c = math.pi / math.sqrt(2 * kn / m - gamma ** 2)
    law = {}
    if hertz:  # as demrun --normal hertz --tangential mindlin; e and t_c depend on the speed
        law = {"normal": "hertz", "tangential": "mindlin"}
    params = {
        "engine": f"{version}, pair {pair[0]}, bench/lammps/in.analysis",
        "kn": kn, "kt": kt, "eta_n": eta_n, "eta_t": eta_t, "mu": mu, "kp": kp, "eta_p": eta_p,
        "eta_p_links": 0.0, "link_spring": 2 * float(bond[1]), "dt": dt, "integrator": "vv",
        "e": math.exp(-gamma * t_c), "t_c": t_c, "t_end": round(steps * dt, 9), "clip": clip,
        "coulomb_bound": ("mu max(F_n, 0) (limit_damping clips F_n at zero)" if clip else
                          "mu |F_n| (LAMMPS; demrun: mu max(F_n, 0))"),
        "tangential_spring": "projected onto the tangent plane each step (LAMMPS; demrun rotates it keeping its length)",
        "wake_tol": 0.0, "virial": 1, "mass": m, "moment_of_inertia": m / 10, "particle_diameter": 1.0,
        "skin": float(last_command(log, "neighbor")[0]),
        "zone_radius": float(zone[6]), "z_min": float(zone[7]),
        "evaporate_every": int(evap[1]), "evaporate_radius": float(evap_zone[6]),
        "evaporate_z_min": float(evap_zone[7]),
        **law,
    }
    if hertz:
        del params["e"], params["t_c"]
    return version, params


def time_of(step, dt):
    return round(step * dt, 9)  # (the decimal time, as demrun stores it)


class Element:
    """An H5MD time element growing by one frame per append (chunked per frame, like demrun's)."""

    def __init__(self, group, name, shape, dtype):
        g = group.create_group(name)
        self.step = g.create_dataset("step", (0,), maxshape=(None,), dtype="i8", chunks=(256,))
        self.time = g.create_dataset("time", (0,), maxshape=(None,), dtype="f8", chunks=(256,))
        compress = {"compression": "gzip", "compression_opts": 1, "shuffle": True} if shape else {}
        self.value = g.create_dataset("value", (0,) + shape, maxshape=(None,) + shape, dtype=dtype,
                                      chunks=(1,) + shape if shape else (256,), **compress)

    def append(self, step, t, value):
        k = self.step.shape[0]
        for d in (self.step, self.time, self.value):
            d.resize(k + 1, axis=0)
        self.step[k], self.time[k], self.value[k] = step, t, value


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--jet", required=True)
    ap.add_argument("--wall", required=True)
    ap.add_argument("--frames", required=True)
    ap.add_argument("--exits", required=True)
    ap.add_argument("--log", required=True)
    ap.add_argument("-o", "--output", required=True)
    a = ap.parse_args()

    version, run = run_parameters(a.log)
    dt = run["dt"]
    with h5py.File(a.jet, "r") as f:
        if f.attrs.get("complete") != 1:
            raise Bad(f"{a.jet}: incomplete file")
        ng = f["particles/grains/position/value"].shape[1]
    with h5py.File(a.wall, "r") as f:
        nw = f["particles/wall/position/value"].shape[1]

    # The exits: each grain's first row.
    exit_step = np.full(ng, -1, dtype=np.int64)
    exit_state = np.zeros((ng, 6))
    for step, rows in dump_frames(a.exits, EXIT_COLS):
        ids = rows[:, 0].astype(np.int64) - 1
        if len(ids) and (ids.min() < 0 or ids.max() >= ng):
            raise Bad(f"{a.exits}: step {step}: an id that is not a grain")
        new = ids[exit_step[ids] < 0]
        sel = exit_step[ids] < 0
        exit_step[new] = step
        exit_state[new] = rows[sel, 1:7]
    scattered = np.flatnonzero(exit_step >= 0)
    scattered = scattered[np.lexsort((scattered, exit_step[scattered]))]

    tmp = os.path.join(os.path.dirname(os.path.abspath(a.output)),
                       f".{os.path.basename(a.output)}.tmp.{os.getpid()}")
    try:
        with h5py.File(tmp, "w") as out, h5py.File(a.jet, "r") as jet, h5py.File(a.wall, "r") as wall:
            for name in ("h5md", "parameters/units", "parameters/jetgen"):
                jet.copy(jet[name], out, name)
            wall.copy(wall["parameters/wallgen"], out, "parameters/wallgen")
            out["h5md/creator"].attrs["name"] = "granjet bench/lammps/dump_to_h5md.py"
            out["h5md/creator"].attrs["engine"] = version
            p = out.create_group("parameters/demrun")
            for k, v in run.items():
                p.attrs[k] = v
            p.attrs["command_line"] = " ".join(sys.argv)
            p.attrs["version"] = version
            grains = out.create_group("particles/grains")
            wallg = out.create_group("particles/wall")
            for g in (grains, wallg):
                box = g.create_group("box")
                box.attrs["dimension"] = 3
                box.attrs.create("boundary", ["none"] * 3, dtype=h5py.string_dtype())
            el = {k: Element(grains, k, s, t) for k, s, t in (
                ("position", (ng, 3), "f8"), ("velocity", (ng, 3), "f8"),
                ("angular_velocity", (ng, 3), "f8"), ("virial", (ng, 3, 3), "f8"),
                ("state", (ng,), "i1"))}
            wel = {k: Element(wallg, k, (nw, 3), "f8") for k in ("position", "velocity")}
            wallg.create_dataset("anchor", data=wall["particles/wall/anchor"][()])
            for name in ("wall_links", "wall_rest_length"):
                d = out.create_dataset(f"connectivity/{name}", data=wall[f"connectivity/{name}"][()])
                d.attrs["particles_group"] = wallg.ref
            obs = Element(out.require_group("observables"), "in_flight", (), "i8")

            spin = np.zeros((ng, 3))
            steps = []
            for step, rows in dump_frames(a.frames, FRAME_COLS):
                ids = rows[:, 0].astype(np.int64) - 1
                is_grain = rows[:, 1] == 1
                gi, wi = ids[is_grain], ids[~is_grain] - ng
                if len(gi) and (gi.min() < 0 or gi.max() >= ng) or len(wi) != nw:
                    raise Bad(f"{a.frames}: step {step}: grain ids out of range or "
                              f"{len(wi)} wall particles (expected {nw})")
                g = rows[is_grain]
                x = np.zeros((ng, 3)); v = np.zeros((ng, 3)); w = np.zeros((ng, 3, 3))
                present = np.zeros(ng, bool); present[gi] = True
                x[gi], v[gi], spin[gi] = g[:, 2:5], g[:, 5:8], g[:, 8:11]
                S, tq = g[:, 11:17], g[:, 17:20]
                W = np.empty((len(gi), 3, 3))
                W[:, 0, 0], W[:, 1, 1], W[:, 2, 2] = -S[:, 0], -S[:, 1], -S[:, 2]
                W[:, 1, 0], W[:, 2, 0], W[:, 2, 1] = -S[:, 3], -S[:, 4], -S[:, 5]
                W[:, 0, 1] = -S[:, 3] + tq[:, 2]
                W[:, 0, 2] = -S[:, 4] - tq[:, 1]
                W[:, 1, 2] = -S[:, 5] + tq[:, 0]
                w[gi] = W
                gone = (exit_step >= 0) & (exit_step <= step)
                lost = ~present & ~gone
                if lost.any():
                    raise Bad(f"{a.frames}: step {step}: grain {np.flatnonzero(lost)[0] + 1} is missing "
                              f"and has no exit record before it ({a.exits})")
                x[gone], v[gone], w[gone] = exit_state[gone, :3], exit_state[gone, 3:], 0
                state = gone.astype(np.int8)
                t = time_of(step, dt)
                for k, val in (("position", x), ("velocity", v), ("angular_velocity", spin),
                               ("virial", w), ("state", state)):
                    el[k].append(step, t, val)
                wr = rows[~is_grain][np.argsort(wi)]
                wel["position"].append(step, t, wr[:, 2:5])
                wel["velocity"].append(step, t, wr[:, 5:8])
                obs.append(step, t, int(ng - state.sum()))
                steps.append(step)
            if not steps:
                raise Bad(f"{a.frames}: no frames")
            p.attrs["frame_dt"] = round((steps[1] - steps[0]) * dt, 9) if len(steps) > 1 else 0.0
            p.attrs["frame_every"] = steps[1] - steps[0] if len(steps) > 1 else 0
            p.attrs["first_frame"] = time_of(steps[0], dt)
            sc = out.create_group("scattered")
            sc.create_dataset("id", data=scattered.astype(np.int64))
            sc.create_dataset("time", data=np.array([time_of(s, dt) for s in exit_step[scattered]]))
            sc.create_dataset("position", data=exit_state[scattered, :3].reshape(-1, 3))
            sc.create_dataset("velocity", data=exit_state[scattered, 3:].reshape(-1, 3))
            out.attrs["engine"] = version
            out.attrs["finished"] = np.int64(1)
            out.attrs["stop_reason"] = "t_end"
            out.attrs["complete"] = np.int64(1)
        os.replace(tmp, a.output)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    print(f"{a.output}: {len(steps)} frames (t = {time_of(steps[0], dt):g} to {time_of(steps[-1], dt):g}), "
          f"{ng} grains, {len(scattered)} scattered, {version}")


if __name__ == "__main__":
    try:
        main()
    except (Bad, KeyError, OSError, ValueError) as e:
        sys.exit(f"dump_to_h5md: {e}")
