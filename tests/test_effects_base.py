"""The Effect protocol (weirsph.effects.base) and the registry: the simulation asks every
effect the same questions, a new effect needs only its own class, and no effect reaches
into another object's private state."""

import ast
import dataclasses
import math
from pathlib import Path

import h5py
import numpy as np
import pytest

import weirsph
import weirsph.effects as effects
from weirsph.compile import compile_scene
from weirsph.effects import REGISTRY, TERMS, Effect, Term
from weirsph.solver import Simulation


def test_a_class_without_name_or_with_an_unknown_term_is_refused():
    with pytest.raises(TypeError, match="sets no name"):
        type("Nameless", (Effect,), {})
    with pytest.raises(TypeError, match="unknown Fortran terms"):
        type("Made", (Term,), {"name": "made_up", "terms": frozenset({"made_up_term"})})


def test_registry_covers_every_compiled_effect_and_terms_have_no_checkpoint_group():
    seen = set()
    for name in weirsph.builtin_scenes():
        c = compile_scene(weirsph.load_scene(name, resolution=20))
        assert all(e in REGISTRY for e in c.effects), (name, c.effects)
        seen |= set(c.effects)
    # every registered effect is used by a built-in scene but the gates (weir_gate's are
    # gone at t = 0; tests/test_effects_gates.py removes some later), the laminar
    # viscosity (no built-in scene is viscous; tests/test_effects_viscosity.py) and the wall
    # suction (no built-in scene asks for it; tests/test_sums.py)
    assert seen == set(REGISTRY) - {"gates", "laminar_viscosity", "wall_suction"}
    for name, cls in REGISTRY.items():
        assert cls.name == name
        assert cls.terms <= TERMS
        assert cls.checkpointed == (not issubclass(cls, Term)), name
        if issubclass(cls, Term):
            assert cls.terms and cls.series_names == () and cls.state_keys == ()
    assert set().union(*(cls.terms for cls in REGISTRY.values())) == TERMS


@pytest.mark.parametrize("name", sorted(weirsph.builtin_scenes()))
def test_terms_are_the_switches_the_core_receives(name):
    """The core runs exactly the terms the scene asks for: the flag word follows the scene's
    switches and buffers, through the effects that declare them."""
    scene = weirsph.load_scene(name, resolution=20)
    sim = Simulation(compile_scene(scene))
    assert sim.physics.on("hydrostatic_correction") == scene.effects["hydrostatic_correction"]
    assert sim.physics.on("wall_repulsion") == scene.effects["wall_repulsion"]
    assert sim.physics.on("inflow_pressure") == (scene["inflow"] is not None)
    assert sim.physics.on("wall_suction") == scene.effects["wall_suction"]
    for term in ("hydrostatic_correction", "wall_repulsion", "inflow_pressure", "wall_suction"):
        assert (term in sim.terms) == sim.physics.on(term)
    assert ("thin_plates" in sim.terms) == (sim.plates[0] > 0)
    assert "wall_pressure" in sim.terms


def test_compiled_scene_is_immutable_and_left_as_it_was_by_a_run():
    c = compile_scene(weirsph.load_scene("weir_gate", resolution=20))
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.plates = (0, None)
    assert isinstance(c.effects, tuple)
    with pytest.raises(TypeError):
        c.n_initial["fluid"] = 0
    before = {name: getattr(c.store, name).copy() for name in c.store.ARRAYS}
    n, plates = c.store.n, c.plates[1].copy()
    sim = Simulation(c)
    for _ in range(5):
        sim.step(1.0)
    assert sim.store is not c.store and c.store.n == n and np.array_equal(c.plates[1], plates)
    for name, arr in before.items():
        assert np.array_equal(getattr(c.store, name), arr), name


class _Counter(Effect):
    """An effect from outside the package: a series, an observer, a stop request and a
    run attribute, through the protocol alone."""

    name = "sample_counter"
    series_names = ("samples_seen",)

    def __init__(self, compiled):
        super().__init__(compiled)
        self.seen = 0

    def sample(self, sim):
        return {"samples_seen": float(self.seen)}

    def observe(self, sim, row):
        assert row["samples_seen"] == self.seen
        self.seen += 1

    def stop_requested(self):
        return self.seen >= 3

    def run_attributes(self):
        return {"samples_counted": self.seen}


def test_a_new_effect_runs_through_the_protocol_alone(tmp_path, monkeypatch):
    """Registered and listed by the compiled scene, an effect the solver has never heard of
    samples its series, sees the rows, stops the run and writes its attribute."""
    monkeypatch.setattr(effects, "REGISTRY", {**REGISTRY, _Counter.name: _Counter})
    scene = weirsph.load_scene("hydrostatic_tank", resolution=10, t_end=1.0)
    compiled = dataclasses.replace(compile_scene(scene), effects=compile_scene(scene).effects + ("sample_counter",))
    monkeypatch.setattr(weirsph.solver.orchestration, "compile_scene", lambda scene: compiled)
    r = weirsph.run(scene, out=tmp_path, quiet=True)
    assert r.status == "complete"
    np.testing.assert_array_equal(r.series["samples_seen"], [0.0, 0.0, 1.0, 2.0])
    # stopped at the third sample after t = 0, not at t_end
    t_stop = 3 * float(scene["series_interval"])
    assert t_stop <= r.series["time"][-1] < t_stop + r.series["dt"].max()
    with h5py.File(r.path, "r") as f:
        assert int(f.attrs["samples_counted"]) == 3
        assert "steady_time" not in f.attrs
        assert f["parameters"].attrs["effects"].endswith(",sample_counter")


def test_default_hooks_do_nothing():
    c = compile_scene(weirsph.load_scene("hydrostatic_tank", resolution=10))
    e = _Counter(c)
    assert e.next_event() == math.inf and e.injected == e.deleted == 0
    assert dict(e.series_widths) == {} and dict(e.constants) == {} and e.state_dict() == {}
    assert not e.adds_energy and e.terms == frozenset()


def test_no_effect_reaches_into_private_state_or_up_to_the_solver():
    """In weirsph/effects/, an attribute with a leading underscore is read only on self, and
    nothing imports the solver (a higher layer)."""
    root = Path(effects.__file__).parent
    for path in sorted(root.glob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
                owner = node.value
                assert isinstance(owner, ast.Name) and owner.id in ("self", "cls"), (
                    f"{path.name}:{node.lineno}: private attribute {node.attr} of {ast.unparse(owner)}")
            if isinstance(node, ast.ImportFrom):
                assert "solver" not in (node.module or "") and all(a.name != "solver" for a in node.names), path.name
