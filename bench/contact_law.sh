#!/usr/bin/env bash
# What the default contact law's arithmetic costs on its own, in ns per contact
# (bench/contact_law.cpp), built with the flags of an AVX2 build of the tools. Not part of ctest.
# Environment: REPEAT (rounds, default 5), CXX (g++).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"${CXX:-g++}" -O3 -DNDEBUG -mavx2 -ffp-contract=off -std=c++20 -I"$here/../lib" -I/usr/include/eigen3 \
  "$here/contact_law.cpp" -o "$out/contact_law"
echo "$(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
"$out/contact_law"
