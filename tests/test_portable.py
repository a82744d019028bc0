"""weirsph.portable: elementary functions from IEEE arithmetic alone, against extended
precision (NumPy's long double, 64-bit mantissa on x86-64), with C99's special values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from weirsph import portable as pm

LD = np.longdouble
RNG = np.random.default_rng(20261223)


def ulp_error(ours, exact):
    """|ours - exact| in units of the last place of exact rounded to double."""
    ours = np.asarray(ours, dtype=np.float64)
    ref = np.asarray(exact).astype(np.float64)
    return np.abs((ours.astype(LD) - exact) / np.spacing(np.abs(ref)).astype(LD)).astype(float)


pytestmark = pytest.mark.skipif(np.finfo(LD).nmant < 63, reason="needs an 80-bit long double for the reference")

CASES = {
    # name: (function, reference, arguments, ulp bound)
    "exp": (pm.exp, np.exp, lambda: (RNG.uniform(-708, 709, 100_000),), 1.0),
    "exp near 0": (pm.exp, np.exp, lambda: (RNG.uniform(-1, 1, 100_000),), 1.0),
    "log": (pm.log, np.log, lambda: (np.exp(RNG.uniform(-700, 700, 100_000)),), 1.5),
    "log near 1": (pm.log, np.log, lambda: (RNG.uniform(0.5, 2.0, 100_000),), 1.5),
    "power": (pm.power, np.power, lambda: (np.exp(RNG.uniform(-30, 30, 100_000)), RNG.uniform(-2, 2, 100_000)), 2.0),
    "power 1/6 near 1": (pm.power, np.power, lambda: (RNG.uniform(0.9, 1.1, 100_000), np.full(100_000, 1 / 6)), 2.0),
    "sin": (pm.sin, np.sin, lambda: (RNG.uniform(-10, 10, 100_000),), 1.5),
    "cos": (pm.cos, np.cos, lambda: (RNG.uniform(-10, 10, 100_000),), 1.5),
    "sin far": (pm.sin, np.sin, lambda: (RNG.uniform(-1e5, 1e5, 100_000),), 3.0),
    "tan": (pm.tan, np.tan, lambda: (RNG.uniform(-1.5, 1.5, 100_000),), 3.0),
    "atan": (pm.atan, np.arctan, lambda: (np.concatenate([RNG.uniform(-3, 3, 50_000),
                                                          np.exp(RNG.uniform(-30, 30, 50_000))]),), 1.0),
    "atan2": (pm.atan2, np.arctan2, lambda: (RNG.normal(size=100_000), RNG.normal(size=100_000)), 2.0),
    "acos": (pm.acos, np.arccos, lambda: (RNG.uniform(-1, 1, 100_000),), 3.0),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_within_its_ulp_bound(case):
    f, ref, args, bound = CASES[case]
    a = args()
    err = ulp_error(f(*a), ref(*(x.astype(LD) for x in a)))
    assert err.max() <= bound, f"{case}: {err.max():.3f} ulp at {[x[err.argmax()] for x in a]}"


def test_exact_values_and_scalars():
    assert pm.exp(0.0) == 1.0 and pm.log(1.0) == 0.0 and pm.sin(0.0) == 0.0 and pm.cos(0.0) == 1.0
    assert pm.power(2.0, 10.0) == 1024.0 and pm.power(4.0, 0.5) == 2.0 and pm.power(-2.0, 3.0) == -8.0
    assert pm.atan2(0.0, -1.0) == math.pi and pm.atan2(-0.0, -1.0) == -math.pi and pm.atan2(1.0, 0.0) == math.pi / 2
    assert pm.acos(1.0) == 0.0 and pm.acos(-1.0) == math.pi and pm.atan(math.inf) == math.pi / 2
    assert pm.PI == math.pi and pm.LN2_HI + pm.LN2_LO == math.log(2.0)
    for f in (pm.exp, pm.log, pm.sin, pm.atan):
        assert type(f(0.5)) is float and isinstance(f(np.array([0.5])), np.ndarray)
    assert pm.hypot(3.0, 4.0) == 5.0


def test_special_values_as_c99():
    inf, nan = math.inf, math.nan
    np.testing.assert_array_equal(pm.exp(np.array([inf, -inf, 800.0, -800.0])), [inf, 0.0, inf, 0.0])
    assert math.isnan(pm.exp(nan))
    np.testing.assert_array_equal(pm.log(np.array([0.0, inf])), [-inf, inf])
    assert math.isnan(pm.log(-1.0)) and math.isnan(pm.log(nan))
    assert pm.log(5e-324) == pytest.approx(math.log(5e-324), rel=1e-15)   # a subnormal
    assert pm.power(0.0, 2.5) == 0.0 and pm.power(0.0, 0.0) == 1.0 and pm.power(0.0, -1.0) == inf
    assert pm.power(nan, 0.0) == 1.0 and math.isnan(pm.power(-2.0, 0.5)) and pm.power(inf, -1.0) == 0.0
    assert math.isnan(pm.sin(inf)) and math.isnan(pm.acos(1.5))


def test_dot_and_total_are_correctly_rounded():
    """fsum's sum does not depend on the order of the terms; a plain sum of these does."""
    a = np.array([1e16, 1.0, -1e16, 1.0] * 1000)
    assert pm.total(a) == 2000.0 and pm.total(a[::-1]) == 2000.0
    m, v = RNG.uniform(0, 1, 10_000), RNG.normal(size=10_000)
    assert pm.dot(m, v) == math.fsum((m * v).tolist())
    perm = RNG.permutation(10_000)
    assert pm.dot(m[perm], v[perm]) == pm.dot(m, v)
