"""``core.force_sweep`` (EOS, dummy-wall pressure and every fluid rate, METHOD §1-4) against
the brute-force NumPy reference, and the conservation and hydrostatic properties it must have."""

import math

import numpy as np
import pytest

import reference as ref
from helpers import KAPPA, Physics, grid_around, hydrostatic_block, random_scene, require_omp_threads, sweep
from weirsph import core
from weirsph.particles import FLUID, INFLOW, OUTFLOW, WALL, WALL_FIRST

TOL = 1e-10
STATE_COLS = ("x", "z", "u", "w", "rho")
AUX_COLS = ("p", "c", "vol", "half_rho_c2", "phi")


def reference_of(store, phys):
    n = store.n
    x, z, u, w, rho = (store.state[:n, k].copy() for k in range(5))
    return ref.force_sweep(x, z, u, w, rho, store.m[:n].copy(), store.kind[:n].copy(), **phys.ref_kwargs())


def assert_close_columns(actual, expected, names, rows=None):
    """|actual - expected| <= TOL * (RMS of the expected column) for every column."""
    for k, name in enumerate(names):
        a = actual[:, k] if rows is None else actual[rows, k]
        e = expected[:, k] if rows is None else expected[rows, k]
        scale = math.sqrt(np.mean(e**2))
        if scale == 0.0:
            assert np.all(a == 0.0), name
            continue
        err = np.max(np.abs(a - e)) / scale
        assert err <= TOL, f"{name}: max error {err:.3e} of its RMS {scale:.3e}"


@pytest.fixture
def threads():
    """Restore the OpenMP thread count after a test that changes it."""
    before = core.threads(0)
    yield
    core.threads(before)


def scene_with_garbage_walls(seed, phys):
    """random_scene, with nonsense density and velocity on the dummies (the sweep must reset them)."""
    rng = np.random.default_rng(seed)
    store = random_scene(rng, phys)
    walls = np.isin(store.kinds, (WALL, WALL_FIRST))
    store.state[: store.n, 2][walls] = rng.normal(0, 3, walls.sum())
    store.state[: store.n, 3][walls] = rng.normal(0, 3, walls.sum())
    store.state[: store.n, 4][walls] = phys.rho0 * rng.uniform(0.5, 1.5, walls.sum())
    return store


@pytest.mark.parametrize("gravity", [(0.0, -9.81), (1.7, -9.6)], ids=["g_down", "g_tilted"])
@pytest.mark.parametrize("correction", [1.0, 0.0], ids=["corr", "nocorr"])
@pytest.mark.parametrize("repulsion", [1, 0], ids=["rep", "norep"])
@pytest.mark.parametrize("seed", [3, 4])
@pytest.mark.parametrize("inflow", [0, 1], ids=["noinflow", "inflow"])
def test_sweep_matches_reference(gravity, correction, repulsion, seed, inflow):
    phys = Physics(gx=gravity[0], gz=gravity[1], correction=correction, wall_repulsion=repulsion, inflow=inflow)
    store = scene_with_garbage_walls(seed, phys)
    expected = reference_of(store, phys)
    n = store.n
    x0 = store.state[:n, :2].copy()
    status, _ = sweep(store, phys)
    assert status == 0
    # state after the sweep: positions untouched, walls reset (METHOD §4)
    np.testing.assert_array_equal(store.state[:n, :2], x0)
    exp_state = np.column_stack([x0[:, 0], x0[:, 1], expected["u"], expected["w"], expected["rho"]])
    assert_close_columns(store.state[:n], exp_state, STATE_COLS)
    exp_aux = np.column_stack([expected[k] for k in AUX_COLS])
    assert_close_columns(store.aux[:n], exp_aux, AUX_COLS)
    assert_close_columns(store.rates[:n], expected["rates"], ("dx/dt", "dz/dt", "du/dt", "dw/dt", "drho/dt"))


@pytest.mark.parametrize("gravity", [(0.0, -9.81), (1.7, -9.6)], ids=["g_down", "g_tilted"])
@pytest.mark.parametrize("seed", [3, 4])
def test_sweep_with_laminar_viscosity_matches_reference(gravity, seed):
    """The viscous term and the no-slip dummy velocities against the NumPy reference, on
    the random particle set with moving fluid; and the term is really there (not vacuous)."""
    phys = Physics(gx=gravity[0], gz=gravity[1], nu=0.05)
    store = scene_with_garbage_walls(seed, phys)
    expected = reference_of(store, phys)
    n = store.n
    x0 = store.state[:n, :2].copy()
    status, _ = sweep(store, phys)
    assert status == 0
    exp_state = np.column_stack([x0[:, 0], x0[:, 1], expected["u"], expected["w"], expected["rho"]])
    assert_close_columns(store.state[:n], exp_state, STATE_COLS)
    assert_close_columns(store.rates[:n], expected["rates"], ("dx/dt", "dz/dt", "du/dt", "dw/dt", "drho/dt"))
    visc = expected["parts"]["viscosity"]
    assert np.abs(visc).max() > 1e-3 * np.abs(expected["rates"][:, 2:4]).max()
    walls = (store.kinds == WALL) | (store.kinds == WALL_FIRST)
    assert np.abs(store.u[walls]).max() > 0  # the dummies carry a no-slip velocity


@pytest.mark.parametrize("seed", [3, 4])
def test_sweep_with_wall_suction_matches_reference(seed):
    """wall_suction: the dummies keep the extrapolated pressure below zero, the reference's
    unclipped one, and the rates follow; on the random set (densities +-1 % of rho0) some
    dummies' pressure is below zero with it and none without (the clip is really skipped)."""
    phys = Physics(suction=1)
    store = scene_with_garbage_walls(seed, phys)
    plain = store.copy()
    expected = reference_of(store, phys)
    n = store.n
    status, _ = sweep(store, phys)
    assert status == 0
    exp_aux = np.column_stack([expected[k] for k in AUX_COLS])
    assert_close_columns(store.aux[:n], exp_aux, AUX_COLS)
    assert_close_columns(store.rates[:n], expected["rates"], ("dx/dt", "dz/dt", "du/dt", "dw/dt", "drho/dt"))
    walls = (store.kinds == WALL) | (store.kinds == WALL_FIRST)
    assert (store.p[walls] < 0).sum() >= 3
    sweep(plain, Physics())
    assert (plain.p[walls] >= 0).all()


def test_scene_exercises_every_branch():
    """The random scene really tests what test_sweep_matches_reference claims: clipped and
    unclipped wall pressures, dummies with no fluid source, dummies that see only inflow
    (which is not a source), active repulsion, and a visible effect of each switch."""
    phys = Physics()
    store = random_scene(np.random.default_rng(3), phys)
    kind = store.kinds
    walls = np.isin(kind, (WALL, WALL_FIRST))
    r = reference_of(store, phys)
    assert np.sum(walls & (r["p"] > 0)) > 10
    assert np.sum(walls & (r["p"] == 0)) > 10
    # a dummy with inflow neighbours only: p = 0, rho = rho0 (inflow is not a fluid source)
    x, z = store.x, store.z
    support = KAPPA * phys.dx
    dist = np.hypot(x[:, None] - x[None, :], z[:, None] - z[None, :])
    near = dist < support
    sees_inflow = (near & (kind[None, :] == INFLOW)).any(axis=1)
    sees_source = (near & np.isin(kind, (FLUID, OUTFLOW))[None, :]).any(axis=1)
    only_inflow = walls & sees_inflow & ~sees_source
    assert only_inflow.sum() >= 1
    sees_outflow_only = walls & (near & (kind[None, :] == OUTFLOW)).any(axis=1) & ~(near & (kind[None, :] == FLUID)).any(axis=1)
    assert sees_outflow_only.sum() >= 1
    status, _ = sweep(store, phys)
    assert status == 0
    assert np.all(store.p[only_inflow] == 0.0) and np.all(store.rho[only_inflow] == phys.rho0)
    assert np.all(store.p[sees_outflow_only] > 0.0)  # outflow is a source
    # repulsion acts on some fluid particles
    assert np.count_nonzero(np.any(r["parts"]["repulsion"] != 0, axis=1)) >= 5
    # each switch changes the rates far beyond the comparison tolerance
    base = store.rates[: store.n].copy()
    for change in ({"correction": 0.0}, {"wall_repulsion": 0}):
        other = Physics(**{**phys.__dict__, **change})
        s2 = random_scene(np.random.default_rng(3), phys)
        assert sweep(s2, other)[0] == 0
        diff = np.abs(s2.rates[: s2.n] - base).max(axis=0)
        scale = np.sqrt(np.mean(base**2, axis=0))
        assert np.max(diff / np.where(scale > 0, scale, 1)) > 1e3 * TOL


def test_repulsion_only_on_fluid_near_first_layer():
    """Switching the repulsion changes du/dt by exactly D * sum over first-layer dummies
    closer than dx, and leaves every other rate and every other particle bitwise alone."""
    phys = Physics()
    on = random_scene(np.random.default_rng(8), phys)
    off = on.copy()
    assert sweep(on, phys)[0] == 0
    assert sweep(off, Physics(wall_repulsion=0))[0] == 0
    n = on.n
    r = reference_of(on, phys)
    acted = np.any(r["parts"]["repulsion"] != 0, axis=1)
    assert acted.sum() >= 5
    np.testing.assert_array_equal(on.rates[:n][~acted], off.rates[:n][~acted])
    np.testing.assert_array_equal(on.rates[:n, [0, 1, 4]], off.rates[:n, [0, 1, 4]])
    delta = on.rates[:n, 2:4] - off.rates[:n, 2:4]
    want = phys.repulsion_d * r["parts"]["repulsion"]
    assert np.max(np.abs(delta - want)) <= TOL * np.max(np.abs(want))
    # the push is away from the wall: the bed is at z = 0 and the left wall at x = 0
    assert np.all(delta[acted] @ np.array([1.0, 1.0]) > 0)


@pytest.mark.parametrize("cell_factor", [1.0, 1.5])
def test_independent_of_particle_order_and_grid(cell_factor):
    """Shuffling the particles and moving/enlarging the cell grid changes only round-off."""
    phys = Physics()
    store = random_scene(np.random.default_rng(9), phys)
    n = store.n
    perm = np.random.default_rng(10).permutation(n)
    shuffled = store.copy()
    for name in ("state", "m", "kind"):
        getattr(shuffled, name)[:n] = getattr(store, name)[:n][perm]
    assert sweep(store, phys)[0] == 0
    grid = grid_around(shuffled.x, shuffled.z, cell_factor * KAPPA * phys.dx, pad=2.3 * phys.dx)
    assert sweep(shuffled, phys, grid)[0] == 0
    assert_close_columns(shuffled.rates[:n], store.rates[:n][perm], ("dx/dt", "dz/dt", "du/dt", "dw/dt", "drho/dt"))
    assert_close_columns(shuffled.aux[:n], store.aux[:n][perm], AUX_COLS)


def test_threads_bitwise_identical(threads):
    """One and two OpenMP threads give bitwise-identical sweeps (each particle gathers its own sum)."""
    require_omp_threads(2)
    phys = Physics()
    base = random_scene(np.random.default_rng(12), phys, nx=24, nz=14)
    results = []
    for k in (1, 2, 1):
        got = core.threads(k)
        assert got == k
        store = base.copy()
        status, cell_start = sweep(store, phys)
        assert status == 0
        results.append((store, cell_start))
    (a, ca), (b, cb), (c, cc) = results
    n = base.n
    for name in ("state", "aux", "rates", "cell_of", "order"):
        x, y, w = (getattr(s, name)[:n] for s in (a, b, c))
        assert x.tobytes() == y.tobytes() == w.tobytes(), name
    assert ca.tobytes() == cb.tobytes() == cc.tobytes()


def test_particle_outside_grid_is_reported():
    phys = Physics()
    store = random_scene(np.random.default_rng(13), phys)
    grid = grid_around(store.x, store.z, KAPPA * phys.dx)
    store.state[41, 0] = grid.xmin + grid.ncx * grid.cell_size + 0.1 * phys.dx
    status, _ = sweep(store, phys, grid)
    assert status == 42


def test_linear_and_angular_momentum_conserved():
    """Fluid only, zero gravity: the Hu & Adams forces are equal, opposite and central, so
    sum_i m_i du_i/dt = 0 and sum_i m_i x_i x du_i/dt = 0 to round-off."""
    phys = Physics(gx=0.0, gz=0.0)
    store = random_scene(np.random.default_rng(14), phys, nx=16, nz=16, jitter=0.35, buffers=False)
    keep = store.kinds == FLUID
    fluid_only = type(store)(64)
    fluid_only.add(*(store.state[: store.n][keep].T), store.m[: store.n][keep], FLUID)
    s = fluid_only
    # stronger pressure contrasts than the 1 % of random_scene
    s.state[: s.n, 4] = phys.rho0 * np.random.default_rng(15).uniform(0.97, 1.03, s.n)
    assert sweep(s, phys)[0] == 0
    n = s.n
    m = s.m[:n]
    ax, az = s.rates[:n, 2], s.rates[:n, 3]
    fx, fz = m * ax, m * az
    scale = np.sum(np.hypot(fx, fz))
    assert scale > 0
    assert abs(fx.sum()) < 1e-13 * scale
    assert abs(fz.sum()) < 1e-13 * scale
    x, z = s.x - s.x.mean(), s.z - s.z.mean()
    torque = x * fz - z * fx
    assert abs(torque.sum()) < 1e-13 * np.sum(np.abs(torque))


@pytest.mark.parametrize("c0_factor", [10.0, 20.0])
def test_hydrostatic_correction_removes_diffusion(c0_factor):
    """On the exact hydrostatic state (dp/dz = -rho g, rho = rho0 (1 + 6 g (H - z)/c0^2)^(1/6)
    for Tait, zero velocity) the diffusion with Pi_ij is < 1e-3 of Ferrari's original for
    every interior particle (drho/dt is the diffusion alone at rest).  c0 = factor sqrt(2 g H)."""
    dx, nz, nx = 0.02, 20, 24
    depth = nz * dx
    c0 = c0_factor * math.sqrt(2 * 9.81 * depth)
    rates = {}
    drho = {}
    for corr in (0.0, 1.0):
        phys = Physics(dx=dx, c0=c0, correction=corr, wall_repulsion=0)
        store = hydrostatic_block(phys, nx, nz, balanced=True)
        expected = reference_of(store, phys)
        assert sweep(store, phys)[0] == 0
        # the lattice has pairs at exactly 3 dx: core and reference must treat them alike.
        # With the correction every pair term (rho_i - rho_j + Pi_ij) cancels to ~1e-6 of
        # rho_i - rho_j, so drho/dt is compared on the scale of the uncorrected diffusion
        # (the size of the terms summed), not on its own cancelled size.
        assert_close_columns(store.rates[: store.n, :4], expected["rates"][:, :4], ("dx/dt", "dz/dt", "du/dt", "dw/dt"))
        drho[corr] = (store.rates[: store.n, 4].copy(), expected["rates"][:, 4])
        x, z = store.x, store.z
        inner = (x > KAPPA * dx) & (x < nx * dx - KAPPA * dx) & (z > KAPPA * dx) & (z < depth - KAPPA * dx)
        assert inner.sum() > 100
        rates[corr] = store.rates[: store.n, 4][inner]
    diffusion_scale = math.sqrt(np.mean(drho[0.0][1] ** 2))
    for corr in (0.0, 1.0):
        got, want = drho[corr]
        assert np.max(np.abs(got - want)) <= TOL * diffusion_scale
    plain = np.abs(rates[0.0])
    corrected = np.abs(rates[1.0])
    assert plain.min() > 0  # Ferrari's diffusion does act on the hydrostatic state
    assert corrected.max() < 1e-3 * plain.min()


def test_inflow_extrapolation_is_exercised():
    """With the inflow switch, buffer particles near fluid take the extrapolated pressure
    (METHOD §5), others keep their EOS pressure; without it all keep the EOS pressure."""
    out = {}
    for inflow in (0, 1):
        phys = Physics(inflow=inflow)
        store = scene_with_garbage_walls(3, phys)
        sweep(store, phys)
        out[inflow] = store.aux[: store.n, 0].copy(), store.kinds.copy()
    (p0, kind), (p1, _) = out[0], out[1]
    buf = kind == INFLOW
    assert buf.sum() >= 2
    changed = np.abs(p1[buf] - p0[buf]) > 1e-6 * np.abs(p0[buf]).max()
    assert changed.any()
    np.testing.assert_array_equal(p1[~buf], p0[~buf])
