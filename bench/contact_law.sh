#!/usr/bin/env bash
# What the default contact law's arithmetic costs on its own, in ns per contact
# (bench/contact_law.cpp): four contacts at a time, and eight where this machine runs AVX-512F
# (built then with -mavx512f -mfma, as lib/dem/laws.cpp is by GRANJET_AVX512). Linked with the
# build's libraries (bench/with_libs.sh; DemParams' defaults). Not part of ctest.
# Environment: BUILD (build: the tools built there first), REPEAT (rounds, default 5), CXX (g++).
source "$(dirname "$0")/with_libs.sh"
grep -qw avx512f /proc/cpuinfo && grep -qw fma /proc/cpuinfo && BENCH_FLAGS="-mavx512f -mfma"
link_bench contact_law dem core
echo "$(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
"$out/contact_law"
