"""Sinks (weirsph.effects.sinks): fluid and outflow particles inside are removed."""

import numpy as np

import weirsph
from weirsph.compile import compile_scene
from weirsph.effects import Sinks
from weirsph.particles import FLUID, INFLOW, WALL, WALL_FIRST
from weirsph.solver import Simulation


def test_sink_removes_fluid_only_and_counts_it():
    scene = weirsph.load_scene("open_channel", resolution=10, sink=[{"x": [0.4, 0.6], "z": [-0.2, 0.1]}])
    sim = Simulation(compile_scene(scene))
    sink = next(e for e in sim.effects if isinstance(e, Sinks))
    s = sim.store
    inside = (s.x > 0.4) & (s.x < 0.6) & (s.z > -0.2) & (s.z < 0.1)
    fluid_in = int(np.count_nonzero(inside & (s.kinds == FLUID)))
    walls_in = int(np.count_nonzero(inside & ((s.kinds == WALL) | (s.kinds == WALL_FIRST))))
    assert fluid_in == 0.2 / 0.02 * 5 and walls_in > 0
    # an inflow particle moved into the sink stays: sinks take fluid and outflow only
    j = np.flatnonzero(s.kinds == INFLOW)[0]
    s.state[j, 0:2] = (0.5, 0.05)
    n = s.n
    sink.after_step(sim)
    assert sink.deleted == fluid_in and s.n == n - fluid_in
    inside = (s.x > 0.4) & (s.x < 0.6) & (s.z > -0.2) & (s.z < 0.1)
    assert not np.any(inside & (s.kinds == FLUID))
    assert np.count_nonzero(inside & ((s.kinds == WALL) | (s.kinds == WALL_FIRST))) == walls_in
    assert np.count_nonzero(inside & (s.kinds == INFLOW)) == 1
    sim.check_bookkeeping()
