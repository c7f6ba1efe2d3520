#!/usr/bin/python3
"""The grains of a demrun checkpoint renumbered so that the awake ones lie together in memory.

  awake_together.py write CHECKPOINT OUT ORDER   OUT: a copy of CHECKPOINT whose grains are in the
                                                 order awake, dormant, inactive (each in its old
                                                 order); ORDER (.npy): the old index of each new one
  awake_together.py compare A B ORDER            whether run B (from OUT) is run A (from CHECKPOINT)
                                                 with its grains renumbered by ORDER, bit for bit

Used by bench/awake_together.sh. The renumbering keeps the order of the awake and the dormant
grains (every dormant grain lies above, and after, every awake one), so a step adds every force
and every sum in the same order, and the runs from the two files agree bit for bit. The
inactive grains (scattered) go last: no step reads them.
"""
import os
import shutil
import sys

import h5py
import numpy as np

PER_GRAIN = ["x", "v", "a", "a_prev", "v_prev", "w", "alpha", "alpha_prev", "active"]  # /checkpoint, [n] or [n][3]
FRAMES = ["position", "velocity", "angular_velocity", "state"]  # /particles/grains/*/value, [frames][ng]...


def fail(msg):
    print(f"awake_together: {msg}", file=sys.stderr)
    sys.exit(1)


def write(src, out, order_path):
    with h5py.File(src, "r") as f:
        if "checkpoint" not in f:
            fail(f"{src}: not a demrun checkpoint (no /checkpoint)")
    part = out + ".part"  # (renamed once complete)
    shutil.copyfile(src, part)
    with h5py.File(part, "r+") as f:
        c = f["checkpoint"]
        ng = c["dormant"].shape[0]
        active = c["active"][:ng].astype(bool)
        dormant = c["dormant"][:].astype(bool) & active
        awake, asleep, gone = np.where(active & ~dormant)[0], np.where(dormant)[0], np.where(~active)[0]
        if len(awake) and len(asleep) and awake.max() > asleep.min():
            f.close()
            os.remove(part)
            fail("a dormant grain lies before an awake one: renumbering would change the order of the sums")
        order = np.concatenate([awake, asleep, gone])
        new_of = np.empty(ng, dtype=np.int64)
        new_of[order] = np.arange(ng)
        for name in PER_GRAIN + ["dormant"]:
            if name in c:
                v = c[name][...]
                v[:ng] = v[:ng][order]
                c[name][...] = v
        pairs, springs = c["pairs"][:], c["springs"][:]
        renum = lambda i: np.where(i < ng, new_of[np.minimum(i, ng - 1)], i)  # (wall particles keep theirs)
        p = np.stack([renum(pairs[:, 0]), renum(pairs[:, 1])], 1) if len(pairs) else pairs
        o = np.lexsort((p[:, 1], p[:, 0])) if len(p) else np.arange(0)
        c["pairs"][...], c["springs"][...] = p[o], springs[o]
        for el in FRAMES:
            key = f"particles/grains/{el}/value"
            if key in f:
                v = f[key][...]
                v[:, :ng] = v[:, order]
                f[key][...] = v
        if "scattered/id" in f:
            f["scattered/id"][...] = new_of[f["scattered/id"][:]]
        runs = lambda idx: int(np.sum(np.diff(idx) != 1) + 1) if len(idx) else 0
        print(f"{len(awake)} awake grains in {runs(awake)} runs of consecutive indices, then in 1; "
              f"{len(asleep)} dormant, {len(gone)} inactive")
    np.save(order_path, order)
    os.replace(part, out)


def compare(a_path, b_path, order_path):
    order = np.load(order_path)
    same = True
    with h5py.File(a_path, "r") as a, h5py.File(b_path, "r") as b:
        for el in FRAMES:
            key = f"particles/grains/{el}/value"
            if key not in a:
                continue
            va, vb = a[key][...], b[key][...]
            back = np.empty_like(vb)
            back[:, order] = vb
            ok = va.shape == back.shape and va.tobytes() == back.tobytes()
            same &= ok
            print(f"  /{key}: {'bitwise the same' if ok else 'DIFFERS'}")
        for g in ["observables", "particles/wall"]:
            def visit(name, obj, g=g):
                nonlocal same
                if isinstance(obj, h5py.Dataset):
                    ok = obj[...].tobytes() == b[f"{g}/{name}"][...].tobytes()
                    same &= ok
                    if not ok:
                        print(f"  /{g}/{name}: DIFFERS")
            a[g].visititems(visit)
        ids_a, ids_b = a["scattered/id"][:], order[b["scattered/id"][:]]
        ok = np.array_equal(ids_a, ids_b) and a["scattered/position"][...].tobytes() == b["scattered/position"][...].tobytes()
        same &= ok
        print(f"  /scattered ({len(ids_a)} grains): {'the same' if ok else 'DIFFERS'}")
    print("the two runs agree bit for bit" if same else "the two runs DIFFER")
    return 0 if same else 1


if __name__ == "__main__":
    if len(sys.argv) == 5 and sys.argv[1] == "write":
        write(*sys.argv[2:])
    elif len(sys.argv) == 5 and sys.argv[1] == "compare":
        sys.exit(compare(*sys.argv[2:]))
    else:
        fail("usage: awake_together.py write CHECKPOINT OUT ORDER | compare A B ORDER")
