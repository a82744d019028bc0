# Sourced by benchmarks/vector_loops.sh and benchmarks/block_code.sh: release_core WORK CPU
# [FLAG ...] compiles the internal modules in meson.build's order and api.f90 with
# meson.build's flags (-O3, LTO, OpenMP, no fused multiply-add, the inlining limit, and for
# native or x86-64-v4 AVX-512 at its full width) for -march=CPU, plus the FLAGs, and links
# them into WORK/core.so; the array LINK_ARGS, if set, is added to the link alone.
release_core() {
  local work=$1 cpu=$2
  shift 2
  local sources flags objects f o
  sources=$(sed -n "/static_library('weirsph_fortran'/,/fortran_args/p" meson.build | grep -o "fortran/[a-z_]*\.f90")
  flags=(-O3 -march="$cpu" -fopenmp -ffp-contract=off -fno-range-check -fno-semantic-interposition
         --param=max-inline-insns-auto=40 -fPIC -flto "$@")
  if [ "$cpu" = native ] || [[ "$cpu" == x86-64-v4* ]]; then flags+=(-mprefer-vector-width=512); fi
  objects=()
  for f in $sources fortran/api.f90; do
    o="$work/$(basename "$f" .f90).o"
    gfortran "${flags[@]}" -J "$work" -c "$f" -o "$o"
    objects+=("$o")
  done
  gfortran "${flags[@]}" -shared -o "$work/core.so" "${objects[@]}" "${LINK_ARGS[@]}"
}
