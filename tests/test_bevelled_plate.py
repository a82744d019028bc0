"""A weir plate bevelled on its downstream side (``[[plate]] bevel``): its outline as drawn at
any resolution, the checks that refuse what it cannot be, and its dummies, which follow the
outline (compile.boundary_dummies) and put the crest where the scene draws it."""

import copy
import math

import numpy as np
import pytest
import shapely

import weirsph
from weirsph.compile import boundary_dummies, lattice_crest
from weirsph.particles import WALL_FIRST
from weirsph.scene import SceneError, validate
from weirsph.scene.geometry import PolygonSolid, bevelled_plate_points


@pytest.mark.parametrize("resolution", [20, 40, 80])
def test_the_crest_is_one_spacing_wide_and_the_bevel_at_its_angle(resolution):
    sc = weirsph.load_scene("bevelled_weir", resolution=resolution)
    dx = sc.dx
    plate = sc["plate"][0]
    pts = np.array(bevelled_plate_points(sc.data, plate))
    (x0, z0), (xa, za), (xb, zb), (xc, zc), (xd, zd) = pts
    assert (x0, za) == (1.5, 0.3) and xb - xa == pytest.approx(dx) and zb == za
    assert xc - x0 == pytest.approx(4 * dx) and xd == xc and zd == z0 == -0.15
    assert math.degrees(math.atan2(xc - xb, zb - zc)) == pytest.approx(45.0)
    solid = sc.solids(0.0)[1]
    assert isinstance(solid, PolygonSolid) and solid.kind == "plate"
    assert solid.polygon.area == pytest.approx(4 * dx * 0.45 - 0.5 * (3 * dx) ** 2)


def _table(**plate):
    data = copy.deepcopy(dict(weirsph.load_scene("bevelled_weir", resolution=40).data))
    data["plate"][0].update(plate)
    return data


@pytest.mark.parametrize("plate, words", [
    ({"layers": 2}, "a bevelled plate needs layers >= wall_layers = 4"),
    ({"bevel": 0.0}, "'plate[0].bevel' = 0.0: must be an angle from the vertical in (0, 90) degrees"),
    ({"bevel": 90.0}, "must be an angle from the vertical in (0, 90) degrees"),
    # a cut that would end below the plate's foot; 5e-324 degrees (a subnormal) once divided by zero
    ({"bevel": 1.0}, "would cut the downstream face below the plate's foot"),
    ({"bevel": 5e-324}, "would cut the downstream face below the plate's foot"),
])
def test_a_plate_that_cannot_be_bevelled_is_refused(plate, words):
    with pytest.raises(SceneError) as e:
        validate(_table(**plate))
    assert words in str(e.value)


def test_a_thin_plate_beside_a_bevelled_one_is_refused():
    data = _table()
    data["plate"].append({"name": "gate", "x": 0.5, "z": [0.4, 0.8], "layers": 1})
    data["domain"]["z"] = [-0.15, 0.8]
    with pytest.raises(SceneError, match=r"plate\[1\] \('gate'\): layers = 1 is thinner than wall_layers"):
        validate(data)


def test_the_dummies_follow_the_bevelled_outline():
    """Every dummy of the plate lies inside its outline; its first layer lies dx/2 inside the
    upstream face, the crest and the bevel (within 0.02 dx), so the water meets the sharp edge
    where it is drawn; the weir's crest for the nappe's coordinates is the drawn one."""
    sc = weirsph.load_scene("bevelled_weir", resolution=40)
    dx = sc.dx
    x, z, kind = boundary_dummies(sc)[:3]
    poly = shapely.Polygon(bevelled_plate_points(sc.data, sc["plate"][0]))
    above_bed = z > 0.0
    mine = above_bed & (x > 1.5 - dx) & (x < 1.5 + 5 * dx)
    assert shapely.contains_xy(poly, x[mine], z[mine]).all()
    first = mine & (kind == WALL_FIRST) & (z > 3 * dx)
    d = shapely.distance(poly.exterior, shapely.points(x[first], z[first]))
    assert first.sum() > 20 and np.abs(d - 0.5 * dx).max() < 0.02 * dx
    assert lattice_crest(sc) == (1.5, 0.3)
