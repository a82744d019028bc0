"""Sinks: rectangles where fluid leaves the scene."""

from __future__ import annotations

import numpy as np

from ..particles import FLUID, OUTFLOW
from .base import Effect


class Sinks(Effect):
    """Rectangles where fluid (and outflow) particles are removed, e.g. under a free fall."""

    name = "sinks"
    order = 50
    scene_keys = ("sink",)
    state_keys = ("injected", "deleted")

    @classmethod
    def enabled(cls, scene, store, plates) -> bool:
        return bool(scene["sink"])

    def __init__(self, compiled):
        super().__init__(compiled)
        self.rects = tuple((s["x"][0], s["x"][1], s["z"][0], s["z"][1]) for s in compiled.scene["sink"])
        self.injected = 0
        self.deleted = 0

    def after_step(self, sim) -> None:
        s = sim.store
        k = s.kinds
        live = (k == FLUID) | (k == OUTFLOW)
        x, z = s.x, s.z
        hit = np.zeros(s.n, dtype=bool)
        for x0, x1, z0, z1 in self.rects:
            hit |= live & (x > x0) & (x < x1) & (z > z0) & (z < z1)
        if hit.any():
            self.deleted += s.delete(np.flatnonzero(hit))
