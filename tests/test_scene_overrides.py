"""weirsph.scene.overrides: dotted keys, --set values, overrides re-validated."""

from __future__ import annotations

import math
import re

import pytest

from weirsph import compile_scene, load_scene
from weirsph.scene import SceneError, apply_overrides, parse_value


@pytest.mark.parametrize(
    "assignment, fragments",
    [
        ("colour=blue", ["unknown key 'colour'", "'blue'"]),
        ("effects.foo=true", ["unknown key 'effects.foo'", "True"]),
        ("fluid[0].colour=1", ["unknown key 'fluid[0].colour'", "allowed keys here"]),
        ("fluid[3].x=[0, 1]", ["key 'fluid[3].x'", "index 3 out of range"]),
        ("domain.x.y=1", ["key 'domain.x.y'", "'domain.x' is a value"]),
        ("fluid.x=[0, 1]", ["key 'fluid.x'", "'fluid' is an array of 1 table(s)", "e.g. 'fluid[0].x'"]),
        ("resolution", ["--set 'resolution'", "expected KEY=VALUE"]),
        ("resolution=abc", ["key 'resolution' = 'abc'", "wrong type"]),
        ("hydrostatic_correction=yes", ["key 'effects.hydrostatic_correction' = 'yes'", "wrong type"]),
        ("wall.x=[0, 1]", ["key 'wall.x'"]),
        ("fluid[0]..x=1", ["key 'fluid[0]..x'", "is not a key name"]),
    ],
)
def test_bad_set(assignment, fragments):
    scene = load_scene("hydrostatic_tank")
    with pytest.raises(SceneError) as err:
        apply_overrides(scene, [assignment])
    for frag in fragments:
        assert frag in str(err.value), str(err.value)


@pytest.mark.parametrize("text, value", [("20", 20), ("0.5", 0.5), ("true", True), ("[0.1, 0.0]", [0.1, 0.0]),
                                         ("rk4", "rk4"), ('"a b"', "a b")])
def test_parse_value(text, value):
    v = parse_value(text)
    assert v == value and type(v) is type(value)


def test_overrides_by_keyword_and_set():
    base = load_scene("hydrostatic_tank")
    s30 = load_scene("hydrostatic_tank", resolution=30, hydrostatic_correction=False)
    assert s30["resolution"] == 30 and s30.dx == pytest.approx(0.5 / 30, rel=1e-15)
    assert s30.effects["hydrostatic_correction"] is False
    assert compile_scene(s30).n_initial["fluid"] == 1800
    assert "hydrostatic_correction" not in compile_scene(s30).effects

    s = apply_overrides(base, ["resolution=30", "t_end=0.05", "hydrostatic_correction=false",
                               "fluid[0].velocity=[0.1, 0.0]", "effects.wall_repulsion=false"])
    assert s["resolution"] == 30 and s["t_end"] == 0.05
    assert s.effects == {"hydrostatic_correction": False, "wall_repulsion": False, "particle_shifting": False,
                         "tensile_instability_control": False, "wall_suction": False, "turbulence": "none",
                         "mdbc": False, "wall_curvature": False}
    assert s["fluid"][0]["velocity"] == [0.1, 0.0]
    assert base["resolution"] == 20 and base.effects["hydrostatic_correction"] is True  # original untouched
    assert s.with_values(resolution=40)["resolution"] == 40


def test_derived_default_follows_its_key():
    # courant was left out: switching the integrator re-derives it instead of keeping RK4's
    s = load_scene("hydrostatic_tank")
    assert s["courant"] == 0.5
    assert s.with_values(integrator="symplectic")["courant"] == 0.4


@pytest.mark.parametrize(
    "values, fragment",
    [
        ({"resolution": 0}, "key 'resolution' = 0: must be > 0"),
        ({"courant": 2.0}, "key 'courant' = 2.0"),
        ({"resolution": 2}, "thickness 0.2 m is smaller than"),  # re-checked geometry
        ({"c0": 5.0}, "below the weak-compressibility limit"),
        # non-finite entries of arrays (issue 13), as --set gravity=[0,inf] writes them
        ({"gravity": [0, math.inf]}, "key 'gravity' = [0, inf]: every entry must be finite"),
        ({"domain.x": [-0.2, math.inf]}, "key 'domain.x' = [-0.2, inf]: every entry must be finite"),
        ({"fluid[0].velocity": [math.nan, 0]}, "key 'fluid[0].velocity' = [nan, 0]: every entry must be finite"),
        ({"gravity": [0, 0]}, "keys 'gravity' = [0, 0] and 'c0' = \"auto\""),
        ({"output_interval": 1e-6, "t_end": 0.05}, "key 'output_interval' = 1e-06: t_end = 0.05 s asks for 50,000"),
    ],
)
def test_overrides_are_revalidated(values, fragment):
    with pytest.raises(SceneError, match=re.escape(fragment)):
        load_scene("hydrostatic_tank", **values)
    assignments = [f"{k}={v}" for k, v in values.items()]
    with pytest.raises(SceneError, match=re.escape(fragment)):
        apply_overrides(load_scene("hydrostatic_tank"), assignments)
    with pytest.raises(SceneError, match=re.escape(fragment)):
        load_scene("hydrostatic_tank").with_values(**values)
