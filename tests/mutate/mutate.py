#!/usr/bin/python3
"""Mutation check of the test suite: does each deliberate bug make a test fail?

Each mutation of tests/mutate/mutations.txt is applied, one at a time, to a scratch copy of the
tracked source tree (WORK/src, never the checkout itself), built in WORK/src/build (the
sources at the same relative paths as from the checkout's build/, which ccache's
CCACHE_BASEDIR can share objects across), and the fast tests
(ctest -LE '^stability-long$') are run there. Each mutation is then

  caught       a unit, physics, stability, cli or fuzz test fails
  golden only  only the golden comparison fails (it says that something changed, not what)
  survived     nothing fails

A table is printed; the exit status is 1 if any mutation survived or was caught by golden only,
2 if the list is broken (a mutation whose old text is not found exactly once, a mutated tree that
does not build) or the unmutated tree fails its own tests.

  tests/mutate/mutate.py [--work build-mutate] [--jobs 2] [--only NAME,...] [--no-baseline]
"""
import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def parse_mutations(path):
    muts, cur = [], {}
    with open(path, encoding="utf-8") as f:
        for lineno, line in enumerate(f, 1):
            line = line.rstrip("\n")
            if line.startswith("#"):
                continue
            if not line.strip():
                if cur:
                    muts.append(cur)
                    cur = {}
                continue
            key, sep, value = line.partition(": ")
            if not sep or key not in ("name", "file", "old", "new"):
                sys.exit(f"mutate: {path}:{lineno}: expected 'name|file|old|new: text', got {line!r}")
            if key in cur:
                sys.exit(f"mutate: {path}:{lineno}: a second '{key}' in one block (blank line missing?)")
            cur[key] = value
            cur.setdefault("line", lineno)
    if cur:
        muts.append(cur)
    for m in muts:
        missing = [k for k in ("name", "file", "old", "new") if k not in m]
        if missing:
            sys.exit(f"mutate: {path}:{m['line']}: block lacks {', '.join(missing)}")
    names = [m["name"] for m in muts]
    if len(set(names)) != len(names):
        sys.exit(f"mutate: {path}: mutation names repeat")
    return muts


def check_applies(src, m):
    """The old text occurs exactly once in the pristine file: else the list has rotted."""
    path = os.path.join(src, m["file"])
    if not os.path.isfile(path):
        return f"{m['file']} does not exist"
    with open(path, encoding="utf-8") as f:
        count = f.read().count(m["old"])
    if count != 1:
        return f"old text found {count} times in {m['file']}: {m['old']!r}"
    return None


def tracked_files():
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, check=True, capture_output=True).stdout
    return [p for p in out.decode().split("\0") if p]


def sync_tree(src):
    """Copy the tracked files (as they are in the checkout, edits included) into src, keeping
    the times of unchanged files so that the build in the scratch tree stays incremental. A
    changed file gets the time of the copy, never the checkout's: an older time than the
    scratch build's objects (a file that was mutated there, then restored) would not rebuild.
    Files of src that the checkout no longer has (removed or renamed since the last sync) are
    removed, outside src/build: a stale source would still be built and checked there."""
    keep = set()
    for rel in tracked_files():
        a, b = os.path.join(ROOT, rel), os.path.join(src, rel)
        if not os.path.isfile(a):
            continue  # (deleted in the checkout, not yet committed)
        keep.add(os.path.normpath(rel))
        if os.path.isfile(b):
            with open(a, "rb") as fa, open(b, "rb") as fb:
                if fa.read() == fb.read():
                    continue
        os.makedirs(os.path.dirname(b), exist_ok=True)
        shutil.copyfile(a, b)
        shutil.copymode(a, b)
    for top, dirs, files in os.walk(src):
        if os.path.normpath(top) == os.path.normpath(src):
            dirs[:] = [d for d in dirs if d != "build"]
        for f in files:
            rel = os.path.normpath(os.path.relpath(os.path.join(top, f), src))
            if rel not in keep:
                os.remove(os.path.join(top, f))


def run(cmd, cwd, log):
    with open(log, "a", encoding="utf-8") as f:
        f.write(f"\n$ {' '.join(cmd)}\n")
        f.flush()
        return subprocess.run(cmd, cwd=cwd, stdout=f, stderr=subprocess.STDOUT).returncode


def build(src, bld, jobs, log):
    if not os.path.isfile(os.path.join(bld, "CMakeCache.txt")):
        if run(["cmake", "-S", src, "-B", bld, "-DCMAKE_BUILD_TYPE=Release",
                "-DGRANJET_PYTHON=/usr/bin/python3"], ROOT, log):
            return False
    return run(["cmake", "--build", bld, "-j", str(jobs)], ROOT, log) == 0


# "  12 - physics: a name (with parentheses) (Failed)": the last parenthesised word is the status.
FAILED = re.compile(r"^\s*\d+\s+-\s+(.*)\s+\(([^()]*)\)\s*$")


def run_tests(bld, jobs, log):
    """The names of the failing fast tests (ctest -LE '^stability-long$')."""
    out = subprocess.run(["ctest", "-j", str(jobs), "-LE", "^stability-long$", "--timeout", "900"],
                         cwd=bld, capture_output=True, text=True)
    with open(log, "a", encoding="utf-8") as f:
        f.write(out.stdout + out.stderr)
    text = out.stdout
    if "tests passed" not in text and "The following tests FAILED" not in text:
        return None  # ctest itself failed (no tests found, a broken build tree)
    failed, inside = [], False
    for line in text.splitlines():
        if line.startswith("The following tests FAILED"):
            inside = True
            continue
        if inside:
            mt = FAILED.match(line)
            if mt:
                failed.append(mt.group(1))
            elif line.strip():
                inside = False
    return failed


def classify(failed):
    real = [t for t in failed if not t.startswith("golden:")]
    if real:
        return "caught", real
    if failed:
        return "golden only", failed
    return "survived", []


def interrupted(signum, frame):
    raise KeyboardInterrupt


def main():
    # SIGTERM (a killed make, a closed terminal) unwinds like Ctrl-C, so the scratch copy is
    # restored by the finally below instead of left mutated.
    signal.signal(signal.SIGTERM, interrupted)
    signal.signal(signal.SIGHUP, interrupted)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", default=os.path.join(ROOT, "build-mutate"),
                    help="scratch folder: WORK/src (the copied tree), WORK/src/build, WORK/NAME.log")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--list", default=os.path.join(ROOT, "tests", "mutate", "mutations.txt"))
    ap.add_argument("--only", default="", help="comma-separated mutation names (default: all)")
    ap.add_argument("--no-baseline", action="store_true",
                    help="skip the run of the unmutated tree (its tests must pass for the table to mean anything)")
    args = ap.parse_args()

    muts = parse_mutations(args.list)
    if args.only:
        wanted = [w for w in args.only.split(",") if w]
        unknown = sorted(set(wanted) - {m["name"] for m in muts})
        if unknown:
            sys.exit(f"mutate: no mutation named {', '.join(unknown)} in {args.list}")
        muts = [m for m in muts if m["name"] in wanted]
    work = os.path.abspath(args.work)
    src = os.path.join(work, "src")
    bld = os.path.join(src, "build")
    os.makedirs(src, exist_ok=True)
    sync_tree(src)
    # Every mutation must apply to the pristine tree before any is run.
    broken = [f"{m['name']}: {err}" for m in muts if (err := check_applies(src, m))]
    if broken:
        for b in broken:
            print(f"mutate: {b}", file=sys.stderr)
        return 2

    if not args.no_baseline:
        log = os.path.join(work, "baseline.log")
        open(log, "w").close()
        t0 = time.time()
        if not build(src, bld, args.jobs, log):
            print(f"mutate: the unmutated tree does not build (see {log})", file=sys.stderr)
            return 2
        failed = run_tests(bld, args.jobs, log)
        if failed is None or failed:
            print(f"mutate: the unmutated tree fails its tests: {failed} (see {log})", file=sys.stderr)
            return 2
        print(f"baseline: all fast tests pass ({time.time() - t0:.0f} s)", flush=True)

    rows, status = [], 0
    for m in muts:
        path = os.path.join(src, m["file"])
        with open(path, encoding="utf-8") as f:
            pristine = f.read()
        log = os.path.join(work, f"{m['name']}.log")
        open(log, "w").close()
        t0 = time.time()
        try:
            with open(path, "w", encoding="utf-8") as f:
                f.write(pristine.replace(m["old"], m["new"], 1))
            if not build(src, bld, args.jobs, log):
                verdict, tests = "build failed", []
            else:
                failed = run_tests(bld, args.jobs, log)
                verdict, tests = ("ctest failed", []) if failed is None else classify(failed)
        finally:
            # The scratch copy goes back to the pristine text whatever happened (Ctrl-C included).
            with open(path, "w", encoding="utf-8") as f:
                f.write(pristine)
        if verdict in ("build failed", "ctest failed"):
            status = max(status, 2)
        elif verdict != "caught":
            status = max(status, 1)
        rows.append((m["name"], verdict, tests))
        print(f"{m['name']}: {verdict} ({time.time() - t0:.0f} s){': ' + ', '.join(tests) if tests else ''}",
              flush=True)

    print()
    w = max([len("mutation")] + [len(r[0]) for r in rows])
    print(f"{'mutation':<{w}}  {'verdict':<12}  failing tests")
    for name, verdict, tests in rows:
        shown = ", ".join(tests[:4]) + (f", ... ({len(tests)} in all)" if len(tests) > 4 else "")
        print(f"{name:<{w}}  {verdict:<12}  {shown}")
    survived = sum(r[1] == "survived" for r in rows)
    golden = sum(r[1] == "golden only" for r in rows)
    print(f"\n{len(rows)} mutations: {len(rows) - survived - golden} caught, {golden} golden only, {survived} survived")
    return status


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        print("mutate: interrupted (the scratch tree is restored; the checkout was never touched)", file=sys.stderr)
        sys.exit(130)
