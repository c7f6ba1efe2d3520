#!/usr/bin/env python3
"""Draw a scene (a jet file and a wall file, or a trajectory frame) as a side view and a top view.

usage: plot_scene.py JET.h5 [WALL.h5] [--time T] -o scene.png

With a trajectory, draws the frame nearest to --time (default: the last), grains in flight only,
coloured by speed.
"""
import argparse

import matplotlib

import h5open  # pipelines/h5open.py

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TOOL = "plot_scene.py"
GROUPS = ("grains", "wall")


def frames(path, time=None):
    """{group: (positions, speeds, time)} of the frame nearest to `time` (default: the last), grains
    in flight only; fails unless the file holds particle positions (a jet, wall or trajectory)."""
    with h5open.open_complete(path, "particles", TOOL, "not a trajectory, jet or wall file") as f:
        out = {}
        for group in GROUPS:
            base = f"particles/{group}"
            if f"{base}/position/value" not in f or f"{base}/position/time" not in f:
                continue
            times = f[f"{base}/position/time"][()]
            if len(times) == 0:
                continue
            k = len(times) - 1 if time is None else int(abs(times - time).argmin())
            x = f[f"{base}/position/value"][k]
            v = f[f"{base}/velocity/value"][k] if f"{base}/velocity/value" in f else 0 * x
            if f"{base}/state/value" in f:
                keep = f[f"{base}/state/value"][k] == 0
                x, v = x[keep], v[keep]
            out[group] = x, (v**2).sum(axis=1) ** 0.5, times[k]
        if not out:
            raise SystemExit(f"{TOOL}: {path}: not a trajectory, jet or wall file "
                             "(no /particles/grains or /particles/wall positions)")
        return out


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("files", nargs="+")
    ap.add_argument("--time", type=float, help="frame time of a trajectory (default: last)")
    ap.add_argument("-o", "--output", required=True)
    args = ap.parse_args()
    h5open.check_output(args.output, TOOL)
    loaded = [frames(path, args.time) for path in args.files]  # every file checked before drawing
    fig, (side, top) = plt.subplots(1, 2, figsize=(10, 5), gridspec_kw={"width_ratios": [1, 1]})
    for got in loaded:
        for group, colour in (("grains", None), ("wall", "tab:red")):
            if group not in got:
                continue
            x, speed, t = got[group]
            # Grains coloured by speed (0 to 1.2 u0), wall particles in one colour.
            style = dict(c=speed, cmap="viridis", vmin=0, vmax=1.2) if colour is None else dict(c=colour)
            side.scatter(x[:, 0], x[:, 2], s=2, label=f"{group} ({len(x)}), t = {t:.1f}", **style)
            top.scatter(x[:, 0], x[:, 1], s=2, **style)
    side.set_xlabel("x [d]")
    side.set_ylabel("z [d]")
    side.set_title("side view")
    side.set_aspect("equal")
    side.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=8, frameon=False)
    top.set_xlabel("x [d]")
    top.set_ylabel("y [d]")
    top.set_title("top view")
    top.set_aspect("equal")
    fig.tight_layout()
    h5open.save_figure(fig, args.output, TOOL, dpi=120)
    print(f"{TOOL}: wrote {args.output}")


if __name__ == "__main__":
    main()
