"""Gates (weirsph.effects.gates): wall parts removed at given times; the simulation
rebuilds its walls, the compiled scene stays as it was."""

import numpy as np

import weirsph
from weirsph.compile import compile_scene
from weirsph.effects import Gates
from weirsph.particles import FLUID, WALL, WALL_FIRST
from weirsph.solver import Simulation


def test_gate_removal_rebuilds_the_walls():
    """A plate removed at t > 0 disappears and the remaining wall gets a new first layer."""
    scene = weirsph.load_scene("hydrostatic_tank", resolution=10, **{
        "plate": [{"x": 1.0 - 0.2, "z": [0.5, 0.9], "remove_at": 0.01, "name": "gate"}],
    })
    sim = Simulation(compile_scene(scene))
    walls0 = sim.store.count(WALL) + sim.store.count(WALL_FIRST)
    while sim.t < 0.02:
        sim.step(sim.next_event() - sim.t if sim.next_event() > sim.t else 0.02 - sim.t)
    walls1 = sim.store.count(WALL) + sim.store.count(WALL_FIRST)
    assert walls1 < walls0
    x, z = sim.store.x, sim.store.z
    gone = (sim.store.kinds != FLUID) & (x > 0.8) & (x < 1.0) & (z > 0.5)
    assert not gone.any()
    assert sim.store.count(FLUID) == 200


def test_removing_a_thin_plate_changes_the_simulation_not_the_compiled_scene():
    """The loop steps to the removal time exactly (next_event); then the simulation's thin
    plates, dummies and wall cores are rebuilt, while the compiled scene keeps the plate."""
    scene = weirsph.load_scene({
        "name": "gated_tank", "depth": 0.3, "resolution": 15, "t_end": 1.0, "output_interval": 0.1,
        "domain": {"x": [-0.2, 0.8], "z": [-0.2, 0.6]},
        "fluid": [{"x": [0.0, 0.3], "z": [0.0, 0.3], "pressure": "hydrostatic"}],
        "wall": [
            {"name": "bed", "x": [-0.2, 0.8], "z": [-0.2, 0.0]},
            {"name": "left", "x": [-0.2, 0.0], "z": [-0.2, 0.6]},
            {"name": "right", "x": [0.6, 0.8], "z": [-0.2, 0.6]},
        ],
        "plate": [{"name": "gate", "x": 0.3, "z": [-0.2, 0.45], "layers": 1, "remove_at": 0.01}],
    })
    c = compile_scene(scene)
    sim = Simulation(c)
    gates = next(e for e in sim.effects if isinstance(e, Gates))
    assert "thin_plates" in c.effects and sim.plates[0] == 1 and gates.next_event() == 0.01
    plates0 = c.plates[1].copy()
    n_walls0 = c.store.count(WALL) + c.store.count(WALL_FIRST)
    n_cores0 = len(sim.wall_cores)
    while sim.t < 0.01 - 1e-12:
        sim.step(sim.next_event() - sim.t)
    assert sim.t == 0.01  # stepped to the event exactly
    assert sim.plates[0] == 0 and gates.times == [] and gates.next_event() == np.inf
    assert not np.any((sim.store.face[: sim.store.n]) > 0)  # no face dummies left
    assert c.plates[0] == 1 and np.array_equal(c.plates[1], plates0)
    assert c.store.count(WALL) + c.store.count(WALL_FIRST) == n_walls0
    assert len(sim.wall_cores) == n_cores0 - 1
    assert sim.store.count(WALL) + sim.store.count(WALL_FIRST) < n_walls0
