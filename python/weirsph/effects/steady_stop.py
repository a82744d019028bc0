"""The steady-state stop: the run ends once the flow is in mass balance and has settled."""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from ..compile import lattice_crest
from ..scene import table_value
from .base import Effect

#: columns of the window history
COLUMNS = ("t", "q_out", "level", "q_in", "pool")


class SteadyStop(Effect):
    """Ask the loop to stop once, over the last ``window`` seconds (window means, and the
    means of its two halves):

    * mass balance: |q_out / q_in - 1| <= ``balance_tolerance``, q_out from the discharge probe
      downstream, q_in from the ``inflow`` probe or else the inflow's imposed discharge
      (or velocity times depth): what
      enters leaves, nothing is still filling (the pool under a nappe) or draining;
    * q_out steady: its change between the halves <= ``discharge_tolerance`` q_in;
    * the level steady: the head over the weir crest (level - crest, the crest as the
      lattice builds it) changes by <= ``head_tolerance`` of itself, or the level by
      <= ``level_tolerance`` m where that is given;
    * the pool steady (a ``pool`` probe): its depth changes by <= ``pool_tolerance`` of itself.

    Samples where a probe found no water (NaN) are skipped; a window needs 80 % of them.
    It watches the /series rows (:meth:`observe`), asks to stop through
    :meth:`stop_requested` and records the time and the balance at the stop as the run
    file's ``steady_time`` and ``steady_balance`` (q_out/q_in - 1).  A run resumed with a
    later end time runs on past it (:meth:`release_stop`).
    """

    name = "steady_stop"
    order = 70
    scene_keys = ("steady_stop",)
    state_keys = ("hist", "stopped_at", "released")

    @classmethod
    def enabled(cls, scene, store, plates) -> bool:
        return scene["steady_stop"] is not None

    def __init__(self, compiled):
        super().__init__(compiled)
        sc = compiled.scene
        self.spec = sc["steady_stop"]
        self.inflow = sc["inflow"]
        crest = lattice_crest(sc)
        self.crest_z = crest[1] if crest is not None else None
        pool = self.spec["pool"]
        self.pool_bed = next((float(p["bed"]) for p in sc["probe"] if p["name"] == pool), 0.0) if pool else 0.0
        self.hist: deque = deque()
        self.stopped_at: float | None = None
        self.released = False   # a run continued past its steady stop (resume --t-end)
        self.balance: float = math.nan

    def state_dict(self) -> dict:
        """The window history (rows of COLUMNS) and the stop time (NaN: not stopped)."""
        return {
            "hist": np.array(self.hist, dtype=float).reshape(-1, len(COLUMNS)),
            "stopped_at": float("nan") if self.stopped_at is None else self.stopped_at,
            "released": np.int8(self.released),
        }

    def load_state_dict(self, state: dict) -> None:
        state = {"released": 0, **state}  # checkpoints written before a stop could be released
        self._check_keys(state)
        self.released = bool(int(state["released"]))
        hist = np.asarray(state["hist"], dtype=float)
        if hist.ndim != 2 or hist.shape[1] != len(COLUMNS):
            raise ValueError(f"effect 'steady_stop': history of shape {hist.shape}, expected (k, {len(COLUMNS)}) "
                             f"({', '.join(COLUMNS)})")
        self.hist = deque(tuple(float(v) for v in row) for row in hist)
        t = float(state["stopped_at"])
        self.stopped_at = None if math.isnan(t) else t
        if self.stopped_at is not None:
            self.balance = self._balance(np.array(self.hist))

    def observe(self, sim, row: dict) -> None:
        if self.stopped_at is None and self.settled(sim.t, row):
            self.stopped_at = sim.t

    def stop_requested(self) -> bool:
        return self.stopped_at is not None and not self.released

    def release_stop(self) -> None:
        """Run on past the steady stop (``weirsph resume DIR --t-end T``, to average longer):
        the stop time and balance stay recorded, the stop no longer asks the loop to end."""
        self.released = True

    def run_attributes(self) -> dict:
        return {"steady_time": self.stopped_at if self.stopped_at is not None else float("nan"),
                "steady_balance": self.balance if self.stopped_at is not None else float("nan")}

    def q_in(self, t: float, row: dict) -> float:
        if self.spec["inflow"] is not None:
            return float(row[self.spec["inflow"]])
        if self.inflow["discharge"] is not None:
            return float(table_value(self.inflow["discharge"], t))
        return float(table_value(self.inflow["velocity"], t)) * float(table_value(self.inflow["depth"], t))

    @staticmethod
    def _balance(arr) -> float:
        with np.errstate(all="ignore"):
            return float(np.nanmean(arr[:, 1]) / np.nanmean(arr[:, 3]) - 1.0)

    def settled(self, t: float, row: dict) -> bool:
        """Add the row at time t to the window; True when the flow is steady (class docstring)."""
        sp = self.spec
        pool = float(row[sp["pool"]]) if sp["pool"] else 0.0
        self.hist.append((t, float(row[sp["discharge"]]), float(row[sp["level"]]), self.q_in(t, row), pool))
        w = sp["window"]
        while self.hist and self.hist[0][0] < t - w:
            self.hist.popleft()
        if t < sp["after"] + w or len(self.hist) < 5 or self.hist[0][0] > t - 0.95 * w:
            return False
        arr = np.array(self.hist)
        half = arr.shape[0] // 2
        if not (np.isfinite(arr).mean(axis=0) >= 0.8).all():
            return False
        first, second = arr[:half], arr[half:]

        def change(col):
            with np.errstate(all="ignore"):
                return float(np.nanmean(second[:, col]) - np.nanmean(first[:, col]))

        q_in = float(np.nanmean(arr[:, 3]))
        if not q_in > 0:
            return False
        balance = self._balance(arr)
        ok = abs(balance) <= sp["balance_tolerance"]
        ok &= abs(change(1)) <= sp["discharge_tolerance"] * q_in
        if sp["level_tolerance"] is not None:
            ok &= abs(change(2)) <= sp["level_tolerance"]
        else:
            head = float(np.nanmean(arr[:, 2])) - self.crest_z
            ok &= head > 0 and abs(change(2)) <= sp["head_tolerance"] * head
        if sp["pool"]:
            depth = float(np.nanmean(arr[:, 4])) - self.pool_bed
            ok &= depth > 0 and abs(change(4)) <= sp["pool_tolerance"] * depth
        if ok:
            self.balance = balance
        return bool(ok)
