"""One SPH kernel interpolator (METHOD §2): Shepard-normalised sums of the truncated Gaussian.

:func:`shepard` interpolates particle fields at points on one vertical x = x0; the vertical
profile estimator (:func:`weirsph.analysis.estimators.vertical_profile`) is it restricted to
the water particles, and :func:`shepard_grid` (the streamline figure's velocity field) is it
column by column.  The arithmetic is that of the profile probes whose series the regression
digests hold: change nothing here without updating them on purpose.
"""

from __future__ import annotations


import numpy as np

from .. import portable as pm
from ..core import KAPPA  # kernel support radius in units of d (METHOD §2), from fortran/kernel.f90

__all__ = ["KAPPA", "shepard", "shepard_grid"]


def shepard(x, z, values, vol, x0, z_points, dx, mask=None):
    """Shepard interpolation of particle fields at the points (x0, z_k)::

        f(x0, z_k) = sum_j f_j W_kj V_j / sum_j W_kj V_j

    with W the truncated Gaussian of METHOD §2, kappa = 3, d = dx (its normalisation phi
    cancels), over the particles j (those of ``mask``, default all) within kappa dx.

    Parameters
    ----------
    x, z : array_like, shape (n,)
        Particle positions [m].
    values : array_like, shape (n,) or (n, k)
        Field(s) carried by the particles (any units).
    vol : array_like, shape (n,)
        Particle volumes V = m/rho [m^2].
    x0 : float
        Abscissa of the vertical [m].
    z_points : array_like, shape (m,)
        Elevations of the points [m].
    dx : float
        Particle spacing = smoothing length d [m].
    mask : array_like of bool, shape (n,), optional
        The particles that take part.

    Returns
    -------
    f : ndarray, shape (m,) or (m, k)
        Interpolated values (units of ``values``); NaN where no particle lies within kappa dx
        (strictly) of the point.
    weight : ndarray, shape (m,)
        sum_j W_kj V_j [m^2] (unnormalised kernel: divide by the integral of W for a fill fraction).
    """
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    vals = np.asarray(values, dtype=float)
    vol = np.asarray(vol, dtype=float)
    zp = np.atleast_1d(np.asarray(z_points, dtype=float))
    h = KAPPA * dx
    sel = np.abs(x - x0) < h
    if mask is not None:
        sel = np.asarray(mask, dtype=bool) & sel
    sel &= (z > zp.min() - h) & (z < zp.max() + h)
    xs, zs, vs = x[sel], z[sel], vol[sel]
    fs = vals[sel]
    r2 = (xs[None, :] - x0) ** 2 + (zs[None, :] - zp[:, None]) ** 2
    # the kernel by weirsph.portable's exp and the sums by NumPy's adds, not BLAS: the probes
    # sample these during a run, and their bits must not depend on the machine
    W = np.where(r2 < h * h, pm.exp(-r2 / (dx * dx)) - pm.exp(-KAPPA * KAPPA), 0.0)
    WV = W * vs[None, :]
    den = WV.sum(axis=1)
    num = (WV * fs[None, :]).sum(axis=1) if fs.ndim == 1 else (WV[:, :, None] * fs[None, :, :]).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        if num.ndim == 2:
            out = np.where(den[:, None] > 0, num / den[:, None], np.nan)
        else:
            out = np.where(den > 0, num / den, np.nan)
    return out, den


def kernel_integral(dx: float) -> float:
    """Integral of the truncated kernel W (without phi) over the plane [m^2]."""
    return pm.PI * dx * dx * (1.0 - (1.0 + KAPPA * KAPPA) * pm.exp(-KAPPA * KAPPA))


def shepard_grid(x, z, values, vol, x_grid, z_grid, dx):
    """:func:`shepard` on a regular grid, column by column, and the fill fraction.

    The fill fraction sum_j W V_j / integral(W) is about 1 inside the water, 1/2 at a free
    surface and falls to 0 a kernel radius outside it: mask cells below 1/2 or so as dry.

    Parameters
    ----------
    x, z, vol : array_like, shape (n,)
        Positions [m] and volumes [m^2] of the particles (pass the water ones).
    values : array_like, shape (n, k)
        Fields to interpolate.
    x_grid, z_grid : array_like, shape (nx,), (nz,)
        Grid abscissae and elevations [m].
    dx : float
        Particle spacing = smoothing length [m].

    Returns
    -------
    fields : ndarray (nz, nx, k), NaN where no particle lies within 3 dx
    fill : ndarray (nz, nx)
    """
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    vol = np.asarray(vol, dtype=float)
    vals = np.asarray(values, dtype=float).reshape(x.size, -1)
    xg = np.asarray(x_grid, dtype=float)
    zg = np.asarray(z_grid, dtype=float)
    h = KAPPA * dx
    norm = kernel_integral(dx)
    fields = np.full((zg.size, xg.size, vals.shape[1]), np.nan)
    fill = np.zeros((zg.size, xg.size))
    order = np.argsort(x)
    xs_sorted = x[order]
    for i, x0 in enumerate(xg):
        a, b = np.searchsorted(xs_sorted, [x0 - h, x0 + h])  # the column's strip, before the exact test
        idx = order[a:b]
        if idx.size == 0:
            continue
        f, den = shepard(x[idx], z[idx], vals[idx], vol[idx], x0, zg, dx)
        fill[:, i] = den / norm
        fields[:, i, :] = f
    return fields, fill
