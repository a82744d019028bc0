"""The eddy-viscosity turbulence closure (fortran/turbulence.f90, weirsph.effects.turbulence):
its sums against the NumPy reference on random particle sets, the strain rate exact in a
linear flow, exact momentum conservation with free-slip walls, the shear mode's decay under a
constant eddy viscosity, the step limit, and the scene keys."""

from __future__ import annotations

import math

import numpy as np
import pytest

import reference as ref
from helpers import Physics, grid_around, random_scene, require_omp_threads, sweep
import weirsph
from weirsph import core
from weirsph.particles import FLUID, WALL, WALL_FIRST, ParticleStore
from weirsph.scene import SceneError

DX = 0.02
#: the three closures as the core's record takes them (effects/turbulence.py: eddy_record)
MODELS = {
    "sps": dict(eddy_length=0.12 * DX, eddy_ci=0.0066),
    "mixing_length": dict(eddy_length=0.5 * DX, eddy_kappa=0.41),
    "constant": dict(eddy_nu0=1e-3),
}


def reference_of(store, phys):
    n = store.n
    x, z, u, w, rho = (store.state[:n, k].copy() for k in range(5))
    return ref.force_sweep(x, z, u, w, rho, store.m[:n].copy(), store.kind[:n].copy(), **phys.ref_kwargs())


def closure_part(store, phys):
    """The closure's share of du/dt, dw/dt as the core sums it: the rates with it less those
    without it, on copies of the same store."""
    on, off = store.copy(), store.copy()
    assert sweep(on, phys)[0] == 0
    assert sweep(off, Physics(**{**vars(phys), "turbulence": 0}))[0] == 0
    return on, on.rates[: on.n, 2:4] - off.rates[: off.n, 2:4]


@pytest.fixture
def threads():
    before = core.threads(0)
    yield
    core.threads(before)


@pytest.mark.parametrize("model", sorted(MODELS))
@pytest.mark.parametrize("seed", [3, 8])
@pytest.mark.parametrize("inflow", [0, 1], ids=["noinflow", "inflow"])
def test_closure_matches_reference(model, seed, inflow):
    """nu_t, q and the closure's accelerations of every particle against the brute-force
    reference, on a jittered block with a bed, a side wall and both buffers; the closure's own
    share within 1e-10 of its RMS (not only of the total rates')."""
    phys = Physics(dx=DX, inflow=inflow, turbulence=1, **MODELS[model])
    store = random_scene(np.random.default_rng(seed), phys)
    expected = reference_of(store, phys)
    on, part = closure_part(store, phys)
    n = store.n
    fl = store.kind[:n] == FLUID
    exp_part = expected["parts"]["turbulence"]
    scale = math.sqrt(np.mean(exp_part[fl] ** 2))
    assert scale > 1e-3 * math.sqrt(np.mean(expected["rates"][fl, 2:4] ** 2)), "the closure must act in this test"
    assert np.abs(part - exp_part).max() <= 1e-10 * scale
    fields = on.eddy_fields()
    nu = fields[:, 0]
    assert np.abs(nu - expected["nu_t"]).max() <= 1e-12 * np.abs(expected["nu_t"]).max()
    q = fields[:, 1]
    if model == "sps":
        assert expected["q"].max() > 0
        assert np.abs(q - expected["q"]).max() <= 1e-12 * expected["q"].max()
    else:
        assert np.all(q == 0.0)
    # the full rates too, every column
    for k in range(5):
        e = expected["rates"][:, k]
        s = math.sqrt(np.mean(e**2))
        assert np.abs(on.rates[:n, k] - e).max() <= 1e-10 * max(s, 1e-300), k


@pytest.mark.parametrize("model", sorted(MODELS))
@pytest.mark.parametrize("seed", [4, 9])
def test_wall_function_matches_reference(model, seed):
    """The log-law wall function (wall_roughness ks > 0) against the reference: the closure's
    share with the bed shear of every particle near the bed and the side wall, within 1e-10 of
    its RMS, and the bed shear's own share large enough to be seen in it."""
    phys = Physics(dx=DX, inflow=1, turbulence=1, wall_roughness=0.5 * DX, wall_kappa=0.41, **MODELS[model])
    store = random_scene(np.random.default_rng(seed), phys)
    expected = reference_of(store, phys)
    _, part = closure_part(store, phys)
    fl = store.kind[: store.n] == FLUID
    exp_part = expected["parts"]["turbulence"]
    scale = math.sqrt(np.mean(exp_part[fl] ** 2))
    assert np.abs(part - exp_part).max() <= 1e-10 * scale
    free_slip = reference_of(store, Physics(**{**vars(phys), "wall_roughness": 0.0}))["parts"]["turbulence"]
    assert math.sqrt(np.mean((exp_part - free_slip)[fl] ** 2)) > 1e-3 * scale, "the bed shear must act in this test"


@pytest.mark.parametrize("seed", [5, 12])
def test_held_columns_hold_the_closures_acceleration(seed):
    """With turbulence_held a sweep's rates are the same bits as without it, and the work
    array's held columns (ParticleStore.eddy_fields, in the store's order) hold each water
    particle's closure acceleration, bed shear included, within 1e-12 of its RMS."""
    phys = Physics(dx=DX, inflow=1, turbulence=1, wall_roughness=0.5 * DX, wall_kappa=0.41, **MODELS["sps"])
    store = random_scene(np.random.default_rng(seed), phys)
    held = Physics(**{**vars(phys), "turbulence_held": 1})
    on, part = closure_part(store, held)
    plain = store.copy()
    assert sweep(plain, phys)[0] == 0
    np.testing.assert_array_equal(on.rates[: on.n], plain.rates[: plain.n])
    fl = store.kind[: store.n] == FLUID
    kept = on.eddy_fields()[:, core.N_TURB - 3: core.N_TURB - 1]
    scale = math.sqrt(np.mean(part[fl] ** 2))
    assert np.abs(kept[fl] - part[fl]).max() <= 1e-12 * scale
    # and the held nu_t is the walk's, particle by particle
    np.testing.assert_array_equal(on.eddy_fields()[fl, core.N_TURB - 1], on.eddy_fields()[fl, 0])


@pytest.mark.parametrize("layers", [1, 3])
def test_closure_matches_reference_across_a_thin_plate(layers):
    """The closure's walks through the lists of visible neighbours near a thin plate (the
    blocks elsewhere) against the reference with the plate's visibility, on jittered water on
    both sides of the plate and over its crest."""
    from test_thin_plates import DX as PLATE_DX, divided_tank, physics_of

    c = weirsph.compile_scene(divided_tank(layers, crest=0.2, over=True))
    s = c.store.copy()
    rng = np.random.default_rng(20 + layers)
    fl = np.flatnonzero(s.kinds == FLUID)
    s.state[fl, 0] += rng.uniform(-0.25, 0.25, fl.size) * PLATE_DX
    s.state[fl, 1] += rng.uniform(-0.25, 0.25, fl.size) * PLATE_DX
    s.state[fl, 2] = rng.uniform(-0.5, 0.5, fl.size)
    s.state[fl, 3] = rng.uniform(-0.5, 0.5, fl.size)
    phys = physics_of(c)
    phys.turbulence, phys.eddy_length, phys.eddy_ci = 1, 0.12 * PLATE_DX, 0.0066
    phys.wall_roughness, phys.wall_kappa = 0.5 * PLATE_DX, 0.41  # the wall function through the lists too
    n = s.n
    args = [s.state[:n, k].copy() for k in range(5)] + [s.m[:n].copy(), s.kind[:n].copy()]
    expected = ref.force_sweep(*args, face=s.face[:n].copy(), **phys.ref_kwargs())
    on, part = closure_part(s, phys)
    exp_part = expected["parts"]["turbulence"]
    scale = math.sqrt(np.mean(exp_part[fl] ** 2))
    assert scale > 0
    assert np.abs(part - exp_part).max() <= 1e-10 * scale
    np.testing.assert_allclose(on.eddy_fields()[:, 0], expected["nu_t"], rtol=0, atol=1e-12 * expected["nu_t"].max())


def lattice_with_bed(nx=16, nz=10, jitter=0.0, seed=0):
    """Water on the lattice (i dx, k dx), k >= 1, over a bed of four dummy layers (z <= 0):
    the bed's face at z = dx/2."""
    rng = np.random.default_rng(seed)
    ii, kk = np.meshgrid(np.arange(nx), np.arange(1, nz + 1), indexing="ij")
    x = (ii.ravel() + rng.uniform(-jitter, jitter, ii.size)) * DX
    z = (kk.ravel() + rng.uniform(-jitter, jitter, ii.size)) * DX
    store = ParticleStore(64)
    store.add(x, z, 0.0, 0.0, 1000.0, 1000.0 * DX * DX, FLUID)
    cols = np.arange(-3, nx + 3) * DX
    for layer in range(4):
        store.add(cols, np.full(cols.size, -layer * DX), 0.0, 0.0, 1000.0, 1000.0 * DX * DX,
                  WALL_FIRST if layer == 0 else WALL)
    return store


@pytest.mark.parametrize("jitter", [0.0, 0.25])
def test_strain_rate_exact_in_uniform_shear(jitter):
    """In u = U + gamma z, w = 0 the strain rate is |S| = |gamma| everywhere, so the SPS closure's
    nu_t is exactly (Cs dx)^2 |gamma| and q = (2/3) C_I dx^2 gamma^2 at every particle, the
    bed's row, the free surface's and the block's ends included (the renormalised gradient is
    exact for a linear field); a rigid rotation has no strain (nu_t = 0)."""
    gamma, cs, ci = 3.0, 0.12, 0.0066
    phys = Physics(dx=DX, gz=0.0, turbulence=1, eddy_length=cs * DX, eddy_ci=ci)
    store = lattice_with_bed(jitter=jitter, seed=1)
    n = store.n
    fl = store.kind[:n] == FLUID
    store.state[:n, 2][fl] = 0.7 + gamma * store.z[fl]
    assert sweep(store, phys)[0] == 0
    nu = store.eddy_fields()[fl, 0]
    np.testing.assert_allclose(nu, (cs * DX) ** 2 * gamma, rtol=1e-9)
    np.testing.assert_allclose(store.eddy_fields()[fl, 1], (2 / 3) * ci * DX**2 * gamma**2, rtol=1e-9)
    # rigid rotation about the block's middle: u = -Omega (z - zc), w = Omega (x - xc)
    omega = 2.0
    xc, zc = store.x[fl].mean(), store.z[fl].mean()
    store.state[:n, 2][fl] = -omega * (store.z[fl] - zc)
    store.state[:n, 3][fl] = omega * (store.x[fl] - xc)
    assert sweep(store, phys)[0] == 0
    assert np.abs(store.eddy_fields()[fl, 0]).max() <= 1e-9 * (cs * DX) ** 2 * omega


@pytest.mark.parametrize("lmax, index", [(0.9 * DX, False), (2.0 * DX, False), (2.0 * DX, True)],
                         ids=["within-support", "far-no-index", "far-index"])
def test_mixing_length_damped_at_the_bed(lmax, index):
    """In the same shear, the mixing length's nu_t = min(l_max, kappa y)^2 |gamma| with y the
    height above the bed's face: the bed's row has y = dx/2.  Where l_max/kappa ends within
    the support (l_max = 0.9 dx) that is every row; where it reaches past it (l_max = 2 dx:
    kappa y < l_max up to y = 4.9 dx), the rows beyond the support (z >= 3 dx) are damped too
    with the wall index, and take l_max without it."""
    gamma, kappa = 2.0, 0.41
    phys = Physics(dx=DX, gz=0.0, turbulence=1, eddy_length=lmax, eddy_kappa=kappa, wall_index=int(index))
    assert (core.wall_reach(phys.record()) > 0) == (lmax > DX)
    store = lattice_with_bed()
    n = store.n
    fl = store.kind[:n] == FLUID
    store.state[:n, 2][fl] = gamma * store.z[fl]
    assert sweep(store, phys)[0] == 0
    z = store.z[fl]
    y = z - 0.5 * DX                    # above the bed's face; its nearest dummy is straight below
    seen = (z < 3.0 * DX) | index       # dummies within the support (3 dx) of the first two rows
    expect = np.where(seen, np.minimum(lmax, kappa * y), lmax) ** 2 * gamma
    np.testing.assert_allclose(store.eddy_fields()[fl, 0], expect, rtol=1e-9)
    assert expect.min() < 0.1 * expect.max()
    beyond = (z >= 3.0 * DX) & (kappa * y < lmax)
    assert beyond.any() == (lmax > DX)  # rows that only the index damps, where it can


@pytest.mark.parametrize("seed", [3, 8])
def test_far_wall_damping_matches_reference(seed):
    """The mixing length with l_max/kappa past the support (l_max = 2 dx) and the wall index:
    nu_t and the closure's share against the reference's nearest wall of all, on the random
    block (its corner's two walls); the particles beyond the support are damped (nu_t differs
    from the run without the index)."""
    phys = Physics(dx=DX, inflow=1, turbulence=1, eddy_length=2.0 * DX, eddy_kappa=0.41, wall_index=1)
    store = random_scene(np.random.default_rng(seed), phys)
    expected = reference_of(store, phys)
    on, part = closure_part(store, phys)
    fl = store.kind[: store.n] == FLUID
    exp_part = expected["parts"]["turbulence"]
    assert np.abs(part - exp_part).max() <= 1e-10 * math.sqrt(np.mean(exp_part[fl] ** 2))
    nu = on.eddy_fields()[:, 0]
    assert np.abs(nu - expected["nu_t"]).max() <= 1e-12 * np.abs(expected["nu_t"]).max()
    without = store.copy()
    assert sweep(without, Physics(**{**vars(phys), "wall_index": 0}))[0] == 0
    changed = np.abs(without.eddy_fields()[:, 0] - nu) > 1e-12 * np.abs(nu).max()
    assert changed[fl].sum() >= 10


def test_wall_index_only_where_the_physics_needs_it():
    """core.wall_reach: l_max/kappa + dx/2 where that passes the support (3 dx) and the mixing
    length damps at walls; 0 for the SPS closure, the constant, a short mixing length, or no
    closure; and the index holds every wall particle in cell order."""
    def reach(**kw):
        return core.wall_reach(Physics(dx=DX, **kw).record())
    assert reach(turbulence=1, eddy_length=2.0 * DX, eddy_kappa=0.41) == pytest.approx(2.0 * DX / 0.41 + 0.5 * DX)
    assert reach(turbulence=1, eddy_length=0.9 * DX, eddy_kappa=0.41) == 0.0
    assert reach(turbulence=1, eddy_length=0.12 * DX, eddy_ci=0.0066) == 0.0
    assert reach(turbulence=1, eddy_nu0=1e-3) == 0.0
    assert reach() == 0.0
    store = lattice_with_bed()
    walls = (store.kinds == WALL) | (store.kinds == WALL_FIRST)
    index = core.wall_index(store.x[walls], store.z[walls], 5.4 * DX, grid_around(store.x, store.z, 3.0 * DX))
    assert index.n == walls.sum() and index.cell_start[-1] == index.n + 1
    got = sorted(map(tuple, index.xz))
    assert got == sorted(zip(store.x[walls], store.z[walls]))
    assert core.wall_index(store.x[:0], store.z[:0], 5.4 * DX, grid_around(store.x, store.z, 3.0 * DX)) is core.NO_WALL_INDEX


@pytest.mark.parametrize("model", ["constant", "mixing_length"])
def test_momentum_exact_with_free_slip_walls(model):
    """Without buffers and without the isotropic stress, each pair's share is antisymmetric and
    no pair has a wall: sum_i m_i a_i = 0 to rounding, in a shear flow over the bed, whose
    no-slip laminar viscosity does take momentum out (the control)."""
    phys = Physics(dx=DX, gz=0.0, turbulence=1, **MODELS[model])
    store = lattice_with_bed(jitter=0.2, seed=4)
    n = store.n
    fl = store.kind[:n] == FLUID
    rng = np.random.default_rng(9)
    store.state[:n, 2][fl] = 1.5 * store.z[fl] / DX * 0.01 + 0.05 * rng.normal(size=fl.sum())
    store.state[:n, 3][fl] = 0.05 * rng.normal(size=fl.sum())
    _, part = closure_part(store, phys)
    m = store.m[:n][fl]
    force = (m[:, None] * part[fl]).sum(axis=0)
    scale = (m[:, None] * np.abs(part[fl])).sum(axis=0)
    assert np.all(np.abs(force) <= 1e-12 * scale), (force, scale)
    lam = Physics(dx=DX, gz=0.0, nu=1e-3)
    on, off = store.copy(), store.copy()
    sweep(on, lam)
    sweep(off, Physics(dx=DX, gz=0.0))
    drag = (m * (on.rates[:n, 2] - off.rates[:n, 2])[fl]).sum()
    assert drag < -1e-3 * (m * np.abs((on.rates[:n, 2] - off.rates[:n, 2])[fl])).sum()


def test_closure_same_bits_on_one_and_two_threads(threads):
    require_omp_threads(2)
    phys = Physics(dx=DX, turbulence=1, inflow=1, **MODELS["sps"])
    store = random_scene(np.random.default_rng(11), phys)
    out = []
    for k in (1, 2):
        core.threads(k)
        s = store.copy()
        assert sweep(s, phys)[0] == 0
        out.append((s.rates[: s.n].copy(), s.eddy_fields()))
    np.testing.assert_array_equal(out[0][0], out[1][0])
    np.testing.assert_array_equal(out[0][1], out[1][1])


# ------------------------------------------------------------------ the shear mode's decay
H, L, U = 1.0, 4.0, 0.01
NU_T = 0.01
TAU = H * H / (4 * math.pi**2 * NU_T)


def free_slip_box(resolution: int, update: str = "sweep", integrator: str = "rk4", interval: int = 1) -> dict:
    """The closed box of tests/test_effects_viscosity.py with the constant eddy viscosity."""
    return {
        "name": "shear_box", "depth": H, "resolution": resolution, "t_end": TAU, "output_interval": TAU,
        "turbulence_update": update, "integrator": integrator, "turbulence_interval": interval,
        "c0": 0.2, "gravity": [0.0, 0.0], "rho0": 1000.0, "eddy_viscosity": NU_T,
        "domain": {"x": [-0.3, L + 0.3], "z": [-0.3, H + 0.3]},
        "effects": {"hydrostatic_correction": False, "wall_repulsion": False, "turbulence": "constant"},
        "fluid": [{"x": [0.0, L], "z": [0.0, H], "pressure": "zero"}],
        "wall": [{"x": [-0.3, L + 0.3], "z": [-0.3, 0.0]}, {"x": [-0.3, L + 0.3], "z": [H, H + 0.3]},
                 {"x": [-0.3, 0.0], "z": [0.0, H]}, {"x": [L, L + 0.3], "z": [0.0, H]}],
    }


def decayed_mode_error(resolution: int, update: str = "sweep", integrator: str = "rk4", interval: int = 1,
                       walks: list | None = None):
    """Between free-slip walls the mode u = U cos(2 pi z/H) decays as exp(-nu_t (2 pi/H)^2 t)
    (du/dz = 0 at both walls, no net flux): the largest deviation over the box's middle at
    t = tau, relative to the exact amplitude, and the fitted amplitude over the exact one
    and the steps' dt.  ``walks``, if given, gets whether each step walked the closure."""
    scene = free_slip_box(resolution, update, integrator, interval)
    sim = weirsph.Simulation(weirsph.compile_scene(weirsph.load_scene(scene)))
    s = sim.store
    fl = s.mask(FLUID)
    s.state[: s.n, 2][fl] = U * np.cos(2 * math.pi * s.z[fl] / H)
    dts = []
    while sim.t < TAU - 1e-12:
        before = sim.closure_walks
        dts.append(sim.step(TAU - sim.t))
        if walks is not None:
            walks.append(sim.closure_walks > before)
    mid = s.mask(FLUID) & (np.abs(s.x - 0.5 * L) < 0.5 * H)
    mode = np.cos(2 * math.pi * s.z[mid] / H)
    amplitude = U * math.exp(-sim.t / TAU)
    error = np.abs(s.u[mid] - amplitude * mode).max() / amplitude
    fitted = np.dot(s.u[mid], mode) / np.dot(mode, mode)
    return float(error), float(fitted / amplitude), np.asarray(dts)


def test_constant_eddy_viscosity_decays_the_free_slip_mode():
    """At t = tau the profile is within 2 % of the exact free-slip mode at H/dx = 30, closer than
    at H/dx = 20, and its amplitude within 2 %: the sum diffuses momentum at the rate nu_t
    says, and the walls take no stress (a no-slip wall would pin u = 0 there, 100 % off)."""
    err20, amp20, _ = decayed_mode_error(20)
    err30, amp30, _ = decayed_mode_error(30)
    assert err30 < 0.02, err30
    assert err30 < err20
    assert abs(amp30 - 1) < 0.02, amp30


def test_eddy_viscous_step_limit():
    """dt <= 0.25 dx^2/max nu_t (fortran/time_stages.f90: eddy_diffusion_number, half the
    explicit Euler step's bound, test_viscous_sum_eigenvalue_on_the_lattice): a constant nu_t
    large enough to bind sets the step."""
    scene = free_slip_box(10) | {"eddy_viscosity": 1.0}
    sim = weirsph.Simulation(weirsph.compile_scene(weirsph.load_scene(scene)))
    s = sim.store
    s.state[: s.n, 2][s.mask(FLUID)] = 1e-3
    sim.step(1.0)
    assert sim.last_dt == pytest.approx(0.25 * (H / 10) ** 2 / 1.0, rel=1e-12)


def viscous_stability():
    """scripts/viscous_stability.py as a module."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "viscous_stability.py"
    spec = importlib.util.spec_from_file_location("viscous_stability", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("k", [(math.pi, math.pi), (math.pi, 0.0), (0.5 * math.pi, 0.25 * math.pi)],
                         ids=["checkerboard", "rows", "oblique"])
def test_viscous_sum_eigenvalue_on_the_lattice(k):
    """The core's closure sum with a constant nu_t, on a lattice block without walls, turns the
    plane wave u_j = cos(k . r_j) into du_i/dt = -lambda(k) u_i at every particle a support
    or more from the block's edges, lambda(k) the eigenvalue scripts/viscous_stability.py
    gives (to 1e-9): the analysis behind the step limit is of the core's own sum. Its largest,
    3.85 nu/dx^2, is at the checkerboard (pi, pi), so the explicit Euler step of it is stable
    for dt <= 0.519 dx^2/nu, and the step limit's 0.25 is within that by a factor of two."""
    vs = viscous_stability()
    nu, n = 1e-3, 24
    ii, kk = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    store = ParticleStore(64)
    store.add(ii.ravel() * DX, kk.ravel() * DX, 0.0, 0.0, 1000.0, 1000.0 * DX * DX, FLUID)
    fl = store.kind[: store.n] == FLUID
    phase = k[0] * ii.ravel() + k[1] * kk.ravel()
    store.state[: store.n, 2][fl] = np.cos(phase)
    phys = Physics(dx=DX, gz=0.0, turbulence=1, eddy_nu0=nu)
    _, part = closure_part(store, phys)
    inner = ((ii.ravel() >= 3) & (ii.ravel() < n - 3) & (kk.ravel() >= 3) & (kk.ravel() < n - 3))
    lam = float(vs.lattice_eigenvalue(k[0], k[1])) * nu / DX**2
    np.testing.assert_allclose(part[inner, 0], -lam * np.cos(phase[inner]), rtol=0, atol=1e-9 * lam)
    assert np.abs(part[:, 1]).max() == 0.0
    lam_max, at = vs.lattice_lambda_max("square")
    assert lam_max == pytest.approx(3.8518, abs=1e-4)
    # the step limit's C (fortran/time_stages.f90: eddy_diffusion_number, 0.25; the step limit's
    # own test, test_eddy_viscous_step_limit) is at least a factor of two within the Euler bound
    assert 2.0 / lam_max >= 2.0 * 0.25
    assert abs(abs(at[0]) - math.pi) < 1e-9 and abs(abs(at[1]) - math.pi) < 1e-9
    assert float(vs.lattice_eigenvalue(*k)) <= lam_max * (1 + 1e-12)


def test_viscous_sum_power_iteration_finds_the_lattice_eigenvalue():
    """The script's power iteration on a lattice block's own pairs (the frame path) finds the
    largest eigenvalue the plane waves give, within 2 % (the block's edges lower it: fewer
    neighbours), and below it: it measures the bound, it does not guess it."""
    vs = viscous_stability()
    n = 40
    ii, kk = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    x, z = ii.ravel() * DX, kk.ravel() * DX
    moving = np.ones(x.size, dtype=bool)
    rows, cols, coef = vs.operator_pairs(x, z, np.full(x.size, DX * DX), moving, moving, DX)
    lam = vs.operator_lambda_max(rows, cols, coef * DX * DX, moving)
    lam_max, _ = vs.lattice_lambda_max("square")
    assert 0.98 * lam_max < lam <= lam_max * (1 + 1e-9)


# ------------------------------------------------------------------ the scene's keys
def test_closure_is_off_by_default():
    c = weirsph.compile_scene(weirsph.load_scene("hydraulic_jump", resolution=3))
    assert "turbulence" not in c.effects
    assert not weirsph.Simulation(c).physics.on("turbulence")


@pytest.mark.parametrize("model, keys", [("sps", {}), ("mixing_length", {"mixing_length": 0.01}),
                                         ("constant", {"eddy_viscosity": 1e-4})])
def test_closure_switched_on_by_the_scene(model, keys):
    scene = weirsph.load_scene("hydraulic_jump", resolution=3, turbulence=model, **keys)
    c = weirsph.compile_scene(scene)
    phys = weirsph.Simulation(c).physics
    assert "turbulence" in c.effects and phys.on("turbulence")
    dx = scene.dx
    expect = {"sps": (0.0, 0.12 * dx, 0.0, 0.0066), "mixing_length": (0.0, 0.01, 0.41, 0.0),
              "constant": (1e-4, 0.0, 0.0, 0.0)}[model]
    got = tuple(phys[k] for k in ("eddy_nu0", "eddy_length", "eddy_kappa", "eddy_ci"))
    assert got == pytest.approx(expect, rel=1e-15)


@pytest.mark.parametrize("model, key", [("mixing_length", "mixing_length"), ("constant", "eddy_viscosity")])
def test_closure_without_its_length_or_viscosity_is_refused(model, key):
    with pytest.raises(SceneError, match=key):
        weirsph.load_scene("hydraulic_jump", resolution=3, turbulence=model)


@pytest.mark.parametrize("key, value", [("turbulence", "k_epsilon"), ("smagorinsky_coefficient", -0.1),
                                        ("mixing_length", 0.0), ("eddy_viscosity", -1e-3)])
def test_bad_closure_keys_are_refused(key, value):
    with pytest.raises(SceneError, match=key):
        weirsph.load_scene("hydraulic_jump", resolution=3, **({"turbulence": "sps"} | {key: value}))


def test_portable_log_within_two_ulp():
    """ln x as the wall function evaluates it (fortran/turbulence.f90: portable_log, the same
    operations on every CPU) within 2 ulp of ln x in extended precision, from 1e-6 to 1e6, at
    powers of two and at both sides of the reduction's sqrt(1/2) (1.6 ulp at worst seen)."""
    if np.finfo(np.longdouble).eps >= np.finfo(np.float64).eps:
        pytest.skip("no extended precision on this platform")
    rng = np.random.default_rng(11)
    edges = np.array([math.sqrt(0.5), math.sqrt(2.0)])
    x = np.concatenate([10.0 ** rng.uniform(-6, 6, 200_000), 2.0 ** np.arange(-20.0, 21.0), edges,
                        np.nextafter(edges, 0.0), np.nextafter(edges, 2.0), [math.e, 30.0]])
    y = np.zeros_like(x)
    core.log_values(x, y)
    exact = np.log(x.astype(np.longdouble))
    ulp = np.spacing(np.abs(exact.astype(np.float64)))
    ulp[exact == 0] = np.spacing(0.0)
    err = np.abs(y.astype(np.longdouble) - exact) / ulp
    assert float(err.max()) <= 2.0, float(err.max())
    assert y[x == 1.0][0] == 0.0


@pytest.mark.parametrize("jitter, shift, share, tolerance", [(0.0, 0.0, 1.0, 1e-12), (0.0, -0.2, 1.0, 1e-12),
                                                          (0.0, 0.2, 1.0, 1e-12), (0.2, 0.0, 1.0, 1e-4),
                                                          (0.0, 0.4, 0.7, 1e-12)])
def test_wall_function_gives_the_log_law_shear(jitter, shift, share, tolerance):
    """Water over a rough bed with the log law's velocity u = (u*/kappa) ln(30 y/ks) (y from the
    bed's face) feels, summed over all of it, the bed shear rho u*^2 per unit length of bed, and
    only along the bed and in its first layer: each particle finds u* again from its own
    height, and the first layer's weights add up to the bed's length, to round-off on the
    lattice lowered or lifted by 0.2 dx (a first layer between dx/4 and 3 dx/4 over the face
    takes all of it), within 1e-4 jittered by 0.2 dx (3.7e-5: the normal tilts by the
    lattice's aliasing). Lifted by 0.4 dx, to 0.9 dx, it takes 0.7."""
    ks, ustar, kappa = 0.5 * DX, 0.05, 0.41
    store = lattice_with_bed(nx=16, nz=10, jitter=jitter, seed=1)
    n = store.n
    fl = store.kind[:n] == FLUID
    store.state[:n, 1][fl] += shift * DX
    y = store.state[:n, 1] - 0.5 * DX
    store.state[:n, 2] = np.where(fl, ustar / kappa * np.log(30.0 * np.maximum(y, 0.25 * DX) / ks), 0.0)
    phys = Physics(dx=DX, gz=0.0, turbulence=1, eddy_length=0.5 * DX, eddy_kappa=kappa,
                   wall_roughness=ks, wall_kappa=kappa)
    on, off = store.copy(), store.copy()
    assert sweep(on, phys)[0] == 0
    assert sweep(off, Physics(**{**vars(phys), "wall_roughness": 0.0, "wall_kappa": 0.0}))[0] == 0
    shear = on.rates[:n, 2:4] - off.rates[:n, 2:4]
    force = float((store.m[:n][fl] * shear[fl, 0]).sum())
    assert abs(force / (-1000.0 * ustar**2 * 16 * DX) - share) <= tolerance
    assert np.abs(shear[fl, 1]).max() <= 1e-3 * np.abs(shear[fl, 0]).max()
    # the first layer only: nothing from 3 dx/2 above the face up
    assert np.all(np.abs(shear[fl & (store.state[:n, 1] - 0.5 * DX >= 1.5 * DX), 0]) <= 1e-12 * np.abs(shear).max())


@pytest.mark.parametrize("keys, message", [
    ({"wall_roughness": 0.001}, "needs an eddy viscosity"),
    ({"wall_roughness": 0.2, "turbulence": "sps"}, "more than 5 dx"),
    ({"wall_roughness": -0.001, "turbulence": "sps"}, "wall_roughness"),
    ({"wall_roughness": 0.001, "von_karman": 0.0, "turbulence": "sps"}, "von_karman > 0"),
])
def test_bad_wall_roughness_is_refused(keys, message):
    """A roughness with no eddy viscosity to carry its shear, one too coarse for the first
    layer, a negative one, or no kappa for its log law: each refused by name."""
    with pytest.raises(SceneError, match=message):
        weirsph.load_scene("open_channel", **keys)


@pytest.mark.parametrize("integrator", ["rk4", "symplectic"])
def test_closure_held_over_the_step_is_first_order_in_time(integrator):
    """turbulence_update = "step" walks the closure in a step's first sweep and holds its
    acceleration over the later ones: for the viscous decay that is the explicit Euler step, so
    each step multiplies the mode by 1 - r dt instead of exp(-r dt), r the decay rate the
    every-sweep closure shows (2.3 % below 1/tau at H/dx = 20), and at t = tau the amplitude is
    the every-sweep one's times prod (1 - r dt) exp(r dt) (1 - 0.59 %, where the eddy
    viscosity's own limit sets dt = tau/80), within 1 % of that deviation: the held rates are
    the first sweep's, added again, not some other value."""
    _, amp_sweep, _ = decayed_mode_error(20, "sweep", integrator)
    _, amp_step, dts = decayed_mode_error(20, "step", integrator)
    rate = (1.0 - math.log(amp_sweep)) / TAU     # the amplitude is exp(-rate tau) over exp(-1)
    expected = float(np.prod((1.0 - rate * dts) * np.exp(rate * dts)))
    assert expected < 0.995
    assert abs((amp_step / amp_sweep - 1.0) / (expected - 1.0) - 1.0) < 0.01


@pytest.mark.parametrize("integrator", ["rk4", "symplectic"])
def test_closure_held_over_steps_lags_as_predicted(integrator):
    """turbulence_interval = 4 holds the closure's acceleration of a walk over the steps up to
    the next: for the viscous decay each run of steps from a walk to the next multiplies the
    mode by 1 - r T (T their summed dt) instead of exp(-r T), so at t = tau the amplitude is
    the every-sweep one's times prod (1 - r T) exp(r T) over the runs, within 1 % of that
    deviation; the step limit takes 4 dt <= 0.25 dx^2/nu_t; the closure walks every 4th step,
    the re-orderings of the store by cell (every 25 steps) carrying the held rows along."""
    _, amp_sweep, _ = decayed_mode_error(20, "sweep", integrator)
    _, _, dts1 = decayed_mode_error(20, "step", integrator)
    walks: list = []
    _, amp_k, dts = decayed_mode_error(20, "step", integrator, interval=4, walks=walks)
    assert dts.max() <= 0.25 * dts1.max() * (1 + 1e-12)     # the eddy viscosity's limit binds here
    assert dts.max() >= 0.25 * dts1.max() * (1 - 1e-9)
    walks = np.asarray(walks)
    starts = np.flatnonzero(walks)
    assert starts[0] == 0
    np.testing.assert_array_equal(starts, np.arange(0, walks.size, 4))
    rate = (1.0 - math.log(amp_sweep)) / TAU
    runs = np.add.reduceat(dts, starts)
    expected = float(np.prod((1.0 - rate * runs) * np.exp(rate * runs)))
    assert expected < 0.995
    assert abs((amp_k / amp_sweep - 1.0) / (expected - 1.0) - 1.0) < 0.01


def test_closure_interval_needs_a_held_closure():
    """turbulence_interval > 1 without a closure, or with turbulence_update = "sweep", is
    refused by name; 0 is refused as not positive."""
    base = free_slip_box(10)
    for keys in ({"turbulence_interval": 4}, {"turbulence_interval": 4, "effects": {**base["effects"], "turbulence": "none"},
                                               "turbulence_update": "step"}):
        with pytest.raises(SceneError, match="turbulence_interval"):
            weirsph.load_scene({**base, **keys})
    with pytest.raises(SceneError, match="turbulence_interval"):
        weirsph.load_scene({**base, "turbulence_interval": 0, "turbulence_update": "step"})
