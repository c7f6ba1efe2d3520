#!/usr/bin/env python3
"""slurm_compare.py DIR_A DIR_B [PATTERN ...]: the HDF5 files of two runs of the same study are the
same: the same files (PATTERN: glob patterns relative to the folders, default **/*.h5), in each the
same objects, every dataset bitwise equal (dtype, shape, values; object references by their
target's name), every attribute equal once each folder's own path is written as RUNS (the command
lines name the folders) and a command line's --threads is left out (a run under a RUNNER takes its
job step's CPUs instead of --threads 1; the results do not depend on the threads). Prints one line per difference; exit 1 if any."""
import glob
import os
import re
import sys

import h5py
import numpy as np


def norm(v, root):
    if isinstance(v, bytes):
        v = v.decode()
    if isinstance(v, str):
        return re.sub(r" --threads \S+", "", v.replace(root, "RUNS"))
    if isinstance(v, np.ndarray) and v.dtype.kind in "OSU":
        return [norm(x, root) for x in v.tolist()]
    return v


def same(x, y):
    if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
        x, y = np.asarray(x), np.asarray(y)
        return x.dtype == y.dtype and x.shape == y.shape and np.array_equal(x, y, equal_nan=x.dtype.kind == "f")
    return type(x) is type(y) and x == y


def objects(f):
    out = {"/": f}
    f.visititems(lambda n, o: out.setdefault("/" + n, o) and None)
    return out


def compare(a_path, b_path, ra, rb, diffs, name):
    with h5py.File(a_path, "r") as fa, h5py.File(b_path, "r") as fb:
        oa, ob = objects(fa), objects(fb)
        if sorted(oa) != sorted(ob):
            diffs.append(f"{name}: objects differ: {sorted(set(oa) ^ set(ob))[:5]}")
            return
        for path in sorted(oa):
            a, b = oa[path], ob[path]
            if sorted(a.attrs) != sorted(b.attrs):
                diffs.append(f"{name}:{path}: attributes differ: {sorted(set(a.attrs) ^ set(b.attrs))}")
            for k in a.attrs:
                if k in b.attrs:
                    x, y = a.attrs[k], b.attrs[k]
                    if isinstance(x, h5py.Reference):
                        x, y = fa[x].name, fb[y].name
                    if not same(norm(x, ra), norm(y, rb)):
                        diffs.append(f"{name}:{path}: attribute {k}: {x!r} != {y!r}")
            if isinstance(a, h5py.Dataset):
                if a.dtype.kind == "O" or h5py.check_dtype(ref=a.dtype):
                    x = [fa[r].name if r else "" for r in np.ravel(a[()])]
                    y = [fb[r].name if r else "" for r in np.ravel(b[()])]
                else:
                    x, y = a[()], b[()]
                    if not isinstance(x, (bytes, str)):
                        x, y = np.asarray(x), np.asarray(y)
                if not same(norm(x, ra) if isinstance(x, (bytes, str)) else x,
                            norm(y, rb) if isinstance(y, (bytes, str)) else y):
                    diffs.append(f"{name}:{path}: dataset differs")


def main():
    if len(sys.argv) < 3:
        sys.exit("usage: slurm_compare.py DIR_A DIR_B [PATTERN ...]")
    ra, rb = (os.path.abspath(d) for d in sys.argv[1:3])
    pats = sys.argv[3:] or ["**/*.h5"]
    names = lambda r: sorted({os.path.relpath(p, r) for pat in pats for p in glob.glob(os.path.join(r, pat), recursive=True)})
    na, nb = names(ra), names(rb)
    diffs = []
    if na != nb:
        diffs.append(f"files differ: {sorted(set(na) ^ set(nb))}")
    if not na:
        diffs.append(f"no files match {pats} in {ra}")
    for n in sorted(set(na) & set(nb)):
        compare(os.path.join(ra, n), os.path.join(rb, n), ra, rb, diffs, n)
    for d in diffs:
        print("slurm_compare:", d)
    print(f"slurm_compare: {len(set(na) & set(nb))} files, {len(diffs)} differences")
    sys.exit(1 if diffs else 0)


if __name__ == "__main__":
    main()
