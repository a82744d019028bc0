"""The steady-state stop: the run ends once the probed discharge and level settle."""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from .base import Effect


class SteadyStop(Effect):
    """Ask the loop to stop once the probed discharge and level have each changed by less
    than ``tolerance`` (relative to their mean) over the last ``window`` seconds.

    It watches the /series rows (:meth:`observe`), asks to stop through
    :meth:`stop_requested` and records the time it did as the run file's ``steady_time``.
    """

    name = "steady_stop"
    state_keys = ("hist", "stopped_at")

    def __init__(self, compiled):
        super().__init__(compiled)
        self.spec = compiled.scene["steady_stop"]
        self.hist: deque = deque()
        self.stopped_at: float | None = None

    def state_dict(self) -> dict:
        """The window history (t, q, h) rows and the stop time (NaN: not stopped)."""
        return {
            "hist": np.array(self.hist, dtype=float).reshape(-1, 3),
            "stopped_at": float("nan") if self.stopped_at is None else self.stopped_at,
        }

    def load_state_dict(self, state: dict) -> None:
        self._check_keys(state)
        hist = np.asarray(state["hist"], dtype=float)
        if hist.ndim != 2 or hist.shape[1] != 3:
            raise ValueError(f"effect 'steady_stop': history of shape {hist.shape}, expected (k, 3)")
        self.hist = deque(tuple(float(v) for v in row) for row in hist)
        t = float(state["stopped_at"])
        self.stopped_at = None if math.isnan(t) else t

    def observe(self, sim, row: dict) -> None:
        if self.stopped_at is None and self.settled(sim.t, row):
            self.stopped_at = sim.t

    def stop_requested(self) -> bool:
        return self.stopped_at is not None

    def run_attributes(self) -> dict:
        return {"steady_time": self.stopped_at if self.stopped_at is not None else float("nan")}

    def settled(self, t: float, row: dict) -> bool:
        """Add the row at time t to the window; True when both quantities have settled."""
        q, h = row[self.spec["discharge"]], row[self.spec["level"]]
        self.hist.append((t, q, h))
        w = self.spec["window"]
        while self.hist and self.hist[0][0] < t - w:
            self.hist.popleft()
        if t < self.spec["after"] + w or len(self.hist) < 5 or self.hist[0][0] > t - 0.95 * w:
            return False
        arr = np.array(self.hist)
        tol = self.spec["tolerance"]
        ok = True
        for col in (1, 2):
            v = arr[:, col]
            if not np.all(np.isfinite(v)):
                return False
            # compare window means of the two halves: robust to particle noise
            half = len(v) // 2
            a, b = v[:half].mean(), v[half:].mean()
            scale = max(abs(v.mean()), 1e-12)
            ok &= abs(b - a) / scale < tol
        return bool(ok)
