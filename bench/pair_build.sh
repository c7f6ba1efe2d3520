#!/usr/bin/env bash
# What one build of the pair list costs (bench/pair_build.cpp): the standard scene's jet and
# target, every particle listed, linked with the build's libraries (bench/with_libs.sh). Not part
# of ctest. Environment: BUILD (build: the tools built there first), THREADS (OpenMP threads,
# default 1, pinned to cores 0..THREADS-1), REPEAT (rounds, default 7), BUILDS (builds per round,
# 100), CXX (g++).
source "$(dirname "$0")/with_libs.sh"
threads=${THREADS:-1}
link_bench pair_build scene io dem core
echo "$(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs); $threads thread(s)"
OMP_NUM_THREADS=$threads taskset -c "0-$((threads - 1))" "$out/pair_build"
