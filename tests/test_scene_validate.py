"""weirsph.scene.validate: geometry against itself and the resolution, cross-key checks, probes."""

from __future__ import annotations

import pytest
from scene_tables import assert_refused, builtin_table, set_path, tank

from weirsph import load_scene
from weirsph.scene import SceneError, validate

# (id, modifier, fragments that must all appear in the message: key, value, problem)
BAD = [
    ("fluid-in-bed", set_path("fluid[0].z", [-0.1, 0.5]), ["fluid[0] ('water') overlaps wall[0] ('bed')", "inside a wall"]),
    ("fluid-in-side-wall", set_path("fluid[0].x", [0.0, 1.1]), ["fluid[0] ('water') overlaps wall[2] ('right')"]),
    ("wall-thinner-than-dx", set_path("resolution", 2),
     ["wall[0] ('bed')", "thickness 0.2 m", "smaller than the particle spacing", "dx = 0.25 m"]),
    # a wall 2 dx thick with water on both sides: its other layers have nowhere to go
    ("wall-wetted-on-both-sides",
     lambda d: d["domain"].update(x=[-0.2, 1.4]) or d["wall"][2].update(x=[1.0, 1.05])
     or d["fluid"].append({"x": [1.05, 1.4], "z": [0.0, 0.3]}),
     ["wall[2] ('right')", "thickness 0.05 m (in x)", "smaller than 4 dummy layers of dx = 0.025 m",
      "fluid can reach both sides", "[[plate]]"]),
    ("fluid-thinner-than-dx", set_path("fluid[0].z", [0.0, 0.02]),
     ["fluid[0] ('water')", "size 0.02 m", "smaller than the particle spacing dx = 0.025 m"]),
    ("c0-too-low", set_path("c0", 10.0), ["key 'c0' = 10.0", "below the weak-compressibility limit 31.32", "1 %"]),
    ("c0-word", set_path("c0", "fast"), ["key 'c0' = 'fast'", "auto"]),
    ("fluid-outside-domain", set_path("domain.z", [-0.2, 0.4]), ["outside the domain"]),
    ("wall-outside-domain", set_path("wall[2].x", [1.0, 1.3]), ["wall[2] ('right')", "extends outside the domain"]),
    ("unknown-figure", set_path("figures", ["pressure_snapshot", "vorticity"]), ["unknown figure 'vorticity'"]),
    ("opening-smaller-than-dx",
     lambda d: d.update(plate=[{"x": 0.5, "z": [-0.2, 0.1]}, {"x": 0.5, "z": [0.115, 1.0], "name": "upper"}],
                        fluid=[{**d["fluid"][0], "x": [0.0, 0.5]}]),
     ["plate[0] and plate[1] ('upper')", "opening between them (0.015 m)", "smaller than the particle spacing dx = 0.025 m"]),
    ("slot-between-walls-smaller-than-dx",
     lambda d: d["domain"].update(x=[-0.2, 1.4]) or d["wall"].append({"x": [1.21, 1.4], "z": [-0.2, 1.0]}),
     ["wall[0] ('bed') and wall[3]", "opening between them (0.01 m)", "dx = 0.025 m"]),
    ("polygon-two-points", lambda d: d["fluid"][0].update(shape="polygon", points=[[0, 0], [1, 0]], x=None, z=None),
     ["fluid[0] ('water')", "at least 3 points"]),
    ("polygon-no-area",
     lambda d: d["fluid"][0].update(shape="polygon", points=[[0, 0], [0.5, 0.1], [1, 0.2]], x=None, z=None),
     ["fluid[0] ('water')", "enclose no area"]),
    ("polygon-in-wall",
     lambda d: d["fluid"][0].update(shape="polygon", points=[[0.1, -0.1], [0.9, 0.1], [0.1, 0.4]], x=None, z=None),
     ["fluid[0] ('water') overlaps wall[0] ('bed')"]),
    ("polygon-with-a-stray-x",
     lambda d: d["fluid"][0].update(shape="polygon", points=[[0.1, 0.1], [0.9, 0.1], [0.9, 0.4], [0.1, 0.4]], z=None),
     ["fluid[0] ('water')", "drawn by its 'points' alone: remove 'x'"]),
    ("polygon-wall-with-a-stray-z",
     lambda d: d["wall"][0].update(shape="polygon", points=[[-0.2, -0.2], [1.2, -0.2], [1.2, 0.0], [-0.2, 0.0]],
                                   x=None),
     ["wall[0] ('bed')", "drawn by its 'points' (and 'arcs') alone: remove 'z'"]),
    ("rectangle-with-points", set_path("fluid[0].points", [[0, 0], [1, 0], [1, 1]]),
     ["fluid[0] ('water')", "a rectangle needs 'x' and 'z' (and no 'points')"]),
]


@pytest.mark.parametrize("modify, fragments", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_geometry_message(modify, fragments):
    data = tank()
    modify(data)
    assert_refused(data, fragments)


# probe checks: these once sat after a `raise` and never ran (a gauge without x gave an
# all-NaN series, a profile without z a TypeError in the run)
PROBE_BAD = [
    ("gauge-without-x", {"name": "h", "type": "gauge"}, "probe[3] ('h'): a gauge probe needs 'x' [m]"),
    ("discharge-without-x", {"name": "q", "type": "discharge"}, "probe[3] ('q'): a discharge probe needs 'x' [m]"),
    ("profile-without-x", {"name": "u", "type": "profile", "z": [0.0, 0.2]},
     "probe[3] ('u'): a profile probe needs 'x' [m]"),
    ("profile-without-z", {"name": "u", "type": "profile", "x": 1.0},
     "probe[3] ('u'): a profile probe needs 'z' = [z_min, z_max] [m]"),
    ("nappe-without-weir", {"name": "jet", "type": "nappe", "h0": 0.1},
     "probe[3] ('jet'): a nappe probe needs a [weir] table (crest position)"),
]


@pytest.mark.parametrize("probe, message", [b[1:] for b in PROBE_BAD], ids=[b[0] for b in PROBE_BAD])
def test_probe_needs_its_position(probe, message):
    data = builtin_table("open_channel")   # three probes; the new one is probe[3]
    data["probe"].append(probe)
    with pytest.raises(SceneError) as err:
        validate(data)
    assert str(err.value) == message


def test_probes_with_their_positions_pass():
    data = builtin_table("open_channel")
    data["probe"] += [{"name": "u", "type": "profile", "x": 1.0, "z": [0.0, 0.2]},
                      {"name": "h", "type": "gauge", "x": 0.5}]
    assert [p["name"] for p in validate(data)["probe"]] == ["q_mid", "h_mid", "h_up", "u", "h"]


def test_nappe_without_h0_needs_an_inflow_discharge():
    data = builtin_table("open_channel")   # its inflow imposes a velocity
    data["probe"].append({"name": "jet", "type": "nappe"})
    with pytest.raises(SceneError, match="a nappe probe without 'h0' needs an inflow 'discharge'"):
        validate(data)


def test_steady_stop_names_probes_of_the_right_type():
    data = builtin_table("sharp_crested_weir")
    data["steady_stop"]["level"] = "q_up"
    with pytest.raises(SceneError, match=r"key 'steady_stop.level' = 'q_up': must name a gauge probe"):
        validate(data)


def test_builtin_scenes_validate():
    for name in ("hydrostatic_tank", "open_channel", "sharp_crested_weir", "weir_gate", "draining_tank"):
        assert load_scene(name).name == name


# inflow and outflow out of flow order (issue 13): once accepted, ending later in a particle
# "leaving the domain"; the open channel has inflow.x = 0, outflow.x = 2, H/dx = 20, dx = 0.01 m
BUFFERS_BAD = [
    ("outflow-upstream-of-inflow", {"outflow.x": -0.2, "fluid[0].x": [0.0, 0.1]},
     ["'inflow.x' = 0.0 and 'outflow.x' = -0.2", "the outflow must lie downstream of the inflow",
      "inflow buffer x = [-0.04, 0] m", "outflow buffer x = [-0.2, -0.16] m"]),
    ("buffers-overlap", {"outflow.x": -0.02, "fluid[0].x": [0.0, 0.1]},
     ["'inflow.x' = 0.0 and 'outflow.x' = -0.02", "downstream of the inflow", "the buffers overlap"]),
    ("outflow-at-inflow", {"outflow.x": 0.0, "fluid[0].x": [0.0, 0.1]},
     ["'inflow.x' = 0.0 and 'outflow.x' = 0.0", "downstream of the inflow"]),
    ("thresholds-closer-than-the-kernel", {"outflow.x": 0.02, "fluid[0].x": [0.0, 0.02]},
     ["'inflow.x' = 0.0 and 'outflow.x' = 0.02", "0.02 m apart", "kernel support 3 dx = 0.03 m"]),
    ("fluid-in-the-inflow-buffer", {"fluid[0].x": [-0.02, 2.0]},
     ["key 'inflow.x' = 0.0", "fluid[0] starts at x = -0.02", "upstream of the inflow threshold", "inflow buffer"]),
    ("polygon-in-the-inflow-buffer",
     {"fluid": [{"shape": "polygon", "points": [[-0.1, 0.0], [1.0, 0.0], [1.0, 0.2]], "velocity": [0.5, 0.0]}]},
     ["key 'inflow.x' = 0.0", "fluid[0] starts at x = -0.1"]),
]


@pytest.mark.parametrize("values, fragments", [b[1:] for b in BUFFERS_BAD], ids=[b[0] for b in BUFFERS_BAD])
def test_buffers_in_flow_order_and_apart(values, fragments):
    data = builtin_table("open_channel")
    for key, value in values.items():
        set_path(key, value)(data)
    assert_refused(data, fragments)


def test_buffers_just_apart_pass():
    data = builtin_table("open_channel")
    data["outflow"]["x"] = 0.03
    data["fluid"][0]["x"] = [0.0, 0.03]
    assert validate(data)["outflow"]["x"] == 0.03


# found by tests/test_scene_properties.py: each once passed validation and then raised a
# ValueError, a ZeroDivisionError or an overflow warning in compile or in the hydraulics
WEIR_BAD = [
    ("negative-discharge", set_path("inflow.discharge", -0.1),
     ["key 'inflow.discharge' = -0.1", "must be >= 0: an inflow brings water in"]),
    ("negative-discharge-in-a-table", set_path("inflow.discharge", [[0.0, 0.2], [1.0, -0.2]]),
     ["key 'inflow.discharge' = [[0.0, 0.2], [1.0, -0.2]]", "must be >= 0"]),
    ("rehbock-without-gravity",
     lambda d: d.update(gravity=[0.0, 0.0], c0=40.0, probe=[p for p in d["probe"] if p["type"] != "nappe"]),
     ["fluid[0]: start = 'rehbock' needs a gravity other than 'gravity' = [0.0, 0.0]"]),
    ("nappe-h0-without-gravity",
     lambda d: d.update(gravity=[0.0, 0.0], c0=40.0) or d["fluid"][0].update(start="given", velocity=[0.3, 0.0]),
     ["a nappe probe without 'h0'", "a gravity other than [0, 0] (it is [0.0, 0.0])", "give the probe its 'h0'"]),
    ("nappe-h0-without-discharge", lambda d: d["inflow"].update(discharge=0.0) or d["fluid"][0].update(start="still"),
     ["a nappe probe without 'h0'", "'inflow.discharge' > 0 at t = 0 (it is 0.0)"]),
    ("weir-lower-than-dx", set_path("weir.height", 1e-300),
     ["key 'weir.height' = 1e-300: smaller than the particle spacing dx = 0.0065 m"]),
    ("weir-outside-the-domain", set_path("weir.x", 9.0), ["weir: the crest (x = 9.0", "lies outside the domain"]),
    # a gauge 88,000 km wide asked the probe for an array of 26 GiB at its first sample
    ("probe-wider-than-the-domain", set_path("probe[0].width", 87955162),
     ["key 'probe[0].width' = 87955162: wider than the domain x = [-0.15, 3.0]", "probe 'q_up'"]),
    ("nappe-probe-wider-than-the-domain", lambda d: [p.update(X=[-1.0, 1e6]) for p in d["probe"] if p["type"] == "nappe"],
     ["key 'probe[", "].X' = [-1.0, 1000000.0]: the nappe probe", "more than the domain x = [-0.15, 3.0]"]),
    ("inflow-layers-above-64", set_path("inflow.layers", 100), ["key 'inflow.layers' = 100", "must be <= 64"]),
    # q = 0.203 through a depth of 1e-159 m: c0 = "auto" = 10 q/H overflowed c0^2 in compile
    ("inflow-depth-near-zero", lambda d: d["inflow"].update(depth=[[0.0, 0.52], [1.0, 1e-159]]),
     ["key 'c0' = \"auto\" gives c0 = 2.03e+159 m/s", "beyond 1e+12"]),
    ("probe-outside-the-domain", set_path("probe[0].x", -5.0),
     ["key 'probe[0].x' = -5.0: outside the domain x = [-0.15, 3.0]", "probe 'q_up'"]),
]


@pytest.mark.parametrize("modify, fragments", [b[1:] for b in WEIR_BAD], ids=[b[0] for b in WEIR_BAD])
def test_weir_scene_ranges(modify, fragments):
    data = builtin_table("sharp_crested_weir")
    modify(data)
    assert_refused(data, fragments)
