"""The modified dynamic boundary condition (``effects.mdbc``; English et al. 2021): the walls'
ghost points (``compile.wall_ghosts``), the dummies' pressure against the NumPy reference, and
the property that makes it worth having, a linear pressure field carried into the wall exactly
within its sources' hydrostatic values (the bound), where the default extrapolation carries
gravity's gradient alone."""

import math

import numpy as np
import pytest

import reference as ref
from helpers import Physics, random_scene, sweep
import weirsph
from weirsph import core
from weirsph.compile import wall_ghosts
from weirsph.particles import FLUID, OUTFLOW, WALL, WALL_FIRST, ParticleStore

TOL = 1e-10


def corner_ghosts(store, dx):
    """random_scene's walls (first layers on x = 0 and z = 0, the water from dx on): each
    dummy mirrored across the face half-way between, x = dx/2 or z = dx/2, the corner's
    through the corner point (dx/2, dx/2)."""
    n = store.n
    x, z = store.x, store.z
    walls = np.isin(store.kinds, (WALL, WALL_FIRST))
    g = np.zeros((n, 2))
    bed = walls & (z <= 1e-12) & (x > 1e-12)
    left = walls & (x <= 1e-12) & (z > 1e-12)
    corner = walls & ~bed & ~left
    g[bed] = np.column_stack([x[bed], dx - z[bed]])
    g[left] = np.column_stack([dx - x[left], z[left]])
    g[corner] = np.column_stack([dx - x[corner], dx - z[corner]])
    return g


@pytest.mark.parametrize("seed", [3, 4, 5])
@pytest.mark.parametrize("gravity", [(0.0, -9.81), (1.7, -9.6)], ids=["g_down", "g_tilted"])
@pytest.mark.parametrize("nu", [0.0, 1e-3], ids=["slip", "no_slip"])
@pytest.mark.parametrize("suction", [0, 1], ids=["clip", "suction"])
def test_wall_pressure_matches_reference(seed, gravity, nu, suction):
    phys = Physics(gx=gravity[0], gz=gravity[1], nu=nu, suction=suction, mdbc=1)
    rng = np.random.default_rng(seed)
    store = random_scene(rng, phys)
    n = store.n
    store.ghost[:n, :2] = corner_ghosts(store, phys.dx)
    args = [store.state[:n, k].copy() for k in range(5)]
    expected = ref.force_sweep(*args, store.m[:n].copy(), store.kind[:n].copy(), **phys.ref_kwargs(),
                               ghost=store.ghost[:n].copy())
    status, _ = sweep(store, phys)
    assert status == 0
    walls = np.isin(store.kinds, (WALL, WALL_FIRST))
    scale = np.sqrt(np.mean(expected["p"][walls] ** 2))
    assert scale > 0
    assert np.max(np.abs(store.p[walls] - expected["p"][walls])) <= TOL * scale
    if nu > 0:
        for k, name in ((2, "u"), (3, "w")):
            e = expected[name][walls]
            assert np.max(np.abs(store.state[:n, k][walls] - e)) <= TOL * max(np.sqrt(np.mean(e**2)), 1e-30)
    # the fluid's rates follow from the walls' pressures: the same as the reference's
    fluid = store.kinds == FLUID
    ex = expected["rates"][fluid]
    for k in range(5):
        sc = np.sqrt(np.mean(ex[:, k] ** 2))
        assert np.max(np.abs(store.rates[:n][fluid][:, k] - ex[:, k])) <= TOL * max(sc, 1e-30)
    # the first-order form was taken for most walls, and it differs from the default there
    _, _, _, taken, _ = ref.mdbc_pressure(*(store.state[:n, k] for k in range(4)), store.p,
                                       store.m[:n] / store.rho, np.isin(store.kinds, (FLUID, OUTFLOW)), walls,
                                       store.ghost[:n], phys.dx)
    assert taken.sum() > 0.5 * walls.sum()


def linear_field_store(phys, grad, tilt=0.0):
    """A block of water on the lattice over a bed of four dummy layers (first layer at z = 0,
    the face at z = dx/2), with the pressure p = p0 + grad . (x - x_c) set through its density;
    the bed's ghosts mirrored across the face.  ``tilt``: the block's lattice jittered by
    that fraction of dx."""
    dx, rho0, c0 = phys.dx, phys.rho0, phys.c0
    rng = np.random.default_rng(11)
    ii, kk = np.meshgrid(np.arange(-8, 9), np.arange(1, 12), indexing="ij")
    x = ii.ravel() * dx + tilt * rng.uniform(-1, 1, ii.size) * dx
    z = kk.ravel() * dx + tilt * rng.uniform(-1, 1, ii.size) * dx
    p = 5000.0 + grad[0] * x + grad[1] * (z - 6 * dx)
    rho = np.empty_like(p)
    core.eos_density(p, rho0, c0, rho)
    store = ParticleStore(64)
    store.add(x, z, 0.0, 0.0, rho, rho * dx * dx, FLUID)
    cols = np.arange(-12, 13)
    for layer in range(4):
        store.add(cols * dx, np.full(cols.size, -layer * dx), 0.0, 0.0, rho0, rho0 * dx * dx,
                  WALL_FIRST if layer == 0 else WALL)
    walls = np.isin(store.kinds, (WALL, WALL_FIRST))
    store.ghost[: store.n][walls, 0] = store.x[walls]
    store.ghost[: store.n][walls, 1] = dx - store.z[walls]
    return store, walls, (lambda xb, zb: 5000.0 + grad[0] * xb + grad[1] * (zb - 6 * dx))


def sources_bound(store, walls, phys):
    """Each wall particle's bound, (min, max) over the water within the support of its ghost of
    p_f + rho_f g . (x_b - x_f), computed here apart from the core and the reference."""
    n = store.n
    water = np.flatnonzero(store.kinds == FLUID)
    lo, hi = np.full(n, np.nan), np.full(n, np.nan)
    for b in np.flatnonzero(walls):
        xg, zg = store.ghost[b, 0], store.ghost[b, 1]
        near = water[(store.x[water] - xg) ** 2 + (store.z[water] - zg) ** 2 < (3 * phys.dx) ** 2 * (1 - 1e-12)]
        if near.size == 0:
            continue
        held = store.p[near] + store.rho[near] * (phys.gx * (store.x[b] - store.x[near])
                                                  + phys.gz * (store.z[b] - store.z[near]))
        lo[b], hi[b] = held.min(), held.max()
    return lo, hi


@pytest.mark.parametrize("grad, gravity", [((0.0, -9810.0), -9.81), ((3000.0, -9810.0), -9.81), ((0.0, 25000.0), -9.81),
                                           ((-8000.0, 4000.0), -9.81), ((3000.0, 0.0), 0.0)],
                         ids=["hydrostatic", "sloped", "centripetal", "oblique", "along_the_wall"])
@pytest.mark.parametrize("tilt", [0.0, 0.2], ids=["lattice", "jittered"])
def test_linear_pressure_carried_into_the_wall(grad, gravity, tilt):
    """Under the water's middle (the ghost's support full) each dummy holds the linear field's
    own value clipped to its bound, the water's values around its ghost carried to it
    hydrostatically (computed apart here), to round-off: the first-order interpolation is exact
    for a linear field. Without gravity, a field varying along the wall lies within the bound
    and is carried exactly; with it, the sources carry their own rho_f g (rho_f = 1.01 rho0 here)
    where the field's gradient is rho0 g, and the bound binds by that much. The default
    extrapolation holds the field only where the normal gradient is gravity's (rho g), and misses
    a centripetal one by about its size times the offset."""
    phys = Physics(mdbc=1, suction=1, wall_repulsion=0, gz=gravity)
    store, walls, field_at = linear_field_store(phys, grad, tilt)
    sweep(store, phys)
    under = walls & (np.abs(store.x) <= 4 * phys.dx)
    exact = field_at(store.x[under], store.z[under])
    lo, hi = sources_bound(store, walls, phys)
    np.testing.assert_allclose(store.p[under], np.clip(exact, lo[under], hi[under]), rtol=0, atol=1e-8 * 5000.0)
    if gravity == 0.0:
        assert np.max(np.abs(store.p[under] - exact)) <= 1e-8 * 5000.0
    if grad == (0.0, 25000.0):   # a departure falling towards the wall, no spread along it: held above
        assert np.all(store.p[under] > exact + 0.5 * phys.rho0 * 9.81 * phys.dx)
    if gravity == 0.0:
        return

    # the default: the two layers that water reaches within the support (deeper ones have no
    # source and stay at zero, where the ghosts, 7 dx above, reach it)
    plain = Physics(mdbc=0, suction=1, wall_repulsion=0)
    store, walls, _ = linear_field_store(plain, grad, tilt)
    sweep(store, plain)
    seen = under & (store.z >= -1.5 * phys.dx)
    miss = np.max(np.abs(store.p[seen] - field_at(store.x[seen], store.z[seen])))
    # what it misses is the normal gradient's departure from gravity's (a tangential gradient
    # cancels in its Shepard mean over a flat bed)
    dev = abs(grad[1] + phys.rho0 * 9.81)
    if dev == 0.0:
        # rho g with rho within 0.6 % of rho0, and the Shepard mean's offset: small, not round-off
        assert miss <= 0.2 * phys.rho0 * 9.81 * phys.dx
    else:
        assert miss >= 0.5 * dev * phys.dx


@pytest.mark.parametrize("excess", [-2.0, 1.0, 3.5], ids=["impinging", "centripetal", "suction"])
@pytest.mark.parametrize("tilt", [0.0, 0.2], ids=["lattice", "jittered"])
def test_normal_departure_from_hydrostatics_is_bounded(excess, tilt):
    """A field whose departure from hydrostatics changes towards the wall, dp/dz = (excess - 1)
    rho g: rising into it faster than hydrostatically (falling water striking a bed), or
    falling towards it (water turning over a convex crest, a suction). Carried unbounded, the
    deeper dummies (up to 7 dx past the ghost) would take seven times the sources' spread;
    each takes its sources' hydrostatic values at it as bounds. So under the water's middle
    every dummy lies between the linear field (exclusive: the bound binds in every layer) and
    the field at its ghost carried down hydrostatically (the ghost's sources below and above it
    reach past that value: within 2 % of rho g times the offset, rho within 2 % of rho0)."""
    phys = Physics(mdbc=1, suction=1, wall_repulsion=0)
    rho_g = phys.rho0 * 9.81
    grad = (0.0, (excess - 1.0) * rho_g)
    store, walls, field_at = linear_field_store(phys, grad, tilt)
    sweep(store, phys)
    under = walls & (np.abs(store.x) <= 4 * phys.dx)
    pb, zb = store.p[under], store.z[under]
    exact = field_at(store.x[under], zb)
    zg = store.ghost[: store.n][under, 1]
    carried = field_at(store.x[under], zg) + rho_g * (zg - zb)
    slack = 0.02 * rho_g * (zg - zb)
    if excess < 0:   # rising into the wall: held below the field
        assert np.all(pb < exact - 0.5 * rho_g * phys.dx)
        assert np.all(pb >= carried - slack)
    else:            # falling towards it: held above
        assert np.all(pb > exact + 0.5 * abs(excess) * rho_g * phys.dx)
        assert np.all(pb <= carried + slack)


def test_ghost_without_water_falls_back_to_the_default():
    """A dummy whose ghost has no water in reach, or too little for a regular system, takes the
    hydrostatic extrapolation: bitwise the default's value."""
    phys = Physics(mdbc=1)
    rng = np.random.default_rng(3)
    store = random_scene(rng, phys)
    n = store.n
    walls = np.isin(store.kinds, (WALL, WALL_FIRST))
    store.ghost[:n] = 0.0
    store.ghost[:n][walls] = (-50.0, -50.0, 0.0)     # far from all water, inside the grid's reach or not
    a = store.copy()
    sweep(a, phys)
    b = store.copy()
    sweep(b, Physics(mdbc=0))
    np.testing.assert_array_equal(a.state[:n], b.state[:n])
    np.testing.assert_array_equal(a.rates[:n], b.rates[:n])


def dummies_of(name, resolution, effects=None, **values):
    sc = weirsph.load_scene(name, resolution=resolution, effects=effects or {"mdbc": True}, **values)
    sim = weirsph.Simulation(weirsph.compile_scene(sc))
    s = sim.store
    walls = np.flatnonzero((s.kinds == WALL) | (s.kinds == WALL_FIRST))
    return sim, s, walls


def test_tank_ghosts_mirror_across_the_faces():
    """The tank's walls: every dummy (k + 1/2) dx inside a flat face has its ghost (k + 1/2) dx
    outside it, on the normal; the corners' through the corner; all in the water's region."""
    sim, s, walls = dummies_of("hydrostatic_tank", 10)
    dx = sim.c.dx
    g = s.ghost[walls]
    off = np.hypot(g[:, 0] - s.x[walls], g[:, 1] - s.z[walls]) / dx
    # flat faces: offsets 1, 3, 5, 7 dx (layers k = 0..3); corners: sqrt(2) times those and mixes
    flat = np.isclose(off, np.round(off)) & (np.round(off) % 2 == 1)
    assert flat.mean() > 0.8
    assert set(np.round(off[flat]).astype(int)) == {1, 3, 5, 7}
    # every ghost lies outside the solids (in the open domain), and the mid-point on a face
    region = weirsph.compile.solid_region(sim.c.scene)
    import shapely
    assert not shapely.contains_xy(region, g[:, 0], g[:, 1]).any()
    mid = 0.5 * (g[:, :2] + np.column_stack([s.x[walls], s.z[walls]]))
    assert np.all(shapely.distance(shapely.points(mid), region.boundary) < 1e-9)


def test_thin_plate_ghosts_stay_on_their_side():
    """The weir's thin plate: each face dummy (real or a ghost column beyond the plate) mirrors
    across its own face into its own side's water, at z unchanged between the bed and the crest."""
    sim, s, walls = dummies_of("sharp_crested_weir", 20)
    face = s.face[walls]
    xm = sim.plates[1][0, 0]
    g = s.ghost[walls]
    code = (face - 1) % 4 + 1
    left = (face > 0) & (code <= 2)
    right = (face > 0) & (code >= 3)
    assert left.any() and right.any()
    # (a crest dummy on the mid-plane mirrors upwards, onto it)
    assert np.all(g[left, 0] <= xm) and np.all(g[right, 0] >= xm)
    z_top = sim.plates[1][2, 0]
    bed = s.z[s.kinds == FLUID].min() - 0.5 * sim.c.dx
    # between the bed and the crest (the dummies under the bed mirror across the bed's top)
    below = left & (s.z[walls] < z_top - 4 * sim.c.dx) & (s.z[walls] > bed + 4 * sim.c.dx)
    assert below.any()
    xl = s.x[walls][left & (code == 1)].min() - 0.5 * sim.c.dx
    np.testing.assert_allclose(g[below, 1], s.z[walls][below], atol=1e-12)
    np.testing.assert_allclose(0.5 * (g[below, 0] + s.x[walls][below]), xl, atol=1e-12)


def test_ogee_ghosts_at_the_dummies_distance():
    """Along the ogee's curved crest each dummy's ghost is as far outside the wall as the dummy
    is inside it, and the segment between them is the wall's normal there."""
    sim, s, walls = dummies_of("ogee_spillway", 10)
    import shapely
    region = weirsph.compile.solid_region(sim.c.scene)
    pts = shapely.points(s.x[walls], s.z[walls])
    gp = shapely.points(s.ghost[walls][:, :2])
    crest = (s.x[walls] > 0.55) & (s.x[walls] < 0.95) & (s.z[walls] > 0.15)
    d_in = shapely.distance(pts, region.boundary)[crest]
    d_out = shapely.distance(gp, region.boundary)[crest]
    np.testing.assert_allclose(d_out, d_in, atol=1e-9)
    assert not shapely.contains_xy(region, s.ghost[walls][crest, 0], s.ghost[walls][crest, 1]).any()


def test_still_tank_with_mdbc_holds_hydrostatic_wall_pressure():
    """The compiled tank at rest: the dummies' pressure after one sweep is hydrostatic in the
    water's depth to within 0.07 rho0 g dx at every depth below 4 dx (the water's own EOS
    departure), where the default leaves the dummies' Shepard offsets."""
    sim, s, walls = dummies_of("hydrostatic_tank", 20)
    sim.step(1e-5)
    fl = s.kinds == FLUID
    dx = sim.c.dx
    top = s.z[fl].max() + 0.5 * dx
    deep = walls[s.z[walls] < top - 4 * dx]
    err = (s.p[deep] - sim.c.rho0 * 9.81 * (top - s.z[deep])) / (sim.c.rho0 * 9.81 * dx)
    assert np.max(np.abs(err)) < 0.07


def test_effect_on_only_when_asked():
    sc = weirsph.load_scene("hydrostatic_tank", resolution=10)
    assert "mdbc" not in weirsph.compile_scene(sc).effects
    sim = weirsph.Simulation(weirsph.compile_scene(sc))
    assert not sim.store.ghost[: sim.store.n].any()
    on = weirsph.compile_scene(weirsph.load_scene("hydrostatic_tank", resolution=10, effects={"mdbc": True}))
    assert "mdbc" in on.effects


# ---- the centripetal wall pressure (effects.wall_curvature)

@pytest.mark.parametrize("seed", [3, 4])
@pytest.mark.parametrize("gravity", [(0.0, -9.81), (1.7, -9.6)], ids=["g_down", "g_tilted"])
@pytest.mark.parametrize("mdbc", [0, 1], ids=["hydrostatic", "mdbc"])
def test_curvature_term_matches_reference(seed, gravity, mdbc):
    """Random curvatures on random_scene's walls: the walls' pressures and every rate as the
    reference's to 1e-10, and a change from the flat-wall extrapolation that is not round-off;
    with the mirrored condition too, whose bound takes each source's centripetal term."""
    phys = Physics(gx=gravity[0], gz=gravity[1], wall_curvature=1, mdbc=mdbc)
    rng = np.random.default_rng(seed)
    store = random_scene(rng, phys)
    n = store.n
    walls = np.isin(store.kinds, (WALL, WALL_FIRST))
    store.ghost[:n, :2] = corner_ghosts(store, phys.dx)
    store.ghost[:n, 2][walls] = rng.uniform(-1, 1, walls.sum()) / (5 * phys.dx)
    args = [store.state[:n, k].copy() for k in range(5)]
    expected = ref.force_sweep(*args, store.m[:n].copy(), store.kind[:n].copy(), **phys.ref_kwargs(),
                               ghost=store.ghost[:n].copy())
    flat = store.copy()
    sweep(store, phys)
    sweep(flat, Physics(gx=gravity[0], gz=gravity[1], mdbc=mdbc))
    scale = np.sqrt(np.mean(expected["p"][walls] ** 2))
    assert np.max(np.abs(store.p[walls] - expected["p"][walls])) <= TOL * scale
    fluid = store.kinds == FLUID
    for k in range(5):
        ex = expected["rates"][fluid][:, k]
        assert np.max(np.abs(store.rates[:n][fluid][:, k] - ex)) <= TOL * max(np.sqrt(np.mean(ex**2)), 1e-30)
    assert np.max(np.abs(store.p[walls] - flat.p[walls])) > 1e-3 * scale


def vortex_around_disc(phys, radius, circulation):
    """Water on rings r = R + (k + 1/2) dx around a disc of radius R, in the potential vortex
    u_t = G / (2 pi r) with its exact pressure p(r) = p_inf - rho0 G^2 / (8 pi^2 r^2) (no
    gravity; density through the EOS); four dummy rings r = R - (k + 1/2) dx inside the disc, each
    mirrored across the disc's face, curvature 1/R.  Returns the store, the walls' mask and p(r)."""
    dx, rho0, c0 = phys.dx, phys.rho0, phys.c0
    p_inf = 2.0e4

    def exact(r):
        return p_inf - rho0 * circulation**2 / (8 * math.pi**2 * r**2)

    def ring(r):
        m = max(8, int(round(2 * math.pi * r / dx)))
        a = 2 * math.pi * (np.arange(m) + 0.5) / m
        return r * np.cos(a), r * np.sin(a), a

    store = ParticleStore(256)
    for k in range(10):
        r = radius + (k + 0.5) * dx
        x, z, a = ring(r)
        ut = circulation / (2 * math.pi * r)
        rho = np.empty_like(x)
        core.eos_density(np.full(x.size, exact(r)), rho0, c0, rho)
        store.add(x, z, -ut * np.sin(a), ut * np.cos(a), rho, rho * dx * dx, FLUID)
    for k in range(4):
        r = radius - (k + 0.5) * dx
        x, z, a = ring(r)
        rows = store.add(x, z, 0.0, 0.0, rho0, rho0 * dx * dx, WALL_FIRST if k == 0 else WALL)
        rg = radius + (k + 0.5) * dx
        store.ghost[rows, 0] = rg * np.cos(a)
        store.ghost[rows, 1] = rg * np.sin(a)
        store.ghost[rows, 2] = 1.0 / radius
    walls = np.isin(store.kinds, (WALL, WALL_FIRST))
    return store, walls, exact


def test_centripetal_wall_pressure_around_a_disc():
    """Water circling a disc (a convex wall) in a potential vortex: the dummies seen by the water
    (the two outer rings) hold the vortex's own pressure at their radius at least four times
    closer with the centripetal term than the flat-wall extrapolation does, which misses the
    whole of the vortex's pressure change across the rings (151 Pa here; 33 Pa with the term;
    the mirrored condition, bounded by its sources' values, 151 Pa)."""
    phys = Physics(gx=0.0, gz=0.0, wall_repulsion=0, suction=1)
    R, G = 0.2, 1.0      # u_t = 0.8 m/s at the wall: u_t^2/R = 3.2 m/s^2
    errors = {}
    for name, kw in (("flat", {}), ("curvature", {"wall_curvature": 1}), ("mdbc", {"mdbc": 1})):
        p = Physics(gx=0.0, gz=0.0, wall_repulsion=0, suction=1, **kw)
        store, walls, exact = vortex_around_disc(p, R, G)
        sweep(store, p)
        r = np.hypot(store.x, store.z)
        seen = walls & (r > R - 2 * phys.dx)
        errors[name] = np.max(np.abs(store.p[seen] - exact(r[seen])))
    drop = exact(R + 0.5 * phys.dx) - exact(R - 1.5 * phys.dx)   # the vortex's pressure change over 2 dx
    assert errors["flat"] > 0.5 * abs(drop)
    assert errors["curvature"] < 0.25 * errors["flat"]
    # the mirrored condition's departure from the sources' values is bounded by their range, and
    # the vortex's drop towards the disc lies below it: no better than the flat extrapolation
    # here (the centripetal term is the convex wall's), and no worse
    assert errors["mdbc"] <= errors["flat"] * (1 + 1e-9)
    assert errors["mdbc"] >= 0.9 * errors["flat"]


def test_face_curvature_of_a_circle_a_line_and_a_corner():
    """face_curvature on shapely faces: 1/R on a circle seen from outside, -1/R from inside, zero
    on a straight face and at a square's corner."""
    import shapely
    from weirsph.compile import face_curvature, nearest_on
    dx = 0.01
    R = 0.2
    a = np.linspace(0, 2 * math.pi, 721)[:-1]
    circle = shapely.LinearRing(np.column_stack([R * np.cos(a), R * np.sin(a)]))
    t = np.linspace(0.1, 6.0, 25)
    outside = np.column_stack([(R + 0.015) * np.cos(t), (R + 0.015) * np.sin(t)])
    inside = np.column_stack([(R - 0.015) * np.cos(t), (R - 0.015) * np.sin(t)])
    # the dummy is on the solid's side: outside the circle for a basin, inside for a disc
    for pts, sign in ((inside, 1.0), (outside, -1.0)):
        foot = nearest_on(pts, circle)
        k = face_curvature(foot, foot - pts, circle, dx)
        # the circle is a 720-gon: its curvature sits at its vertices, which the stencil of
        # +-dx (about 6 edges) averages to within half a per cent
        np.testing.assert_allclose(k, sign / R, rtol=1e-2)
    square = shapely.box(0.0, 0.0, 1.0, 1.0).exterior
    dummies = np.array([[0.5, -0.015], [-0.015, 0.3], [-0.01, -0.01], [1.005, 1.005]])
    foot = nearest_on(dummies, square)
    np.testing.assert_array_equal(face_curvature(foot, foot - dummies, square, dx), 0.0)


def test_ogee_crest_curvature_is_the_wes_profile_s():
    """The ogee's dummies mirrored onto the WES crest's downstream curve z = -x^1.85/(2 Hd^0.85):
    their curvature within 4 % of the curve's own, z''/(1 + z'^2)^1.5, from x = 0.2 to 0.8 Hd (the
    drawn curve's chords are a few mm; the stencil of +- 2 dx averages their vertices)."""
    sim, s, walls = dummies_of("ogee_spillway", 20, effects={"wall_curvature": True})
    wall = next(w for w in sim.c.scene["wall"] if w.get("shape") == "ogee")
    hd, (xc, zc) = float(wall["design_head"]), wall["crest"]
    g = s.ghost[walls]
    foot = 0.5 * (g[:, :2] + np.column_stack([s.x[walls], s.z[walls]]))
    xr = (foot[:, 0] - xc) / hd
    on = (xr > 0.2) & (xr < 0.8) & (foot[:, 1] > zc - 0.5 * hd)
    assert on.sum() >= 10
    X = foot[on, 0] - xc
    d1 = -1.85 * X**0.85 / (2 * hd**0.85)
    d2 = -1.85 * 0.85 * X**-0.15 / (2 * hd**0.85)
    kappa = np.abs(d2) / (1 + d1**2) ** 1.5
    np.testing.assert_allclose(g[on, 2], kappa, rtol=0.04)


@pytest.mark.parametrize("name", ["hydrostatic_tank", "sloped_tank"])
def test_curvature_term_leaves_flat_walls_bitwise(name):
    """Tanks whose faces are flat (the slope's ends are corners): every dummy's curvature is
    zero and twenty steps with the centripetal term are bit for bit the default's."""
    runs = []
    for on in (False, True):
        sc = weirsph.load_scene(name, resolution=10, effects={"wall_curvature": on})
        sim = weirsph.Simulation(weirsph.compile_scene(sc))
        for _ in range(20):
            sim.step(1.0)
        runs.append(sim)
    a, b = runs
    assert "wall_curvature" in b.c.effects
    walls = np.isin(b.store.kinds, (WALL, WALL_FIRST))
    assert not b.store.ghost[: b.store.n, 2][walls].any()
    np.testing.assert_array_equal(a.store.state[: a.store.n], b.store.state[: b.store.n])
