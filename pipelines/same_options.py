#!/usr/bin/env python3
"""Whether an analysis output was made with the given options: exit 0 if so, 1 if not (or if it
cannot tell: no such file, not complete, no such group; no message then), 2 with a usage line
for a malformed command. pipelines/studies.mk asks it once per output, when it first
writes the options file that the output depends on (scatter.cfg, mesh.cfg): an output made with
the same options then keeps its date and is not remade.

usage: same_options.py OUTPUT TOOL [--NAME VALUE ...]

Each --NAME VALUE is compared, as numbers where both read as numbers, with the attribute NAME
(dashes as underscores) of /parameters/TOOL in OUTPUT.
"""
import sys

import h5py


def same(recorded, wanted):
    try:
        return float(recorded) == float(wanted)
    except (TypeError, ValueError):
        return str(recorded) == wanted


def main(argv):
    if len(argv) < 2 or len(argv) % 2 != 0 or not all(n.startswith("--") for n in argv[2::2]):
        print("usage: same_options.py OUTPUT TOOL [--NAME VALUE ...]", file=sys.stderr)
        return 2
    output, tool, options = argv[0], argv[1], argv[2:]
    try:
        with h5py.File(output, "r") as f:
            if f.attrs.get("complete") != 1 or f"parameters/{tool}" not in f:
                return 1
            attrs = f[f"parameters/{tool}"].attrs
            for name, value in zip(options[::2], options[1::2]):
                key = name.lstrip("-").replace("-", "_")
                if key not in attrs or not same(attrs[key], value):
                    return 1
    except OSError:
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
