#!/usr/bin/env bash
# What one build of the pair list costs (bench/pair_build.cpp): the standard scene's jet and
# target, every particle listed, built with the flags of an AVX2 build of the tools (Eigen's
# alignment must match the libraries') and linked with the build's libraries. Not part of ctest.
# Environment: BUILD (build: the tools built there first), THREADS (OpenMP threads, default 1,
# pinned to cores 0..THREADS-1), REPEAT (rounds, default 7), BUILDS (builds per round, 100), CXX.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
build=$(cd "${BUILD:-$here/../build}" 2>/dev/null && pwd) && [ -f "$build/libgranjet_dem.a" ] \
  || { echo "pair_build: no libgranjet_dem.a in ${BUILD:-build} (build the tools, or set BUILD)" >&2; exit 1; }
threads=${THREADS:-1}
"${CXX:-g++}" -O3 -DNDEBUG -mavx2 -ffp-contract=off -std=c++20 -I"$here/../lib" -I"$build/generated" -I/usr/include/eigen3 \
  -I/usr/include/hdf5/serial "$here/pair_build.cpp" "$build/libgranjet_scene.a" "$build/libgranjet_io.a" \
  "$build/libgranjet_dem.a" "$build/libgranjet_core.a" -L/usr/lib/x86_64-linux-gnu/hdf5/serial -lhdf5 -lfmt -fopenmp \
  -o "$out/pair_build"
echo "$(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs); $threads thread(s)"
OMP_NUM_THREADS=$threads taskset -c "0-$((threads - 1))" "$out/pair_build"
