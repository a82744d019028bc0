project('weirsph', 'c', 'fortran',
  version: '0.1.0',
  license: 'BSD-3-Clause',
  meson_version: '>= 1.1.0',
  default_options: ['buildtype=release', 'b_ndebug=if-release', 'b_lto=true', 'warning_level=1'],
)

py = import('python').find_installation(pure: false)
py_dep = py.dependency()
omp_dep = dependency('openmp', language: 'fortran', required: true)

# numpy and f2py include directories, relative to this directory: Meson refuses absolute
# include paths inside the source tree (a virtual environment inside the checkout).
incdir_numpy = run_command(py,
  ['-c', 'import os, sys, numpy; print(os.path.relpath(numpy.get_include(), sys.argv[1]))',
   meson.current_source_dir()], check: true).stdout().strip()
incdir_f2py = run_command(py,
  ['-c', 'import os, sys, numpy.f2py; print(os.path.relpath(numpy.f2py.get_include(), sys.argv[1]))',
   meson.current_source_dir()], check: true).stdout().strip()
inc_np = include_directories(incdir_numpy, incdir_f2py)
fortranobject_c = incdir_f2py / 'fortranobject.c'

# -fno-semantic-interposition: the module procedures (is_wall, row_range, gauss_exp, ...) are
# global symbols of a shared object, which GCC would otherwise call through the PLT and
# never inline across files.
# -ffp-contract=off: no multiply-add is fused, so every target rounds every operation alike
# and a run is the same bit for bit on a build for any instruction set (the regression
# digests of tests/test_regression.py hold for all of them).
# --param=max-inline-insns-auto=40 (30 at -O3): the pair records' gathering of particle i's
# values (pair_terms.f90: values_of) inlines into the fluid rates, where GCC called it at
# five places: the sweep 4 % faster (benchmarks/README.md, "The blocks on AVX2"); the
# kernel's exponential stays inlined into the blocks' vector loop as it grows (a call there
# would stop the loop from being vectorised).
fortran_args = ['-fno-range-check', '-fno-semantic-interposition', '-ffp-contract=off',
                '--param=max-inline-insns-auto=40']
# The instruction set (option cpu): the neighbour blocks (fortran/neighbour_blocks.f90) need
# vector gathers, AVX2 or AVX-512 on x86-64; the baseline x86-64 target (SSE2) has none and
# runs them lane by lane, about half as fast as AVX2 (benchmarks/README.md). 'native' (the
# default) builds for the machine that compiles; a build that travels names a target.
cpu = get_option('cpu')
if cpu != ''
  fortran_args += ['-march=' + cpu]
  # AVX-512 at its full width (GCC would use half of it by default): one register holds a block
  if host_machine.cpu_family() == 'x86_64' and (cpu == 'native' or cpu.startswith('x86-64-v4'))
    fortran_args += ['-mprefer-vector-width=512']
  endif
endif

# weirsph/_target.py: the instruction sets this build lets the compiler emit, read by
# weirsph.core at import to refuse a core built for a CPU other than the one running it
target_py = configure_file(
  output: '_target.py',
  command: [py, meson.current_source_dir() / 'fortran' / 'target_features.py',
            meson.get_compiler('fortran').cmd_array(), cpu != '' ? '-march=' + cpu : ''],
  capture: true,
)
py.install_sources(target_py, subdir: 'weirsph')

# Internal modules, in dependency order; f2py never sees them.
core_lib = static_library('weirsph_fortran',
  'fortran/kinds.f90',
  'fortran/particle_kinds.f90',
  'fortran/parameters.f90',
  'fortran/kernel.f90',
  'fortran/eos.f90',
  'fortran/cell_list.f90',
  'fortran/thin_plates.f90',
  'fortran/wall_distance.f90',
  'fortran/store.f90',
  'fortran/neighbour_walk.f90',
  'fortran/pair_terms.f90',
  'fortran/neighbour_blocks.f90',
  'fortran/boundary_pressure.f90',
  'fortran/turbulence.f90',
  'fortran/sweep.f90',
  'fortran/time_stages.f90',
  'fortran/shifting.f90',
  fortran_args: fortran_args,
  dependencies: omp_dep,
  pic: true,
)

core_source = custom_target('_coremodule',
  input: 'fortran/api.f90',
  output: ['_coremodule.c', '_core-f2pywrappers.f'],
  command: [py, '-m', 'numpy.f2py', '@INPUT@', '-m', '_core', '--lower', '--build-dir', '@OUTDIR@'],
)

py.extension_module('_core',
  ['fortran/api.f90', core_source, fortranobject_c],
  include_directories: inc_np,
  link_with: core_lib,
  fortran_args: fortran_args,
  # F2PY_REPORT_ON_ARRAY_COPY makes every silent array copy print a line: tests assert none.
  c_args: ['-DF2PY_REPORT_ON_ARRAY_COPY=1', '-DNPY_NO_DEPRECATED_API=NPY_1_7_API_VERSION'],
  dependencies: [py_dep, omp_dep],
  install: true,
  subdir: 'weirsph',
)

py.install_sources(
  'python/weirsph/__init__.py',
  'python/weirsph/particles.py',
  'python/weirsph/core.py',
  'python/weirsph/compile.py',
  'python/weirsph/cli.py',
  'python/weirsph/progress.py',
  'python/weirsph/hydraulics.py',
  'python/weirsph/portable.py',
  'python/weirsph/build_target.py',
  subdir: 'weirsph',
)

py.install_sources(
  'python/weirsph/io/__init__.py',
  'python/weirsph/io/output.py',
  'python/weirsph/io/checkpoint.py',
  'python/weirsph/io/rundir.py',
  'python/weirsph/io/units.py',
  'python/weirsph/io/export.py',
  'python/weirsph/io/system.py',
  subdir: 'weirsph/io',
)
py.install_sources(
  'python/weirsph/scene/__init__.py',
  'python/weirsph/scene/schema.py',
  'python/weirsph/scene/geometry.py',
  'python/weirsph/scene/validate.py',
  'python/weirsph/scene/overrides.py',
  'python/weirsph/scene/load.py',
  'python/weirsph/scene/toml.py',
  subdir: 'weirsph/scene',
)

py.install_sources(
  'python/weirsph/solver/__init__.py',
  'python/weirsph/solver/health.py',
  'python/weirsph/solver/walls.py',
  'python/weirsph/solver/stepping.py',
  'python/weirsph/solver/orchestration.py',
  subdir: 'weirsph/solver',
)

py.install_sources(
  'python/weirsph/effects/__init__.py',
  'python/weirsph/effects/base.py',
  'python/weirsph/effects/terms.py',
  'python/weirsph/effects/inflow.py',
  'python/weirsph/effects/outflow.py',
  'python/weirsph/effects/tailwater.py',
  'python/weirsph/effects/sinks.py',
  'python/weirsph/effects/gates.py',
  'python/weirsph/effects/probes.py',
  'python/weirsph/effects/steady_stop.py',
  'python/weirsph/effects/viscosity.py',
  'python/weirsph/effects/turbulence.py',
  'python/weirsph/effects/shifting.py',
  subdir: 'weirsph/effects',
)
py.install_sources(
  'python/weirsph/analysis/__init__.py',
  'python/weirsph/analysis/result.py',
  'python/weirsph/analysis/series.py',
  'python/weirsph/analysis/estimators.py',
  'python/weirsph/analysis/free_surface.py',
  'python/weirsph/analysis/jump.py',
  'python/weirsph/analysis/interpolate.py',
  'python/weirsph/analysis/geometry.py',
  'python/weirsph/analysis/measures.py',
  'python/weirsph/analysis/convergence.py',
  subdir: 'weirsph/analysis',
)
py.install_sources(
  'python/weirsph/plots/__init__.py',
  'python/weirsph/plots/common.py',
  'python/weirsph/plots/snapshots.py',
  'python/weirsph/plots/tank.py',
  'python/weirsph/plots/drain.py',
  'python/weirsph/plots/weir.py',
  'python/weirsph/plots/animation.py',
  subdir: 'weirsph/plots',
)
py.install_sources(
  'python/weirsph/runs/__init__.py',
  'python/weirsph/runs/task.py',
  'python/weirsph/runs/executor.py',
  'python/weirsph/runs/progress.py',
  'python/weirsph/runs/table.py',
  'python/weirsph/runs/naming.py',
  'python/weirsph/runs/sweeps.py',
  subdir: 'weirsph/runs',
)
py.install_sources(
  'python/weirsph/studies/__init__.py',
  'python/weirsph/studies/rating.py',
  'python/weirsph/studies/accuracy_cost.py',
  'python/weirsph/studies/weir.py',
  'python/weirsph/studies/answer.py',
  'python/weirsph/studies/scene_ladder.py',
  'python/weirsph/studies/jump.py',
  'python/weirsph/studies/dambreak.py',
  'python/weirsph/studies/sluice.py',
  'python/weirsph/studies/rough_channel.py',
  'python/weirsph/studies/broad_crest.py',
  'python/weirsph/studies/ogee.py',
  'python/weirsph/studies/validation.py',
  subdir: 'weirsph/studies',
)
py.install_sources(
  'python/weirsph/scenes/hydrostatic_tank.toml',
  'python/weirsph/scenes/dam_break.toml',
  'python/weirsph/scenes/tank_with_step.toml',
  'python/weirsph/scenes/open_channel.toml',
  'python/weirsph/scenes/sharp_crested_weir.toml',
  'python/weirsph/scenes/draining_tank.toml',
  'python/weirsph/scenes/weir_gate.toml',
  'python/weirsph/scenes/hydraulic_jump.toml',
  'python/weirsph/scenes/rough_channel.toml',
  'python/weirsph/scenes/dam_break_ritter.toml',
  'python/weirsph/scenes/dam_break_stoker.toml',
  'python/weirsph/scenes/sluice_gate.toml',
  'python/weirsph/scenes/broad_crested_weir.toml',
  'python/weirsph/scenes/sloped_tank.toml',
  'python/weirsph/scenes/ogee_spillway.toml',
  'python/weirsph/scenes/bevelled_weir.toml',
  subdir: 'weirsph/scenes',
)
