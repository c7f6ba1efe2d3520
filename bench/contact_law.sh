#!/usr/bin/env bash
# What the default contact law's arithmetic costs on its own, in ns per contact
# (bench/contact_law.cpp), built with the flags of an AVX2 build of the tools and linked with the
# build's libraries (DemParams' defaults). Not part of ctest.
# Environment: BUILD (build: the tools built there first), REPEAT (rounds, default 5), CXX (g++).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
build=$(cd "${BUILD:-$here/../build}" 2>/dev/null && pwd) && [ -f "$build/libgranjet_dem.a" ] \
  || { echo "contact_law: no libgranjet_dem.a in ${BUILD:-build} (build the tools, or set BUILD)" >&2; exit 1; }
"${CXX:-g++}" -O3 -DNDEBUG -mavx2 -ffp-contract=off -std=c++20 -I"$here/../lib" -I"$build/generated" \
  -I/usr/include/eigen3 "$here/contact_law.cpp" "$build/libgranjet_dem.a" "$build/libgranjet_core.a" -lfmt -fopenmp \
  -o "$out/contact_law"
echo "$(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
"$out/contact_law"
