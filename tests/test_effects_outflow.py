"""The outflow buffer (weirsph.effects.outflow, METHOD §5)."""

import numpy as np

import weirsph
from weirsph.compile import compile_scene
from weirsph.effects import OutflowBuffer
from weirsph.particles import FLUID, OUTFLOW
from weirsph.solver import Simulation


def channel():
    sim = Simulation(compile_scene(weirsph.load_scene("open_channel", resolution=10)))
    return sim, next(e for e in sim.effects if isinstance(e, OutflowBuffer))


def test_fluid_at_the_threshold_continues_into_the_buffer():
    """At the start the last fluid column is copied into each buffer column (zero
    gradient), so the channel does not end in a vertical free face."""
    sim, out = channel()
    s = sim.store
    assert s.count(OUTFLOW) == out.layers * 10 and sim.c.store.count(OUTFLOW) == 0
    buf = s.kinds == OUTFLOW
    last = (s.kinds == FLUID) & (np.abs(s.x - (out.x_out - 0.5 * sim.c.dx)) < 0.25 * sim.c.dx)
    assert sorted(s.z[buf]) == sorted(np.tile(s.z[last], out.layers))
    assert s.x[buf].min() > out.x_out and s.x[buf].max() < out.x_end


def test_particles_leave_past_the_end_and_inside_a_wall():
    """A buffer particle past the buffer's end, and one that has drifted into a wall core
    (``Simulation.wall_cores``), are deleted and counted; the fluid crossing x_out enters."""
    sim, out = channel()
    s = sim.store
    dx = sim.c.dx
    x0, x1, z0, z1 = next(core for core in sim.wall_cores if core[2] < 0 < core[3] or core[3] <= 0)
    buf = np.flatnonzero(s.kinds == OUTFLOW)
    s.state[buf[0], 0] = out.x_end + 0.5 * dx                        # past the end
    s.state[buf[1], 0:2] = (0.5 * (x0 + x1), 0.5 * (z0 + z1))         # inside a wall
    fl = np.flatnonzero(s.kinds == FLUID)
    i = fl[np.argmax(s.x[fl])]
    s.state[i, 0] = out.x_out + 0.1 * dx                             # crosses into the buffer
    z_i = s.z[i]
    n = s.count(OUTFLOW)
    out.after_step(sim)
    assert out.deleted == 2 and s.count(OUTFLOW) == n - 2 + 1
    assert np.any((s.kinds == OUTFLOW) & (s.z == z_i) & (np.abs(s.x - (out.x_out + 0.1 * dx)) < 1e-12))
