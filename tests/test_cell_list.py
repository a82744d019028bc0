"""The cell-linked list (fortran/cell_list.f90) through ``core.neighbour_pairs``: it must find
exactly the pairs closer than the support that a brute-force search finds."""

import math

import numpy as np
import pytest

import reference as ref
from helpers import Grid, grid_around
from weirsph import core


def cell_pairs(x, z, support, grid, max_pairs=None):
    """Run neighbour_pairs; returns (set of 0-based pairs, npairs, status, cell_of, cell_start, order)."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    z = np.ascontiguousarray(z, dtype=np.float64)
    n = x.size
    cell_of = np.zeros(n, dtype=np.int32)
    order = np.zeros(n, dtype=np.int32)
    cell_start = np.zeros(grid.ncell + 1, dtype=np.int32)
    if max_pairs is None:
        max_pairs = max(n * n, 1)
    pi = np.zeros(max_pairs, dtype=np.int32)
    pj = np.zeros(max_pairs, dtype=np.int32)
    npairs, status = core.neighbour_pairs(x, z, support, grid, cell_of, cell_start, order, pi, pj)
    k = min(npairs, max_pairs)
    pairs = set(zip((pi[:k] - 1).tolist(), (pj[:k] - 1).tolist()))
    return pairs, int(npairs), int(status), cell_of, cell_start, order


def brute_set(x, z, support):
    i, j = ref.brute_pairs(x, z, support)
    return set(zip(i.tolist(), j.tolist()))


def check_list_invariants(x, z, grid, cell_of, cell_start, order):
    """order is a permutation sorted by cell, ascending index inside a cell, and cell_of is
    the cell c = cz*ncx + cx + 1 that contains each particle."""
    n = x.size
    assert sorted(order.tolist()) == list(range(1, n + 1))
    assert cell_start[0] == 1 and cell_start[-1] == n + 1
    assert np.all(np.diff(cell_start) >= 0)
    cx = np.floor((x - grid.xmin) / grid.cell_size).astype(int)
    cz = np.floor((z - grid.zmin) / grid.cell_size).astype(int)
    np.testing.assert_array_equal(cell_of, cz * grid.ncx + cx + 1)
    for c in range(grid.ncell):
        members = order[cell_start[c] - 1 : cell_start[c + 1] - 1]
        assert np.all(cell_of[members - 1] == c + 1)
        assert np.all(np.diff(members) > 0)


def uniform_set(rng, n, size):
    return rng.uniform(0.0, size, n), rng.uniform(0.0, size, n)


def clustered_set(rng, n, size):
    """Tight clusters (many particles per cell) plus exact duplicates (distance 0)."""
    centres = rng.uniform(0.2 * size, 0.8 * size, (4, 2))
    which = rng.integers(0, 4, n)
    x = centres[which, 0] + rng.normal(0, 0.01 * size, n)
    z = centres[which, 1] + rng.normal(0, 0.01 * size, n)
    x[-5:] = x[0]
    z[-5:] = z[0]
    return x, z


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("layout", ["uniform", "clustered"])
@pytest.mark.parametrize("cell_factor", [0.5, 0.61, 1.0, 1.37])
def test_random_sets(seed, layout, cell_factor):
    rng = np.random.default_rng(seed)
    support = 0.06
    x, z = (uniform_set if layout == "uniform" else clustered_set)(rng, 400, 1.0)
    grid = grid_around(x, z, cell_factor * support, pad=rng.uniform(0.0, 0.5) * support)
    pairs, npairs, status, cell_of, cell_start, order = cell_pairs(x, z, support, grid)
    assert status == 0
    expected = brute_set(x, z, support)
    assert len(expected) > 100
    assert npairs == len(expected)  # no pair twice
    assert pairs == expected
    check_list_invariants(x, z, grid, cell_of, cell_start, order)


def test_points_on_cell_edges():
    """Particles exactly on cell boundaries (x = xmin + k h), the lower grid edge, the last
    representable coordinate below the upper edge, and pairs at exactly the support
    distance (excluded: r < kappa d, not <=).  h = 1/8 so every coordinate is exact."""
    h = 0.125
    support = h
    k = np.arange(0, 8)
    gx, gz = np.meshgrid(k * h, k * h, indexing="ij")
    x = gx.ravel()
    z = gz.ravel()
    # half-way points and points a hair inside the support from lattice points
    x = np.concatenate([x, x[:20] + 0.5 * h, [np.nextafter(8 * h, 0.0), 0.0, 3 * h - 1e-9]])
    z = np.concatenate([z, z[:20] + 0.25 * h, [np.nextafter(8 * h, 0.0), np.nextafter(8 * h, 0.0), 4 * h]])

    grid = Grid(0.0, 0.0, h, 8, 8)  # the points fill the grid to its edges
    pairs, npairs, status, cell_of, cell_start, order = cell_pairs(x, z, support, grid)
    assert status == 0
    expected = brute_set(x, z, support)
    # the lattice neighbours at exactly h are not pairs, the hair-inside ones are
    assert (0, 1) not in expected
    assert len(expected) > 0
    assert npairs == len(expected)
    assert pairs == expected
    check_list_invariants(x, z, grid, cell_of, cell_start, order)


@pytest.mark.parametrize("points", [[(0.0, 0.0)], [(0.001, 0.001), (2.399, 2.399), (2.39, 2.395)]])
def test_near_empty_grid(points):
    """One particle, or three in opposite corners of a 40 x 40 grid (almost every cell empty)."""
    x = np.array([p[0] for p in points])
    z = np.array([p[1] for p in points])

    grid = Grid(-0.0, -0.0, 0.06, 40, 40)
    pairs, npairs, status, cell_of, cell_start, order = cell_pairs(x, z, 0.06, grid)
    assert status == 0
    assert pairs == brute_set(x, z, 0.06)
    assert npairs == len(pairs)
    check_list_invariants(x, z, grid, cell_of, cell_start, order)


def test_max_pairs_truncation():
    """With too small a pair buffer, npairs still counts every pair and the stored ones are true pairs."""
    rng = np.random.default_rng(7)
    x, z = uniform_set(rng, 200, 0.5)
    grid = grid_around(x, z, 0.06)
    expected = brute_set(x, z, 0.06)
    pairs, npairs, status, *_ = cell_pairs(x, z, 0.06, grid, max_pairs=50)
    assert status == 0
    assert npairs == len(expected) > 50
    assert len(pairs) == 50 and pairs <= expected


@pytest.mark.parametrize(
    "where",
    ["left", "below", "right_edge", "top_edge", "far", "nan"],
)
def test_particle_outside_grid(where):
    """status is the 1-based index of the first particle outside the grid (NaN counts as outside)."""
    rng = np.random.default_rng(11)

    grid = Grid(0.0, 0.0, 0.1, 10, 10)  # covers [0, 1) x [0, 1)
    x, z = rng.uniform(0.0, 1.0, 50), rng.uniform(0.0, 1.0, 50)
    bad = {"left": (-1e-12, 0.5), "below": (0.5, -1e-12), "right_edge": (1.0, 0.5),
           "top_edge": (0.5, 1.0), "far": (1e6, -1e6), "nan": (math.nan, 0.5)}[where]
    x[17], z[17] = bad
    x[33], z[33] = -5.0, -5.0  # a second one later: only the first is reported
    _, npairs, status, *_ = cell_pairs(x, z, 0.1, grid)
    assert status == 18
    assert npairs == 0


def test_cell_start_too_small():

    x = np.array([0.1, 0.2])
    z = np.array([0.1, 0.2])
    grid = Grid(0.0, 0.0, 0.1, 10, 10)
    cell_start = np.zeros(grid.ncell, dtype=np.int32)  # one short
    cell_of = np.zeros(2, dtype=np.int32)
    order = np.zeros(2, dtype=np.int32)
    pi = np.zeros(4, dtype=np.int32)
    pj = np.zeros(4, dtype=np.int32)
    npairs, status = core.neighbour_pairs(x, z, 0.1, grid, cell_of, cell_start, order, pi, pj)
    assert status == -1 and npairs == 0


def test_support_margin():
    """Pairs are those with r^2 < support^2 (1 - 1e-12) (kernel.f90): a pair 1e-13 inside the
    support radius is out, one 1e-11 inside is in, also when it straddles a cell boundary."""

    s = 0.06
    grid = Grid(-0.3, -0.3, s, 10, 10)
    for rel, is_pair in ((0.5e-13, False), (0.5e-11, True)):
        for x0 in (0.0, s - 0.25 * s, -0.5 * s):  # inside one cell, across one boundary
            x = np.array([x0, x0 + s * (1.0 - rel)])
            z = np.array([0.01, 0.01])
            pairs, npairs, status, *_ = cell_pairs(x, z, s, grid)
            assert status == 0
            assert (npairs == 2) is is_pair
            assert pairs == brute_set(x, z, s)


@pytest.mark.parametrize("cells_per_support", [1, 2])
def test_pairs_just_inside_support_across_cell_boundaries(cells_per_support):
    """Cells of the support or of half of it (as the solver uses): a pair just inside the
    support with one particle a hair below a cell boundary and the other a hair below the
    boundary cells_per_support + 1 further on in exact arithmetic must still be found,
    whatever the rounding of (x - xmin)/cell_size."""

    rng = np.random.default_rng(5)
    for _ in range(2000):
        h = rng.uniform(0.015, 0.15)
        s = h / cells_per_support
        xmin = -rng.uniform(0.0, 1.0)
        k = int(rng.integers(1, 100))
        xj = np.nextafter(xmin + k * s, -np.inf)
        xi = xj + h * (1.0 - 2e-12)
        x = np.array([xj, xi])
        z = np.zeros(2)
        pairs, npairs, status, *_ = cell_pairs(x, z, h, Grid(xmin, -h, s, k + 3 * cells_per_support, 2 * cells_per_support))
        assert status == 0
        assert pairs == brute_set(x, z, h) == {(0, 1), (1, 0)}


def test_cells_smaller_than_half_the_support_are_refused():
    """The walk reaches two cells each way: a grid of cells under half the support would miss
    neighbours, so the search refuses it (status -1) rather than return too few pairs."""
    rng = np.random.default_rng(3)
    x, z = uniform_set(rng, 200, 1.0)
    support = 0.06
    _, _, status, *_ = cell_pairs(x, z, support, grid_around(x, z, 0.499 * support))
    assert status == -1
    _, _, status, *_ = cell_pairs(x, z, support, grid_around(x, z, 0.5 * support))
    assert status == 0


@pytest.mark.parametrize("layout", ["uniform", "clustered"])
def test_neighbour_counts_match_brute_force(layout):
    """neighbour_counts (the benchmarks' pair count, no pair list) gives each particle the
    number of brute-force neighbours, on one thread and on two."""
    rng = np.random.default_rng(11)
    support = 0.06
    x, z = (uniform_set if layout == "uniform" else clustered_set)(rng, 500, 1.0)
    grid = grid_around(x, z, support)
    i, _ = ref.brute_pairs(x, z, support)
    expected = np.bincount(i, minlength=x.size)
    assert expected.sum() > 100 and expected.max() > expected.min()
    before = core.threads(0)
    try:
        for threads in (1, 2):
            core.threads(threads)
            counts = np.zeros(x.size, dtype=np.int32)
            cell_of, order = np.zeros(x.size, dtype=np.int32), np.zeros(x.size, dtype=np.int32)
            cell_start = np.zeros(grid.ncell + 1, dtype=np.int32)
            status = core.neighbour_counts(x, z, support, grid, cell_of, cell_start, order, counts)
            assert status == 0
            assert np.array_equal(counts, expected)
    finally:
        core.threads(before)


@pytest.mark.parametrize("around", [63, 64, 65, 128, 129])
def test_walks_of_exactly_one_or_two_full_lists(around):
    """A particle with as many neighbours as the walk's lists hold (64,
    fortran/neighbour_walk.f90: list_len), one fewer, one more, or twice as many: the walk
    hands them out in lists and stops at the first list that is not full, so none may be lost
    or counted twice at a list's edge. Particle 0 sits at the centre of a ring of ``around``
    particles inside its support."""
    support = 0.06
    angle = 2 * math.pi * np.arange(around) / around
    radius = 0.5 * support
    x = np.concatenate([[0.5], 0.5 + radius * np.cos(angle)])
    z = np.concatenate([[0.5], 0.5 + radius * np.sin(angle)])
    grid = grid_around(x, z, support)
    pairs, npairs, status, *_ = cell_pairs(x, z, support, grid)
    assert status == 0
    expected = brute_set(x, z, support)
    assert npairs == len(expected) and pairs == expected
    assert sum(1 for i, _ in expected if i == 0) == around
    counts = np.zeros(x.size, dtype=np.int32)
    cell_of, order = np.zeros(x.size, dtype=np.int32), np.zeros(x.size, dtype=np.int32)
    cell_start = np.zeros(grid.ncell + 1, dtype=np.int32)
    assert core.neighbour_counts(x, z, support, grid, cell_of, cell_start, order, counts) == 0
    assert counts[0] == around


def test_cell_list_alone_is_the_sweeps_list():
    """core.cell_list (the profile's neighbour-search timing) builds the same list as the
    search behind neighbour_pairs, sorted by cell; a particle outside the grid is named."""
    rng = np.random.default_rng(12)
    x, z = uniform_set(rng, 300, 1.0)
    grid = grid_around(x, z, 0.06)
    _, _, status, cell_of, cell_start, order = cell_pairs(x, z, 0.06, grid)
    assert status == 0
    c_of, c_start, c_order = (np.zeros_like(a) for a in (cell_of, cell_start, order))
    assert core.cell_list(x, z, grid, c_of, c_start, c_order) == 0
    assert np.array_equal(c_of, cell_of) and np.array_equal(c_start, cell_start) and np.array_equal(c_order, order)
    check_list_invariants(x, z, grid, c_of, c_start, c_order)
    x[17] = np.nan
    assert core.cell_list(x, z, grid, c_of, c_start, c_order) == 18
