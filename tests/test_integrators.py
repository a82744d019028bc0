"""The time integrators (fortran/time_stages.f90): RK4 and the second-order symplectic scheme.

Order of accuracy on a smooth problem against a fine RK4 reference, the still tank, exact
momentum conservation, thread independence, the boundary kinds treated as RK4 treats them,
and the scene key ``integrator`` (validation, Courant defaults, /parameters, sweep counts).
"""

from __future__ import annotations

import math
import re

import h5py
import numpy as np
import pytest

import weirsph
from helpers import KAPPA, Physics, grid_around, random_scene, require_omp_threads
from weirsph import SceneError, core
from weirsph.particles import FLUID, INFLOW, OUTFLOW, WALL, WALL_FIRST, ParticleStore
from weirsph.scene import INTEGRATORS

G = 9.81


@pytest.fixture
def threads():
    """Restore the OpenMP thread count after a test that changes it."""
    before = core.threads(0)
    yield
    core.threads(before)


def step(name: str, s: ParticleStore, phys: Physics, grid, cell_start, courant: float, dt_max: float):
    """One step of integrator ``name`` on a store's own arrays; returns (dt, status, bad)."""
    return core.step(INTEGRATORS[name].routine, s, phys.record(), grid, cell_start, courant, dt_max, phys.plate_args())


# --------------------------------------------------------------------------- order of accuracy
T_PATCH = 0.04  # [s]: one acoustic crossing of the 0.2 m patch at c0 = 5 m/s


def patch(integrator: str) -> weirsph.Simulation:
    """A free 0.2 m x 0.2 m patch of 400 particles, no walls, no gravity, c0 = 5 m/s, with a
    smooth velocity field (a strain plus a shear wave, |u| up to 0.06 m/s).  Positions are
    jittered by up to 0.15 dx and densities by 1e-4, so that no pair starts exactly on the
    kernel cut-off or on the kink of c_ij = max(c_i, c_j): with the small velocities, few
    pairs cross the cut-off (where the kernel gradient jumps by exp(-9)) during the run and
    the right-hand side is smooth along the solution."""
    scene = weirsph.load_scene({
        "name": "patch", "depth": 0.2, "resolution": 20, "t_end": T_PATCH, "output_interval": T_PATCH,
        "c0": 5.0, "gravity": [0.0, 0.0], "integrator": integrator,
        "courant": INTEGRATORS[integrator].courant_max,  # the steps are set by dt_max, below this CFL
        "effects": {"wall_repulsion": False},
        # rows are compared between runs of different steps: the store keeps its order (its
        # re-ordering by cell would follow each run's own positions near a cell edge)
        "cell_order_interval": 0,
        "domain": {"x": [-0.3, 0.5], "z": [-0.3, 0.5]},
        "fluid": [{"x": [0.0, 0.2], "z": [0.0, 0.2], "pressure": "zero"}],
    })
    sim = weirsph.Simulation(weirsph.compile_scene(scene))
    s = sim.store
    n = s.n
    rng = np.random.default_rng(1)
    dx = scene.dx
    s.state[:n, 0] += rng.uniform(-0.15, 0.15, n) * dx
    s.state[:n, 1] += rng.uniform(-0.15, 0.15, n) * dx
    s.state[:n, 4] *= 1.0 + 1e-4 * rng.uniform(-1.0, 1.0, n)
    x, z = s.x - 0.1, s.z - 0.1
    s.state[:n, 2] = 0.2 * x + 0.05 * np.sin(10.0 * z)
    s.state[:n, 3] = -0.2 * z
    return sim


def patch_at_end(integrator: str, steps: int) -> np.ndarray:
    """The patch state (x, z, u, w, rho) at T_PATCH after `steps` equal steps."""
    sim = patch(integrator)
    dt = T_PATCH / steps
    for k in range(steps):
        got = sim.step(T_PATCH - sim.t if k == steps - 1 else dt)
        assert got == pytest.approx(dt, rel=1e-9)  # the step is the one asked for, not the CFL one
    return sim.store.state[: sim.store.n].copy()


def test_symplectic_is_second_order():
    """Errors at dt, dt/2, dt/4 (dt = 1 ms, Cr = 0.5) against RK4 at dt/16 fall by 4 per
    halving in position, velocity and density: observed order 2 (RK4's own error at dt/4 is
    below 2 % of the symplectic one there, so the reference does not limit the order)."""
    ref = patch_at_end("rk4", 640)
    errors = []
    for steps in (40, 80, 160):
        y = patch_at_end("symplectic", steps)
        errors.append([np.abs(y[:, c] - ref[:, c]).max() for c in ((0, 1), (2, 3), (4,))])
    errors = np.array(errors)
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(errors[-1] > 0)
    assert np.all((orders > 1.8) & (orders < 2.3)), orders
    # and the error is that of a consistent scheme, not just a convergent-looking one: at
    # dt the velocity error is small against the velocities themselves (0.06 m/s)
    assert errors[0, 1] < 1e-3 * 0.06


# --------------------------------------------------------------------------- the still tank
def still_tank(integrator: str, t_star: float = 13.0, resolution: int = 10):
    """The hydrostatic tank at H/dx = 10, with the correction, at the integrator's default
    Courant number: E_pot drift at t* and the largest fluid speed over the run."""
    scene = weirsph.load_scene("hydrostatic_tank", resolution=resolution, integrator=integrator)
    H = scene["depth"]
    t_end = t_star / math.sqrt(G / H)
    sim = weirsph.Simulation(weirsph.compile_scene(scene))
    s = sim.store
    fl = s.mask(FLUID)
    e0 = G * np.dot(s.masses[fl], s.z[fl])
    umax = 0.0
    while sim.t < t_end - 1e-12:
        sim.step(t_end - sim.t)
        fl = s.mask(FLUID)   # the store's rows are re-ordered by cell now and then
        umax = max(umax, float(np.hypot(s.u[fl], s.w[fl]).max()))
    sim.check_containment()
    fl = s.mask(FLUID)
    drift = (G * np.dot(s.masses[fl], s.z[fl]) - e0) / e0
    return drift, umax, sim


def test_still_tank_stays_at_rest():
    """Symplectic, H/dx = 10, t* = 13 (Cr = 0.4). At this coarse resolution the drift is set
    by the spatial discretisation: RK4 (Cr = 0.5) drifts +0.078 % and peaks at 0.054 m/s
    (the start-up transient) here.  The integrator may add at most 5 % of that drift and
    10 % to that speed; absolute bounds: |drift| < 0.1 %, speed < 0.03 sqrt(g H)."""
    drift, umax, sim = still_tank("symplectic")
    drift_rk4, umax_rk4, sim_rk4 = still_tank("rk4")
    assert sim.courant == 0.4 and sim_rk4.courant == 0.5
    assert abs(drift) < 1e-3
    assert umax < 0.03 * math.sqrt(G * 0.5)
    assert abs(drift - drift_rk4) < 0.05 * abs(drift_rk4), (drift, drift_rk4)
    assert umax < 1.1 * umax_rk4, (umax, umax_rk4)
    assert sim.sweeps == 2 * sim.steps and sim_rk4.sweeps == 4 * sim_rk4.steps


# --------------------------------------------------------------------------- conservation
def fluid_patch(seed: int) -> tuple[ParticleStore, Physics]:
    """Only fluid: a jittered block with random velocities (non-zero mean), densities within
    3 % of rho0 and masses within 2 %: no walls, no gravity, no buffers."""
    phys = Physics(gx=0.0, gz=0.0, wall_repulsion=0)
    base = random_scene(np.random.default_rng(seed), phys, nx=16, nz=16, jitter=0.3, buffers=False)
    keep = base.kinds == FLUID
    s = ParticleStore(64)
    s.add(*(base.state[: base.n][keep].T), base.m[: base.n][keep], FLUID)
    rng = np.random.default_rng(seed + 1)
    s.state[: s.n, 2] += 0.3  # a mean drift, so that P is not zero
    s.state[: s.n, 4] = phys.rho0 * rng.uniform(0.97, 1.03, s.n)
    return s, phys


@pytest.mark.parametrize("integrator", sorted(INTEGRATORS))
def test_momentum_conserved(integrator):
    """Pairwise Hu & Adams forces are equal and opposite, so every integrator whose stages
    weight all particles alike keeps sum m u to round-off, and the centre of mass moves
    with P/M.  Round-off scale: 1e-13 of sum m |u|, over 50 steps."""
    s, phys = fluid_patch(21)
    grid = grid_around(s.x, s.z, KAPPA * phys.dx, pad=10 * phys.dx)
    cell_start = np.zeros(grid.ncell + 1, dtype=np.int32)
    n = s.n
    m = s.m[:n].copy()
    p0 = np.array([m @ s.u, m @ s.w])
    scale = m @ np.hypot(s.u, s.w)
    xc0 = np.array([m @ s.x, m @ s.z])
    t = 0.0
    for _ in range(50):
        dt, status, bad = step(integrator, s, phys, grid, cell_start, INTEGRATORS[integrator].courant, 1.0)
        assert status == 0 and bad == 0
        t += dt
    p = np.array([m @ s.u, m @ s.w])
    assert np.all(np.abs(p - p0) < 1e-13 * scale), (p - p0) / scale
    # forces really acted: the velocity field changed well beyond round-off
    assert np.abs(s.rates[:n, 2:4]).max() > 1.0
    xc = np.array([m @ s.x, m @ s.z])
    assert np.all(np.abs(xc - xc0 - p0 * t) < 1e-12 * (m.sum() * 0.5 + scale * t))


# --------------------------------------------------------------------------- threads, kinds
def test_symplectic_threads_bitwise_identical(threads):
    """One and two OpenMP threads give bitwise-identical steps (walls, both buffers, inflow
    extrapolation on; every loop writes only particle i)."""
    require_omp_threads(2)
    phys = Physics(inflow=1)
    base = random_scene(np.random.default_rng(31), phys, nx=24, nz=14)
    grid = grid_around(base.x, base.z, KAPPA * phys.dx, pad=3 * phys.dx)
    results = []
    for k in (1, 2, 1):
        assert core.threads(k) == k
        s = base.copy()
        cell_start = np.zeros(grid.ncell + 1, dtype=np.int32)
        dts = []
        for _ in range(10):
            dt, status, bad = step("symplectic", s, phys, grid, cell_start, 0.4, 1.0)
            assert status == 0
            dts.append(dt)
        results.append((s, dts))
    n = base.n
    (a, da), (b, db), (c, dc) = results
    assert da == db == dc
    for name in ("state", "aux", "rates", "y0"):
        x, y, w = (getattr(st, name)[:n] for st in (a, b, c))
        assert x.tobytes() == y.tobytes() == w.tobytes(), name


def test_boundary_kinds_as_rk4():
    """From the same state and dt: walls stay where they are with zero velocity, inflow and
    outflow buffers move by dt u with u, w unchanged, outflow density frozen and inflow
    density the one extrapolated from the fluid at the start of the step: the same for both
    integrators (and so not integrated from a rate)."""
    phys = Physics(inflow=1)
    base = random_scene(np.random.default_rng(41), phys)
    grid = grid_around(base.x, base.z, KAPPA * phys.dx, pad=3 * phys.dx)
    n = base.n
    kind = base.kinds.copy()
    wall = np.isin(kind, (WALL, WALL_FIRST))
    buf = np.isin(kind, (INFLOW, OUTFLOW))
    assert wall.sum() > 50 and (kind == INFLOW).sum() == 4 and (kind == OUTFLOW).sum() == 4
    dt_ask = 1e-4  # below the CFL step of both (0.4 dx/c0 = 4e-4 s)
    ends = {}
    for name in INTEGRATORS:
        s = base.copy()
        cell_start = np.zeros(grid.ncell + 1, dtype=np.int32)
        dt, status, bad = step(name, s, phys, grid, cell_start, 0.4, dt_ask)
        assert status == 0 and dt == dt_ask
        ends[name] = s.state[:n].copy()
    x0 = base.state[:n]
    for name, y in ends.items():
        assert np.array_equal(y[wall, :2], x0[wall, :2]), name
        assert np.all(y[wall, 2:4] == 0.0), name
        # to a few ulp of the position (the moves are ~1e-5 dx, far above that)
        np.testing.assert_allclose(y[buf, :2], x0[buf, :2] + dt_ask * x0[buf, 2:4], rtol=1e-15, atol=1e-18)
        assert np.array_equal(y[buf, 2:4], x0[buf, 2:4]), name
        assert np.array_equal(y[kind == OUTFLOW, 4], x0[kind == OUTFLOW, 4]), name
    # inflow density: the first sweep's extrapolation (it differs from the stored start value)
    inflow = kind == INFLOW
    assert np.array_equal(ends["symplectic"][inflow, 4], ends["rk4"][inflow, 4])
    assert not np.array_equal(ends["symplectic"][inflow, 4], x0[inflow, 4])
    # while the fluid did move, and both integrators agree on it up to O(dt^2)
    fl = kind == FLUID
    change = np.abs(ends["rk4"][fl] - x0[fl]).max(axis=0)
    differ = np.abs(ends["symplectic"][fl] - ends["rk4"][fl]).max(axis=0)
    assert np.all(change > 0) and np.all(differ < 0.02 * change), differ / change  # 0.05 % to 0.5 % seen


def test_symplectic_reports_a_particle_leaving_the_grid():
    phys = Physics()
    s = random_scene(np.random.default_rng(51), phys)
    grid = grid_around(s.x, s.z, KAPPA * phys.dx, pad=3 * phys.dx)
    cell_start = np.zeros(grid.ncell + 1, dtype=np.int32)
    s.state[17, 0] = grid.xmin + grid.ncx * grid.cell_size + 0.1 * phys.dx
    x0 = s.state[: s.n].copy()
    dt, status, bad = step("symplectic", s, phys, grid, cell_start, 0.4, 1.0)
    assert (status, bad, dt) == (1, 18, 0.0)
    assert np.array_equal(s.state[: s.n], x0)  # left at the start of the failing stage


def test_symplectic_store_arrays_not_copied(capfd):
    """The solver's own call of symplectic_step passes the store's arrays without a copy."""
    sim = weirsph.Simulation(weirsph.compile_scene(
        weirsph.load_scene("hydrostatic_tank", resolution=10, integrator="symplectic")))
    x0 = sim.store.x.copy()
    capfd.readouterr()
    sim.step(1.0)
    err = capfd.readouterr().err
    assert "copied an array" not in err and "created an array from object" not in err
    assert np.any(sim.store.x != x0) or np.any(sim.store.rates[: sim.store.n, 3] != 0)


# --------------------------------------------------------------------------- the scene key
@pytest.mark.parametrize("value", ["euler", "RK4", "leapfrog"])
def test_unknown_integrator_refused(value):
    with pytest.raises(SceneError) as e:
        weirsph.load_scene("hydrostatic_tank", integrator=value)
    msg = str(e.value)
    assert f"key 'integrator' = {value!r}" in msg
    assert "'rk4'" in msg and "'symplectic'" in msg


def test_integrator_wrong_type_refused():
    with pytest.raises(SceneError, match=re.escape("key 'integrator' = 4: wrong type int")):
        weirsph.load_scene("hydrostatic_tank", integrator=4)


def test_courant_defaults_and_limits_follow_the_integrator():
    tank = weirsph.load_scene("hydrostatic_tank")
    assert tank["integrator"] == "rk4" and tank["courant"] == 0.5
    sym = tank.with_values(integrator="symplectic")
    assert sym["courant"] == 0.4  # re-derived, not RK4's default carried over
    assert weirsph.load_scene("hydrostatic_tank", integrator="symplectic")["courant"] == 0.4
    assert sym.with_values(integrator="rk4")["courant"] == 0.5
    given = tank.with_values(courant=0.3)
    assert given.with_values(integrator="symplectic")["courant"] == 0.3  # a given value is kept
    assert weirsph.load_scene("hydrostatic_tank", integrator="symplectic", courant=0.7)["courant"] == 0.7
    assert weirsph.load_scene("hydrostatic_tank", courant=1.0)["courant"] == 1.0
    with pytest.raises(SceneError, match=re.escape("key 'courant' = 0.8: must lie in (0, 0.7] with integrator 'symplectic'")):
        weirsph.load_scene("hydrostatic_tank", integrator="symplectic", courant=0.8)
    with pytest.raises(SceneError, match=re.escape("key 'courant' = 0: must lie in (0, 0.7]")):
        weirsph.load_scene("hydrostatic_tank", integrator="symplectic", courant=0)


def test_run_records_integrator_and_sweeps(tmp_path):
    """/parameters names the integrator and its sweeps per step; the file's sweep count is
    2 per symplectic step and 4 per RK4 step; the dt obeys the integrator's Courant number."""
    for name, per_step in (("symplectic", 2), ("rk4", 4)):
        scene = weirsph.load_scene("hydrostatic_tank", resolution=10, t_end=0.02, output_interval=0.01,
                                   series_interval=0.005, integrator=name)
        r = weirsph.run(scene, out=tmp_path / name, quiet=True)
        assert r.status == "complete"
        assert r.parameters["integrator"] == name
        assert r.parameters["sweeps_per_step"] == per_step
        assert r.parameters["courant"] == INTEGRATORS[name].courant
        with h5py.File(r.path, "r") as f:
            steps, sweeps = int(f.attrs["steps"]), int(f.attrs["sweeps"])
        assert steps == int(r.series["step"][-1]) > 10
        assert sweeps == per_step * steps
        dt_cfl = INTEGRATORS[name].courant * r.parameters["dx"] / r.parameters["c0"]
        assert np.all(r.series["dt"][1:] <= dt_cfl * (1 + 1e-12))
        assert r.scene["integrator"] == name  # the resolved scene keeps it too


# --------------------------------------------------------------------------- one step against NumPy
def reference_rk4_step(store: ParticleStore, phys: Physics, dt: float) -> np.ndarray:
    """One classic RK4 step (METHOD §3) with every right-hand side from the brute-force NumPy
    sums (tests/reference.py): each sweep resets the dummies' density and velocity and the
    inflow buffer's density, the stages move every particle that is not a wall."""
    import reference as ref

    n = store.n
    m, kind = store.m[:n].copy(), store.kind[:n].copy()
    moving = ~np.isin(kind, (WALL, WALL_FIRST))

    def sweep(y):
        out = ref.force_sweep(*(y[:, k] for k in range(5)), m, kind, **phys.ref_kwargs())
        y = y.copy()
        y[:, 2], y[:, 3], y[:, 4] = out["u"], out["w"], out["rho"]
        return y, out["rates"]

    y, k1 = sweep(store.state[:n].copy())
    y0, acc = y.copy(), k1.copy()
    for h, w in ((0.5 * dt, 2.0), (0.5 * dt, 2.0), (dt, 1.0)):
        y[moving] = y0[moving] + h * k1[moving]
        y, k1 = sweep(y)
        acc[moving] += w * k1[moving]
    y[moving] = y0[moving] + dt / 6.0 * acc[moving]
    return y


@pytest.mark.parametrize("correction", [1.0, 0.0], ids=["corr", "nocorr"])
@pytest.mark.parametrize("gravity", [(0.0, -9.81), (1.7, -9.6)], ids=["g_down", "g_tilted"])
def test_rk4_step_matches_numpy_reference(correction, gravity):
    """One fused Fortran RK4 step (table exponential, gathered aux, the correction as
    (A_i + A_j)(phi_j - phi_i)) against RK4 on the plain NumPy sums, on jittered water with
    random velocities, dummy walls and both buffers: every field within 1e-12 of the step's
    own change of that field (its largest |y1 - y0| over the moving particles); measured:
    positions identical, velocities 2e-15, densities 3e-14 (the dummies' extrapolated
    densities included)."""
    phys = Physics(gx=gravity[0], gz=gravity[1], correction=correction, inflow=1)
    store = random_scene(np.random.default_rng(21), phys)
    n = store.n
    dt = 2.0e-4  # below the CFL limit of this scene (0.25 dx / (c0 + |u|) = 2.4e-4 s)
    expected = reference_rk4_step(store, phys, dt)
    start = store.state[:n].copy()
    grid = grid_around(store.x, store.z, KAPPA * phys.dx)
    cell_start = np.zeros(grid.ncell + 1, dtype=np.int32)
    taken, status, bad = step("rk4", store, phys, grid, cell_start, 0.25, dt)
    assert status == 0 and taken == dt
    moving = ~np.isin(store.kinds, (WALL, WALL_FIRST))
    for k, name in enumerate(("x", "z", "u", "w", "rho")):
        change = np.max(np.abs(expected[moving, k] - start[moving, k]))
        err = np.max(np.abs(store.state[:n, k] - expected[:, k]))
        assert change > 0.0, name
        assert err <= 1e-12 * change, f"{name}: {err:.3e} of a change {change:.3e} ({err / change:.2e})"
