# Sourced by the LAMMPS benchmarks: makes "$LMP" a LAMMPS binary on PATH, installing Debian's
# lammps when it is missing and this is root. Uses the caller's die().
need_lammps() {
  command -v "$LMP" >/dev/null && return
  [ "$(id -u)" = 0 ] || die "'$LMP' not found and not root: install Debian's lammps (apt-get install lammps)"
  echo "installing LAMMPS (apt-get install lammps)"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq lammps >/dev/null || die "apt-get install lammps failed"
  LMP=lmp
  command -v "$LMP" >/dev/null || die "lammps installed but no 'lmp' on PATH"
}
