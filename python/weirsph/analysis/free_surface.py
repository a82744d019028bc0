"""Free-surface particles (Marrone et al. 2010) and the nappe envelopes drawn from them.

Marrone, Colagrossi, Le Touzé and Graziani (2010), "Fast free-surface detection and
level-set function definition in SPH solvers", J. Comput. Phys. 229: 3652-3663.  For each
water particle i, with the kernel of METHOD §2 (d = dx, support kappa d) summed over the
water particles j::

    B_i = sum_j (x_j - x_i) (x) grad_i W_ij V_j          (the inverse renormalisation matrix)
    lambda_i = the smaller eigenvalue of B_i               (1 in the bulk, about 0.5 at a
                                                            flat surface, 0 for a lone particle)
    n_i = -B_i^-1 sum_j grad_i W_ij V_j / |...|            (outward normal, their Eq. 8)

lambda_i <= 0.2: free surface; lambda_i > 0.75: interior; in between, the scan-region test
(their section 3.2): particle i is on the free surface if no neighbour j lies in the
umbrella-shaped region at T = x_i + h n_i, that is neither |x_j - T| < h for |x_ji| >= sqrt(2) h
nor |n_perp . (x_j - T)| + |n_i . (x_j - T)| < h for |x_ji| < sqrt(2) h; here h = d = dx.

Walls are not summed over: a water particle against a wall has a one-sided neighbourhood
and is flagged like a free-surface particle, with its normal into the wall; it is then
dropped when the point x_i + dx n_i lies inside a solid (``solids``, objects with a
``contains(x, z)`` method such as the scene's :class:`weirsph.scene.Solid`).  This needs only
the geometry, not the dummy particles, so frames and the running solver see the same thing
whatever the walls' dummy layout (thin plates put dummies on the far side of the plate).

The nappe envelopes (:func:`nappe_envelopes`) are taken from the free-surface particles of
the connected water region over the crest (particles linked within ``link`` = 1.5 dx, never
through a solid): a pool under the nappe separated from it by air, and droplets, are other
regions.  Each free-surface particle stands for its surface point, where the colour function
(the kernel-smoothed indicator of the water, :func:`colour`) falls through 1/2 along its normal:
on a lattice dx/2 beyond the outer centres, with the staircase of a sloping lattice surface
smoothed out (:func:`surface_points`).  Points facing up (n_z >= 0.4) with open air straight
above them for ``hole`` = 4 dx (no water and no wall there, but for the weir's own top
under the lower nappe) draw the upper envelope, those facing down with open air below the
lower (:func:`open_air`): the floor and roof of a void inside the jet (tensile clumping where
p < 0) face a gap shallower than that, and so does water lifted off the bed by a jet.  Of
those, a point with another of its class more than ``margin`` = 1.5 dx (plus its slope over
the strip) beyond it within a spacing in x is dropped (a pool's surface under the nappe).
Each bin's value is a least-squares line through the remaining points within 1.5 spacings of
the bin centre, evaluated at the centre (unbiased on a sloping surface, where the highest
particle of a bin is not at its centre).  Validated on jittered synthetic nappes in
``tests/test_analysis_free_surface.py``.
"""

from __future__ import annotations

import math

import numpy as np

from .. import core
from .. import portable as pm
from ..compile import Grid
from .estimators import FLUID_KINDS, water

__all__ = ["neighbour_pairs", "marrone_eigenvalue", "free_surface_particles", "connected_regions", "colour",
           "surface_points", "open_air", "nappe_envelopes", "envelope_statistics", "pool_level"]

#: Marrone et al. (2010) thresholds on the smaller eigenvalue of B (2-D)
LAMBDA_SURFACE = 0.2
LAMBDA_INTERIOR = 0.75


def _grid(x, z, support):
    pad = 2.0 * support
    xmin, zmin = float(x.min()) - pad, float(z.min()) - pad
    ncx = int(math.ceil((float(x.max()) + pad - xmin) / support)) + 1
    ncz = int(math.ceil((float(z.max()) + pad - zmin) / support)) + 1
    return Grid(xmin, zmin, float(support), ncx, ncz)


def neighbour_pairs(x, z, support):
    """Every ordered pair (i, j), i != j, closer than ``support`` (0-based index arrays),
    through the solver's own cell list (``core.neighbour_pairs``)."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    z = np.ascontiguousarray(z, dtype=np.float64)
    n = x.size
    if n < 2:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    grid = _grid(x, z, support)
    cell_of = np.zeros(n, dtype=np.int32)
    order = np.zeros(n, dtype=np.int32)
    cell_start = np.zeros(grid.ncx * grid.ncz + 1, dtype=np.int32)
    cap = 32 * n
    while True:
        pi = np.zeros(cap, dtype=np.int32)
        pj = np.zeros(cap, dtype=np.int32)
        npairs, status = core.neighbour_pairs(x, z, float(support), grid, cell_of, cell_start, order, pi, pj)
        if status != 0:
            raise RuntimeError(f"neighbour search failed (status {status})")
        if npairs <= cap:
            return pi[:npairs].astype(np.int64) - 1, pj[:npairs].astype(np.int64) - 1
        cap = npairs


def marrone_eigenvalue(x, z, vol, dx, pairs=None):
    """The smaller eigenvalue lambda of B_i and the outward unit normal n_i of every particle
    (Marrone et al. 2010, Eqs. 4 and 8; module docstring).

    Returns (lam, nx, nz, pairs) with pairs = (i, j) the neighbour pairs within kappa dx.
    A particle without neighbours has lambda = 0 and a zero normal."""
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    vol = np.broadcast_to(np.asarray(vol, dtype=float), x.shape)
    n = x.size
    if pairs is None:
        pairs = neighbour_pairs(x, z, core.KAPPA * dx)
    i, j = pairs
    xij = x[i] - x[j]
    zij = z[i] - z[j]
    w = np.empty(i.size)
    f = np.empty(i.size)
    if i.size:
        core.kernel_values(np.ascontiguousarray(xij * xij + zij * zij), float(dx), w, f)
    # grad_i W_ij = F x_ij; (x_j - x_i) (x) grad_i W_ij V_j = -F V_j x_ij (x) x_ij
    fv = f * vol[j]
    bxx = np.bincount(i, -fv * xij * xij, minlength=n)
    bxz = np.bincount(i, -fv * xij * zij, minlength=n)
    bzz = np.bincount(i, -fv * zij * zij, minlength=n)
    gx = np.bincount(i, fv * xij, minlength=n)
    gz = np.bincount(i, fv * zij, minlength=n)
    half_tr = 0.5 * (bxx + bzz)
    lam = half_tr - np.sqrt((0.5 * (bxx - bzz)) ** 2 + bxz**2)
    det = bxx * bzz - bxz**2
    ok = np.abs(det) > 1e-12 * np.maximum(half_tr, 1e-300) ** 2
    # nu = -B^-1 g (B symmetric), with B^-1 = [[bzz, -bxz], [-bxz, bxx]] / det
    nu_x = np.where(ok, -(bzz * gx - bxz * gz) / np.where(ok, det, 1.0), -gx)
    nu_z = np.where(ok, -(-bxz * gx + bxx * gz) / np.where(ok, det, 1.0), -gz)
    norm = pm.hypot(nu_x, nu_z)
    nx = np.where(norm > 0, nu_x / np.where(norm > 0, norm, 1.0), 0.0)
    nz = np.where(norm > 0, nu_z / np.where(norm > 0, norm, 1.0), 0.0)
    return lam, nx, nz, pairs


def free_surface_particles(x, z, vol, dx, solids=(), pairs=None):
    """Free-surface particles by Marrone et al. (2010) (module docstring).

    Parameters
    ----------
    x, z : array_like, shape (n,)
        Positions of the water particles [m] (pass water only: walls are given by ``solids``).
    vol : array_like or float
        Particle volumes V = m/rho [m^2] (dx**2 for frames).
    dx : float
        Particle spacing = smoothing length d [m].
    solids : sequence
        Objects with ``contains(x, z)`` (the scene's walls and plates): a flagged particle
        whose point x_i + dx n_i is inside one is a wall contact, not a free surface.

    Returns
    -------
    surface : ndarray of bool, shape (n,)
    lam, nx, nz : ndarray, shape (n,)
        Eigenvalue and outward unit normal.
    """
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    lam, nx, nz, (i, j) = marrone_eigenvalue(x, z, vol, dx, pairs)
    h = float(dx)
    surface = lam <= LAMBDA_SURFACE
    cand = (lam > LAMBDA_SURFACE) & (lam <= LAMBDA_INTERIOR)
    # the scan region of each candidate: is any neighbour j inside it?
    sel = cand[i]
    ii, jj = i[sel], j[sel]
    rx, rz = x[jj] - x[ii], z[jj] - z[ii]
    r = pm.hypot(rx, rz)
    tx, tz = rx - h * nx[ii], rz - h * nz[ii]          # x_j - T
    far = (r >= math.sqrt(2.0) * h) & (pm.hypot(tx, tz) < h)
    near = (r < math.sqrt(2.0) * h) & (np.abs(-nz[ii] * tx + nx[ii] * tz) + np.abs(nx[ii] * tx + nz[ii] * tz) < h)
    occupied = np.zeros(x.size, dtype=bool)
    occupied[ii[far | near]] = True
    surface |= cand & ~occupied
    if len(solids):
        px, pz = x + h * nx, z + h * nz
        contact = np.zeros(x.size, dtype=bool)
        for s in solids:
            contact |= np.asarray(s.contains(px, pz), dtype=bool)
        surface &= ~contact
    return surface, lam, nx, nz


def connected_regions(n, pairs):
    """Labels of the connected components of the graph on n particles with edges ``pairs``
    (label = smallest particle index of the component): vectorised hooking and pointer
    jumping, O(log n) passes."""
    i, j = pairs
    parent = np.arange(n)
    if i.size == 0:
        return parent
    while True:
        ri, rj = parent[i], parent[j]
        lo, hi = np.minimum(ri, rj), np.maximum(ri, rj)
        diff = lo != hi
        if not diff.any():
            break
        np.minimum.at(parent, hi[diff], lo[diff])
        while True:  # compress: every particle points at its root
            nxt = parent[parent]
            if np.array_equal(nxt, parent):
                break
            parent = nxt
    return parent


def colour(px, pz, x, z, vol, dx):
    """The colour function c(P) = sum_j V_j W(P - x_j) / sum_lattice dx^2 W at the points P:
    the kernel-smoothed indicator of the water, 1 inside it and 1/2 on the surface of a flat
    lattice, dx/2 beyond its outer centres (``tests/test_analysis_free_surface.py``)."""
    px = np.asarray(px, dtype=float)
    npts = px.size
    allx = np.concatenate([px, np.asarray(x, dtype=float)])
    allz = np.concatenate([np.asarray(pz, dtype=float), np.asarray(z, dtype=float)])
    i, j = neighbour_pairs(allx, allz, core.KAPPA * dx)
    keep = (i < npts) & (j >= npts)
    i, j = i[keep], j[keep]
    r2 = np.ascontiguousarray((allx[i] - allx[j]) ** 2 + (allz[i] - allz[j]) ** 2)
    w = np.empty(i.size)
    f = np.empty(i.size)
    if i.size:
        core.kernel_values(r2, float(dx), w, f)
    vol = np.broadcast_to(np.asarray(vol, dtype=float), (allx.size - npts,))
    return np.bincount(i, w * vol[j - npts], minlength=npts) / _lattice_sum(dx)


def _lattice_sum(dx):
    k = np.arange(-int(core.KAPPA) - 1, int(core.KAPPA) + 2)
    X, Z = np.meshgrid(k * dx, k * dx)
    r2 = np.ascontiguousarray((X * X + Z * Z).ravel())
    w = np.empty(r2.size)
    f = np.empty(r2.size)
    core.kernel_values(r2, float(dx), w, f)
    return float(w.sum() * dx * dx)


#: spacing [dx] of the colour-function samples along a surface particle's normal
_STEP = 0.25


def surface_points(x, z, vol, which, nx, nz, dx, solids=()):
    """The surface points of the particles ``which`` of the set (x, z): along the outward
    normal n_i of each, where the colour function of the whole set (:func:`colour`; points
    inside a solid count as water), sampled every dx/4 from -dx/2 to 3dx/2, first falls
    through 1/2: the particle's cell boundary with the lattice's staircase smoothed by the
    kernel; x_i + (dx/2) n_i where it does not.  Returns (px, pz)."""
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    xs, zs = x[which], z[which]
    S = np.arange(-0.5, 1.5 + 1e-9, _STEP) * dx
    PX = xs[:, None] + S[None, :] * nx[:, None]
    PZ = zs[:, None] + S[None, :] * nz[:, None]
    c = _colour_with_solids(PX, PZ, x, z, vol, dx, solids)
    above = c >= 0.5
    cross = above[:, :-1] & ~above[:, 1:]
    has = cross.any(axis=1)
    k = np.where(has, np.argmax(cross, axis=1), 0)
    rows = np.arange(xs.size)
    c0, c1 = c[rows, k], c[rows, k + 1]
    frac = np.where(has, (c0 - 0.5) / np.where(c0 > c1, c0 - c1, 1.0), 0.0)
    off = np.where(has, S[k] + frac * _STEP * dx, 0.5 * dx)
    return xs + off * nx, zs + off * nz


def open_air(px, pz, up, x, z, vol, dx, solids=(), depth=4.0, through=None):
    """Whether the points (px, pz) have air for ``depth`` dx straight above them (``up``
    True) or below them: the colour function of the set (x, z) stays below 1/2 there,
    solids counting as water.  A shallower gap is a hole inside the water (a tensile-clumping
    void in a jet), or a film of air between water and a wall (water lifted off the bed where
    a jet strikes it).  ``through``: points (boolean mask) for which solids count as air, such
    as the lower nappe over a weir's own crest, which springs clear of a thick plate's top
    with less than ``depth`` of air beneath."""
    S = np.arange(_STEP, depth + 1e-9, _STEP) * dx
    sign = np.where(np.asarray(up, dtype=bool), 1.0, -1.0)
    PX = np.repeat(np.asarray(px, dtype=float)[:, None], S.size, axis=1)
    PZ = np.asarray(pz, dtype=float)[:, None] + sign[:, None] * S[None, :]
    c = colour(PX.ravel(), PZ.ravel(), x, z, vol, dx).reshape(PX.shape)
    solid = np.zeros(PX.shape, dtype=bool)
    for sol in solids:
        solid |= np.asarray(sol.contains(PX, PZ), dtype=bool)
    if through is not None:
        solid &= ~np.asarray(through, dtype=bool)[:, None]
    return ~np.any((c >= 0.5) | solid, axis=1)


def _colour_with_solids(PX, PZ, x, z, vol, dx, solids):
    c = colour(PX.ravel(), PZ.ravel(), x, z, vol, dx).reshape(PX.shape)
    for sol in solids:
        c = np.where(np.asarray(sol.contains(PX, PZ), dtype=bool), 1.0, c)
    return c


def _keep_extreme(X, Z, slope, halfwidth, margin, upper):
    """Drop the points with another point of the class beyond them (above for the upper
    envelope, below for the lower) by more than margin + |slope| halfwidth within halfwidth
    in X: the floor and roof of a gap inside the jet, a pool's surface under the nappe.
    The slope term keeps the points of one steep surface from dropping each other."""
    order = np.argsort(X)
    Xs, Zs, Ss = X[order], Z[order], np.minimum(np.abs(slope[order]), 3.0)
    keep = np.ones(X.size, dtype=bool)
    lo = np.searchsorted(Xs, Xs - halfwidth, side="left")
    hi = np.searchsorted(Xs, Xs + halfwidth, side="right")
    for k in range(Xs.size):
        seg = Zs[lo[k]:hi[k]]
        m = margin + Ss[k] * halfwidth
        keep[k] = not (np.any(seg > Zs[k] + m) if upper else np.any(seg < Zs[k] - m))
    out = np.empty(X.size, dtype=bool)
    out[order] = keep
    return out


def _bin_values(X, Z, Xb, window, min_spread):
    out = np.full(Xb.shape, np.nan)
    for k, xc in enumerate(Xb):
        m = np.abs(X - xc) <= window
        if not m.any():
            continue
        xs, zs = X[m] - xc, Z[m]
        if xs.size >= 2 and np.ptp(xs) >= min_spread:
            # the least-squares line's value at xc, by NumPy's adds (no LAPACK, whose
            # kernels, and so bits, depend on the CPU: the probes sample this in a run)
            xm, zm = xs.mean(), zs.mean()
            out[k] = zm - xm * ((xs - xm) * (zs - zm)).sum() / ((xs - xm) * (xs - xm)).sum()
        else:
            out[k] = zs.mean()
    return out


def nappe_envelopes(x, z, vol, kind, crest_x, crest_z, h0, dx, X_bins, solids=(), fluid_kinds=FLUID_KINDS,
                    link=1.5, margin=1.5, hole=4.0, detail=False):
    """Upper and lower nappe envelopes Z(X) at the bin centres ``X_bins`` (X = (x - crest_x)/h0,
    Z = (z - crest_z)/h0), from the free-surface particles of the connected water region over
    the crest (module docstring).

    Parameters
    ----------
    x, z : array_like, shape (n,)
        Particle positions [m] (all kinds; only ``fluid_kinds`` are water).
    vol : array_like or float
        Particle volumes [m^2].
    kind : array_like of int
        Particle kinds.
    crest_x, crest_z : float
        The crest edge as compiled on the lattice [m] (:func:`weirsph.compile.lattice_crest`).
    h0 : float
        Head over the crest [m], the unit of X and Z.
    dx : float
        Particle spacing [m].
    X_bins : array_like
        Bin centres [-].
    solids : sequence
        Walls and plates (``contains(x, z)`` and ``bounds()``, as the scene's solids), to tell
        wall contacts and films of air on walls from free surface.
    link : float
        Particles closer than link dx are connected [-].
    hole : float
        A surface point with water or a wall less than hole dx straight above it (upper) or
        below it (lower) borders a hole in the water or a film of air on a wall, and is not on
        the envelope (:func:`open_air`); the weir's own top does not count under the lower
        nappe [-].
    margin : float
        A surface point with another of its class more than margin dx beyond it is dropped [-].
    detail : bool
        Also return a dict of the particles used (indices into the input, flags, normals).

    Returns
    -------
    Z_upper, Z_lower : ndarray
        NaN where a bin has no surface point of that class within 1.5 spacings (no lower
        nappe upstream of the crest, where the water rests on the bed, or where the jet
        has merged with the pool).
    """
    h0 = float(h0)
    if not h0 > 0:
        raise ValueError(f"h0 must be > 0, got {h0!r}")
    Xb = np.atleast_1d(np.asarray(X_bins, dtype=float))
    upper = np.full(Xb.shape, np.nan)
    lower = np.full(Xb.shape, np.nan)
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    vol = np.broadcast_to(np.asarray(vol, dtype=float), x.shape)
    # the water within reach of the bins (plus a kernel support, so that bins' particles
    # have whole neighbourhoods)
    xa = crest_x + Xb.min() * h0 - (core.KAPPA + 2.0) * dx
    xb = crest_x + Xb.max() * h0 + (core.KAPPA + 2.0) * dx
    idx = np.flatnonzero(water(kind, fluid_kinds) & (x >= xa) & (x <= xb))
    result = (upper, lower) if not detail else (upper, lower, {"index": idx})
    if idx.size < 2:
        return result
    xw, zw, vw = x[idx], z[idx], vol[idx]
    pairs = neighbour_pairs(xw, zw, core.KAPPA * dx)  # one search: the links are the closest of these
    surface, lam, nx, nz = free_surface_particles(xw, zw, vw, dx, solids, pairs)
    labels = connected_regions(idx.size, _links(xw, zw, link * dx, solids, pairs))
    over = np.flatnonzero((np.abs(xw - (crest_x + 0.5 * dx)) < dx) & (zw > crest_z))
    if over.size == 0:
        return result
    main = labels == np.bincount(labels[over]).argmax()
    fs = np.flatnonzero(surface & main)
    mi = np.flatnonzero(main)
    pos = np.searchsorted(mi, fs)            # the surface particles among the main region's
    PX, PZ = surface_points(xw[mi], zw[mi], vw[mi], pos, nx[fs], nz[fs], dx, solids)
    # over the weir's own top (from the crest edge to the far face of the solid under it) the
    # plate is no water below the lower nappe: it springs clear of a thick plate's top
    top = next((sol.bounds() for sol in solids if sol.contains(crest_x + 0.5 * dx, crest_z - 0.5 * dx)), None)
    over_crest = (PX >= crest_x) & (PX <= top.x1) & (PZ >= crest_z) if top is not None else None
    facing_air = open_air(PX, PZ, nz[fs] > 0, xw[mi], zw[mi], vw[mi], dx, solids, hole, over_crest)
    X = np.full(idx.size, np.nan)
    Z = np.full(idx.size, np.nan)
    X[fs] = (PX - crest_x) / h0
    Z[fs] = (PZ - crest_z) / h0
    open_ = np.zeros(idx.size, dtype=bool)
    open_[fs] = facing_air
    b = dx / h0
    # a surface steeper than about 66 degrees (|n_z| < 0.4) belongs to neither envelope over
    # the fits' ranges (Lodomez slopes reach 1.7, |n_z| = 0.5): the ends of a hole, a jet's foot
    for cls, out, is_upper in ((open_ & (nz >= 0.4), upper, True), (open_ & (nz <= -0.4), lower, False)):
        k = np.flatnonzero(cls)
        if k.size == 0:
            continue
        slope = nx[k] / np.where(np.abs(nz[k]) > 1e-6, nz[k], 1e-6)
        keep = k[_keep_extreme(X[k], Z[k], slope, b, margin * b, is_upper)]
        out[:] = _bin_values(X[keep], Z[keep], Xb, 1.5 * b, 0.5 * b)
    if detail:
        result[2].update(surface=surface, main=main, lam=lam, nx=nx, nz=nz)
    return result


def envelope_statistics(Z_frames):
    """Per bin over frames (rows): mean, median, the frame-to-frame standard deviation and
    the number of frames with a value (NaN entries skipped)."""
    Z = np.atleast_2d(np.asarray(Z_frames, dtype=float))
    count = np.isfinite(Z).sum(axis=0)
    with np.errstate(all="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            mean = np.nanmean(Z, axis=0)
            median = np.nanmedian(Z, axis=0)
            spread = np.nanstd(Z, axis=0, ddof=1) if Z.shape[0] > 1 else np.full(Z.shape[1], np.nan)
    spread = np.where(count > 1, spread, np.nan)
    return {"mean": mean, "median": median, "spread": spread, "count": count}


def pool_level(x, z, vol, kind, x0, bed, dx, solids=(), fluid_kinds=FLUID_KINDS, hole=4.0):
    """Free-surface elevation [m] of the water resting on the bed at the section x = x0: the
    pool under a nappe, which the highest particle of the section (:func:`weirsph.analysis.
    estimators.free_surface_level`) would miss under the jet.

    The water region (linked within 1.5 dx, not through solids) holding the lowest water
    particle within dx of x0 above ``bed``; of its free-surface particles (Marrone et al.
    2010) facing up with ``hole`` dx of air above them, the lowest cluster (within 1.5 dx of
    the lowest point, slope allowed for) within 1.5 dx of x0; a least-squares line through
    their surface points evaluated at x0.  NaN where no water rests on the bed there or its
    surface is not open (a pool filled up to the jet).
    """
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    vol = np.broadcast_to(np.asarray(vol, dtype=float), x.shape)
    reach = (core.KAPPA + 3.0) * dx
    idx = np.flatnonzero(water(kind, fluid_kinds) & (np.abs(x - x0) <= reach))
    if idx.size < 2:
        return math.nan
    xw, zw, vw = x[idx], z[idx], vol[idx]
    column = np.flatnonzero((np.abs(xw - x0) < dx) & (zw > bed))
    if column.size == 0:
        return math.nan
    foot = column[np.argmin(zw[column])]
    if zw[foot] > bed + 1.5 * dx:   # nothing rests on the bed here
        return math.nan
    pairs = neighbour_pairs(xw, zw, core.KAPPA * dx)
    labels = connected_regions(idx.size, _links(xw, zw, 1.5 * dx, solids, pairs))
    region = labels == labels[foot]
    surface, _, nx, nz = free_surface_particles(xw, zw, vw, dx, solids, pairs)
    mi = np.flatnonzero(region)
    fs = np.flatnonzero(surface & region & (nz >= 0.4))
    if fs.size == 0:
        return math.nan
    pos = np.searchsorted(mi, fs)
    PX, PZ = surface_points(xw[mi], zw[mi], vw[mi], pos, nx[fs], nz[fs], dx, solids)
    ok = open_air(PX, PZ, np.ones(fs.size, dtype=bool), xw[mi], zw[mi], vw[mi], dx, solids, hole)
    near = ok & (np.abs(PX - x0) <= 1.5 * dx)
    if not near.any():
        return math.nan
    PX, PZ = PX[near], PZ[near]
    slope = np.abs(nx[fs][near] / nz[fs][near])
    low = PZ <= PZ.min() + 1.5 * dx + slope * 1.5 * dx
    value = _bin_values((PX[low] - x0) / dx, PZ[low], np.zeros(1), 1.5, 0.5)
    return float(value[0])


def _links(x, z, link, solids, pairs):
    """Of the neighbour ``pairs`` (found within a larger support), those closer than
    ``link`` whose midpoint lies in no solid."""
    li, lj = pairs
    near = (x[li] - x[lj]) ** 2 + (z[li] - z[lj]) ** 2 < link * link * (1.0 - 1e-12)
    li, lj = li[near], lj[near]
    if len(solids):  # no link through a wall or a plate (the two faces of a thin plate)
        mx, mz = 0.5 * (x[li] + x[lj]), 0.5 * (z[li] + z[lj])
        through = np.zeros(li.size, dtype=bool)
        for sol in solids:
            through |= np.asarray(sol.contains(mx, mz), dtype=bool)
        li, lj = li[~through], lj[~through]
    return li, lj
