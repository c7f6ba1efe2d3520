#!/usr/bin/env bash
# What the default contact law's arithmetic costs on its own, in ns per contact
# (bench/contact_law.cpp), linked with the build's libraries (bench/with_libs.sh; DemParams'
# defaults). Not part of ctest.
# Environment: BUILD (build: the tools built there first), REPEAT (rounds, default 5), CXX (g++).
source "$(dirname "$0")/with_libs.sh"
link_bench contact_law dem core
echo "$(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
"$out/contact_law"
