"""A dependency-free progress bar on stderr."""

from __future__ import annotations

import sys
import time


class Progress:
    """``with Progress("label", total) as bar: bar.update()`` draws ``label [#####.....] 5/10 3.2 s``.

    Draws nothing when ``enabled`` is False; redraws at most ten times a second. ``update(note=...)``
    shows a note after the count; ``time_left=True`` adds the time left at the rate so far.
    """

    def __init__(self, label: str, total: int, enabled: bool = True, stream=None, time_left: bool = False) -> None:
        self.label, self.total, self.enabled = label, max(int(total), 1), enabled
        self.stream = stream or sys.stderr
        self.done = 0
        self.start = time.perf_counter()
        self._last = 0.0
        self.note, self.time_left, self._width = "", time_left, 0

    def __enter__(self) -> Progress:
        self._draw(force=True)
        return self

    def update(self, count: int = 1, note: str | None = None) -> None:
        self.done = min(self.total, self.done + count)
        if note is not None:
            self.note = note
        self._draw(force=self.done == self.total)

    def _draw(self, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if not force and now - self._last < 0.1:
            return
        self._last = now
        filled = int(30 * self.done / self.total)
        bar = "#" * filled + "." * (30 - filled)
        elapsed = now - self.start
        left = ""
        if self.time_left and 0 < self.done < self.total:
            left = f", {elapsed * (self.total - self.done) / self.done:.0f} s left"
        note = f" {self.note}" if self.note else ""
        line = f"{self.label} [{bar}] {self.done}/{self.total}{note} {elapsed:.1f} s{left}"
        self.stream.write(f"\r{line}{' ' * max(0, self._width - len(line))}")  # blanks over a longer last line
        self._width = len(line)
        self.stream.flush()

    def __exit__(self, *exc) -> None:
        if self.enabled:
            self._draw(force=True)
            self.stream.write("\n")
            self.stream.flush()
