#!/usr/bin/env python3
"""Every HDF5 object reference in the given files dereferences, within its own file, to the
object it should name (H5MD 1.1: a connectivity dataset's particles_group attribute is a
reference to its particle group /particles/<name>).

Each file is walked whole (the root, every group and dataset, every attribute of each); every
attribute and dataset of object-reference dtype is read and each reference in it dereferenced.
A NULL reference, one that does not resolve, or one that resolves to an object without a name
(an unlinked copy) is an error; for particles_group, the target must be a group directly under
/particles whose name is the prefix of the dataset's name (/connectivity/wall_links ->
/particles/wall), whose particles the dataset's indices address.

usage: h5md_refs.py [--expect FILE=N ...] FILE...
  --expect FILE=N  FILE must hold exactly N references (so that a file that lost its
                   references, or a walk that found none, fails).
Prints one line per problem and exits 1 if there is any; prints a summary line otherwise.
"""
import sys

import h5py
import numpy as np


def references(f):
    """(where, reference) for every object reference in file f."""
    found = []

    def scan(path, obj):
        for name in obj.attrs:
            a = obj.attrs.get_id(name)
            if h5py.check_dtype(ref=a.dtype) is h5py.Reference:
                value = obj.attrs[name]
                for ref in np.asarray(value, dtype=object).ravel():
                    found.append((f"{path}@{name}", ref))
        if isinstance(obj, h5py.Dataset) and h5py.check_dtype(ref=obj.dtype) is h5py.Reference:
            for ref in np.asarray(obj[()], dtype=object).ravel():
                found.append((path, ref))

    scan("/", f)
    f.visititems(lambda name, obj: scan("/" + name, obj))
    return found


def check_file(path):
    """Problems of one file, and how many references it holds."""
    problems = []
    with h5py.File(path, "r") as f:
        refs = references(f)
        for where, ref in refs:
            if not isinstance(ref, h5py.Reference) or not ref:
                problems.append(f"{path}:{where}: NULL object reference")
                continue
            try:
                target = f[ref]
            except Exception as e:  # h5py: "Invalid HDF5 object reference"
                problems.append(f"{path}:{where}: reference does not resolve ({e})")
                continue
            if target.file.filename != f.filename or not target.name:
                problems.append(f"{path}:{where}: reference names no linked object of this file")
                continue
            owner, _, attr = where.partition("@")
            if attr != "particles_group":
                continue
            dataset = owner.rsplit("/", 1)[-1]
            want = "/particles/" + dataset.split("_", 1)[0]
            if target.name != want or not isinstance(target, h5py.Group):
                problems.append(f"{path}:{where}: names {target.name}, not the group {want}")
                continue
            if "position/value" not in target:
                problems.append(f"{path}:{where}: {want} is not an H5MD particle group (no position)")
                continue
            n = target["position/value"].shape[1]
            data = f[owner]
            if data.dtype.kind == "i" and data.size and not (0 <= data[()].min() and data[()].max() < n):
                problems.append(f"{path}:{owner}: indices outside the {n} particles of {want}")
    return problems, len(refs)


def main(argv):
    expect, files = {}, []
    it = iter(argv)
    for a in it:
        if a == "--expect":
            name, _, n = next(it).partition("=")
            expect[name] = int(n)
        else:
            files.append(a)
    problems, total = [], 0
    for path in files:
        p, n = check_file(path)
        problems += p
        total += n
        if path in expect and n != expect[path]:
            problems.append(f"{path}: {n} object references, expected {expect[path]}")
    for p in problems:
        print(p)
    if not problems:
        print(f"{len(files)} files, {total} object references, all resolve to their targets")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
