#!/usr/bin/env python3
"""Seeded mutation fuzzing of the tools' HDF5 readers.

Small valid files made here by the real tools (a jet, a wall, a trajectory with its checkpoint,
its mesh and scatter outputs, as in testdata/golden) are mutated: bytes flipped, the file
truncated, objects and attributes deleted, datasets given other types or shapes, NaN and Inf
written, groups swapped for datasets, dangling and cyclic links, absurd particle counts. Each
mutant is read by the tool that reads that kind of file (demrun --jet / --wall / --resume,
meshstats, scatter, fitkin eos|viscosity|yield|psi0), and every run must:
  - exit 0 or 1: never a signal, never 2 or more (a crash, a sanitizer report, a usage error);
  - on 1, print exactly one line on stderr, 'TOOL: ...';
  - on 1, leave nothing in its output folder (no file under the final name, no temporary, no
    TSV); on 0, leave a complete output (root attribute complete = 1).

usage: fuzz_readers.py --bin BIN --work WORK [--seed S] [--mutants N]
       [--only I]   (rerun mutant I alone; it is kept as WORK/mutant-I.h5)
Under the ASan/UBSan build, a report makes the tool exit 86 (set here in ASAN_OPTIONS and
UBSAN_OPTIONS) and is counted as a failure; allocator_may_return_null=1 lets an absurd size fail
as std::bad_alloc, as it does without the sanitizer.
"""
import argparse
import os
import random
import shutil
import subprocess
import sys
import time

import h5py
import numpy as np

# --- the mutations ------------------------------------------------------------------------------


def objects(f):
    """All datasets and groups below the root, and all (object, attribute) pairs, sorted."""
    datasets, groups, attrs = [], [], [("/", a) for a in f.attrs]

    def visit(name, obj):
        (datasets if isinstance(obj, h5py.Dataset) else groups).append("/" + name)
        attrs.extend(("/" + name, a) for a in obj.attrs)

    f.visititems(visit)
    return sorted(datasets), sorted(groups), sorted(attrs)


def replace(f, name, data=None, **kw):
    """Replaces dataset `name` by a new one (keeping its attributes where they copy)."""
    kept = {}
    for k in f[name].attrs:
        try:
            kept[k] = f[name].attrs[k]
        except Exception:
            pass
    del f[name]
    d = f.create_dataset(name, data=data, **kw)
    for k, v in kept.items():
        try:
            d.attrs[k] = v
        except Exception:
            pass


def m_delete(f, rng):
    datasets, groups, attrs = objects(f)
    what = rng.random()
    if what < 0.45 and datasets:
        name = rng.choice(datasets)
        del f[name]
        return f"delete dataset {name}"
    if what < 0.7 and groups:
        name = rng.choice(groups)
        del f[name]
        return f"delete group {name}"
    obj, a = rng.choice(attrs)
    del f[obj].attrs[a]
    return f"delete attribute {obj}@{a}"


DTYPES = ["i1", "u1", "i4", "i8", "u8", "f2", "f4", "f8", ">f8", ">i8", "S8", "bool", "c16",
          "compound", "vlen-str", "enum"]


def m_dtype(f, rng):
    datasets, _, _ = objects(f)
    name = rng.choice(datasets)
    data = f[name][()]
    t = rng.choice(DTYPES)
    shape = np.shape(data)
    if t == "compound":
        arr = np.zeros(shape, dtype=[("a", "f8"), ("b", "i4")])
    elif t == "vlen-str":
        arr = np.full(shape, "x", dtype=object)
        replace(f, name, data=arr, dtype=h5py.string_dtype())
        return f"{name} as {t}"
    elif t == "enum":
        arr = np.zeros(shape, dtype="i1")
        replace(f, name, data=arr, dtype=h5py.enum_dtype({"A": 0, "B": 1}, basetype="i1"))
        return f"{name} as {t}"
    else:
        with np.errstate(all="ignore"):
            try:
                arr = np.asarray(data).astype(t)
            except (ValueError, TypeError):
                arr = np.zeros(shape, dtype=t)
    replace(f, name, data=arr)
    return f"{name} as {t}"


def m_shape(f, rng):
    datasets, _, _ = objects(f)
    name = rng.choice(datasets)
    a = np.asarray(f[name][()])
    kind = rng.choice(["drop-axis", "add-axis", "transpose", "fewer", "more", "empty-rows",
                       "scalar", "null", "flatten"])
    if a.ndim == 0 and kind in ("drop-axis", "transpose", "fewer", "more", "empty-rows", "flatten"):
        kind = "add-axis"
    if kind == "drop-axis":
        b = a[..., 0] if a.ndim > 1 else a[0]
    elif kind == "add-axis":
        b = a[..., None] if rng.random() < 0.5 else a[None]
    elif kind == "transpose":
        b = a.T.copy() if a.ndim > 1 else a[::-1].copy()
    elif kind == "fewer":
        ax = rng.randrange(a.ndim)
        b = np.take(a, range(max(a.shape[ax] - 1, 0)), axis=ax)
    elif kind == "more":
        ax = rng.randrange(a.ndim)
        b = np.concatenate([a, np.take(a, [0], axis=ax) if a.shape[ax] else
                            np.zeros(a.shape[:ax] + (1,) + a.shape[ax + 1:], a.dtype)], axis=ax)
    elif kind == "empty-rows":
        b = a[:0]
    elif kind == "scalar":
        b = a.flat[0] if a.size else np.zeros((), a.dtype)
    elif kind == "flatten":
        b = a.reshape(-1)
    else:  # a null dataspace (no elements, no shape)
        replace(f, name, data=h5py.Empty(a.dtype if a.dtype.kind in "iuf" else "f8"))
        return f"{name} with a null dataspace"
    replace(f, name, data=b)
    return f"{name} {kind} {a.shape} -> {np.shape(b)}"


def m_nonfinite(f, rng):
    datasets, _, _ = objects(f)
    numeric = [d for d in datasets if f[d].dtype.kind in "iuf" and f[d].size > 0]
    if not numeric:
        return m_delete(f, rng)
    name = rng.choice(numeric)
    a = np.array(f[name][()])
    flat = a.reshape(-1)
    n = rng.choice([1, 1, 2, flat.size])
    idx = [rng.randrange(flat.size) for _ in range(n)]
    if a.dtype.kind == "f":
        v = rng.choice([np.nan, np.inf, -np.inf, 1e308, -1e308, -1.0, 0.0, 1e-300])
    else:
        info = np.iinfo(a.dtype)
        v = rng.choice([-1, info.max, info.min, 2**31 if info.max > 2**31 else info.max, 0, 7])
    with np.errstate(all="ignore"):
        flat[idx] = v
    replace(f, name, data=a)
    return f"{name}: {len(idx)} entries set to {v}"


def m_attr(f, rng):
    _, _, attrs = objects(f)
    obj, a = rng.choice(attrs)
    v = rng.choice(["nan", "inf", "-1", "0", "huge", "string", "empty", "array", "bool", "int"])
    value = {"nan": np.nan, "inf": np.inf, "-1": -1.0, "0": 0.0, "huge": 1e300, "string": "x",
             "empty": h5py.Empty("f8"), "array": np.array([1.0, 2.0, 3.0]), "bool": np.bool_(True),
             "int": np.int64(3)}[v]
    f[obj].attrs[a] = value
    return f"attribute {obj}@{a} = {v}"


def m_swap(f, rng):
    datasets, groups, _ = objects(f)
    if rng.random() < 0.5 and datasets:
        name = rng.choice(datasets)
        del f[name]
        f.create_group(name)
        return f"dataset {name} replaced by a group"
    name = rng.choice(groups)
    del f[name]
    f.create_dataset(name, data=0.0)
    return f"group {name} replaced by a dataset"


def m_link(f, rng):
    datasets, groups, _ = objects(f)
    name = rng.choice(datasets + groups)
    del f[name]
    kind = rng.choice(["dangling", "cycle", "external"])
    if kind == "dangling":
        f[name] = h5py.SoftLink("/nowhere/at/all")
    elif kind == "cycle":
        f[name] = h5py.SoftLink("/")
    else:
        f[name] = h5py.ExternalLink("no-such-file.h5", "/x")
    return f"{name} -> {kind} link"


def m_huge(f, rng):
    """A time element's value claiming many particles or frames (chunked, nothing written)."""
    datasets, _, _ = objects(f)
    values = [d for d in datasets if d.endswith("/value") and f[d].ndim >= 2]
    if not values:
        return m_shape(f, rng)
    name = rng.choice(values)
    shape = list(f[name].shape)
    kind = rng.choice(["particles x4", "particles 2^40", "frames 2^40"])
    if kind == "particles x4":
        shape[1] *= 4
    elif kind == "particles 2^40":
        shape[1] = 2**40
    else:
        shape[0] = 2**40
    chunks = tuple(min(s, 1024) for s in shape)
    replace(f, name, shape=tuple(shape), dtype=f[name].dtype, chunks=chunks)
    return f"{name} claims shape {tuple(shape)}"


STRUCTURAL = [(m_delete, 3), (m_dtype, 3), (m_shape, 3), (m_nonfinite, 3), (m_attr, 3),
              (m_swap, 1), (m_link, 1), (m_huge, 1)]


def m_flip(path, rng):
    data = bytearray(open(path, "rb").read())
    n = rng.choice([1, 2, 4, 16, 64])
    for _ in range(n):
        data[rng.randrange(len(data))] ^= rng.randrange(1, 256)
    open(path, "wb").write(data)
    return f"{n} bytes flipped"


def m_truncate(path, rng):
    size = os.path.getsize(path)
    keep = rng.choice([0, 1, 8, rng.randrange(size), rng.randrange(size // 2, size), size - 1])
    with open(path, "r+b") as fh:
        fh.truncate(keep)
    return f"truncated to {keep} of {size} bytes"


def mutate(base, path, rng):
    shutil.copyfile(base, path)
    what = []
    r = rng.random()
    if r < 0.2:
        what.append(m_flip(path, rng))
    elif r < 0.3:
        what.append(m_truncate(path, rng))
    else:
        funcs, weights = zip(*STRUCTURAL)
        with h5py.File(path, "r+") as f:
            for _ in range(1 if rng.random() < 0.8 else 2):
                try:
                    what.append(rng.choices(funcs, weights)[0](f, rng))
                except (KeyError, ValueError, TypeError, IndexError, OSError) as e:
                    what.append(f"(mutation not applicable: {type(e).__name__})")
        if rng.random() < 0.1:
            what.append(m_flip(path, rng))
    return "; ".join(what)


# --- the readers --------------------------------------------------------------------------------


def make_bases(args, work):
    """The valid files, made here by the real tools (the commands of testdata/golden/golden.toml)."""
    d = os.path.join(work, "bases")
    os.makedirs(d)
    b = {k: os.path.join(d, f"{k}.h5") for k in ("jet", "wall", "traj", "ckpt", "mesh", "scatter")}

    def tool(*argv):
        subprocess.run([os.path.join(args.bin, argv[0])] + list(argv[1:]), check=True,
                       capture_output=True)

    tool("jetgen", "--diameter", "4", "--length", "3", "--fill", "0.8", "--seed", "7", "-o", b["jet"])
    tool("wallgen", "--diameter", "5", "--jitter", "0.05", "--seed", "4", "-o", b["wall"])
    tool("demrun", "--jet", b["jet"], "--wall", b["wall"], "--t-end", "12", "--mu", "0.2",
         "--virial", "--checkpoint-dt", "2", "--checkpoint", b["ckpt"], "--progress", "none",
         "-o", b["traj"])
    tool("meshstats", b["traj"], "--tmin", "1", "--tmax", "12", "-o", b["mesh"])
    tool("scatter", b["traj"], "-o", b["scatter"])
    # fitkin psi0 fits 3 constants to one-seed outputs (psi0_sem = 0, unweighted): it needs 5
    # points at 3 or more distinct X, so the mutant goes with four copies at other X, on a curve
    # psi0(X), for the fit to run on what the mutant's reading leaves.
    for k, x in (("scatter2", 2.0), ("scatter3", 3.5), ("scatter4", 5.0), ("scatter5", 7.0)):
        b[k] = os.path.join(d, f"{k}.h5")
        shutil.copyfile(b["scatter"], b[k])
        with h5py.File(b[k], "r+") as f:
            f["scatter/X"][()] = x
            f["scatter/psi0"][()] = np.sqrt(1.25 ** 2 * (1 - np.exp(-0.49 * x * x / 1.25 ** 2))) + 0.05
    return b


def commands(kind, m, out, b, rng):
    """The tool runs that read a mutant of this kind (argv lists)."""
    demrun = ["demrun", "--progress", "none", "-o", out]
    if kind == "jet":
        return [demrun + ["--jet", m, "--wall", b["wall"], "--t-end", "0.2"]]
    if kind == "wall":
        return [demrun + ["--jet", b["jet"], "--wall", m, "--t-end", "0.2"]]
    if kind == "ckpt":
        return [demrun + ["--resume", m, "--t-end", "12.2"]]
    if kind == "traj":
        window = ["--tmin", "1", "--tmax", "12"] if rng.random() < 0.5 else []
        return [["meshstats", m, "-o", out] + window, ["scatter", m, "-o", out]]
    if kind == "mesh":
        return [["fitkin", rng.choice(["eos", "viscosity", "yield"]), m, "-o", out]]
    return [["fitkin", "psi0", m, b["scatter2"], b["scatter3"], b["scatter4"], b["scatter5"], "-o", out]]


def check_run(argv, bin_dir, out_dir, env, timeout):
    """Runs one tool in an empty output folder; returns (status, problem or None)."""
    shutil.rmtree(out_dir, ignore_errors=True)
    os.makedirs(out_dir)
    tool = argv[0]
    try:
        p = subprocess.run([os.path.join(bin_dir, tool)] + argv[1:], capture_output=True,
                           env=env, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "timeout", f"no answer in {timeout} s"
    err = p.stderr.decode(errors="replace")
    rc = p.returncode
    left = sorted(os.listdir(out_dir))
    if rc < 0:
        return f"signal {-rc}", "killed by a signal; stderr: " + err[-2000:]
    if rc not in (0, 1):
        return f"exit {rc}", "stderr: " + err[-2000:]
    if rc == 1:
        lines = err.splitlines()
        if len(lines) != 1 or not lines[0].startswith(tool + ": "):
            return "exit 1", f"stderr is not one line '{tool}: ...':\n{err[-2000:]}"
        if left:
            return "exit 1", f"left behind after a failure: {left}"
        return "exit 1", None
    out = os.path.join(out_dir, "out.h5")
    if any(".tmp." in x for x in left):
        return "exit 0", f"temporary left behind: {left}"
    try:
        with h5py.File(out, "r") as f:
            if f.attrs.get("complete") != 1:
                return "exit 0", "output without complete = 1"
    except OSError as e:
        return "exit 0", f"output unreadable: {e}"
    return "exit 0", None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--seed", type=int, default=8)
    ap.add_argument("--mutants", type=int, default=300)
    ap.add_argument("--timeout", type=float, default=60)
    ap.add_argument("--only", type=int, default=None)
    args = ap.parse_args()
    if args.only is None and args.mutants < 1:  # a fuzz run of nothing must not pass
        ap.error(f"--mutants {args.mutants}: give at least 1")
    args.bin = os.path.abspath(args.bin)
    work = os.path.abspath(args.work)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    for var in ("ASAN_OPTIONS", "UBSAN_OPTIONS"):
        extra = "exitcode=86:allocator_may_return_null=1" if var == "ASAN_OPTIONS" else "exitcode=86"
        env[var] = ":".join(x for x in (env.get(var, ""), "detect_leaks=0", extra) if x)
    b = make_bases(args, work)
    kinds = ["jet", "wall", "ckpt", "traj", "mesh", "scatter"]
    t0 = time.time()
    tally, failures = {}, []
    out_dir = os.path.join(work, "out")
    indices = [args.only] if args.only is not None else range(args.mutants)
    for i in indices:
        rng = random.Random(f"{args.seed}/{i}")
        kind = kinds[i % len(kinds)]
        m = os.path.join(work, f"mutant-{i}.h5")
        what = mutate(b[kind], m, rng)
        for argv in commands(kind, m, os.path.join(out_dir, "out.h5"), b, rng):
            status, problem = check_run(argv, args.bin, out_dir, env, args.timeout)
            tally[(argv[0], status)] = tally.get((argv[0], status), 0) + 1
            if problem is not None:
                failures.append(f"mutant {i} ({kind}: {what}): {' '.join(argv[:2])}: {status}: {problem}")
        if args.only is None and not any(f.startswith(f"mutant {i} ") for f in failures):
            os.remove(m)
    shutil.rmtree(out_dir, ignore_errors=True)
    runs = sum(tally.values())
    print(f"fuzz: {len(indices)} mutants, {runs} runs in {time.time() - t0:.1f} s (seed {args.seed})")
    for (tool, status), n in sorted(tally.items()):
        print(f"  {tool:10s} {status:10s} {n}")
    for f in failures:
        print("FAIL:", f)
    if failures:
        print(f"{len(failures)} failures; rerun one with --only I (its mutant is kept in {work})")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
