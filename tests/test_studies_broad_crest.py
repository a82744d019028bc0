"""The broad-crested weir (broad_crested_weir, weirsph.studies.broad_crest): the critical-flow
discharge and its inverse, the crest-depth estimator on synthetic water with a pool against the
crest's face, and a coarse run (H/dx = 5, to its steady stop at about 3 s, under a minute here) whose
discharge coefficient is Bos's and whose flow passes the critical depth on the crest."""

import math

import numpy as np
import pytest

import weirsph
from weirsph.particles import FLUID, WALL
from weirsph.studies.broad_crest import (CD_BOS, broad_crest_measures, crest_depth, discharge_coefficient,
                                         total_head, weir_discharge)


@pytest.mark.parametrize("head", [0.02, 0.1, 0.5])
def test_ideal_weir_is_critical_flow_at_two_thirds_of_the_head(head):
    """Cd = 1 is critical flow: q = sqrt(g y_c^3) with y_c = 2/3 H1, the depth that carries q
    with the least specific energy y + q^2/(2 g y^2) = H1 (to 1e-12); Cd comes back from q."""
    g = 9.81
    q = weir_discharge(1.0, head, g)
    yc = (q * q / g) ** (1.0 / 3.0)
    assert yc == pytest.approx(2.0 * head / 3.0, rel=1e-12)
    assert yc + q * q / (2 * g * yc * yc) == pytest.approx(head, rel=1e-12)
    ys = np.linspace(0.3 * yc, 3 * yc, 2001)
    assert np.all(ys + q * q / (2 * g * ys * ys) >= head * (1 - 1e-12))
    for cd in (0.8, CD_BOS, 1.0):
        assert discharge_coefficient(weir_discharge(cd, head, g), head, g) == pytest.approx(cd, rel=1e-12)


def test_total_head_adds_the_approach_velocity_head():
    """A deep approach (P -> infinity) leaves h1; at the scene's P = 0.2 m the approach velocity
    head is 1.2 mm, 1.2 % of the head (1.8 % in Cd), and it grows as q^2."""
    g, q, h1 = 9.81, 0.0457, 0.098
    assert total_head(q, h1, 1e6, g) == pytest.approx(h1, rel=1e-12)
    extra = total_head(q, h1, 0.2, g) - h1
    assert extra == pytest.approx(0.00120, abs=2e-5)
    assert total_head(2 * q, h1, 0.2, g) - h1 == pytest.approx(4 * extra, rel=1e-12)


def _synthetic_crest(dx, rng, jitter):
    """A crest of wall particles (top z = 0.2) from x = 0.8 to 1.3, a pool against its
    upstream face up to z = 0.3, and on the crest water of depth d(x) = 0.06 - 0.04 (x - 0.8),
    all on a lattice of spacing dx jittered by ``jitter`` dx.  Returns x, z, kind, d."""
    top, xc, xe = 0.2, 0.8, 1.3
    xs, zs, ks = [], [], []
    for xi in np.arange(0.5 * dx, xc, dx):  # the pool, touching the crest's face
        for zi in np.arange(0.5 * dx, 0.3, dx):
            xs.append(xi), zs.append(zi), ks.append(FLUID)
    for xi in np.arange(xc + 0.5 * dx, xe, dx):
        for zi in np.arange(-3 * dx + 0.5 * dx, top, dx):  # the crest and the bed below it
            xs.append(xi), zs.append(zi), ks.append(WALL)
        d = 0.06 - 0.04 * (xi - xc)
        n = int(round(d / dx))
        for j in range(n):
            xs.append(xi), zs.append(top + (j + 0.5) * dx), ks.append(FLUID)
    x, z = np.array(xs), np.array(zs)
    x = x + jitter * dx * rng.uniform(-1, 1, x.size)
    z = z + jitter * dx * rng.uniform(-1, 1, z.size)
    return x, z, np.array(ks, dtype=np.int32)


@pytest.mark.parametrize("jitter", [0.0, 0.25])
def test_crest_depth_reads_the_water_on_the_crest_not_the_pool(jitter):
    """On a lattice the depth is n dx of the column's n rows (the volume's hat sums rows
    exactly, to 1e-12); jittered by a quarter spacing, the mean of 20 frames (the study
    averages its window's) over each 5 cm of crest is within 2 % of the set depth's mean
    there (a single section of one frame scatters by up to 15 %: a column's particles move
    across the hat).  At the corner itself only water above the crest's top counts: half the
    pool's 0.1 m above it and half the crest's first column, 0.08 m (the whole of the pool's
    0.3 m column would give 0.18 m), in the mean of the frames."""
    dx = 0.005
    rng = np.random.default_rng(7)
    xs = np.arange(0.8 + 0.5 * dx, 1.3 - 0.25 * dx, 0.5 * dx)
    frames = 1 if jitter == 0.0 else 20
    d = np.mean([crest_depth(x, z, dx * dx, kind, 0.2, xs, dx)
                 for x, z, kind in (_synthetic_crest(dx, rng, jitter) for _ in range(frames))], axis=0)
    cols = np.arange(0.8 + 0.5 * dx, 1.3, dx)
    exact = np.round((0.06 - 0.04 * (cols - 0.8)) / dx) * dx
    expect = np.interp(xs, cols, exact)
    inner = (xs > 0.8 + 2 * dx) & (xs < 1.3 - 2 * dx)
    if jitter == 0.0:
        assert np.max(np.abs(d[inner] / expect[inner] - 1.0)) < 1e-12
    else:
        for lo in np.arange(0.81, 1.25, 0.05):
            reach = inner & (xs >= lo) & (xs < lo + 0.05)
            assert abs(np.mean(d[reach]) / np.mean(expect[reach]) - 1.0) < 0.02, lo
    corner = np.mean([crest_depth(x, z, dx * dx, kind, 0.2, 0.8, dx)
                      for x, z, kind in (_synthetic_crest(dx, rng, jitter) for _ in range(frames))])
    assert corner == pytest.approx(0.08, rel=0.03)


@pytest.fixture(scope="module")
def coarse(tmp_path_factory):
    scene = weirsph.load_scene("broad_crested_weir", resolution=5)
    r = weirsph.run(scene, out=tmp_path_factory.mktemp("broad_crest"), quiet=True)
    return r, broad_crest_measures(r)


@pytest.mark.slow
def test_coarse_weir_reaches_a_steady_state_in_mass_balance(coarse):
    """At H/dx = 5 the run stops steady (mass balance within 1 % over the window) before t_end,
    and the head found itself at H1/L within Bos's band of a constant Cd."""
    r, m = coarse
    assert r.status == "complete"
    assert math.isfinite(r.steady_time) and r.steady_time < float(r.scene["t_end"])
    assert abs(m["balance"]) < 0.01, m["balance"]
    assert m["in_bos_range"], m["H1_over_L"]


@pytest.mark.slow
def test_coarse_weir_discharge_coefficient_is_bos(coarse):
    """Cd from q (imposed, passed in mass balance) and the total head within 5 % of Bos's 0.848
    at H/dx = 5 (measured: +1.6 %; the crest's stream is three particles deep, and 1 % in the
    head is 1.5 % in Cd); without the approach velocity head the coefficient is larger, as it
    must be."""
    _, m = coarse
    assert abs(m["cd"] / CD_BOS - 1.0) < 0.05, m["cd"]
    assert m["cd_static"] > m["cd"]


@pytest.mark.slow
def test_coarse_weir_passes_the_critical_depth_on_the_crest(coarse):
    """The crest is the control: the water enters it deeper than y_c (subcritical), is within
    25 % of y_c over its middle third, and leaves it at the brink shallower than the middle
    (measured at H/dx = 5: 1.4 y_c at the corner, 0.88 y_c mid-crest, 0.64 y_c at the brink)."""
    _, m = coarse
    d, yc = m["depth"], m["yc"]
    assert np.mean(d[:4]) > yc
    assert 0.75 < m["y_mid_over_yc"] < 1.25, m["y_mid_over_yc"]
    assert m["y_brink"] < m["y_mid"]
