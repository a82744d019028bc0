"""Thin plates (METHOD §4: "the thin weir plate has fluid on both sides, so a fluid particle
must only see the dummy layers of its own side"): a plate thinner than the kernel support
with water at different levels on its two sides, and water over its crest."""

import math

import numpy as np
import pytest

import reference as ref
import weirsph
from helpers import Physics, sweep
from weirsph.compile import compile_scene
from weirsph.particles import FLUID, WALL, WALL_FIRST
from weirsph.scene import SceneError
from weirsph.solver import Simulation

RES = 15          # H/dx with H = 0.3 m: dx = 0.02 m
DX = 0.3 / RES


def divided_tank(layers, crest=0.45, over=False, res=RES):
    """0.3 m of water left of a plate `layers` lattice columns thick at x = 0.3 m, 0.1 m
    right of it; with ``over``, a water block also sits on the crest (crest below 0.3 m)."""
    dx = 0.3 / res
    fluid = [
        {"name": "deep", "x": [0.0, 0.3], "z": [0.0, 0.3], "pressure": "hydrostatic"},
        {"name": "shallow", "x": [0.3 + layers * dx, 0.6], "z": [0.0, 0.1], "pressure": "hydrostatic"},
    ]
    if over:
        fluid.append({"name": "on the crest", "x": [0.3, 0.3 + layers * dx], "z": [crest, 0.3],
                      "pressure": "hydrostatic", "surface": 0.3})
    return weirsph.load_scene({
        "name": "divided_tank", "depth": 0.3, "resolution": res, "t_end": 1.0, "output_interval": 0.1,
        "domain": {"x": [-0.2, 0.8], "z": [-0.2, 0.6]},
        "fluid": fluid,
        "wall": [
            {"name": "bed", "x": [-0.2, 0.8], "z": [-0.2, 0.0]},
            {"name": "left", "x": [-0.2, 0.0], "z": [-0.2, 0.6]},
            {"name": "right", "x": [0.6, 0.8], "z": [-0.2, 0.6]},
        ],
        "plate": [{"name": "divider", "x": 0.3, "z": [-0.2, crest], "layers": layers}],
    })


def physics_of(c, correction=1.0):
    n_plates, plates = c.plates
    return Physics(dx=c.dx, rho0=c.rho0, c0=c.c0, gx=c.gravity[0], gz=c.gravity[1], repulsion_d=c.repulsion_d,
                   correction=correction, plates=plates, n_plates=n_plates)


@pytest.mark.parametrize("layers", [1, 2, 3])
def test_face_dummies_layout(layers):
    """Each face gets wall_layers (4) dummy columns: the plate's own columns and ghosts
    beyond it; plates at least 4 columns thick are ordinary walls."""
    c = compile_scene(divided_tank(layers))
    s = c.store
    assert c.plates[0] == 1 and "thin_plates" in c.effects
    xm = c.plates[1][0, 0]
    assert xm == pytest.approx(0.3 + 0.5 * layers * DX)
    face = s.face[: s.n]
    above_bed = s.z > 0
    for code, sign in ((1, 1), (2, 1), (3, -1), (4, -1)):
        cols = np.unique(np.round(s.x[(face == code) & above_bed] / DX - 0.5).astype(int))
        real = code in (1, 3)
        assert len(cols) == (layers if real else 4 - layers), (code, cols)
        # real columns inside the plate, ghosts on the far side of the mid-plane
        inside = np.abs(s.x[(face == code)] - xm) < 0.5 * layers * DX
        assert np.all(inside) if real else np.all(sign * (s.x[face == code] - xm) > 0)
    # the first layer of each face, and the crest row, repel
    assert np.all(s.kinds[(face == 1) & above_bed & (np.abs(s.x - (0.3 + 0.5 * DX)) < 1e-9)] == WALL_FIRST)
    top = s.z[face == 1].max()
    assert np.all(s.kinds[(face == 1) & (s.z == top)] == WALL_FIRST)
    assert compile_scene(divided_tank(4)).plates[0] == 0


@pytest.mark.parametrize("layers", [1, 2, 3])
@pytest.mark.parametrize("correction", [1.0, 0.0], ids=["corr", "nocorr"])
def test_sweep_matches_reference_across_a_thin_plate(layers, correction):
    """The Fortran sums with thin-plate visibility against the brute-force NumPy reference,
    on jittered water on both sides of the plate and over its crest."""
    c = compile_scene(divided_tank(layers, crest=0.2, over=True))
    s = c.store.copy()  # the compiled store is read-only: a writable copy to jitter
    rng = np.random.default_rng(layers)
    fl = np.flatnonzero(s.kinds == FLUID)
    s.state[fl, 0] += rng.uniform(-0.25, 0.25, fl.size) * DX
    s.state[fl, 1] += rng.uniform(-0.25, 0.25, fl.size) * DX
    s.state[fl, 2] = rng.uniform(-0.5, 0.5, fl.size)
    s.state[fl, 3] = rng.uniform(-0.5, 0.5, fl.size)
    s.state[fl, 4] *= 1.0 + 0.005 * rng.uniform(-1, 1, fl.size)
    phys = physics_of(c, correction)
    n = s.n
    args = [s.state[:n, k].copy() for k in range(5)] + [s.m[:n].copy(), s.kind[:n].copy()]
    expected = ref.force_sweep(*args, face=s.face[:n].copy(), **phys.ref_kwargs())
    blind = ref.force_sweep(*args, **{**phys.ref_kwargs(), "plates": None})
    status, _ = sweep(s, phys)
    assert status == 0
    for k, name in enumerate(("dx/dt", "dz/dt", "du/dt", "dw/dt", "drho/dt")):
        e = expected["rates"][:, k]
        scale = math.sqrt(np.mean(e**2))
        err = np.max(np.abs(s.rates[:n, k] - e)) / scale
        assert err <= 1e-10, f"{name}: {err:.3e}"
    walls = np.isin(s.kinds, (WALL, WALL_FIRST))
    p_err = np.max(np.abs(s.aux[:n, 0][walls] - expected["p"][walls])) / np.max(expected["p"][walls])
    assert p_err <= 1e-10
    # the comparison is not vacuous: without the visibility rules the plate leaks pressure
    assert np.max(np.abs(blind["rates"][fl, 3] - expected["rates"][fl, 3])) > 10.0


def test_sweep_matches_reference_with_more_neighbours_than_one_list():
    """Water five times as dense as the lattice beside and over a thin plate: a particle has
    more visible neighbours than one list of the neighbour walk holds (64,
    fortran/neighbour_walk.f90: list_len), so every walk near the plate (the fluid's sums
    and the face dummies' extrapolation) resumes where its list filled; the sums must still
    be the brute-force NumPy reference's."""
    c = compile_scene(divided_tank(2, crest=0.2, over=True))
    s = c.store.copy()
    rng = np.random.default_rng(7)
    fl = np.flatnonzero(s.kinds == FLUID)
    x, z = s.state[fl, 0], s.state[fl, 1]
    keep = np.abs(x - 0.3) > 0.6 * DX  # no other particle inside the plate's columns
    for _ in range(4):
        s.add(x[keep] + rng.uniform(-0.3, 0.3, keep.sum()) * DX, z[keep] + rng.uniform(-0.3, 0.3, keep.sum()) * DX,
              0.0, 0.0, s.state[fl[keep], 4], s.m[fl[keep]], FLUID)
    fl = np.flatnonzero(s.kinds == FLUID)
    s.state[fl, 2] = rng.uniform(-0.5, 0.5, fl.size)
    s.state[fl, 3] = rng.uniform(-0.5, 0.5, fl.size)
    phys = physics_of(c)
    n = s.n
    pi, pj = ref.brute_pairs(s.state[:n, 0], s.state[:n, 1], ref.KAPPA * DX)
    near = np.abs(s.state[:n, 0] - 0.3) < 3 * DX
    water = s.kinds == FLUID
    counts = np.bincount(pi, minlength=n)  # every partner of a fluid particle
    sources = np.bincount(pi[water[pj]], minlength=n)  # the fluid partners of a dummy
    assert counts[near & water].max() > 2 * 64 and sources[near & ~water].max() > 64
    args = [s.state[:n, k].copy() for k in range(5)] + [s.m[:n].copy(), s.kind[:n].copy()]
    expected = ref.force_sweep(*args, face=s.face[:n].copy(), **phys.ref_kwargs())
    status, _ = sweep(s, phys)
    assert status == 0
    for k, name in enumerate(("dx/dt", "dz/dt", "du/dt", "dw/dt", "drho/dt")):
        e = expected["rates"][:, k]
        err = np.max(np.abs(s.rates[:n, k] - e)) / math.sqrt(np.mean(e**2))
        assert err <= 1e-10, f"{name}: {err:.3e}"
    walls = np.isin(s.kinds, (WALL, WALL_FIRST))
    assert np.max(np.abs(s.aux[:n, 0][walls] - expected["p"][walls])) <= 1e-10 * np.max(expected["p"][walls])


@pytest.mark.parametrize("layers", [1, 2, 3])
def test_divided_tank_stays_at_rest(layers):
    """0.3 m of water against 0.1 m across a thin plate for t = 1 s (t* = 5.7): no particle
    crosses, both levels hold, both faces carry their own side's hydrostatic pressure and
    the water stays as quiet as beside a plate 4 columns thick (|u| < 0.05 m/s, about
    3 % of sqrt(g H)).  The same tank with the visibility rules switched off (each side
    feeling the other's dummies) is driven at over 40 m/s^2 at t = 0, against below
    0.1 m/s^2 with them (the residual beside a thick wall)."""
    c = compile_scene(divided_tank(layers))
    sim = Simulation(c)
    s = sim.store
    xm = c.plates[1][0, 0]
    fl = s.kinds == FLUID
    left0, right0 = np.count_nonzero(fl & (s.x < xm)), np.count_nonzero(fl & (s.x > xm))
    near = fl & (np.abs(s.x - xm) < 3 * DX) & (s.z < 0.1 - 3 * DX)  # beyond the surfaces' reach

    def residual():
        sim.sweep()
        return np.hypot(s.rates[: s.n, 2], s.rates[: s.n, 3])[near].max()

    plates = sim.plates
    sim.plates = (0, plates[1])
    blind = residual()
    sim.plates = plates
    assert residual() < 0.1 and blind > 40.0
    vmax = 0.0
    while sim.t < 1.0:
        sim.step(1.0)
        if sim.steps % 50 == 0:
            vmax = max(vmax, np.hypot(s.u, s.w)[s.kinds == FLUID].max())
    fl = s.kinds == FLUID
    assert np.count_nonzero(fl & (s.x < xm)) == left0 and np.count_nonzero(fl & (s.x > xm)) == right0
    assert abs(s.z[fl & (s.x < xm)].max() - 0.29) < 0.25 * DX
    assert abs(s.z[fl & (s.x > xm)].max() - 0.09) < 0.25 * DX
    assert vmax < 0.05
    for code, level in ((1, 0.3), (3, 0.1)):
        sel = (s.face[: s.n] == code) & (s.z > 0) & (s.z < 0.05)
        expected = c.rho0 * 9.81 * (level - s.z[sel])
        np.testing.assert_allclose(s.p[sel], expected, rtol=0.05, atol=0.02 * c.rho0 * 9.81 * 0.3)


def test_plate_must_fit_the_lattice():
    with pytest.raises(SceneError, match="layers"):
        divided_tank(0)


def test_particle_through_a_thin_plate_is_caught():
    """A particle driven through a one-column plate (repulsion off, 60 m/s towards it) stops
    the run with an error naming the plate, although no check at sampling times could see
    it inside a plate one dx thick."""
    from weirsph.solver import InstabilityError

    scene = divided_tank(1).with_values(wall_repulsion=False)
    c = compile_scene(scene)
    sim = Simulation(c)
    s = sim.store
    xm = c.plates[1][0, 0]
    fl = np.flatnonzero(s.kinds == FLUID)
    i = fl[np.argmin(np.abs(s.x[fl] - (xm - DX)) + np.abs(s.z[fl] - 0.15))]
    s.state[i, 2] = 60.0
    with pytest.raises(InstabilityError, match="thin plate at x = 0.31") as err:
        for _ in range(50):
            sim.step(1.0)
    assert err.value.quantity == "position"
