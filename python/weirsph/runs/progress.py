"""Progress of many runs on stderr: a line per finished run and an overall line (finished,
failed and running runs, each running one with its simulated time t / t_end)."""

from __future__ import annotations

import math
import sys
import threading
import time

from .naming import label

__all__ = ["SweepProgress"]


class SweepProgress:
    """Progress of a sweep on stderr: a line per finished run and an overall line.

    The overall line (finished, failed, running runs with their simulated time t / t_end) is
    redrawn in place on a terminal and printed every ``interval`` seconds otherwise.
    """

    def __init__(self, tasks: list, stream=None, live: bool | None = None, interval: float = 30.0):
        self.stream = stream or sys.stderr
        self.total = len(tasks)
        self.live = self.stream.isatty() if live is None else live
        self.interval = 0.5 if self.live else interval
        self.labels = {t.name: label(t) for t in tasks}
        self.running: dict[str, tuple[float, float]] = {}
        self.done = 0
        self.failed = 0
        self.start = time.perf_counter()
        self.last = self.start
        self.lock = threading.Lock()
        self.enabled = True

    def event(self, msg: dict) -> None:
        with self.lock:
            if msg.get("name") in self.labels:
                self.running[msg["name"]] = (float(msg["t"]), float(msg["t_end"]))

    def dask_handler(self, event) -> None:
        """Handler of Client.subscribe_topic: events come as (timestamp, message)."""
        msg = event[1] if isinstance(event, tuple) else event
        if isinstance(msg, dict):
            self.event(msg)

    def finished(self, row: dict) -> None:
        with self.lock:
            self.running.pop(row["run"], None)
            self.done += 1
            ok = row["status"] == "complete"
            self.failed += not ok
            what = "finished before, not run again" if row.get("resumed") else row["status"]
            extra = ""
            if ok and not row.get("resumed"):
                steady = row.get("steady_time_s", math.nan)
                extra = f", {row.get('wall_s', math.nan):.3g} s wall, t = {row.get('time_s', math.nan):.3g} s" + \
                        (" (steady)" if isinstance(steady, float) and math.isfinite(steady) else "")
            if row.get("error"):
                extra += f": {row['error']}"
            self._clear()
            self.stream.write(f"[{self.done}/{self.total}] {self.labels.get(row['run'], row['run'])}: {what}{extra}\n")
            self.stream.flush()
            if self.live:
                self._draw()

    def tick(self) -> None:
        now = time.perf_counter()
        if now - self.last >= self.interval:
            with self.lock:
                self._draw()

    def line(self) -> str:
        runs = "; ".join(f"{self.labels[n]} t = {t:.3g}/{te:.3g} s" for n, (t, te) in sorted(self.running.items()))
        return (f"sweep: {self.done}/{self.total} done, {self.failed} failed, {len(self.running)} running"
                + (f" ({runs})" if runs else "") + f", {time.perf_counter() - self.start:.0f} s elapsed")

    def _draw(self) -> None:
        self.last = time.perf_counter()
        if not self.enabled:
            return
        if self.live:
            self.stream.write("\r" + self.line()[:200] + "\033[K")
        elif self.running:
            self.stream.write(self.line() + "\n")
        self.stream.flush()

    def _clear(self) -> None:
        if self.live and self.enabled:
            self.stream.write("\r\033[K")

    def close(self) -> None:
        if self.live and self.enabled:
            self.stream.write("\r\033[K")
            self.stream.flush()
