"""The same bits on every machine: the regression digests (tests/test_regression.py) under
what differs from one x86-64 CPU to another, each in a subprocess that checks the whole table.

- NumPy's dispatch limited to its baseline (X86_V2) and, where the CPU has AVX-512, to
  X86_V3 (AVX2): NumPy's float64 ufuncs (exp, power, sin, ...) take other code paths there;
- every elementary function of libm perturbed by one ulp (a preloaded library that calls the
  real one and returns the next double up): glibc picks FMA variants of exp, log, pow, sin,
  ... by CPU, and a digest that moved here would depend on them;
- another BLAS kernel (OpenBLAS's Prescott kernels instead of the CPU's own), as np.dot and
  ``@`` add in another order there.

A core built for another instruction set (meson option cpu) is checked by ``.ci/run``
(``scripts/check_targets.sh``), which builds the cores.  And the core's build target
against the CPU that loads it (``weirsph.build_target``).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from weirsph import build_target

HERE = Path(__file__).resolve().parent
SHIM = r"""
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
static double up(double r) { return (isfinite(r) && r != 0.0) ? nextafter(r, INFINITY) : r; }
#define F1(f) double f(double x) { static double (*g)(double); if (!g) g = dlsym(RTLD_NEXT, #f); return up(g(x)); }
#define F2(f) double f(double x, double y) { static double (*g)(double, double); \
    if (!g) g = dlsym(RTLD_NEXT, #f); return up(g(x, y)); }
F1(exp) F1(exp2) F1(expm1) F1(log) F1(log2) F1(log10) F1(log1p) F1(sin) F1(cos) F1(tan) F1(asin) F1(acos)
F1(atan) F1(sinh) F1(cosh) F1(tanh) F1(asinh) F1(acosh) F1(atanh) F1(cbrt) F1(erf)
F2(pow) F2(atan2) F2(hypot)
void sincos(double x, double *s, double *c) {
    static void (*g)(double, double *, double *);
    if (!g) g = dlsym(RTLD_NEXT, "sincos");
    g(x, s, c); *s = up(*s); *c = up(*c);
}
"""


def check_digests(env_extra: dict) -> None:
    env = {**os.environ, **env_extra}
    out = subprocess.run([sys.executable, str(HERE / "test_regression.py"), "--check"], env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, f"digests differ with {env_extra}:\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}"


def numpy_features():
    from numpy._core import _multiarray_umath as mu
    return list(mu.__cpu_dispatch__), dict(mu.__cpu_features__)


def test_digests_with_numpy_at_its_baseline():
    dispatch, found = numpy_features()
    disable = [f for f in dispatch if found.get(f)]
    if not disable:
        pytest.skip("NumPy found no dispatch target above its baseline on this CPU: the default run is the baseline run")
    check_digests({"NPY_DISABLE_CPU_FEATURES": " ".join(disable)})


def test_digests_with_numpy_limited_to_avx2():
    dispatch, found = numpy_features()
    above = [f for f in dispatch if found.get(f) and (f.startswith("AVX512") or f == "X86_V4")]
    if not above:
        pytest.skip("this CPU has no AVX-512: the default run is the X86_V3 run, "
                    "test_digests_with_numpy_at_its_baseline the X86_V2 one")
    check_digests({"NPY_DISABLE_CPU_FEATURES": " ".join(above)})


@pytest.fixture(scope="module")
def perturbing_libm(tmp_path_factory):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler to build the perturbing library (gfortran's Debian package brings gcc)")
    d = tmp_path_factory.mktemp("libm")
    (d / "perturb.c").write_text(SHIM, encoding="utf-8")
    lib = d / "libperturb.so"
    subprocess.run([cc, "-O2", "-shared", "-fPIC", "-o", str(lib), str(d / "perturb.c"), "-ldl", "-lm"], check=True)
    return lib


def test_the_perturbing_libm_perturbs(perturbing_libm):
    """The control: under the preloaded library, Python's and NumPy's exp and pow move."""
    code = "import math, numpy as np; print(math.exp(1.0).hex(), np.exp(np.array([1.0]))[0].hex(), (2.0 ** 0.5).hex())"
    plain = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    moved = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                           env={**os.environ, "LD_PRELOAD": str(perturbing_libm)}).stdout.split()
    assert plain[0] != moved[0] and plain[2] != moved[2]
    dispatch, found = numpy_features()
    if not any(found.get(f) for f in dispatch if f.startswith("AVX512")):   # NumPy's own exp on AVX-512
        assert plain[1] != moved[1]


def test_digests_with_every_libm_function_one_ulp_off(perturbing_libm):
    check_digests({"LD_PRELOAD": str(perturbing_libm)})


def test_digests_with_another_blas_kernel():
    cfg = np.show_config(mode="dicts")
    blas = cfg.get("Build Dependencies", {}).get("blas", {})
    if "openblas" not in str(blas.get("name", "")).lower() or "DYNAMIC_ARCH" not in str(blas.get("openblas configuration", "")):
        pytest.skip(f"NumPy's BLAS ({blas.get('name')}) is not OpenBLAS with DYNAMIC_ARCH: its kernel cannot be chosen")
    check_digests({"OPENBLAS_CORETYPE": "Prescott"})


# ---------------------------------------------------------------------- the core's build target

AVX512_CPU = "processor\t: 0\nmodel name\t: Some Xeon\nflags\t\t: fpu sse sse2 pni ssse3 sse4_1 sse4_2 avx avx2 fma avx512f avx512bw\n"
AVX2_CPU = "processor\t: 0\nmodel name\t: Some EPYC\nflags\t\t: fpu sse sse2 pni ssse3 sse4_1 sse4_2 avx avx2 fma\n"


class Target:
    TARGET = "native (icelake-server)"
    CPU_OPTION = "native"
    FEATURES = ("avx", "avx2", "avx512bw", "avx512f", "fma", "pni", "sse4_1", "sse4_2", "ssse3")


def test_a_core_for_avx512_is_refused_on_an_avx2_cpu():
    with pytest.raises(build_target.BuildTargetError) as err:
        build_target.refuse_foreign_build(Target, AVX2_CPU)
    msg = str(err.value)
    for part in ("-march=native (icelake-server)", "Some EPYC", "avx512bw, avx512f", "-Csetup-args=-Dcpu=native"):
        assert part in msg, part
    build_target.refuse_foreign_build(Target, AVX512_CPU)       # and taken where the CPU has them
    build_target.refuse_foreign_build(Target, "no flags here")  # nothing known: nothing refused


@pytest.mark.parametrize("march, has, lacks", [
    ("-march=x86-64", (), ("avx", "avx2", "fma", "avx512f")),
    ("-march=x86-64-v3", ("avx", "avx2", "fma", "bmi2", "sse4_2"), ("avx512f",)),
    ("-march=x86-64-v4", ("avx2", "avx512f", "avx512bw", "avx512vl"), ()),
])
def test_the_build_record_names_the_targets_instruction_sets(march, has, lacks):
    """fortran/target_features.py, as meson runs it, on gfortran's own account of each target:
    the sets a core for it may use, under /proc/cpuinfo's names."""
    fc = shutil.which("gfortran")
    if fc is None:
        pytest.skip("no gfortran")
    out = subprocess.run([sys.executable, str(HERE.parent / "fortran" / "target_features.py"), fc, march],
                         capture_output=True, text=True, check=True).stdout
    record = {}
    exec(out, record)
    assert record["CPU_OPTION"] == march[len("-march="):] and march[len("-march="):] in record["TARGET"]
    assert set(has) <= set(record["FEATURES"]) and not set(lacks) & set(record["FEATURES"]), record["FEATURES"]


def test_this_build_runs_here():
    """The installed core's record, checked against this CPU, is what let it load."""
    from weirsph import _target
    if Path("/proc/cpuinfo").exists():
        flags = build_target.cpu_flags(Path("/proc/cpuinfo").read_text(encoding="utf-8"))
        assert not build_target.missing_instructions(_target.FEATURES, flags)
        if _target.CPU_OPTION == "native" and "avx2" in flags:
            assert "avx2" in _target.FEATURES      # a native build records what the machine has


def test_a_foreign_core_fails_at_import_not_with_sigill():
    """In a subprocess, the import of weirsph with the build's record claiming an instruction
    no CPU has: an ImportError naming it, before the core is loaded."""
    code = ("import sys, types; t = types.ModuleType('weirsph._target'); t.TARGET = 'native (future)'; "
            "t.CPU_OPTION = 'native'; t.FEATURES = ('avx2', 'avx10_9'); sys.modules['weirsph._target'] = t; "
            "import weirsph")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 1 and "BuildTargetError" in out.stderr and "avx10_9" in out.stderr
