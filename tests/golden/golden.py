#!/usr/bin/env python3
"""Golden-file tests of the real binaries.

Each entry of testdata/golden/golden.toml names a command (run with {bin} = the build's bin
folder and {out} = the output path) and the file it must reproduce, with its tolerances.
Every group, dataset and attribute is compared, in both directions (an entry present on one side
only fails): numbers within the tolerances, strings exactly, object references by their targets
(the path each points to, "<NULL reference>" for a NULL one); provenance (command_line,
version, /h5md/creator, /h5md/author) is ignored.

  golden.py check  --bin DIR --testdata DIR --work DIR     # compare (ctest runs this)
  golden.py update --bin DIR --testdata DIR --work DIR     # write NAME.new, print differences
  golden.py update ... --accept                            # ... and replace those that differ
"""
import argparse
import pathlib
import shlex
import shutil
import subprocess
import sys
import tomllib

import h5py
import numpy as np

# Provenance: the command line, the version and the file names a tool was given.
IGNORED_ATTRS = {"command_line", "version", "inputs", "tsv", "output", "jet", "wall", "resume",
                 "checkpoint", "resumed_from"}
IGNORED_PATHS = {"/h5md/creator", "/h5md/author"}


def walk(f):
    """Map path -> object for every group and dataset below the root (root included)."""
    out = {"/": f}
    f.visititems(lambda name, obj: out.__setitem__("/" + name, obj))
    return out


def target(f, ref):
    """What an object reference points to, as a path in its file (a reference is compared by
    its target: the same object in two files has different addresses)."""
    if not isinstance(ref, h5py.Reference) or not ref:
        return "<NULL reference>"
    try:
        name = f[ref].name
    except Exception:  # h5py: "Invalid HDF5 object reference"
        return "<unresolved reference>"
    return name if name else "<unlinked object>"


def read(obj, attr=None):
    """The value of a dataset (attr None) or of one of its attributes, with object references
    replaced by their targets and strings decoded, so that every kind compares by content."""
    if attr is None:
        dtype, value = obj.dtype, obj[()]
    else:
        dtype, value = obj.attrs.get_id(attr).dtype, obj.attrs[attr]
    if h5py.check_dtype(ref=dtype) is not None:
        refs = np.asarray(value, dtype=object)
        return np.array([target(obj.file, r) for r in refs.ravel()], dtype=object).reshape(refs.shape)
    a = np.asarray(value)
    if a.dtype.kind in "OSU":
        flat = [v.decode("utf-8", "replace") if isinstance(v, bytes) else v for v in a.ravel()]
        return np.array(flat, dtype=object).reshape(a.shape)
    return a


def same_value(a, b, rtol, atol):
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        return f"shape {a.shape} != {b.shape}"
    if (a.dtype.kind == "O") != (b.dtype.kind == "O"):
        return "types differ"
    if a.dtype.kind == "O":  # reference targets and strings: equal or not
        if a.shape == () and a[()] != b[()]:
            return f"{a[()]!r} != {b[()]!r}"
        bad = [(x, y) for x, y in zip(a.ravel(), b.ravel()) if x != y]
        return f"{len(bad)} value(s) differ, first {bad[0][0]!r} != {bad[0][1]!r}" if bad else None
    if a.dtype.kind in "fc" or b.dtype.kind in "fc":
        if not np.allclose(a, b, rtol=rtol, atol=atol, equal_nan=True):
            diff = np.max(np.abs(a.astype(float) - b.astype(float)))
            return f"values differ (max abs difference {diff:.3g}, rtol {rtol}, atol {atol})"
        return None
    return None if np.array_equal(a, b) else "values differ"


def compare(new_path, ref_path, rtol, atol):
    diffs = []
    with h5py.File(new_path) as new, h5py.File(ref_path) as ref:
        a, b = walk(new), walk(ref)
        for path in sorted(set(a) | set(b)):
            if any(path == p or path.startswith(p + "/") for p in IGNORED_PATHS):
                continue
            if path not in a:
                diffs.append(f"{path}: missing in the new file")
                continue
            if path not in b:
                diffs.append(f"{path}: not in the golden file (new entry)")
                continue
            x, y = a[path], b[path]
            if isinstance(x, h5py.Dataset) != isinstance(y, h5py.Dataset):
                diffs.append(f"{path}: group in one file, dataset in the other")
                continue
            if isinstance(x, h5py.Dataset):
                if x.dtype != y.dtype:
                    diffs.append(f"{path}: dtype {x.dtype} != {y.dtype}")
                elif (msg := same_value(read(x), read(y), rtol, atol)):
                    diffs.append(f"{path}: {msg}")
            for name in sorted(set(x.attrs) | set(y.attrs)):
                if name in IGNORED_ATTRS:
                    continue
                if name not in x.attrs or name not in y.attrs:
                    diffs.append(f"{path}@{name}: present in one file only")
                elif (msg := same_value(read(x, name), read(y, name), rtol, atol)):
                    diffs.append(f"{path}@{name}: {msg}")
    return diffs


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mode", choices=["check", "update"])
    ap.add_argument("--bin", required=True)
    ap.add_argument("--testdata", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--accept", action="store_true", help="replace golden files with the new ones")
    args = ap.parse_args()
    golden = pathlib.Path(args.testdata) / "golden"
    work = pathlib.Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    manifest = tomllib.loads((golden / "golden.toml").read_text())
    if not manifest:  # a check of nothing must not pass
        print(f"golden: {golden / 'golden.toml'} lists no golden file; 0 passed, 1 failed")
        return 1
    failed = passed = 0
    for name, entry in manifest.items():
        out = work / entry["file"]
        out.unlink(missing_ok=True)
        cmd = entry["command"].format(bin=args.bin, out=out, testdata=args.testdata)
        run = subprocess.run(shlex.split(cmd), capture_output=True, text=True)
        ref = golden / entry["file"]
        if run.returncode != 0:
            print(f"FAIL {name}: command failed ({run.returncode}): {run.stderr.strip()}")
            failed += 1
            continue
        if not ref.exists():
            diffs = [f"{ref}: no golden file yet"]
        else:
            diffs = compare(out, ref, float(entry.get("rtol", 1e-12)), float(entry.get("atol", 1e-12)))
        if args.mode == "update":
            new = ref.with_name(ref.name + ".new")
            shutil.copy(out, new)
            print(f"{name}: wrote {new}")
            for d in diffs:
                print("   ", d)
            if args.accept and diffs:
                new.replace(ref)
                print(f"{name}: replaced {ref}")
        if diffs:
            if args.mode == "check":
                print(f"FAIL {name}: {len(diffs)} difference(s) from {ref}")
                for d in diffs[:20]:
                    print("   ", d)
            failed += 1
        else:
            print(f"ok   {name}")
            passed += 1
    print(f"golden: {passed} passed, {failed} failed")
    return 1 if (failed and args.mode == "check") else 0


if __name__ == "__main__":
    sys.exit(main())
