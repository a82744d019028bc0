"""weirsph.scene.schema: keys, types, defaults and ranges; the two depths."""

from __future__ import annotations

import math

import pytest
from scene_tables import assert_refused, delete_key, set_path, tank

from weirsph import compile_scene, load_scene
from weirsph.scene import TOP, SceneError, reference_depth, required_c0, validate

# (id, modifier, fragments that must all appear in the message: key, value, problem)
BAD = [
    ("unknown-top", set_path("colour", "blue"), ["unknown key 'colour'", "'blue'", "allowed keys"]),
    ("unknown-effect", set_path("effects.foo", True), ["unknown key 'effects.foo'", "True", "hydrostatic_correction"]),
    ("unknown-fluid-key", set_path("fluid[0].colour", "red"), ["unknown key 'fluid[0].colour'", "'red'", "velocity"]),
    ("unknown-wall-key", set_path("wall[1].thickness", 0.1), ["unknown key 'wall[1].thickness'", "0.1"]),
    ("unknown-domain-key", set_path("domain.y", [0, 1]), ["unknown key 'domain.y'"]),
    ("resolution-string", set_path("resolution", "abc"), ["key 'resolution' = 'abc'", "wrong type str", "number"]),
    ("resolution-bool", set_path("resolution", True), ["key 'resolution' = True", "wrong type bool"]),
    ("correction-string", set_path("effects.hydrostatic_correction", "yes"),
     ["key 'effects.hydrostatic_correction' = 'yes'", "wrong type str", "true/false"]),
    ("layers-float", set_path("wall_layers", 4.5), ["key 'wall_layers' = 4.5", "wrong type float", "integer"]),
    ("velocity-not-pair", set_path("fluid[0].velocity", [1.0]), ["key 'fluid[0].velocity' = [1.0]", "pair of numbers"]),
    ("resolution-zero", set_path("resolution", 0), ["key 'resolution' = 0", "must be > 0"]),
    ("resolution-negative", set_path("resolution", -20), ["key 'resolution' = -20", "must be > 0"]),
    ("depth-zero", set_path("depth", 0.0), ["key 'depth' = 0.0", "must be > 0"]),
    ("depth-negative", set_path("depth", -0.5), ["key 'depth' = -0.5", "must be > 0"]),
    ("t_end-negative", set_path("t_end", -1.0), ["key 't_end' = -1.0", "must be > 0"]),
    ("output-interval-zero", set_path("output_interval", 0.0), ["key 'output_interval' = 0.0", "must be > 0"]),
    ("series-interval-negative", set_path("series_interval", -0.01), ["key 'series_interval' = -0.01", "must be > 0"]),
    ("nan", set_path("t_end", math.nan), ["key 't_end' = nan", "finite"]),
    ("domain-decreasing", set_path("domain.x", [1.2, -0.2]), ["key 'domain.x' = [1.2, -0.2]", "must be increasing"]),
    ("fluid-empty-interval", set_path("fluid[0].z", [0.5, 0.5]), ["key 'fluid[0].z' = [0.5, 0.5]", "must be increasing"]),
    ("wall-decreasing", set_path("wall[2].x", [1.2, 1.0]), ["key 'wall[2].x' = [1.2, 1.0]", "must be increasing"]),
    ("interval-three", set_path("domain.z", [0, 1, 2]), ["key 'domain.z' = [0, 1, 2]", "pair of numbers"]),
    ("courant-above-1", set_path("courant", 1.5), ["key 'courant' = 1.5", "(0, 1]", "unstable"]),
    ("courant-zero", set_path("courant", 0.0), ["key 'courant' = 0.0", "(0, 1]"]),
    ("layers-three", set_path("wall_layers", 3), ["key 'wall_layers' = 3", ">= 4"]),
    ("missing-depth", delete_key("depth"), ["missing required key 'depth'"]),
    ("pressure-choice", set_path("fluid[0].pressure", "warm"), ["key 'fluid[0].pressure' = 'warm'", "'hydrostatic'"]),
    ("stability-unknown", set_path("stability.max_drho", 0.1), ["unknown key 'stability.max_drho'", "max_density_deviation"]),
    ("stability-negative", set_path("stability.max_mach", -1.0), ["key 'stability.max_mach' = -1.0", "must be > 0"]),
    ("probe-type", lambda d: d.update(probe=[{"name": "a", "type": "thermometer", "x": 0.5}]),
     ["key 'probe[0].type' = 'thermometer'", "'gauge'"]),
]


@pytest.mark.parametrize("modify, fragments", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_scene_message(modify, fragments):
    data = tank()
    modify(data)
    assert_refused(data, fragments)


def test_defaults_filled_in():
    s = validate(tank())
    assert s["integrator"] == "rk4" and s["courant"] == 0.5 and s["wall_layers"] == 4
    assert s["series_interval"] == 0.02 and s["repulsion_coefficient"] == 1.0
    del_interval = tank()
    del del_interval["series_interval"]
    assert validate(del_interval)["series_interval"] == pytest.approx(0.5 / 20, rel=1e-15)
    assert validate({**tank(), "integrator": "symplectic"})["courant"] == 0.4


def test_the_two_depths_are_documented():
    assert "dx = depth/resolution" in TOP["depth"].doc and "reference_depth" in TOP["depth"].doc
    assert "reference depth" in TOP["c0"].doc and "reference depth" in TOP["repulsion_coefficient"].doc
    assert "reference depth" in (reference_depth.__doc__ or "").lower() or "H_ref" in reference_depth.__doc__


def test_reference_depth_is_the_larger_of_depth_and_the_tallest_block():
    data = tank()
    assert reference_depth(validate(data).data) == 0.5
    # a taller block (0.8 m) sets t*, c0 = "auto" and D; depth alone still sets dx
    data["fluid"][0]["z"] = [0.0, 0.8]
    s = validate(data)
    assert reference_depth(s.data) == pytest.approx(0.8, rel=1e-15)
    assert s.dx == 0.5 / 20
    assert required_c0(s.data) == pytest.approx(10 * math.sqrt(2 * 9.81 * 0.8), rel=1e-14)
    c = compile_scene(s)
    assert c.c0 == pytest.approx(10 * math.sqrt(2 * 9.81 * 0.8), rel=1e-14)
    assert c.repulsion_d == pytest.approx(2 * 9.81 * 0.8, rel=1e-14)
    # a hydrostatic block with a surface above its top counts to the surface
    data = tank()
    data["fluid"][0]["surface"] = 0.7
    assert reference_depth(validate(data).data) == pytest.approx(0.7, rel=1e-15)


def test_velocity_raises_the_c0_limit():
    # c0 = 10 max(|u|, sqrt(2 g H)): a 5 m/s block needs c0 >= 50 m/s
    data = tank()
    data["fluid"][0]["velocity"] = [3.0, 4.0]
    data["c0"] = 40.0
    with pytest.raises(SceneError, match=r"key 'c0' = 40.0: below the weak-compressibility limit 50 m/s"):
        validate(data)
    data["c0"] = 50.0
    assert validate(data)["c0"] == 50.0


def test_short_t_end_keeps_the_scene_intervals():
    # --set t_end=0.05 alone must work: frames come at 0 and t_end whatever output_interval says
    s = load_scene("hydrostatic_tank", t_end=0.05)
    assert s["t_end"] == 0.05 and s["output_interval"] == 0.5
