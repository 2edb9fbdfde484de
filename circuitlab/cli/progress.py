"""A small progress bar on stderr for long runs.

>>> bar = Progress(100, "tran", force=False)  # silent unless stderr is a terminal
>>> bar.update(50)
>>> bar.close()

The bar stays invisible for the first ``delay`` seconds (short runs never
flicker), redraws at most every ``interval`` seconds, and draws nothing when
the stream is not a terminal unless ``force=True``.
"""

from __future__ import annotations

import sys
import time
from typing import IO, Any

__all__ = ["Progress"]


class Progress:
    """Progress bar ``label [#####.....]  42% 1.2 s``.

    Parameters
    ----------
    total
        Amount of work (any unit: points, seconds of simulated time...).
    label
        Short text in front of the bar.
    stream
        Where to draw (default ``sys.stderr``).
    force
        Draw even if ``stream`` is not a terminal.
    delay
        Seconds before the bar first appears.
    interval
        Minimum seconds between redraws.
    width
        Bar width in characters.
    """

    def __init__(self, total: float, label: str = "", *, stream: IO[str] | None = None,
                 force: bool = False, delay: float = 0.5, interval: float = 0.1,
                 width: int = 30) -> None:
        self.total = float(total) if total and total > 0 else 1.0
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = bool(force or (isatty is not None and isatty()))
        self.delay = delay
        self.interval = interval
        self.width = width
        self.done = 0.0
        self.start = time.monotonic()
        self._last_draw = 0.0
        self._drawn = False
        self._closed = False

    def update(self, amount: float = 1.0) -> None:
        """Advance by ``amount``."""
        self.set(self.done + amount)

    def set(self, done: float) -> None:
        """Set the amount of work done so far."""
        self.done = min(max(float(done), 0.0), self.total)
        if not self.enabled or self._closed:
            return
        now = time.monotonic()
        if now - self.start < self.delay or now - self._last_draw < self.interval:
            return
        self._draw(now)

    def _draw(self, now: float) -> None:
        fraction = self.done / self.total
        filled = int(round(fraction * self.width))
        bar = "#" * filled + "." * (self.width - filled)
        text = f"\r{self.label} [{bar}] {100 * fraction:3.0f}% {now - self.start:.1f} s"
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):  # closed stream: stop drawing
            self.enabled = False
            return
        self._last_draw = now
        self._drawn = True

    def close(self) -> None:
        """Finish the bar (draws 100 % and a newline if it was shown)."""
        if self._closed:
            return
        self._closed = True
        if self.enabled and self._drawn:
            self.done = self.total
            self._draw(time.monotonic())
            try:
                self.stream.write("\n")
                self.stream.flush()
            except (OSError, ValueError):
                pass

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
