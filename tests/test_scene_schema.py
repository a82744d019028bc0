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
    # non-finite numbers inside arrays and tables (issue 13): once accepted, the run then
    # reported an instability at t = 0 or raised an OverflowError
    ("gravity-inf", set_path("gravity", [0, math.inf]), ["key 'gravity' = [0, inf]", "every entry must be finite"]),
    ("gravity-nan", set_path("gravity", [math.nan, -9.81]), ["key 'gravity' = [nan, -9.81]", "finite"]),
    ("domain-inf", set_path("domain.x", [-0.2, math.inf]), ["key 'domain.x' = [-0.2, inf]", "every entry must be finite"]),
    ("domain-minus-inf", set_path("domain.z", [-math.inf, 1.0]), ["key 'domain.z' = [-inf, 1.0]", "finite"]),
    ("velocity-nan", set_path("fluid[0].velocity", [math.nan, 0.0]),
     ["key 'fluid[0].velocity' = [nan, 0.0]", "every entry must be finite"]),
    ("fluid-z-inf", set_path("fluid[0].z", [0.0, math.inf]), ["key 'fluid[0].z' = [0.0, inf]", "finite"]),
    ("wall-x-nan", set_path("wall[1].x", [math.nan, 0.0]), ["key 'wall[1].x' = [nan, 0.0]", "finite"]),
    ("polygon-point-nan",
     lambda d: d["fluid"][0].update(shape="polygon", points=[[0, 0], [1, 0], [0.5, math.nan]], x=None, z=None),
     ["key 'fluid[0].points' = [[0, 0], [1, 0], [0.5, nan]]", "every entry must be finite"]),
    ("plate-z-inf", lambda d: d.update(plate=[{"x": 0.5, "z": [0.0, math.inf]}]), ["key 'plate[0].z' = [0.0, inf]", "finite"]),
    ("sink-x-nan", lambda d: d.update(sink=[{"x": [math.nan, 1.0], "z": [0.0, 0.1]}]), ["key 'sink[0].x'", "finite"]),
    ("probe-X-inf", lambda d: d.update(probe=[{"name": "a", "type": "gauge", "x": 0.5, "X": [0.0, math.inf]}]),
     ["key 'probe[0].X' = [0.0, inf]", "finite"]),
    ("probe-x-nan", lambda d: d.update(probe=[{"name": "a", "type": "gauge", "x": math.nan}]),
     ["key 'probe[0].x' = nan", "must be finite"]),
    # beyond 1e12 squares overflow (c0^2 of a 1e300 m/s block: an OverflowError in compile)
    ("velocity-huge", set_path("fluid[0].velocity", [1e300, 0.0]),
     ["key 'fluid[0].velocity' = [1e+300, 0.0]", "every entry must lie within +-1e+12"]),
    ("depth-huge", set_path("depth", 1e16), ["key 'depth' = 1e+16", "it must lie within +-1e+12"]),
    ("layers-huge", set_path("wall_layers", 10**18), ["key 'wall_layers' = 1000000000000000000", "within"]),
    ("domain-huge", set_path("domain.x", [-1e16, 1.4]), ["key 'domain.x' = [-1e+16, 1.4]", "within"]),
    # counts that only cost memory (a pad of 10^6 dummy layers: a lattice of 10^9 cells)
    ("layers-above-64", set_path("wall_layers", 65), ["key 'wall_layers' = 65", "must be <= 64"]),
    ("plate-layers-above-64", lambda d: d.update(plate=[{"x": 0.5, "z": [0.0, 0.2], "layers": 1000}]),
     ["key 'plate[0].layers' = 1000", "must be <= 64"]),
    ("probe-points", lambda d: d.update(probe=[{"name": "u", "type": "profile", "x": 0.5, "z": [0.0, 0.4],
                                                "points": 10**9}]),
     ["key 'probe[0].points' = 1000000000", "must be <= 10,000"]),
    # the geometric checks work on masks of the lattice: a fine one (found by the property tests)
    # kept _check_backing busy for minutes; at 1e9 the masks alone would not fit in memory
    ("lattice-too-fine", set_path("resolution", 1e9),
     ["keys 'depth' = 0.5 and 'resolution' = 1000000000.0", "6.72e+18 lattice cells", "more than 1e+08"]),
    # a quotient of two fine numbers that underflows: dx = 0 once passed to compile (ZeroDivisionError)
    ("dx-underflow", lambda d: d.update(depth=5e-324, resolution=30),
     ["keys 'depth' = 5e-324 and 'resolution' = 30", "dx = depth/resolution = 0.0 m", "positive finite"]),
    # physical consistency: c0 = "auto" is 10 sqrt(2 g H) for still water, 0 without gravity
    ("gravity-zero-auto-c0", set_path("gravity", [0, 0]), ["'gravity' = [0, 0]", "'c0' = \"auto\"", "non-zero"]),
    ("gravity-zero-float-auto-c0", set_path("gravity", [0.0, -0.0]), ["'gravity' = [0.0, -0.0]", "'c0'"]),
    ("c0-negative", set_path("c0", -30.0), ["key 'c0' = -30.0", "must be > 0"]),
    ("c0-zero-no-gravity", lambda d: d.update(gravity=[0, 0], c0=0), ["key 'c0' = 0", "must be > 0"]),
    # an absurd cadence: 50,000 frames (the XDMF index alone grows as frames^2)
    ("output-cadence", lambda d: d.update(output_interval=1e-6, t_end=0.05),
     ["key 'output_interval' = 1e-06", "t_end = 0.05 s", "50,000 frames", "limit of 10,000"]),
    ("series-cadence", set_path("series_interval", 1e-8),
     ["key 'series_interval' = 1e-08", "t_end = ", "samples", "limit of 1,000,000"]),
    ("cadence-from-t_end", set_path("t_end", 1e5), ["key 'output_interval' = 0.5", "t_end = 100000.0 s", "200,000 frames"]),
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


def test_gravity_zero_with_a_given_c0_is_accepted():
    # without gravity only c0 = "auto" is undefined: a given c0 (above 10 |u|max) runs
    data = tank()
    data.update(gravity=[0.0, 0.0], c0=20.0)
    assert validate(data)["gravity"] == [0.0, 0.0]


def test_cadence_at_the_limits_is_accepted():
    from weirsph.scene.schema import MAX_FRAMES, MAX_SERIES_SAMPLES

    data = tank()
    data.update(t_end=1.0, output_interval=1.0 / MAX_FRAMES, series_interval=1.0 / MAX_SERIES_SAMPLES)
    s = validate(data)
    assert s["output_interval"] == 1e-4 and s["series_interval"] == 1e-6
