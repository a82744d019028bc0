"""Free-surface particles (Marrone et al. 2010) and the nappe envelopes drawn from them
(``weirsph.analysis.free_surface``), validated on particle sets whose surfaces are known."""

import math

import numpy as np
import pytest

import weirsph
from synthetic_nappe import Box, jet
from weirsph.analysis import estimators as E
from weirsph.analysis import free_surface as F
from weirsph.compile import lattice_crest
from weirsph.hydraulics import lodomez_lower, lodomez_upper


def slab(nx=30, nz=12, dx=0.01, jitter=0.0, seed=0):
    rng = np.random.default_rng(seed)
    X, Z = np.meshgrid((np.arange(nx) + 0.5) * dx, (np.arange(nz) + 0.5) * dx, indexing="ij")
    x = X.ravel() + rng.uniform(-jitter, jitter, X.size) * dx
    z = Z.ravel() + rng.uniform(-jitter, jitter, X.size) * dx
    return x, z


def test_marrone_eigenvalue_bulk_surface_and_lone_particle():
    """In the bulk of a lattice B is the identity (lambda = 1 within 0.5 %: the Gaussian is
    truncated at 3 d and normalised on its support), the same at every bulk particle; at a flat surface lambda drops to about one half and the normal points out;
    a lone particle has lambda = 0."""
    dx = 0.01
    x, z = slab(dx=dx)
    lam, nx, nz, _ = F.marrone_eigenvalue(x, z, dx * dx, dx)
    bulk = (x > 6 * dx) & (x < 24 * dx) & (z > 4 * dx) & (z < 8 * dx)
    assert np.allclose(lam[bulk], 1.0, atol=5e-3) and np.ptp(lam[bulk]) < 1e-12
    top = (z > 11 * dx) & (x > 6 * dx) & (x < 24 * dx)
    assert np.all((lam[top] > 0.3) & (lam[top] < 0.7))
    assert np.all(nz[top] > 0.999)
    bottom = (z < dx) & (x > 6 * dx) & (x < 24 * dx)
    assert np.all(nz[bottom] < -0.999)
    lam1, _, _, _ = F.marrone_eigenvalue(np.array([0.0, 1.0]), np.array([0.0, 0.0]), dx * dx, dx)
    assert np.all(lam1 == 0.0)


@pytest.mark.parametrize("jitter", [0.0, 0.25])
def test_free_surface_particles_of_a_slab_on_a_bed(jitter):
    """On a slab resting on a bed, with its two sides against walls: the top row is the free
    surface (but its two corner particles, whose normals lean into the walls: a documented
    limit), the rest is not, wall contacts are told apart by the solids; without the solids
    the rows against them are flagged like a free surface (the sums see no wall)."""
    dx = 0.01
    x, z = slab(dx=dx, jitter=jitter, seed=3)
    walls = [Box(-1, 1, -1, 0), Box(-1, 0, -1, 1), Box(0.3, 1, -1, 1)]
    surface, lam, nx, nz = F.free_surface_particles(x, z, dx * dx, dx, walls)
    row = np.rint(z / dx - 0.5).astype(int)
    top = (row == 11) & (x > dx) & (x < 29 * dx)
    assert surface[top].all()
    assert not surface[row <= 9].any()
    bare, _, _, _ = F.free_surface_particles(x, z, dx * dx, dx)
    assert bare[row == 0].mean() >= 0.9 and not surface[row == 0].any()


def test_colour_function_is_one_half_on_a_lattice_surface():
    """Inside a lattice slab c = 1; dx/2 above its top centres (the slab's surface) c = 1/2,
    which is where the surface points are put."""
    dx = 0.01
    x, z = slab(nx=40, nz=12, dx=dx)
    xs = np.full(5, 20 * dx)
    c = F.colour(xs, np.array([6.0, 12.0, 12.5, 13.0, 16.0]) * dx, x, z, dx * dx, dx)
    assert c[0] == pytest.approx(1.0, abs=1e-3)  # a mid-lattice point: the lattice sum to 5e-4
    assert c[1] == pytest.approx(0.5, abs=0.01) and c[2] < 0.3 and c[4] < 1e-3


def test_connected_regions_against_breadth_first_search():
    rng = np.random.default_rng(7)
    x, z = rng.uniform(0, 1, 400), rng.uniform(0, 1, 400)
    link = 0.06
    labels = F.connected_regions(x.size, F.neighbour_pairs(x, z, link))
    adj = np.hypot(x[:, None] - x[None, :], z[:, None] - z[None, :]) < link
    ref = -np.ones(x.size, dtype=int)
    for s in range(x.size):
        if ref[s] >= 0:
            continue
        stack, ref[s] = [s], s
        while stack:
            k = stack.pop()
            for j in np.flatnonzero(adj[k] & (ref < 0)):
                ref[j] = s
                stack.append(j)
    assert np.array_equal(labels, ref)  # both label a component by its smallest index
    assert len(set(labels.tolist())) > 5


DX = 1.0 / 40
XB = np.arange(-1.0, 1.5 + 1e-9, DX)
UPPER = (XB >= -1.0) & (XB <= 1.5)
LOWER = (XB >= 2 * DX) & (XB <= 1.5)


def holes(dx):
    """Tensile-clumping voids of 3 dx inside the jet: (X, height of the floor above the lower
    nappe, length [dx], height [dx])."""
    return [(0.5, 4 * dx, 5, 3), (1.0, 3 * dx, 5, 3), (0.25, 10 * dx, 4, 3)]


HOLES = holes(DX)


def envelope_errors(estimate, seeds=range(6), dx=DX, **case):
    """Errors [dx] of the envelopes against the known curves at bins dx apart, one row per
    jittered frame."""
    xb = np.arange(-1.0, 1.5 + 1e-9, dx)
    eu, el = [], []
    for seed in seeds:
        x, z, kind, solids = jet(dx, seed=seed, **case)
        up, lo = estimate(x, z, kind, solids, dx, xb)
        eu.append((up - lodomez_upper(xb)) / dx)
        el.append((lo - lodomez_lower(xb)) / dx)
    return np.array(eu), np.array(el)


def new_rule(x, z, kind, solids, dx=DX, xb=XB):
    return F.nappe_envelopes(x, z, dx * dx, kind, 0.0, 0.0, 1.0, dx, xb, solids=solids)


def gap_rule(x, z, kind, solids, dx=DX, xb=XB):
    return E.gap_rule_envelopes(x, z, kind, 0.0, 0.0, 1.0, dx, xb)


def rms(e):
    return float(np.sqrt(np.nanmean(e * e)))


@pytest.mark.parametrize("resolution", [40, 80])
@pytest.mark.parametrize("case", ["jet", "jet_and_pool", "jet_pool_and_voids"])
def test_nappe_envelopes_recover_a_jittered_jet(case, resolution):
    """A jet between the Lodomez curves on a lattice jittered by up to 0.25 dx, with a pool
    beneath it (3 dx of air at the jet's end) and 3-dx voids inside it: both envelopes within
    0.25 dx RMS in every frame, the mean error over frames and bins below 0.05 dx, every bin
    of both fits' ranges found; the gap rule fails the same frames (lower envelope cut short
    by each gap, up only); h0/dx = 40 and 80."""
    dx = 1.0 / resolution
    xb = np.arange(-1.0, 1.5 + 1e-9, dx)
    kw = {"jet": {}, "jet_and_pool": {"pool_top": -0.9}, "jet_pool_and_voids": {"pool_top": -0.9, "holes": holes(dx)}}[case]
    eu, el = envelope_errors(new_rule, dx=dx, **kw)
    for e, m in ((eu, xb <= 1.5), (el, (xb >= 2 * dx) & (xb <= 1.5))):
        assert not np.isnan(e[:, m]).any()
        assert max(rms(row) for row in e[:, m]) <= 0.25
        assert abs(float(np.mean(e[:, m]))) <= 0.05
    gu, gl = envelope_errors(gap_rule, dx=dx, **kw)
    lower = (xb >= 2 * dx) & (xb <= 1.5)
    assert rms(gl[:, lower]) > 2.0 and float(np.nanmean(gl[:, lower])) > 1.0


def test_nappe_envelopes_with_the_pool_touching_the_jet():
    """Pool surface at Z = -0.6, which the jet's lower curve crosses at X = 1.36, and the pool
    lifted off the bed by two rows over 0.3 < X < 0.7: upstream the lower envelope is still the
    jet's (within 0.25 dx RMS, never the pool's surface nor its lifted bottom), where they have
    merged there is no lower nappe (NaN), and the pool's surface is never the upper one."""
    eu, el = envelope_errors(new_rule, pool_top=-0.6, holes=HOLES, lifted=(0.3, 0.7))
    free = LOWER & (XB < 1.25)
    assert not np.isnan(el[:, free]).any() and rms(el[:, free]) <= 0.25
    merged = XB > 1.42
    assert np.isnan(el[:, merged]).all()
    assert np.nanmax(np.abs(el[:, LOWER])) < 1.5
    assert rms(eu[:, UPPER]) <= 0.25


def test_nappe_envelopes_over_a_thick_plate():
    """A plate 0.5 h0 thick (the rating curve's 4 dx at h0/dx = 8): the lower nappe springs
    clear of its top with less than a spacing of air beneath, and is still found over it
    (the plate is no water below the nappe), within 0.25 dx RMS."""
    dx = 1.0 / 16
    xb = np.arange(0.0, 1.2 + 1e-9, dx)
    errors = []
    for seed in range(6):
        x, z, kind, solids = jet(dx, seed=seed, plate=8, pool_top=-0.9)
        _, lo = F.nappe_envelopes(x, z, dx * dx, kind, 0.0, 0.0, 1.0, dx, xb, solids=solids)
        errors.append((lo - lodomez_lower(xb)) / dx)
    e = np.array(errors)[:, (xb >= 2 * dx) & (xb <= 1.0)]
    assert not np.isnan(e).any() and rms(e) <= 0.25


@pytest.mark.parametrize("pool_top", [-0.9, -0.6], ids=["detached", "touching"])
def test_pool_level_under_the_nappe(pool_top):
    """The level of the water resting on the bed under the jet (a gauge would find the jet's
    top there), within 0.2 dx at four sections in six jittered frames, the pool detached from
    the jet or touching it; NaN where no water rests on the bed."""
    errors = []
    for seed in range(6):
        x, z, kind, solids = jet(DX, seed=seed, pool_top=pool_top, holes=HOLES)
        errors += [F.pool_level(x, z, DX * DX, kind, x0, -1.0, DX, solids) - pool_top for x0 in (0.1, 0.3, 0.7, 1.2)]
    assert np.max(np.abs(errors)) <= 0.2 * DX
    x, z, kind, solids = jet(DX, seed=0)
    assert math.isnan(F.pool_level(x, z, DX * DX, kind, 0.5, -1.0, DX, solids))


def test_envelope_statistics():
    Z = np.array([[0.0, 1.0, np.nan], [2.0, 1.0, np.nan], [4.0, 4.0, 5.0]])
    s = F.envelope_statistics(Z)
    assert np.allclose(s["mean"][:2], [2.0, 2.0]) and s["mean"][2] == 5.0
    assert np.allclose(s["median"][:2], [2.0, 1.0])
    assert np.allclose(s["spread"][:2], [2.0, math.sqrt(3.0)]) and np.isnan(s["spread"][2])
    assert s["count"].tolist() == [3, 3, 1]


@pytest.mark.parametrize("resolution", [20, 40, 80])
def test_lattice_crest_is_the_plate_top_on_the_lattice(resolution):
    """The crest as compiled: on the lattice's cell interfaces (lines of the scene's lattice
    origin), where the scene draws it (the origin puts it there: 1.5 m and 0.3 m are 57.7 and
    11.5 dx at H/dx = 20), at the top upstream corner of the plate's dummy cells."""
    sc = weirsph.load_scene("sharp_crested_weir", resolution=resolution)
    dx = sc.dx
    ox, oz = sc.lattice_origin
    cx, cz = lattice_crest(sc)
    assert abs((cx - ox) / dx - round((cx - ox) / dx)) < 1e-9 and abs((cz - oz) / dx - round((cz - oz) / dx)) < 1e-9
    assert abs(cx - 1.5) <= 1e-9 and abs(cz - 0.3) <= 1e-9
    s = weirsph.compile_scene(sc).store
    plate = (np.abs(s.x - (cx + 0.5 * dx)) < 0.25 * dx) & (s.kinds != 0)
    assert np.count_nonzero(plate) >= round((0.3 + 0.15) / dx)  # the plate's column, domain floor (z = -0.15) to crest
    assert abs(s.z[plate].max() + 0.5 * dx - cz) < 1e-9
