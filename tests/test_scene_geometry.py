"""weirsph.scene.geometry and the lattice of weirsph.compile: solids, fluid blocks, dummy layers."""

from __future__ import annotations

import ast
import copy
from pathlib import Path

import numpy as np
import pytest
import shapely
from scene_tables import builtin_table, tank

import weirsph
from weirsph import builtin_scenes, compile_scene, load_scene
from weirsph.particles import FLUID, WALL, WALL_FIRST
from weirsph.scene import Rect, RectSolid, Solid, SceneError, validate
from weirsph.scene.geometry import (FluidReach, FluidShape, PolygonSolid, backing, boundary_core, built_line,
                                    spacing)

BUILTINS = sorted(builtin_scenes())


# ---------------------------------------------------------------- the Solid interface
def test_rect_solid_interface():
    s = RectSolid("wall", 2, Rect(1.0, 1.2, -0.2, 1.0), name="right", remove_at=0.5)
    assert isinstance(s, Solid)
    assert s.label == "wall[2] ('right')" and RectSolid("plate", 0, Rect(0, 1, 0, 1)).label == "plate[0]"
    assert s.bounds() == Rect(1.0, 1.2, -0.2, 1.0)
    assert s.thickness() == pytest.approx(0.2)
    assert s.present(0.0) and s.present(0.49) and not s.present(0.5)
    x = np.array([[1.1, 1.0], [0.9, 1.19]])
    z = np.array([[0.0, 0.0], [0.0, 0.99]])
    np.testing.assert_array_equal(s.contains(x, z), [[True, False], [False, True]])  # strictly inside
    assert s.overlap_area(Rect(1.1, 2.0, 0.0, 0.5)) == pytest.approx(0.1 * 0.5)
    # openings: one above the other, side by side, or not facing
    above = RectSolid("wall", 3, Rect(1.1, 1.3, 1.05, 1.5))
    beside = RectSolid("wall", 4, Rect(1.25, 1.4, 0.0, 0.5))
    apart = RectSolid("wall", 5, Rect(2.0, 2.1, 2.0, 2.1))
    assert s.opening(above) == pytest.approx(0.05) and s.opening(beside) == pytest.approx(0.05)
    assert s.opening(apart) is None
    assert not s.thin_plate(4)
    assert RectSolid("plate", 0, Rect(0, 0.025, 0, 1), layers=1).thin_plate(4)
    assert not RectSolid("plate", 0, Rect(0, 0.1, 0, 1), layers=4).thin_plate(4)


def test_the_solids_answer_for_their_dummies_containment_and_outline():
    """How a solid's dummies are placed, the region behind its first dummy layer and what a
    figure draws of it come from the solid itself: a rectangle's dummies fill its lattice
    cells, its core is its rectangle as built shrunk by dx/2 and its squares show its shape;
    a polygon's dummies follow the boundary, its core is that of the polygons together and
    a figure draws its outline."""
    dx, origin = 0.1, (0.0, 0.02)
    r = RectSolid("wall", 0, Rect(0.98, 1.21, -0.2, 1.0))
    assert not r.follows_boundary and r.outline() is None and r.rect == r.bounds()
    assert r.containment_core(dx, origin) == (built_line(0.98, dx) + 0.05, built_line(1.21, dx) - 0.05,
                                               built_line(-0.2, dx, 0.02) + 0.05, built_line(1.0, dx, 0.02) - 0.05)
    assert r.shape().equals(shapely.box(0.98, -0.2, 1.21, 1.0))
    p = PolygonSolid("wall", 1, [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    assert p.follows_boundary and p.containment_core(dx, origin) is None and p.rect is None
    assert p.shape() is p.polygon
    xs, zs = p.outline()
    assert list(zip(xs, zs)) == list(p.polygon.exterior.coords)
    core = boundary_core([r, p], dx)
    assert core.equals(p.polygon.buffer(-0.5 * dx, join_style="mitre", mitre_limit=10.0))
    assert boundary_core([r], dx) is None


@pytest.mark.parametrize("name", BUILTINS)
def test_one_function_gives_dx(name):
    """A scene's dx is spacing's, depth/resolution to the bit."""
    sc = load_scene(name)
    assert spacing(sc.data) == sc.dx == sc["depth"] / sc["resolution"]


def test_nothing_outside_the_scene_package_tests_a_solids_class():
    """Outside weirsph.scene a solid is seen through its interface only: no isinstance or
    issubclass names one of its classes."""
    package = Path(weirsph.__file__).resolve().parent
    classes = {"Solid", "RectSolid", "PolygonSolid"}
    found = []
    for path in sorted(package.rglob("*.py")):
        if path.relative_to(package).parts[0] == "scene":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) in ("isinstance", "issubclass") \
                    and len(node.args) == 2:
                names = {n.id if isinstance(n, ast.Name) else getattr(n, "attr", None) for n in ast.walk(node.args[1])}
                if names & classes:
                    found.append(f"{path.relative_to(package)}:{node.lineno}")
            if isinstance(node, ast.ImportFrom) and any(a.name in ("RectSolid", "PolygonSolid") for a in node.names):
                found.append(f"{path.relative_to(package)}:{node.lineno} (import)")
    assert not found, found


def test_backing_strips_only_across_thin_pairs_of_faces():
    s = RectSolid("wall", 0, Rect(-0.2, 1.2, -0.2, 0.0))
    assert s.backing_strips(0.025, 4) == []                      # 8 layers thick
    faces = dict(s.backing_strips(0.0625, 4))                    # 3.2 layers thick in z
    assert sorted(faces) == ["bottom", "top"]
    assert faces["bottom"] == Rect(-0.2, 1.2, -0.45, -0.2) and faces["top"] == Rect(-0.2, 1.2, 0.0, 0.25)


def test_backing_goes_beyond_the_domain_or_into_other_walls_never_into_water():
    sc = load_scene("tank_with_step", resolution=10)             # dx = 0.05: the step is 3 layers
    solids = sc.solids()
    strips, missing = backing(solids, sc.dx, 4, FluidReach(sc.data, sc.dx))
    assert missing == []
    # the step continues into the bed, below it, not into the water above it
    assert Rect(0.6, 1.2, -0.2, 0.0) in strips and Rect(0.6, 1.2, 0.15, 0.35) not in strips
    # fluid never reaches the domain's outside or the step
    reach = FluidReach(sc.data, sc.dx)
    assert not reach(np.array([-0.3, 0.9, 0.5]), np.array([0.3, 0.1, -0.1])).any()
    assert reach(np.array([0.3, 0.9]), np.array([0.3, 0.7])).all()


def test_fluid_reach_stops_at_a_sink():
    # draining_tank: water falls over the weir into the sink; under the bed, beyond the
    # sink, no water comes, so a coarse bed's dummies may continue there
    sc = load_scene("draining_tank")
    reach = FluidReach(sc.data, sc.dx)
    assert not reach(np.array([0.5]), np.array([-0.4])).any()
    assert reach(np.array([1.3, 0.5]), np.array([-0.5, 0.3])).all()


def test_fluid_shape_polygon_and_rectangle():
    rect = FluidShape({"shape": "rectangle", "x": [0.0, 1.0], "z": [0.0, 0.5], "points": None})
    tri = FluidShape({"shape": "polygon", "x": None, "z": None, "points": [[0, 0], [1, 0], [0, 1]]})
    x, z = np.array([0.2, 0.8, 0.2]), np.array([0.2, 0.4, 0.7])
    np.testing.assert_array_equal(rect.contains(x, z), [True, True, False])
    np.testing.assert_array_equal(tri.contains(x, z), [True, False, True])
    assert tri.bounds() == Rect(0, 1, 0, 1) and tri.top == 1 and rect.top == 0.5
    wall = RectSolid("wall", 0, Rect(0.6, 1.0, 0.6, 1.0))     # in the triangle's box, not in it
    assert tri.overlap_area(wall) == 0.0 and rect.overlap_area(wall) == 0.0
    assert rect.overlap_area(RectSolid("wall", 0, Rect(0.5, 1.5, 0.25, 1.0))) == pytest.approx(0.125)


# ---------------------------------------------------------------- the lattice
def test_polygon_fluid_equals_rectangles():
    poly = load_scene("tank_with_step")
    data = copy.deepcopy(poly.data)
    water = dict(name="water", shape="rectangle", points=None, velocity=[0.0, 0.0], pressure="hydrostatic", surface=0.5)
    data["fluid"] = [dict(water, x=[0.0, 0.6], z=[0.0, 0.5]), dict(water, name="over_step", x=[0.6, 1.0], z=[0.15, 0.5])]
    rect = validate(data)
    a, b = compile_scene(poly), compile_scene(rect)
    assert a.n_initial == b.n_initial
    assert a.n_initial["fluid"] == 20 * 24 + 16 * 14  # 0.6 m x 0.5 m plus 0.4 m x 0.35 m at dx = 0.025 m

    def fluid(c):
        s = c.store
        fl = s.mask(FLUID)
        cols = np.column_stack([s.x[fl], s.z[fl], s.rho[fl]])
        return cols[np.lexsort((cols[:, 1], cols[:, 0]))]

    np.testing.assert_allclose(fluid(a), fluid(b), rtol=0, atol=1e-12)


def _nearest(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each point of a (n, 2) to its nearest point of b (m, 2), brute force."""
    out = np.empty(len(a))
    for k in range(0, len(a), 512):
        d = a[k : k + 512, None, :] - b[None, :, :]
        out[k : k + 512] = np.sqrt(np.min(np.einsum("ijk,ijk->ij", d, d), axis=1))
    return out


@pytest.mark.parametrize("name", BUILTINS)
def test_uniform_lattice_across_walls(name):
    from weirsph.compile import has_polygon_walls

    scene = load_scene(name)
    c = compile_scene(scene)
    s, dx = c.store, c.dx
    if has_polygon_walls(scene):
        # dummies that follow the walls (compile.boundary_dummies): the water starts on a row
        # dx/2 outside them, a spacing from the first layer, and on the lattice from dx out,
        # so no water is closer than 0.98 dx to a dummy, the first row is dx from the first
        # layer, and no two water particles start closer than dx/2 (the row against the
        # lattice; tests/test_polygon_walls.py)
        fl = s.mask(FLUID)
        pf = np.column_stack([s.x[fl], s.z[fl]])
        pd = np.column_stack([s.x[~fl], s.z[~fl]])
        assert _nearest(pf, pd).min() > 0.98 * dx
        first = np.column_stack([s.x[s.mask(WALL_FIRST)], s.z[s.mask(WALL_FIRST)]])
        assert _nearest(pf, first).min() == pytest.approx(dx, rel=0.02)
        d = np.hypot(pf[:, None, 0] - pf[None, :, 0], pf[:, None, 1] - pf[None, :, 1])
        np.fill_diagonal(d, np.inf)
        assert d.min() >= 0.5 * dx * (1 - 1e-9)
        return
    fl = s.mask(FLUID)
    # a thin plate's ghost columns lie in the other side's water on purpose (one lattice
    # site each), seen only through the plate (fortran/thin_plates.f90): not a dummy the
    # water next to it touches
    face = s.face[: s.n]
    ghost = (face > 0) & ((face - 1) % 2 == 1)
    dummy = (s.mask(WALL) | s.mask(WALL_FIRST)) & ~ghost
    pf = np.column_stack([s.x[fl], s.z[fl]])
    pd = np.column_stack([s.x[dummy], s.z[dummy]])
    if ghost.any():
        # ghosts sit on the fluid lattice: each ghost in the water coincides with a site
        pg = np.column_stack([s.x[ghost], s.z[ghost]])
        d = _nearest(pg, pf)
        assert np.all((d < 1e-9 * dx) | (d >= dx * (1 - 1e-12)))
    to_dummy = _nearest(pf, pd)
    # no fluid particle closer than one full dx to a dummy (METHOD §4) ...
    assert to_dummy.min() >= dx * (1 - 1e-12)
    # ... and the fluid next to a wall sits exactly one dx from the first layer
    assert to_dummy.min() == pytest.approx(dx, rel=1e-12)
    first = np.column_stack([s.x[s.mask(WALL_FIRST)], s.z[s.mask(WALL_FIRST)]])
    assert _nearest(pf, first).min() == pytest.approx(dx, rel=1e-12)
    # and the fluid itself starts on the same lattice: every fluid particle's nearest
    # other fluid particle is exactly dx away
    ff = np.empty(len(pf))
    for k in range(0, len(pf), 512):
        d = pf[k : k + 512, None, :] - pf[None, :, :]
        r2 = np.einsum("ijk,ijk->ij", d, d)
        r2[np.arange(r2.shape[0]), np.arange(k, k + r2.shape[0])] = np.inf
        ff[k : k + 512] = np.sqrt(r2.min(axis=1))
    np.testing.assert_allclose(ff, dx, rtol=1e-12)


@pytest.mark.parametrize("resolution, n_fluid", [(20, 800), (30, 1800), (40, 3200), (60, 7200)])
def test_tank_fluid_particle_counts(resolution, n_fluid):
    # METHOD §7.1: H/dx = 20, 30, 40, 60 give 800, 1800, 3200, 7200 fluid particles
    c = compile_scene(load_scene("hydrostatic_tank", resolution=resolution))
    assert c.n_initial["fluid"] == n_fluid
    assert c.store.count(FLUID) == n_fluid


# ---------------------------------------------------------------- thin walls, coarse scenes
def layers_behind_wetted_faces(c) -> tuple[int, list]:
    """(wetted faces, faces with fewer than wall_layers dummies behind): for each fluid
    lattice site and each of the four lattice directions in which its neighbour is a dummy,
    the wall_layers sites from that neighbour on away from the fluid must all be dummies."""
    s, dx = c.store, c.dx
    layers = int(c.scene["wall_layers"])
    ij = np.round(np.column_stack([s.x, s.z]) / dx - 0.5).astype(int)
    dummy = {tuple(p) for p in ij[(s.kinds == WALL) | (s.kinds == WALL_FIRST)]}
    wetted, short = 0, []
    for i, k in ij[s.kinds == FLUID]:
        for di, dk in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            if (i + di, k + dk) not in dummy:
                continue
            wetted += 1
            depth = next((j for j in range(1, layers + 1) if (i + j * di, k + j * dk) not in dummy), layers + 1) - 1
            if depth < layers:
                short.append(((i, k), (di, dk), depth))
    return wetted, short


COARSE = [("hydrostatic_tank", 8), ("hydrostatic_tank", 5), ("tank_with_step", 8), ("tank_with_step", 10),
          ("dam_break", 8), ("open_channel", 3), ("draining_tank", 8)]


@pytest.mark.parametrize("name, resolution", COARSE)
def test_coarse_scene_has_wall_layers_behind_each_wetted_face(name, resolution):
    # these walls are thinner than wall_layers dx: before, the scene refused to compile
    scene = load_scene(name, resolution=resolution)
    layers = scene["wall_layers"]
    assert any(s.kind == "wall" and s.thickness() < layers * scene.dx for s in scene.solids())
    c = compile_scene(scene)
    wetted, short = layers_behind_wetted_faces(c)
    assert wetted > 0 and short == []
    # the cell grid holds every particle, those behind the domain's edge too
    g = c.grid
    s = c.store
    assert s.x.min() >= g.xmin and s.x.max() < g.xmin + g.ncx * g.cell_size
    assert s.z.min() >= g.zmin and s.z.max() < g.zmin + g.ncz * g.cell_size


@pytest.mark.parametrize("name", ["hydrostatic_tank", "tank_with_step", "dam_break"])
def test_default_scene_walls_need_no_backing(name):
    # walls at least wall_layers dx thick keep exactly their own cells (digests!)
    scene = load_scene(name)
    c = compile_scene(scene)
    (x0, x1), (z0, z1) = scene["domain"]["x"], scene["domain"]["z"]
    s = c.store
    assert np.all((s.x > x0) & (s.x < x1) & (s.z > z0) & (s.z < z1))
    assert layers_behind_wetted_faces(c)[1] == []


@pytest.mark.parametrize("name", ["hydrostatic_tank", "tank_with_step"])
def test_coarse_still_water_stays_at_rest(name):
    """A coarse tank (H/dx = 8, walls 3.2 dx thick) behaves as a fine one: the bottom row's
    residual acceleration is below 0.1 m/s^2 (METHOD §4) and after 20 steps the water has
    not started to move (|u| below 1 % of sqrt(g H))."""
    scene = load_scene(name, resolution=8)
    sim = weirsph.Simulation(compile_scene(scene))
    sim.sweep()
    s = sim.store
    fl = s.mask(FLUID)
    z = s.z[fl]
    a = np.hypot(s.rates[: s.n, 2][fl], s.rates[: s.n, 3][fl])
    bottom = z < z.min() + 0.5 * scene.dx
    assert bottom.sum() >= 8 and a[bottom].max() < 0.1
    n0 = s.count(FLUID)
    for _ in range(20):
        sim.step(1.0)
    s = sim.store
    fl = s.mask(FLUID)
    assert s.count(FLUID) == n0 and np.isfinite(s.state[: s.n]).all()
    assert np.hypot(s.u[fl], s.w[fl]).max() < 0.01 * np.sqrt(9.81 * 0.5)


def test_thin_wall_between_waters_is_refused():
    data = tank()
    data["domain"]["x"] = [-0.2, 1.4]
    data["wall"][2]["x"] = [1.0, 1.05]
    data["fluid"].append({"x": [1.05, 1.4], "z": [0.0, 0.3]})
    with pytest.raises(SceneError, match=r"wall\[2\] \('right'\): thickness 0.05 m \(in x\)"):
        validate(data)
    data["fluid"].pop()                          # dry behind: the dummies continue there
    c = compile_scene(validate(data))
    assert layers_behind_wetted_faces(c)[1] == []


def test_sharp_crested_weir_thin_plate_unchanged_at_coarse_resolution():
    # thin plates (fluid on both sides) keep their face dummies; a coarse bed continues below
    c = compile_scene(load_scene("sharp_crested_weir", resolution=16))
    assert c.plates[0] == 1
    assert builtin_table("sharp_crested_weir")["plate"][0]["layers"] == 1
