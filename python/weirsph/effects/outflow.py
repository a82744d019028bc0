"""The outflow buffer (METHOD §5): fluid leaves through a frozen buffer past x_out."""

from __future__ import annotations

import numpy as np

from ..compile import snap
from ..particles import FLUID, OUTFLOW
from .base import Effect


class OutflowBuffer(Effect):
    """Aristodemo-type outflow (METHOD §5): fluid crossing x_out enters a buffer ``layers``
    dx wide where every field is frozen but the position, which moves with the frozen
    velocity (zero gradients at the outlet); particles leaving it are deleted."""

    name = "outflow_buffer"
    order = 40
    scene_keys = ("outflow",)
    series_names = ("outflow_buffer_count",)
    state_keys = ("injected", "deleted")

    @classmethod
    def enabled(cls, scene, store, plates) -> bool:
        return scene["outflow"] is not None and scene["outflow"]["depth"] is None

    def __init__(self, compiled):
        super().__init__(compiled)
        spec = compiled.scene["outflow"]
        dx = compiled.dx
        self.x_out = snap(spec["x"], dx, compiled.scene.lattice_origin[0])
        self.layers = int(spec["layers"])
        self.x_end = self.x_out + self.layers * dx
        self.injected = 0
        self.deleted = 0

    def start(self, sim) -> None:
        """Fluid that reaches the threshold at t = 0 continues into the buffer with the
        states of its last column (zero gradient), so the outlet does not start as a
        vertical free face that would collapse and drain the channel."""
        s = sim.store
        dx = self.c.dx
        last = np.flatnonzero((s.kinds == FLUID) & (np.abs(s.x - (self.x_out - 0.5 * dx)) < 0.25 * dx))
        if last.size:
            for k in range(self.layers):
                s.add(
                    np.full(last.size, self.x_out + (k + 0.5) * dx), s.z[last], s.u[last], s.w[last], s.rho[last], s.m[last], OUTFLOW
                )

    def after_step(self, sim) -> None:
        s = sim.store
        kind = s.kinds
        enter = (kind == FLUID) & (s.x >= self.x_out)
        s.kind[: s.n][enter] = OUTFLOW
        out = s.kinds == OUTFLOW
        gone = (s.x >= self.x_end) | (s.x < self.x_out - self.c.dx)
        # a frozen particle that was falling when it entered drifts down: remove it when it
        # reaches a wall rather than let it pass through
        for x0, x1, z0, z1 in sim.wall_cores:
            gone |= (s.x > x0) & (s.x < x1) & (s.z > z0) & (s.z < z1)
        leave = np.flatnonzero(out & gone)
        if leave.size:
            self.deleted += s.delete(leave)

    def sample(self, sim) -> dict:
        return {"outflow_buffer_count": float(sim.store.count(OUTFLOW))}
