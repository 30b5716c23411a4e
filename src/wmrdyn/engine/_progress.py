"""A small progress bar on stderr for long work: silent for the first couple of seconds."""

from __future__ import annotations

import sys
import time


class Progress:
    """Call ``update(done)`` as work advances and ``close()`` at the end.

    Parameters
    ----------
    total : int
        Units of work in all.
    enabled : bool or None
        True always draws, False never does, None draws only on a terminal.
    delay : float
        Seconds of silence before the bar appears, so that short work prints nothing.
    label : str
        Shown before the bar.
    """

    def __init__(self, total: int, enabled: bool | None = None, *, delay: float = 2.0, label: str = "simulating", stream=None):
        self.stream = stream or sys.stderr
        if enabled is None:
            enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.enabled = enabled and total > 0
        self.total, self.delay, self.label = total, delay, label
        self.start = time.perf_counter()
        self._last = 0.0
        self._shown = False

    def update(self, done: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.start < self.delay or now - self._last < 0.1:
            return
        self._last = now
        self._draw(done, now)

    def _draw(self, done: int, now: float) -> None:
        frac = min(max(done / self.total, 0.0), 1.0)
        elapsed = now - self.start
        eta = elapsed * (1 - frac) / frac if frac > 0 else float("nan")
        bar = "#" * int(30 * frac)
        self.stream.write(f"\r{self.label} [{bar:<30}] {100 * frac:5.1f}%  {elapsed:6.1f}s elapsed, {eta:6.1f}s left")
        self.stream.flush()
        self._shown = True

    def close(self) -> None:
        if self._shown:
            self._draw(self.total, time.perf_counter())
            self.stream.write("\n")
            self.stream.flush()
