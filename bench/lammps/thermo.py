"""The thermo table of a log of bench/lammps/in.standard (thermo_style custom step time
v_in_flight ...): one list of fields per row, from the header line to the first row that is not
a step number. Used by bench/lammps_vs_demrun.sh for the grain-steps and the scene check."""
import re


def rows(log_path):
    txt = open(log_path).read()
    head = re.search(r"^\s*Step\s+Time\s+v_in_flight.*$", txt, re.M)
    out = []
    for line in txt[head.end() + 1:].splitlines():
        f = line.split()
        if not f or not re.match(r"^-?\d+$", f[0]):
            break
        out.append(f)
    return out
