"""Probes (weirsph.effects.probes): the series a scene's probes declare and their samples
(the estimators themselves: tests/test_analysis_estimators.py)."""

import numpy as np
import pytest

import weirsph
from weirsph.analysis import estimators as P
from weirsph.compile import compile_scene
from weirsph.effects import Probes
from weirsph.solver import Simulation


def weir(**overrides):
    sim = Simulation(compile_scene(weirsph.load_scene("sharp_crested_weir", resolution=20, **overrides)))
    return sim, next(e for e in sim.effects if isinstance(e, Probes))


def test_series_widths_and_constants_of_the_weir_probes():
    sim, probes = weir()
    assert probes.series_names == ("q_up", "q_out", "h_up", "h_far", "pool", "nappe_upper", "nappe_lower", "u_apex", "p_crest")
    nb = probes.series_widths["nappe_upper"]
    assert probes.series_widths == {"nappe_upper": nb, "nappe_lower": nb, "u_apex": 61, "p_crest": 31}
    assert set(probes.constants) == {"nappe_X", "u_apex_z", "p_crest_z"}
    np.testing.assert_array_equal(probes.constants["u_apex_z"], np.linspace(0.0, 0.6, 61))
    assert probes.constants["nappe_X"][0] == -1.0 and probes.constants["nappe_X"][-1] == 2.0
    # the simulation gathers them from its effects in their order (the probes run last here)
    assert sim.series_names[-len(probes.series_names):] == list(probes.series_names)
    assert sim.series_widths == dict(probes.series_widths)
    assert probes.state_dict() == {} and probes.checkpointed  # an empty checkpoint group


def test_samples_are_the_estimators_on_the_simulation_store():
    """The wiring: each series is its estimator at its probe's section (the gauge's level
    against a known surface: test_gauge_reads_the_still_levels_of_two_basins)."""
    sim, probes = weir()
    sim.sweep()
    row = probes.sample(sim)
    s = sim.store
    assert set(row) == set(probes.series_names)
    assert row["h_up"] == float(P.free_surface_level(s.x, s.z, s.kinds, 0.7, sim.c.dx))
    assert abs(row["h_up"] - sim.c.scene["inflow"]["depth"]) < sim.c.dx
    assert row["q_up"] > 0 and np.asarray(row["u_apex"]).shape == (61,)
    assert np.isnan(row["pool"])  # the bed under the nappe is dry at the start
    # a gauge probe moved to the dry bed downstream samples NaN, not a level
    _, dry = weir(probe=[{"name": "h_dry", "type": "gauge", "x": 2.6}], steady_stop=None)
    assert np.isnan(dry.sample(sim)["h_dry"])


def two_basins(t_end):
    """Still water 0.3 m deep left of a wall 4 dx thick at x = 0.45 to 0.55 m and 0.15 m deep
    right of it (dx = 0.025 m: both tops on the lattice, 12 and 6 rows), with gauges in
    each basin, one averaged over a width, one in a corner column and one above the wall."""
    return weirsph.load_scene({
        "name": "two_basins", "depth": 0.3, "resolution": 12, "t_end": t_end, "output_interval": t_end,
        "series_interval": 0.01,
        "domain": {"x": [-0.1, 1.1], "z": [-0.1, 0.5]},
        "fluid": [{"name": "deep", "x": [0.0, 0.45], "z": [0.0, 0.3], "pressure": "hydrostatic"},
                  {"name": "shallow", "x": [0.55, 1.0], "z": [0.0, 0.15], "pressure": "hydrostatic"}],
        "wall": [{"name": "bed", "x": [-0.1, 1.1], "z": [-0.1, 0.0]},
                 {"name": "left", "x": [-0.1, 0.0], "z": [-0.1, 0.5]},
                 {"name": "right", "x": [1.0, 1.1], "z": [-0.1, 0.5]},
                 {"name": "divider", "x": [0.45, 0.55], "z": [0.0, 0.5]}],
        "probe": [{"name": "h_deep", "type": "gauge", "x": 0.2},
                  {"name": "h_shallow", "type": "gauge", "x": 0.8},
                  {"name": "h_deep_mean", "type": "gauge", "x": 0.225, "width": 0.25},
                  {"name": "h_corner", "type": "gauge", "x": 0.01},
                  {"name": "h_wall", "type": "gauge", "x": 0.5}],
    })


def test_gauge_reads_the_still_levels_of_two_basins(tmp_path):
    """Gauges against levels known beforehand: the tops of the two fluid blocks, 0.3 and
    0.15 m, which the compiled lattice keeps (rows dx/2 to top - dx/2).  The gauge reads the
    top water particle's centre + dx/2, exact on a lattice (1e-12,
    tests/test_analysis_estimators.py): so at t = 0 every gauge in the water reads its block's
    top to 1e-12, and afterwards it is off by the top row's vertical displacement, at most
    |u|max t with the still tank's |u|max < 0.05 m/s (METHOD §4, tests/test_tank.py): 0.4 dx at
    t = 0.2 s, less before (measured: 0.02 dx in the basins, 0.08 dx in the corner column).
    Missing the dx/2 offset (0.5 dx), reading the other basin (6 dx) or a wall's top (8 dx)
    breaks it; above the wall, no water within the strip: NaN."""
    scene = two_basins(0.2)
    r = weirsph.run(scene, out=tmp_path / "basins", quiet=True)
    assert r.status == "complete"
    dx = r.parameters["dx"]
    assert dx == pytest.approx(0.025)
    t = r.series["time"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(0.2) and t.size >= 20
    for name, top in (("h_deep", 0.3), ("h_shallow", 0.15), ("h_deep_mean", 0.3), ("h_corner", 0.3)):
        h = r.series[name]
        assert abs(h[0] - top) < 1e-12, name
        assert np.all(np.abs(h - top) <= 0.05 * t + 1e-12), (name, np.max(np.abs(h - top)) / dx)
    assert np.all(np.isnan(r.series["h_wall"]))
