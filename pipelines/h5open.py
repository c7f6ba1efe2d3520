"""Opening a granjet output for a pipeline script (complete, and holding the group it needs), and
writing the script's output (its folder checked first, the file renamed into place when complete).

Each failure ends the script with one line `TOOL: FILE: reason` (exit 1), as the tools do.
"""
import os

import h5py


def open_complete(path, group, tool, what=None):
    """The file opened read-only; fails unless it is HDF5, complete = 1, and has /<group>."""
    if not os.path.exists(path):
        raise SystemExit(f"{tool}: {path}: no such file")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise SystemExit(f"{tool}: {path}: cannot open as HDF5 ({exc.__class__.__name__})")
    if f.attrs.get("complete") != 1:
        f.close()
        raise SystemExit(f"{tool}: {path}: incomplete file (no root attribute complete = 1)")
    if group not in f:
        f.close()
        raise SystemExit(f"{tool}: {path}: no /{group}" + (f" ({what})" if what else ""))
    return f


def check_output(path, tool):
    """Fails unless the folder of the output `path` exists: checked before the work, not after."""
    folder = os.path.dirname(path) or "."
    if not os.path.isdir(folder):
        raise SystemExit(f"{tool}: {path}: no such folder {folder}/")


def write_atomic(path, tool, write):
    """Calls write(tmp) for a temporary beside `path`, then renames it to `path`; on failure
    removes the temporary and fails with one line, so no half-written output is left."""
    check_output(path, tool)
    root, ext = os.path.splitext(path)
    tmp = f"{root}.tmp{os.getpid()}{ext}"
    try:
        write(tmp)
        os.replace(tmp, path)
    except (OSError, ValueError) as exc:
        try:
            os.remove(tmp)
        except OSError:
            pass
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise SystemExit(f"{tool}: {path}: cannot write ({reason})")


def save_figure(fig, path, tool, **savefig_args):
    """fig.savefig(path) through write_atomic (the format from the name's extension)."""
    ext = os.path.splitext(path)[1].lstrip(".").lower() or "png"
    write_atomic(path, tool, lambda tmp: fig.savefig(tmp, format=ext, **savefig_args))
