"""Gates: wall parts (walls, plates) removed at given times."""

from __future__ import annotations

import math

import numpy as np

from .base import Effect, plain_number


class Gates(Effect):
    """Removable wall parts: at each removal time the simulation rebuilds its dummy
    particles from the walls that remain (:meth:`weirsph.solver.Simulation.rebuild_walls`),
    so the new first layer and the layers behind it are right."""

    name = "gates"
    order = 20
    scene_keys = ("wall.remove_at", "plate.remove_at")
    # weir_gate's gate is gone at t = 0 (remove_at = 0), before any step
    example = ("hydrostatic_tank", {"plate": [{"x": 0.8, "z": [0.5, 0.9], "remove_at": 0.01, "name": "gate"}]})
    state_keys = ("times", "injected", "deleted")

    def __init__(self, compiled):
        super().__init__(compiled)
        self.times = list(compiled.scene.removal_times())
        self.injected = 0
        self.deleted = 0

    @classmethod
    def enabled(cls, scene, store, plates) -> bool:
        return bool(scene.removal_times())

    def state_dict(self) -> dict:
        """Removal times still to come (the gates already removed are gone from the list)."""
        return {"times": np.asarray(self.times, dtype=float), "injected": self.injected, "deleted": self.deleted}

    def load_state_dict(self, state: dict) -> None:
        self._check_keys(state)
        times = [float(t) for t in np.asarray(state["times"], dtype=float).ravel()]
        if any(t not in self.c.scene.removal_times() for t in times):
            raise ValueError(f"effect 'gates': removal times {times} are not the scene's {self.c.scene.removal_times()}")
        self.times = times
        self.injected = plain_number(state["injected"])
        self.deleted = plain_number(state["deleted"])

    def after_step(self, sim) -> None:
        if not self.times or sim.t < self.times[0] - 1e-12:
            return
        while self.times and sim.t >= self.times[0] - 1e-12:
            self.times.pop(0)
        sim.rebuild_walls()

    def next_event(self) -> float:
        return self.times[0] if self.times else math.inf
