"""The tailwater outflow (METHOD §5, extended): an outflow buffer that holds a prescribed
downstream depth, so that a structure can run submerged and a hydraulic jump be held."""

from __future__ import annotations

import math

import numpy as np

from ..analysis.estimators import free_surface_level, volume_depth
from ..analysis.jump import jump_position
from ..compile import hydrostatic_density, snap
from ..particles import FLUID, OUTFLOW
from ..scene import table_value
from ..scene.validate import HOLD_RANGE
from .base import Effect

#: how often a tailwater that holds a jump reads the jump's position [s], and over how long it
#: smooths it (the roller's surface moves by a few spacings from frame to frame)
HOLD_INTERVAL = 0.02
HOLD_SMOOTHING = 0.5


class TailwaterOutflow(Effect):
    """An outflow buffer of ``layers`` lattice columns downstream of x_out that stands for a
    tailwater of depth y_t(t) (``outflow.depth``, a number or a [[t, value]] table) over the
    bed ``outflow.bed``.  The free outflow (:class:`~weirsph.effects.outflow.OutflowBuffer`)
    lets the water leave at whatever depth arrives; this one imposes the tailwater's pressure,
    the way a deep downstream reservoir does.

    - Water crossing x_out enters the buffer and leaves the domain at x_out + layers dx.
      The buffer's water moves horizontally (w = 0) at one velocity, the mean u of the fluid
      within 3 dx upstream of x_out (zero gradient at the outlet), never below zero: the
      tailwater takes water out, it brings none in.  Frozen at the crossing instead, as in the
      free outflow, it lagged an accelerating flow and blocked the outlet (still water 0.2 m
      deep against 0.15 m stood at 0.18 m by the outlet after 1 s).
    - Every buffer particle carries the hydrostatic density of the tailwater's level,
      p = rho0 g (bed + y_t - z) through the EOS (zero above the level): the water next to the
      buffer feels the tailwater's pressure, so a subcritical flow backs up or draws down to
      y_t; water above the level feels no pressure from the buffer and is carried out with it.
    - Where the buffer has a hole below the level (a site of its lattice with no water within
      0.9 dx: at the start, where the water arriving is shallower than y_t, or when y_t rises),
      a particle is added there, so that no gap opens at the threshold when the buffer moves
      ahead of the water arriving.

    Bookkeeping: every water particle that crosses x_out leaves the fluid there (counted in
    ``outflow_removed``), so the water out of the fluid is exactly that count of particles (of
    mass rho dx^2 each, rho their starting density, within g H/c0^2 of rho0); particles the
    buffer adds or deletes count as injected and deleted.  ``bed`` falls on the nearest
    lattice line, as the inflow's does.  The tailwater's pressure can do work on the water
    (a tailwater above the water's level, a rising table), so the effect counts as one through
    which energy may enter, and the closed scene's energy-growth check does not run with it.

    With ``outflow.absorbing = true`` the level the buffer imposes is not y_t itself but the
    one the shallow-water characteristics give (:meth:`_absorbing_state`): waves running out of
    the domain leave instead of being reflected back from a fixed level, while the steady level
    is still y_t.  ``outflow.relax_time`` [s] is how slowly the tailwater's velocity follows the
    water's (longer than the waves to be absorbed).

    The buffer's velocity is never negative, so a flow that sloshes at the outlet (a standing
    wave between a structure and the tailwater) loses water on each outgoing half-wave and gets
    none back on the returning one: its mean level there settles below y_t.  The absorbing
    tailwater, which lets such waves out, makes this smaller.

    With ``outflow.hold_jump_at = X`` the tailwater holds a hydraulic jump at x = X, as the
    tailgate of a flume is set: every :data:`HOLD_INTERVAL` it reads the jump's position x_j
    (where the free surface rises through (y1 + y_t)/2 between the inflow and the outflow,
    :func:`weirsph.analysis.jump.jump_position`, smoothed over :data:`HOLD_SMOOTHING`) and sets
    the level to y_t + G (e + (1/T) int e dt), e = x_j - X, G = ``hold_gain`` [m of level per
    m of displacement] and T = ``hold_time`` [s], within :data:`~weirsph.scene.validate.HOLD_RANGE`
    of y_t.  On a frictionless bed a jump has no position of its own (any mismatch between the
    tailwater and the sequent depth moves it at a speed), so the proportional part is what
    keeps it (a jump too far upstream lowers the tailwater) and the integral part takes the
    level to the sequent depth the jump itself needs: the level held is then a result, the
    measured y2, not Belanger's.

    A first version held the level by moving a recycled lattice at the arriving water's speed
    times a power of h/y_t; on a hydraulic jump a surge made that factor race, the recycled
    columns landed on the arriving water, and a particle was driven through the bed.  Imposing
    the pressure has no such loop.
    """

    name = "tailwater_outflow"
    order = 45  # beside the free outflow (40): a scene's outflow is the one or the other
    scene_keys = ("outflow",)
    adds_energy = True
    series_names = ("outflow_depth", "outflow_velocity", "outflow_buffer_count", "outflow_removed")
    state_keys = ("velocity_now", "injected", "deleted", "removed", "level_now", "velocity_mean",
                  "hold_offset", "hold_integral", "hold_position", "hold_next")

    @classmethod
    def enabled(cls, scene, store, plates) -> bool:
        return scene["outflow"] is not None and scene["outflow"]["depth"] is not None

    def __init__(self, compiled):
        super().__init__(compiled)
        spec = compiled.scene["outflow"]
        dx = compiled.dx
        self.dx = dx
        self.spec = spec
        self.x_out = snap(spec["x"], dx, compiled.scene.lattice_origin[0])
        self.bed = snap(spec["bed"], dx, compiled.scene.lattice_origin[1])
        self.layers = int(spec["layers"])
        self.x_end = self.x_out + self.layers * dx
        self.g = compiled.g
        self.absorbing = bool(spec["absorbing"])
        self.relax_time = float(spec["relax_time"])
        self.velocity_now = 0.0
        self.velocity_mean = math.nan   # the slow mean of u at the threshold (absorbing)
        self.level_now = math.nan       # the level the buffer imposes (absorbing: from the invariants)
        self.injected = 0
        self.deleted = 0
        self.removed = 0
        self.hold_x = spec["hold_jump_at"]
        self.hold_offset = 0.0          # the level's offset from y_t (holding a jump)
        self.hold_integral = 0.0        # int (x_j - X) dt [m s]
        self.hold_position = math.nan   # the jump's smoothed position [m]
        self.hold_next = 0.0            # when the position is read next [s]
        if self.hold_x is not None:
            inflow = compiled.scene["inflow"]
            self.hold_gain = float(spec["hold_gain"])
            self.hold_time = float(spec["hold_time"])
            self.hold_y1 = float(inflow["depth"])
            self.hold_sections = np.arange(float(inflow["x"]) + 0.5 * dx, self.x_out - 0.5 * dx, dx)
            self.series_names = type(self).series_names + ("jump_position",)

    def depth(self, t: float) -> float:
        """The tailwater's depth: y_t(t), and when holding a jump y_t plus the controller's offset."""
        return table_value(self.spec["depth"], t) + self.hold_offset

    def _hold(self, store, t: float) -> None:
        """Read the jump's position and move the level's offset (class docstring)."""
        while t >= self.hold_next - 1e-12:
            self.hold_next += HOLD_INTERVAL
            y_t = table_value(self.spec["depth"], t)
            h = free_surface_level(store.x, store.z, store.kinds, self.hold_sections, self.dx) - self.bed
            x_j = jump_position(self.hold_sections, h, 0.5 * (self.hold_y1 + y_t))
            if not math.isfinite(x_j):
                continue
            if not math.isfinite(self.hold_position):
                self.hold_position = x_j
            self.hold_position += min(1.0, HOLD_INTERVAL / HOLD_SMOOTHING) * (x_j - self.hold_position)
            e = self.hold_position - self.hold_x
            integral = self.hold_integral + e * HOLD_INTERVAL
            offset = self.hold_gain * (e + integral / self.hold_time)
            lo, hi = (HOLD_RANGE[0] - 1.0) * y_t, (HOLD_RANGE[1] - 1.0) * y_t
            if lo <= offset <= hi:
                self.hold_integral = integral
            else:  # at the range's edge the integral stops growing (no wind-up)
                offset = min(max(offset, lo), hi)
            self.hold_offset = offset

    def n_rows(self, depth: float) -> int:
        """Rows whose centre (j + 1/2) dx lies below the tailwater's surface."""
        return max(0, math.ceil(depth / self.dx - 0.5 - 1e-9))

    def _density(self, z, depth):
        c = self.c
        return hydrostatic_density(np.maximum(self.bed + depth - z, 0.0), c.rho0, c.c0, self.g)

    def _mean_velocity(self, store) -> float:
        """Mean u of the fluid within 3 dx upstream of x_out, >= 0; the previous value where
        there is none."""
        k = store.kinds
        near = (k == FLUID) & (store.x >= self.x_out - 3.0 * self.dx) & (store.x < self.x_out)
        if not near.any():
            return self.velocity_now
        return max(0.0, float(np.mean(store.u[near])))

    def _arriving_depth(self, store) -> float:
        """The water's depth at the threshold from its volume
        (:func:`weirsph.analysis.estimators.volume_depth`, exact on a lattice whatever its
        phase), averaged over the sections x_out - 2 dx and x_out - 3 dx; NaN without water."""
        dx = self.dx
        near = (store.kinds == FLUID) & (store.x >= self.x_out - 4.0 * dx) & (store.x < self.x_out)
        if not near.any():
            return math.nan
        vol = store.masses[near] / store.rho[near]
        sections = self.x_out - np.array([2.0, 3.0]) * dx
        return float(np.mean(volume_depth(store.x[near], vol, store.kinds[near], sections, dx, fluid_kinds=(FLUID,))))

    def _absorbing_state(self, store, depth, dt) -> tuple[float, float]:
        """Level and velocity of the buffer from the shallow-water Riemann invariants: the one
        leaving the domain, R+ = u + 2 sqrt(g h), from the water at the threshold; the one
        entering, R- = U - 2 sqrt(g y_t), from the tailwater with U the water's mean velocity
        there relaxed over ``relax_time``.  Then c_b = (R+ - R-)/4, h_b = c_b^2/g and
        u_b = (R+ + R-)/2: a long wave reaching the outlet passes out instead of being
        reflected by a fixed level (linear theory: no reflection), and a steady flow still ends
        at h_b = y_t, where u = U."""
        h = self._arriving_depth(store)
        u = self._mean_velocity(store)
        if not math.isfinite(h) or h <= 0:
            return depth, u
        if not math.isfinite(self.velocity_mean):
            self.velocity_mean = u
        a = min(1.0, dt / self.relax_time) if dt > 0 else 0.0
        self.velocity_mean += a * (u - self.velocity_mean)
        g = self.g
        r_out = u + 2.0 * math.sqrt(g * h)
        r_in = self.velocity_mean - 2.0 * math.sqrt(g * depth)
        c_b = max(0.25 * (r_out - r_in), 0.0)
        return c_b * c_b / g, max(0.0, 0.5 * (r_out + r_in))

    def _fill(self, store, depth, count=True) -> None:
        """Add a particle at every site of the buffer's lattice below the level with no water
        (fluid or buffer) within 0.9 dx."""
        dx = self.dx
        nrows = self.n_rows(depth)
        if nrows == 0:
            return
        xs = self.x_out + (np.arange(self.layers) + 0.5) * dx
        zs = self.bed + (np.arange(nrows) + 0.5) * dx
        X, Z = np.meshgrid(xs, zs, indexing="ij")
        X, Z = X.ravel(), Z.ravel()
        k = store.kinds
        near = ((k == FLUID) | (k == OUTFLOW)) & (store.x > self.x_out - dx) & (store.x < self.x_end + dx) \
            & (store.z < self.bed + nrows * dx + dx)
        px, pz = store.x[near], store.z[near]
        if px.size:
            d2 = (X[:, None] - px[None, :]) ** 2 + (Z[:, None] - pz[None, :]) ** 2
            empty = d2.min(axis=1) > (0.9 * dx) * (0.9 * dx)
        else:
            empty = np.ones(X.size, dtype=bool)
        if empty.any():
            x, z = X[empty], Z[empty]
            rho = self._density(z, depth)
            store.add(x, z, self.velocity_now, 0.0, rho, rho * dx * dx, OUTFLOW)
            if count:
                self.injected += int(empty.sum())

    # --- hooks
    def start(self, sim) -> None:
        self.velocity_now = self._mean_velocity(sim.store)
        self.level_now = self.depth(0.0)
        self._fill(sim.store, self.level_now, count=False)

    def after_step(self, sim) -> None:
        s = sim.store
        if self.hold_x is not None:
            self._hold(s, sim.t)
        depth = self.depth(sim.t)
        # water over the threshold enters the buffer: it leaves the fluid here
        enter = np.flatnonzero((s.kinds == FLUID) & (s.x >= self.x_out))
        if enter.size:
            s.kind[enter] = OUTFLOW
            s.w[enter] = 0.0
            self.removed += int(enter.size)
        buf = s.kinds == OUTFLOW
        # the buffer's water leaves the domain at its end (or if it ever drifts back upstream)
        gone = np.flatnonzero(buf & ((s.x >= self.x_end) | (s.x < self.x_out - self.dx)))
        if gone.size:
            self.deleted += s.delete(gone)
        if self.absorbing:
            self.level_now, self.velocity_now = self._absorbing_state(s, depth, sim.last_dt)
        else:
            self.level_now, self.velocity_now = depth, self._mean_velocity(s)
        self._fill(s, self.level_now)
        buf = s.kinds == OUTFLOW
        s.u[buf] = self.velocity_now
        s.rho[buf] = self._density(s.z[buf], self.level_now)

    def load_state_dict(self, state: dict) -> None:
        # checkpoints of the fixed-level tailwater before the absorbing one hold neither
        # nor the jump-holding ones
        super().load_state_dict({"level_now": math.nan, "velocity_mean": math.nan, "hold_offset": 0.0,
                                 "hold_integral": 0.0, "hold_position": math.nan, "hold_next": 0.0, **state})

    def sample(self, sim) -> dict:
        row = {
            "outflow_depth": self.depth(sim.t),
            "outflow_velocity": self.velocity_now,
            "outflow_buffer_count": float(sim.store.count(OUTFLOW)),
            "outflow_removed": float(self.removed),
        }
        if self.hold_x is not None:
            row["jump_position"] = self.hold_position
        return row
