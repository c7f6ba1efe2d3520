#!/usr/bin/env bash
# Installs the Debian 12 packages granjet needs to build, test and draw its figures (run as root),
# and slurm-wlm and munge for tests/cli/slurm.sh (a one-machine Slurm cluster it starts and stops
# itself with its own key, socket, ports and state; without systemd, installing them starts no
# daemon, and with it Debian's slurmctld and slurmd stay down without /etc/slurm/slurm.conf).
# Does nothing when everything is already there.
set -euo pipefail
pkgs=(build-essential cmake git pkg-config libeigen3-dev libhdf5-dev hdf5-tools libcli11-dev
      libfmt-dev catch2 python3-h5py python3-numpy python3-matplotlib time
      slurm-wlm munge)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "install-deps: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
