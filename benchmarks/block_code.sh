#!/usr/bin/env bash
# The machine code of the fluid rates' neighbour blocks, as the release build compiles them
# for a target: the internal modules and api.f90 with meson.build's flags (-O3, LTO, OpenMP,
# no fused multiply-add) and -g, linked into a shared object in a temporary directory, then
# disassembled (objdump -d -l). benchmarks/block_code.py counts, in the instructions that
# the line table attributes to the block (pair_block and the pair functions and kernel
# exponential inlined into it), every instruction, the stack loads and stores (spills and
# reloads: a memory operand on %rsp or %rbp), the gathers and the scalar loads of a lane
# (vmovsd/vmovhpd/vmovlpd), once per copy of the block (with and without the correction).
#
#   bash benchmarks/block_code.sh                      # -march=native
#   bash benchmarks/block_code.sh znver3 x86-64-v3     # other targets, one after another
#
# gfortran builds for any x86-64 target on any x86-64 machine; the counts need no such CPU.
set -euo pipefail
cd "$(dirname "$0")/.."
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(native)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
source benchmarks/release_core.sh
LINK_ARGS=()
echo "gfortran $(gfortran -dumpfullversion)"
for cpu in "${targets[@]}"; do
  rm -rf "$work"/*
  release_core "$work" "$cpu" -g
  objdump -d -l --inlines --no-show-raw-insn "$work/core.so" > "$work/core.dis"
  python benchmarks/block_code.py "$work/core.dis" "-march=$cpu"
  # KEEP_DIS=PREFIX keeps each disassembly as PREFIX.TARGET.dis
  if [ -n "${KEEP_DIS:-}" ]; then cp "$work/core.dis" "$KEEP_DIS.$cpu.dis"; fi
done
