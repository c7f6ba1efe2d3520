#!/usr/bin/env bash
# What synchronising two threads costs on this machine (bench/fork_join.cpp): an empty OpenMP
# region, one with demrun's reductions, a flag's round trip between two spinning threads, in TSC
# cycles. Not part of ctest. Environment: REPEAT (rounds, default 5), CXX (g++).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"${CXX:-g++}" -O2 -std=c++20 -fopenmp -pthread "$here/fork_join.cpp" -o "$out/fork_join"
echo "$(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(grep -m1 "cpu MHz" /proc/cpuinfo | cut -d: -f2 | xargs) MHz (cpuinfo)"
"$out/fork_join"
