"""Scene validation, overrides, TOML round trip and the compiled lattice (no time stepping)."""

from __future__ import annotations

import copy
import math
import re
import tomllib

import numpy as np
import pytest

from weirsph import SceneError, builtin_scenes, compile_scene, load_scene
from weirsph.particles import FLUID, WALL, WALL_FIRST
from weirsph.scene import apply_overrides, validate

BUILTINS = sorted(builtin_scenes())


def tank() -> dict:
    """The hydrostatic tank as a plain table (H = 0.5 m, H/dx = 20, dx = 0.025 m)."""
    return tomllib.loads(builtin_scenes()["hydrostatic_tank"].read_text())


def _set(path: str, value):
    """A modifier that sets a dotted path ('fluid[0].z', 'effects.foo') in a scene table."""

    def modify(d):
        node = d
        parts = path.split(".")
        for p in parts[:-1]:
            m = re.fullmatch(r"(\w+)\[(\d+)\]", p)
            node = node[m.group(1)][int(m.group(2))] if m else node.setdefault(p, {})
        node[parts[-1]] = value

    return modify


def _delete(key):
    def modify(d):
        del d[key]

    return modify


# (id, modifier, fragments that must all appear in the message: key, value, problem)
BAD = [
    ("unknown-top", _set("colour", "blue"), ["unknown key 'colour'", "'blue'", "allowed keys"]),
    ("unknown-effect", _set("effects.foo", True), ["unknown key 'effects.foo'", "True", "hydrostatic_correction"]),
    ("unknown-fluid-key", _set("fluid[0].colour", "red"), ["unknown key 'fluid[0].colour'", "'red'", "velocity"]),
    ("unknown-wall-key", _set("wall[1].thickness", 0.1), ["unknown key 'wall[1].thickness'", "0.1"]),
    ("unknown-domain-key", _set("domain.y", [0, 1]), ["unknown key 'domain.y'"]),
    ("resolution-string", _set("resolution", "abc"), ["key 'resolution' = 'abc'", "wrong type str", "number"]),
    ("resolution-bool", _set("resolution", True), ["key 'resolution' = True", "wrong type bool"]),
    ("correction-string", _set("effects.hydrostatic_correction", "yes"),
     ["key 'effects.hydrostatic_correction' = 'yes'", "wrong type str", "true/false"]),
    ("layers-float", _set("wall_layers", 4.5), ["key 'wall_layers' = 4.5", "wrong type float", "integer"]),
    ("velocity-not-pair", _set("fluid[0].velocity", [1.0]), ["key 'fluid[0].velocity' = [1.0]", "pair of numbers"]),
    ("resolution-zero", _set("resolution", 0), ["key 'resolution' = 0", "must be > 0"]),
    ("resolution-negative", _set("resolution", -20), ["key 'resolution' = -20", "must be > 0"]),
    ("depth-zero", _set("depth", 0.0), ["key 'depth' = 0.0", "must be > 0"]),
    ("depth-negative", _set("depth", -0.5), ["key 'depth' = -0.5", "must be > 0"]),
    ("t_end-negative", _set("t_end", -1.0), ["key 't_end' = -1.0", "must be > 0"]),
    ("output-interval-zero", _set("output_interval", 0.0), ["key 'output_interval' = 0.0", "must be > 0"]),
    ("series-interval-negative", _set("series_interval", -0.01), ["key 'series_interval' = -0.01", "must be > 0"]),
    ("nan", _set("t_end", math.nan), ["key 't_end' = nan", "finite"]),
    ("domain-decreasing", _set("domain.x", [1.2, -0.2]), ["key 'domain.x' = [1.2, -0.2]", "must be increasing"]),
    ("fluid-empty-interval", _set("fluid[0].z", [0.5, 0.5]), ["key 'fluid[0].z' = [0.5, 0.5]", "must be increasing"]),
    ("wall-decreasing", _set("wall[2].x", [1.2, 1.0]), ["key 'wall[2].x' = [1.2, 1.0]", "must be increasing"]),
    ("interval-three", _set("domain.z", [0, 1, 2]), ["key 'domain.z' = [0, 1, 2]", "pair of numbers"]),
    ("fluid-in-bed", _set("fluid[0].z", [-0.1, 0.5]), ["fluid[0] ('water') overlaps wall[0] ('bed')", "inside a wall"]),
    ("fluid-in-side-wall", _set("fluid[0].x", [0.0, 1.1]), ["fluid[0] ('water') overlaps wall[2] ('right')"]),
    ("wall-thinner-than-dx", _set("resolution", 2), ["wall[0] ('bed')", "thickness 0.2 m", "smaller than", "dx = 0.25 m"]),
    ("wall-thinner-than-4-layers", _set("resolution", 5),
     ["wall[0] ('bed')", "thickness 0.2 m", "smaller than 4 dummy layers of dx = 0.1 m"]),
    ("fluid-thinner-than-dx", _set("fluid[0].z", [0.0, 0.02]),
     ["fluid[0] ('water')", "size 0.02 m", "smaller than the particle spacing dx = 0.025 m"]),
    ("courant-above-1", _set("courant", 1.5), ["key 'courant' = 1.5", "(0, 1]", "unstable"]),
    ("courant-zero", _set("courant", 0.0), ["key 'courant' = 0.0", "(0, 1]"]),
    ("c0-too-low", _set("c0", 10.0), ["key 'c0' = 10.0", "below the weak-compressibility limit 31.32", "1 %"]),
    ("c0-word", _set("c0", "fast"), ["key 'c0' = 'fast'", "auto"]),
    ("layers-three", _set("wall_layers", 3), ["key 'wall_layers' = 3", ">= 4"]),
    ("missing-depth", _delete("depth"), ["missing required key 'depth'"]),
    ("fluid-outside-domain", _set("domain.z", [-0.2, 0.4]), ["outside the domain"]),
    ("unknown-figure", _set("figures", ["pressure_snapshot", "vorticity"]), ["unknown figure 'vorticity'"]),
    ("pressure-choice", _set("fluid[0].pressure", "warm"), ["key 'fluid[0].pressure' = 'warm'", "'hydrostatic'"]),
    ("opening-smaller-than-dx",
     lambda d: d.update(plate=[{"x": 0.5, "z": [-0.2, 0.1]}, {"x": 0.5, "z": [0.115, 1.0], "name": "upper"}],
                        fluid=[{**d["fluid"][0], "x": [0.0, 0.5]}]),
     ["plate[0] and plate[1] ('upper')", "opening between them (0.015 m)", "smaller than the particle spacing dx = 0.025 m"]),
    ("slot-between-walls-smaller-than-dx",
     lambda d: d["domain"].update(x=[-0.2, 1.4]) or d["wall"].append({"x": [1.21, 1.4], "z": [-0.2, 1.0]}),
     ["wall[0] ('bed') and wall[3]", "opening between them (0.01 m)", "dx = 0.025 m"]),
    ("stability-unknown", _set("stability.max_drho", 0.1), ["unknown key 'stability.max_drho'", "max_density_deviation"]),
    ("stability-negative", _set("stability.max_mach", -1.0), ["key 'stability.max_mach' = -1.0", "must be > 0"]),
    ("polygon-two-points", lambda d: d["fluid"][0].update(shape="polygon", points=[[0, 0], [1, 0]], x=None, z=None),
     ["fluid[0] ('water')", "at least 3 points"]),
]


@pytest.mark.parametrize("modify, fragments", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_scene_message(modify, fragments):
    data = tank()
    modify(data)
    with pytest.raises(SceneError) as err:
        validate(data)
    msg = str(err.value)
    for frag in fragments:
        assert frag in msg, f"{frag!r} missing from: {msg}"
    assert "\n" not in msg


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
    s = apply_overrides(load_scene("hydrostatic_tank"), ["t_end=0.05"])
    assert s["t_end"] == 0.05 and s["output_interval"] == 0.5


def test_bad_toml_syntax(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('name = "broken"\ndepth = = 0.5\n')
    with pytest.raises(SceneError) as err:
        load_scene(path)
    msg = str(err.value)
    assert str(path) in msg and "not valid TOML" in msg and "line 2" in msg


def test_unknown_scene_name():
    with pytest.raises(SceneError) as err:
        load_scene("no_such_scene")
    msg = str(err.value)
    assert "'no_such_scene'" in msg and "no built-in scene" in msg
    for name in BUILTINS:
        assert name in msg  # the message lists what exists


@pytest.mark.parametrize(
    "assignment, fragments",
    [
        ("colour=blue", ["unknown key 'colour'", "'blue'"]),
        ("effects.foo=true", ["unknown key 'effects.foo'", "True"]),
        ("fluid[0].colour=1", ["unknown key 'fluid[0].colour'", "allowed keys here"]),
        ("fluid[3].x=[0, 1]", ["key 'fluid[3].x'", "index 3 out of range"]),
        ("domain.x.y=1", ["key 'domain.x.y'", "'domain.x' is a value"]),
        ("resolution", ["--set 'resolution'", "expected KEY=VALUE"]),
        ("resolution=abc", ["key 'resolution' = 'abc'", "wrong type"]),
        ("hydrostatic_correction=yes", ["key 'effects.hydrostatic_correction' = 'yes'", "wrong type"]),
    ],
)
def test_bad_set(assignment, fragments):
    scene = load_scene("hydrostatic_tank")
    with pytest.raises(SceneError) as err:
        apply_overrides(scene, [assignment])
    for frag in fragments:
        assert frag in str(err.value), str(err.value)


@pytest.mark.parametrize("name", BUILTINS)
def test_builtin_scene_validates_and_compiles(name):
    scene = load_scene(name)
    assert scene.name == name and scene["description"]
    c = compile_scene(scene)
    s = c.store
    fl = s.mask(FLUID)
    walls = s.mask(WALL) | s.mask(WALL_FIRST)
    assert fl.sum() == c.n_initial["fluid"] > 0
    assert walls.sum() == c.n_initial["wall"] > 0
    assert s.count(WALL_FIRST) > 0
    (x0, x1), (z0, z1) = scene["domain"]["x"], scene["domain"]["z"]
    assert np.all((s.x > x0) & (s.x < x1) & (s.z > z0) & (s.z < z1))
    assert np.all(np.isfinite(s.rho)) and np.all(s.masses > 0)
    assert c.c0 >= 10 * math.sqrt(2 * 9.81 * c.reference_depth) * (1 - 1e-12)
    assert "hydrostatic_correction" in c.effects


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
    assert s.effects == {"hydrostatic_correction": False, "wall_repulsion": False}
    assert s["fluid"][0]["velocity"] == [0.1, 0.0]
    assert base["resolution"] == 20 and base.effects["hydrostatic_correction"] is True  # original untouched
    assert s.with_values(resolution=40)["resolution"] == 40


@pytest.mark.parametrize(
    "values, fragment",
    [
        ({"resolution": 0}, "key 'resolution' = 0: must be > 0"),
        ({"courant": 2.0}, "key 'courant' = 2.0"),
        ({"resolution": 2}, "thickness 0.2 m is smaller than"),  # re-checked geometry
        ({"c0": 5.0}, "below the weak-compressibility limit"),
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


@pytest.mark.parametrize("name", BUILTINS)
def test_toml_round_trip(name):
    for scene in (load_scene(name), load_scene(name, resolution=25, hydrostatic_correction=False, t_end=0.5)):
        text = scene.to_toml()
        again = validate(tomllib.loads(text))
        assert again.data == scene.data
        assert again.to_toml() == text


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
    c = compile_scene(load_scene(name))
    s, dx = c.store, c.dx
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
