"""The Tait equation of state of METHOD §1 (gamma = 7), through ``core.eos_pressure`` / ``eos_density``."""

import numpy as np
import pytest

import reference as ref
from weirsph import core

CASES = [(1000.0, 20.0), (1000.0, 62.6), (998.2, 1.5)]


def pressure(rho, rho0, c0):
    rho = np.ascontiguousarray(rho, dtype=np.float64)
    p = np.zeros_like(rho)
    c = np.zeros_like(rho)
    core.eos_pressure(rho, rho0, c0, p, c)
    return p, c


def density(p, rho0, c0):
    p = np.ascontiguousarray(p, dtype=np.float64)
    rho = np.zeros_like(p)
    core.eos_density(p, rho0, c0, rho)
    return rho


@pytest.mark.parametrize("rho0,c0", CASES)
def test_reference_state(rho0, c0):
    """p(rho0) = 0 and c(rho0) = c0 exactly, and rho(p = 0) = rho0."""
    p, c = pressure(np.array([rho0]), rho0, c0)
    assert p[0] == 0.0
    assert c[0] == c0
    assert density(np.array([0.0]), rho0, c0)[0] == rho0


@pytest.mark.parametrize("rho0,c0", CASES)
def test_matches_method(rho0, c0):
    """p and c follow METHOD's formulas (written out in reference.py)."""
    rho = rho0 * np.linspace(0.9, 1.1, 201)
    p, c = pressure(rho, rho0, c0)
    scale = rho0 * c0**2 / 7.0
    np.testing.assert_allclose(p, ref.tait_pressure(rho, rho0, c0), rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(c, ref.sound_speed(rho, rho0, c0), rtol=1e-14)
    assert np.all(np.diff(p) > 0)


@pytest.mark.parametrize("rho0,c0", CASES)
def test_round_trip(rho0, c0):
    """rho -> p -> rho and p -> rho -> p both return the start (1e-13 relative)."""
    rho = rho0 * np.linspace(0.95, 1.05, 101)
    p, _ = pressure(rho, rho0, c0)
    np.testing.assert_allclose(density(p, rho0, c0), rho, rtol=1e-13)
    scale = rho0 * c0**2 / 7.0
    p_in = scale * np.linspace(-0.3, 0.5, 101)
    p_back, _ = pressure(density(p_in, rho0, c0), rho0, c0)
    np.testing.assert_allclose(p_back, p_in, rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize("rho0,c0", CASES)
def test_sound_speed_is_sqrt_dp_drho(rho0, c0):
    """c^2 = dp/drho, checked by central differences of the core's own p(rho)."""
    rho = rho0 * np.linspace(0.97, 1.03, 61)
    h = 3e-5 * rho0  # truncation error ~ 5 h^2/rho0^2 ~ 5e-9, round-off ~ 1e-13
    pp, _ = pressure(rho + h, rho0, c0)
    pm, _ = pressure(rho - h, rho0, c0)
    _, c = pressure(rho, rho0, c0)
    dpdrho = (pp - pm) / (2 * h)
    np.testing.assert_allclose(c**2, dpdrho, rtol=1e-7)


def test_density_root_within_one_ulp():
    """tait_density takes the 7th root with IEEE arithmetic alone (eos.f90: seventh_root, no
    library pow, whose last bit depends on the CPU): within 1 ulp of the root in extended
    precision from 1e-16 to 1e300, exact at 1 and at 2^7k."""
    rng = np.random.default_rng(7)
    a = np.concatenate([rng.uniform(1e-6, 3.0, 100_000), np.exp(rng.uniform(-36.0, 690.0, 100_000)),
                        [1.0, 2.0, 128.0, 2.0**-49, 2.0**700]])
    p = (a - 1.0) / 7.0
    rho = density(p, 1.0, 1.0)
    arg = 1.0 + 7.0 * p / (1.0 * 1.0 * 1.0)          # the root's argument as eos.f90 forms it
    exact = np.power(arg.astype(np.longdouble), np.longdouble(1) / 7)
    if np.finfo(np.longdouble).nmant >= 63:
        err = np.abs((rho.astype(np.longdouble) - exact) / np.spacing(exact.astype(float)).astype(np.longdouble))
        assert float(err.max()) <= 1.0
    assert density(np.array([0.0, 127.0 / 7.0, (2.0**-49 - 1) / 7]), 1.0, 1.0).tolist() == [1.0, 2.0, 2.0**-7]
    low = density(np.array([-1.0 / 7.0, -2.0 / 7.0, np.inf]), 1.0, 1.0)
    assert low[0] == 0.0 and np.isnan(low[1]) and low[2] == np.inf
