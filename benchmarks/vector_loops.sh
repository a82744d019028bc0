#!/usr/bin/env bash
# Which loops of the Fortran core the compiler vectorises, as the release build compiles them:
# the internal modules in meson.build's order and api.f90, with meson.build's flags (-O3, LTO,
# OpenMP, no fused multiply-add), linked into a shared object in a temporary directory; the
# vectoriser's report is taken at the LTO link, where the pair functions are inlined into the
# sums. Prints each vectorised loop (file:line and vector width) and how many copies of it.
#
#   bash benchmarks/vector_loops.sh                # -march=native
#   bash benchmarks/vector_loops.sh x86-64-v3      # another target
#
# The fluid rates' blocks (fortran/neighbour_blocks.f90: the loop of pair_block) must appear
# twice: the copy with the hydrostatic correction and the copy without it.
set -euo pipefail
cd "$(dirname "$0")/.."
cpu=${1:-native}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
source benchmarks/release_core.sh
LINK_ARGS=(-fopt-info-vec-optimized)
release_core "$work" "$cpu" 2> "$work/report.txt"
echo "gfortran $(gfortran -dumpfullversion), -march=$cpu"
grep "loop vectorized" "$work/report.txt" | sed -E 's/^([^:]+):([0-9]+):[0-9]+: optimized: loop vectorized using ([0-9]+) byte vectors.*/\1:\2 \3-byte/' \
  | sort | uniq -c | sort -k2
