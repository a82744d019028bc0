"""The one kernel interpolator (weirsph.analysis.interpolate): Shepard sums against a brute-force
loop on random particles, the profile estimator and the streamline grid built on it against the
two NumPy versions they replaced, and a lattice whose answers are known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from weirsph.analysis import estimators, interpolate
from weirsph.particles import FLUID, INFLOW, WALL

KAPPA = 3.0


def random_particles(rng, n=400, dx=0.02):
    x = rng.uniform(0.0, 0.5, n)
    z = rng.uniform(0.0, 0.3, n)
    vol = dx * dx * rng.uniform(0.98, 1.02, n)
    return x, z, vol, dx


def brute_force(x, z, values, vol, x0, zp, dx, mask=None):
    """f(x0, z_k) = sum_j f_j W V_j / sum_j W V_j, one particle and one point at a time."""
    values = np.asarray(values, dtype=float).reshape(len(x), -1)
    out = np.full((len(zp), values.shape[1]), np.nan)
    weight = np.zeros(len(zp))
    for k, zk in enumerate(zp):
        num = np.zeros(values.shape[1])
        den = 0.0
        for j in range(len(x)):
            if mask is not None and not mask[j]:
                continue
            r2 = (x[j] - x0) ** 2 + (z[j] - zk) ** 2
            if r2 < (KAPPA * dx) ** 2:
                w = (math.exp(-r2 / dx**2) - math.exp(-KAPPA**2)) * vol[j]
                num += w * values[j]
                den += w
        weight[k] = den
        if den > 0:
            out[k] = num / den
    return out, weight


def test_shepard_against_brute_force_on_random_particles():
    rng = np.random.default_rng(11)
    x, z, vol, dx = random_particles(rng)
    f1 = rng.normal(size=x.size)
    f2 = np.column_stack([f1, 3.0 * x - z])
    zp = np.linspace(-0.1, 0.4, 23)  # below, inside and above the particles
    mask = rng.uniform(size=x.size) < 0.7
    for x0 in (0.0, 0.137, 0.31, 0.7):
        want, weight = brute_force(x, z, f2, vol, x0, zp, dx, mask)
        got, den = interpolate.shepard(x, z, f2, vol, x0, zp, dx, mask=mask)
        np.testing.assert_allclose(den, weight, rtol=1e-12, atol=1e-18)
        np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-12)
        assert np.array_equal(np.isnan(got), np.isnan(want))
        got1, _ = interpolate.shepard(x, z, f1, vol, x0, zp, dx, mask=mask)  # 1-D values: 1-D result
        assert got1.shape == zp.shape
        np.testing.assert_allclose(got1, want[:, 0], rtol=1e-11, atol=1e-12)
    # no mask: every particle takes part
    want, weight = brute_force(x, z, f1, vol, 0.2, zp, dx)
    got, den = interpolate.shepard(x, z, f1, vol, 0.2, zp, dx)
    np.testing.assert_allclose(got, want[:, 0], rtol=1e-11, atol=1e-12)
    assert np.isnan(got[0]) and np.isnan(got[-1]) and den[0] == 0.0  # 5 dx below, 5 dx above


def _old_vertical_profile(x, z, values, vol, kind, x0, z_points, dx):
    """weirsph.probes.vertical_profile as it was before the interpolator was shared, with
    NumPy's exp and BLAS's sums (which the interpolator no longer takes: their last bit
    depends on the CPU, and the probes sample it in a run)."""
    vals = np.asarray(values, dtype=float)
    zp = np.atleast_1d(np.asarray(z_points, dtype=float))
    h = KAPPA * dx
    sel = np.isin(kind, np.asarray(estimators.FLUID_KINDS)) & (np.abs(x - x0) < h)
    sel &= (z > zp.min() - h) & (z < zp.max() + h)
    xs, zs, vs = x[sel], z[sel], vol[sel]
    fs = vals[sel]
    r2 = (xs[None, :] - x0) ** 2 + (zs[None, :] - zp[:, None]) ** 2
    W = np.where(r2 < h * h, np.exp(-r2 / (dx * dx)) - math.exp(-(KAPPA**2)), 0.0)
    WV = W * vs[None, :]
    den = WV.sum(axis=1)
    num = WV @ fs
    with np.errstate(invalid="ignore", divide="ignore"):
        if num.ndim == 2:
            return np.where(den[:, None] > 0, num / den[:, None], np.nan)
        return np.where(den > 0, num / den, np.nan)


def test_vertical_profile_is_the_old_arithmetic_to_rounding():
    """The shared interpolator against the formula written out with NumPy's exp and BLAS:
    the same to rounding (weirsph.portable's exp within 1 ulp, the sums in another order)."""
    rng = np.random.default_rng(5)
    x, z, vol, dx = random_particles(rng, n=2000)
    kind = rng.choice([FLUID, INFLOW, WALL], size=x.size, p=[0.8, 0.1, 0.1])
    u = rng.normal(size=x.size)
    zp = np.linspace(0.02, 0.28, 41)
    for x0 in (0.05, 0.25, 0.49):
        np.testing.assert_allclose(estimators.vertical_profile(x, z, u, vol, kind, x0, zp, dx),
                                   _old_vertical_profile(x, z, u, vol, kind, x0, zp, dx), rtol=1e-12, atol=1e-14)
        both = np.column_stack([u, z])
        np.testing.assert_allclose(estimators.vertical_profile(x, z, both, vol, kind, x0, zp, dx),
                                   _old_vertical_profile(x, z, both, vol, kind, x0, zp, dx), rtol=1e-12, atol=1e-14)


def _old_shepard_grid(x, z, values, vol, x_grid, z_grid, dx):
    """weirsph.plots.shepard_grid as it was before it used the shared interpolator."""
    vals = np.asarray(values, dtype=float).reshape(x.size, -1)
    h = KAPPA * dx
    cut = math.exp(-(KAPPA**2))
    norm = math.pi * dx * dx * (1.0 - (1.0 + KAPPA**2) * cut)
    fields = np.full((z_grid.size, x_grid.size, vals.shape[1]), np.nan)
    fill = np.zeros((z_grid.size, x_grid.size))
    order = np.argsort(x)
    xs_sorted = x[order]
    for i, x0 in enumerate(x_grid):
        a, b = np.searchsorted(xs_sorted, [x0 - h, x0 + h])
        idx = order[a:b]
        if idx.size == 0:
            continue
        r2 = (x[idx][None, :] - x0) ** 2 + (z[idx][None, :] - z_grid[:, None]) ** 2
        WV = np.where(r2 < h * h, np.exp(-r2 / (dx * dx)) - cut, 0.0) * vol[idx][None, :]
        den = WV.sum(axis=1)
        fill[:, i] = den / norm
        with np.errstate(invalid="ignore", divide="ignore"):
            fields[:, i, :] = np.where(den[:, None] > 0, (WV @ vals[idx]) / den[:, None], np.nan)
    return fields, fill


def test_streamline_grid_matches_its_old_version():
    """The figure path: on a jittered lattice of water (as the streamlines figure grids it, 1.5 dx
    and 1 dx beyond the water) the grid agrees with the old per-column code to rounding."""
    rng = np.random.default_rng(8)
    dx = 0.01
    xs, zs = np.meshgrid(np.arange(0.5, 60) * dx, np.arange(0.5, 25) * dx)
    x = xs.ravel() + rng.uniform(-0.3, 0.3, xs.size) * dx
    z = zs.ravel() + rng.uniform(-0.3, 0.3, xs.size) * dx
    vel = rng.normal(size=(x.size, 2))
    vol = np.full(x.size, dx * dx)
    step = 1.5 * dx
    xg = np.arange(x.min() - dx, x.max() + dx + 0.5 * step, step)
    zg = np.arange(z.min() - dx, z.max() + dx + 0.5 * step, step)
    f, fill = interpolate.shepard_grid(x, z, vel, vol, xg, zg, dx)
    f_old, fill_old = _old_shepard_grid(x, z, vel, vol, xg, zg, dx)
    assert np.array_equal(np.isnan(f), np.isnan(f_old))
    np.testing.assert_allclose(fill, fill_old, rtol=1e-13, atol=0)
    np.testing.assert_allclose(f, f_old, rtol=1e-12, atol=1e-15)


def test_shepard_grid_on_a_lattice():
    dx = 0.01
    xs, zs = np.meshgrid(np.arange(0.5, 40) * dx, np.arange(0.5, 20) * dx)  # 0.4 m x 0.2 m of water
    x, z = xs.ravel(), zs.ravel()
    vals = np.column_stack([np.full(x.size, 0.3), 2.0 * x + 1.0])
    xg = np.array([0.2])
    zg = np.array([0.1, 0.2, 0.26])  # interior, at the free surface, 6 dx above it
    f, fill = interpolate.shepard_grid(x, z, vals, np.full(x.size, dx * dx), xg, zg, dx)
    assert f.shape == (3, 1, 2) and fill.shape == (3, 1)
    assert f[0, 0, 0] == pytest.approx(0.3) and f[1, 0, 0] == pytest.approx(0.3)  # constants exact
    assert f[0, 0, 1] == pytest.approx(1.4, abs=1e-3 * dx * 2)  # linear in x, symmetric support
    assert fill[0, 0] == pytest.approx(1.0, abs=0.01)
    assert fill[1, 0] == pytest.approx(0.5, abs=0.05)
    assert fill[2, 0] == 0.0 and np.isnan(f[2, 0]).all()


def test_kernel_integral_is_the_integral_of_the_truncated_kernel():
    dx = 0.01
    r = np.linspace(0.0, KAPPA * dx, 200001)
    w = np.exp(-(r / dx) ** 2) - math.exp(-KAPPA**2)
    integral = float(np.sum(0.5 * (w[1:] * r[1:] + w[:-1] * r[:-1]) * np.diff(r))) * 2 * math.pi
    assert interpolate.kernel_integral(dx) == pytest.approx(integral, rel=1e-8)
