"""A dependency-free progress bar for long runs (stderr, redrawn at most twice a second)."""

from __future__ import annotations

import sys
import time


class ProgressBar:
    def __init__(self, total: float, label: str = "", enabled: bool | None = None, stream=None):
        self.total = total
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.start = time.perf_counter()
        self.last = 0.0

    def update(self, value: float, info: str = "") -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.last < 0.5 and value < self.total:
            return
        self.last = now
        frac = min(max(value / self.total, 0.0), 1.0) if self.total > 0 else 1.0
        width = 30
        fill = int(round(frac * width))
        elapsed = now - self.start
        eta = elapsed * (1 - frac) / frac if frac > 0 else float("nan")
        self.stream.write(
            f"\r{self.label} [{'#' * fill}{'.' * (width - fill)}] {100 * frac:5.1f}% "
            f"{elapsed:6.0f} s elapsed, {eta:6.0f} s left {info}   "
        )
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
