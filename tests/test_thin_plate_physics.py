"""Thin plates against thick walls: the physics that does not depend on a plate's thickness.

tests/test_thin_plates.py holds the core's sums to tests/reference.py, which restates the
visibility rules of fortran/thin_plates.f90 (a fluid particle sees only the dummies of its own
side of a thin plate), so an error in the rules would be shared by both.  These tests share
nothing with the rules.  The same water stands or flows against a plate one lattice column
thick (``layers = 1``: the thin-plate dummies and rules) and against a rectangular wall four
columns thick (an ordinary wall: no thin-plate code at all), both with their upstream face at
x = 0.3 m and their top at the same height.  What happens upstream of the face does not depend
on how thick the obstacle is behind it, and no water may go through either: a particle is
followed step by step (the store is never re-ordered, so a row is a particle) and its path
from one step to the next must not cross the obstacle's mid-plane below its top.

Coarse and short, H/dx = 15 (dx = 0.02 m, 150 to 225 fluid particles): about 10 s of CPU on
one core for the four runs.
"""

import math

import numpy as np
import pytest

import weirsph
from weirsph.analysis import estimators as E
from weirsph.compile import compile_scene
from weirsph.particles import FLUID
from weirsph.solver import Simulation

RES = 15                 # resolution: dx = 0.3 m / 15
DX = 0.3 / RES
FACE = 0.3               # upstream face of the plate and of the wall [m]
THICK = 4                # the wall's thickness in dx: at least wall_layers, an ordinary wall
RHO_G = 1000.0 * 9.81    # rho0 g [Pa/m]


def tank(thin: bool, level: float, crest: float, t_end: float):
    """A reservoir of water ``level`` deep between the left wall and the obstacle's upstream
    face at x = FACE, dry beyond it up to a wall at x = 0.9 m; the obstacle's top at
    ``crest``: a plate one column thick (``thin``) or a rectangular wall THICK columns thick."""
    walls = [
        {"name": "bed", "x": [-0.2, 1.0], "z": [-0.2, 0.0]},
        {"name": "left", "x": [-0.2, 0.0], "z": [-0.2, 0.5]},
        {"name": "right", "x": [0.9, 1.0], "z": [-0.2, 0.5]},
    ]
    data = {
        "name": "thin_or_thick", "depth": 0.3, "resolution": RES, "t_end": t_end, "output_interval": t_end,
        "cell_order_interval": 0,  # rows stay put: row i is the same particle throughout
        "domain": {"x": [-0.2, 1.0], "z": [-0.2, 0.5]},
        "fluid": [{"name": "reservoir", "x": [0.0, FACE], "z": [0.0, level], "pressure": "hydrostatic"}],
        "wall": walls,
    }
    if thin:
        data["plate"] = [{"name": "plate", "x": FACE, "z": [-0.2, crest], "layers": 1}]
    else:
        walls.append({"name": "block", "x": [FACE, FACE + THICK * DX], "z": [0.0, crest]})
    return weirsph.load_scene(data)


def run(thin: bool, level: float, crest: float, t_end: float, interval: float, sample):
    """Step the tank to t_end, calling ``sample(sim)`` every ``interval`` seconds (and at
    t = 0), and follow every fluid particle across the obstacle's mid-plane.  Returns the
    samples, the crossings below the top, the fluid particles on the far side at the end
    that did not get there over the top, and the simulation."""
    c = compile_scene(tank(thin, level, crest, t_end))
    assert c.plates[0] == (1 if thin else 0)  # the thin plate takes the thin-plate path, the wall does not
    sim = Simulation(c)
    s = sim.store
    n = s.n
    xm = FACE + (0.5 if thin else 0.5 * THICK) * DX  # the obstacle's mid-plane
    over = np.zeros(n, dtype=bool)                   # on the far side, having come over the top
    through = 0
    x0, z0 = s.x.copy(), s.z.copy()
    sim.sweep()  # the pressures of the initial state
    samples = [sample(sim)]
    next_sample = interval
    while sim.t < t_end - 1e-12:
        sim.step(min(next_sample, t_end) - sim.t)
        assert s.n == n
        x1, z1 = s.x, s.z
        crossed = (s.kinds == FLUID) & ((x0 - xm) * (x1 - xm) < 0)
        if crossed.any():
            rows = np.flatnonzero(crossed)
            zc = z0[rows] + (z1[rows] - z0[rows]) * (xm - x0[rows]) / (x1[rows] - x0[rows])
            through += int(np.count_nonzero(zc < crest))
            over[rows[(zc >= crest) & (x1[rows] > xm)]] = True
            over[rows[(zc >= crest) & (x1[rows] < xm)]] = False
        x0, z0 = x1.copy(), z1.copy()
        if sim.t >= next_sample - 1e-12:
            samples.append(sample(sim))
            next_sample += interval
    far = (s.kinds == FLUID) & (s.x > xm)
    return samples, through, int(np.count_nonzero(far & ~over)), sim


# ---------------------------------------------------------------------------- still water
H_STILL = 0.2            # water depth [m], below the top of the obstacle
TOP_STILL = 0.3


def still_sample(sim):
    """Fluid positions and pressures, and the pressure error of the fluid column along the
    face below the top two rows, in rho0 g H (the tank tests' measure, tests/test_tank.py)."""
    s = sim.store
    fl = s.kinds == FLUID
    col = fl & (s.x > FACE - DX) & (s.x < FACE) & (s.z < H_STILL - 2 * DX)
    err = np.abs(s.p[col] - RHO_G * (H_STILL - s.z[col])).max() / (RHO_G * H_STILL)
    speed = np.hypot(s.u, s.w)[fl].max()
    return dict(t=sim.t, x=s.x[fl].copy(), z=s.z[fl].copy(), p=s.p[fl].copy(), col=int(col.sum()), err=err,
                speed=speed, top=s.z[fl].max() + 0.5 * DX)


@pytest.fixture(scope="module")
def still():
    """0.2 m of still water against the obstacle, dry beyond it, for t = 1 s (t* = 7)."""
    return {thin: run(thin, H_STILL, TOP_STILL, 1.0, 0.05, still_sample) for thin in (True, False)}


def test_still_water_against_a_thin_plate_stays_put(still):
    """Water on one side of a one-column plate, dry on the other: no particle crosses the
    plate, none reaches the dry side, the level holds (the top row within 0.25 dx), the
    water stays still (|u| < 0.05 m/s, the tank's figure, METHOD §4) and the fluid column
    along the plate carries the hydrostatic pressure rho0 g (H - z) within 2 % of rho0 g H
    (the tank tests' tolerance, tests/test_tank.py) at every sample."""
    samples, through, strays, sim = still[True]
    assert through == 0 and strays == 0
    s = sim.store
    fl = s.kinds == FLUID
    assert np.count_nonzero(fl) == samples[0]["x"].size and np.count_nonzero(fl & (s.x > FACE)) == 0
    for row in samples:
        assert row["col"] >= round((H_STILL - 2 * DX) / DX) - 1, row["t"]  # the column is all there
        assert row["err"] < 0.02, (row["t"], row["err"])
        assert row["speed"] < 0.05, (row["t"], row["speed"])
        assert abs(row["top"] - H_STILL) < 0.25 * DX, (row["t"], row["top"])
        assert row["x"].max() < FACE


def test_still_water_sees_the_same_plate_thin_or_thick(still):
    """With the far side dry, a fluid particle beside the one-column plate sees its own face's
    four dummy columns where the thick wall has its four: the two runs are the same sums in
    another order, so every particle's position and pressure agree to rounding (1e-6 dx and
    1e-6 rho0 g H; a particle that saw the far face's dummies, or none behind its own, would
    feel O(1) differences: 40 m/s^2 at t = 0 in tests/test_thin_plates.py)."""
    thin, thick = still[True][0], still[False][0]
    assert len(thin) == len(thick) == 21
    for a, b in zip(thin, thick):
        assert a["t"] == pytest.approx(b["t"], abs=1e-12)
        assert np.abs(a["x"] - b["x"]).max() < 1e-6 * DX and np.abs(a["z"] - b["z"]).max() < 1e-6 * DX
        assert np.abs(a["p"] - b["p"]).max() < 1e-6 * RHO_G * H_STILL, a["t"]
    assert still[False][1] == 0 and still[False][2] == 0


# ---------------------------------------------------------------------------- overflow
H_OVER = 0.3             # reservoir level at t = 0 [m]
CREST = 0.2              # top of the obstacle: head h0 = 0.1 m = 5 dx over it
H0 = H_OVER - CREST
T_OVER = 0.3             # [s], t sqrt(g/h0) = 3: the first fraction of a second of the spill
GAUGE = 0.1              # the reservoir's gauge, 0.2 m (10 dx) upstream of the face [m]
PROFILE_Z = np.arange(0.5 * DX, CREST - 2.5 * DX, DX)  # below the crest's drawdown: z <= crest - 3 dx


def over_sample(sim):
    """Particles past the upstream face (the water drained from the reservoir), the level at
    the gauge and the SPH pressure profile half a spacing upstream of the face."""
    s = sim.store
    fl = s.kinds == FLUID
    return dict(t=sim.t, passed=int(np.count_nonzero(fl & (s.x >= FACE))),
                level=float(E.free_surface_level(s.x, s.z, s.kinds, GAUGE, DX)),
                p=E.vertical_profile(s.x, s.z, s.p, s.field("vol"), s.kinds, FACE - 0.5 * DX, PROFILE_Z, DX))


@pytest.fixture(scope="module")
def overflow():
    """The reservoir 0.1 m over the top released at t = 0, to t = 0.3 s."""
    return {thin: run(thin, H_OVER, CREST, T_OVER, 0.01, over_sample) for thin in (True, False)}


def test_no_water_through_the_plate_when_it_overflows(overflow):
    """Water spills over the top of both obstacles, and every particle on the far side got
    there over the top: no path crosses the mid-plane below it, through the one-column plate
    or through the wall."""
    for thin in (True, False):
        samples, through, strays, sim = overflow[thin]
        assert through == 0 and strays == 0, ("thin" if thin else "thick", through, strays)
        s = sim.store
        assert np.count_nonzero((s.kinds == FLUID) & (s.x > FACE + THICK * DX)) > 10  # it did overflow


def test_overflow_upstream_is_the_same_thin_or_thick(overflow):
    """Upstream of the common face the flow over a thin plate and over a thick wall of the
    same height is the same flow to within a spacing, sampled every 0.01 s to t = 0.3 s:

    * drained volume (particles past the face): the stream over the crest is at most h0 deep
      at the face, h0/dx particle rows, so the same stream displaced by up to one spacing at
      the face changes the count by at most ceil(h0/dx) = 5 particles (of 25 drained by
      t = 0.3 s; measured at most 3);
    * level at the gauge 10 dx upstream: that volume spread over the reservoir's length L,
      h0 dx / L = dx/3 (measured at most 0.09 dx);
    * pressure half a spacing upstream of the face, below the crest's drawdown (z from dx/2
      to crest - 3 dx), averaged over t = 0.05 to 0.3 s (single samples carry the acoustic
      noise of the release, 10 to 20 % of rho0 g H): within the tank tests' 2 % of rho0 g H0
      (measured 0.2 %).
    """
    thin, thick = overflow[True][0], overflow[False][0]
    assert len(thin) == len(thick) == 31
    bound_n = math.ceil(H0 / DX - 1e-9)
    for a, b in zip(thin, thick):
        assert a["t"] == pytest.approx(b["t"], abs=1e-12)
        assert abs(a["passed"] - b["passed"]) <= bound_n, (a["t"], a["passed"], b["passed"])
        assert abs(a["level"] - b["level"]) <= H0 * DX / FACE, (a["t"], (a["level"] - b["level"]) / DX)
    assert thin[-1]["passed"] > 3 * bound_n  # the bound is a fraction of what drained
    assert thin[-1]["level"] < H_OVER - DX  # and the level did fall
    pa = np.mean([r["p"] for r in thin if r["t"] >= 0.05 - 1e-12], axis=0)
    pb = np.mean([r["p"] for r in thick if r["t"] >= 0.05 - 1e-12], axis=0)
    assert np.abs(pa - pb).max() < 0.02 * RHO_G * H_OVER, np.abs(pa - pb).max() / (RHO_G * H_OVER)
    # and it is the reservoir's pressure, rising with depth, not a plate's artefact near zero
    assert np.all(np.diff(pa) < 0) and pa[0] > 0.7 * RHO_G * H_OVER
