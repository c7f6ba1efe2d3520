# Sourced by the bench scripts that build a program of their own against the built libraries
# (contact_law.sh, pair_build.sh). Sets `here` (bench/), `out` (a temporary folder, removed at
# exit) and `build` (BUILD, default build/: the tools built there first), and defines
# `link_bench NAME LAYER...`: bench/NAME.cpp compiled with the flags of an AVX2 build of the
# tools (Eigen's alignment must match the libraries') and linked with libgranjet_LAYER.a of each
# layer named, in link order, into $out/NAME. CXX: the compiler (g++); BENCH_FLAGS: more flags.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
build=$(cd "${BUILD:-$here/../build}" 2>/dev/null && pwd) && [ -f "$build/libgranjet_dem.a" ] \
  || { echo "$(basename "$0" .sh): no libgranjet_dem.a in ${BUILD:-build} (build the tools, or set BUILD)" >&2; exit 1; }
grep -qs -e -mavx2 "$build/CMakeFiles/granjet_dem.dir/flags.make" \
  || { echo "$(basename "$0" .sh): ${BUILD:-build} is not an AVX2 build (GRANJET_AVX=OFF, or no AVX2 on the build machine)" >&2; exit 1; }
link_bench() {
  local name=$1 layer libs=()
  shift
  for layer in "$@"; do libs+=("$build/libgranjet_$layer.a"); done
  "${CXX:-g++}" -O3 -DNDEBUG -mavx2 -ffp-contract=off ${BENCH_FLAGS:-} -std=c++20 -I"$here/../lib" -I"$build/generated" \
    -I/usr/include/eigen3 -I/usr/include/hdf5/serial "$here/$name.cpp" "${libs[@]}" \
    -L/usr/lib/x86_64-linux-gnu/hdf5/serial -lhdf5 -lfmt -fopenmp -o "$out/$name"
}
