"""A small progress bar on stderr (no dependency): redrawn in place on a terminal, a line
every 10 % otherwise (logs, CI)."""

from __future__ import annotations

import sys
import time


class ProgressBar:
    """Call ``update(done, total)``; use as a context manager to finish the line."""

    def __init__(self, label: str, stream=None, width: int = 30):
        self.label = label
        self.stream = stream or sys.stderr
        self.width = width
        self.start = time.monotonic()
        self.tty = self.stream.isatty()
        self._last_decile = -1

    def update(self, done: int, total: int) -> None:
        frac = done / total if total else 1.0
        elapsed = time.monotonic() - self.start
        eta = elapsed / frac * (1 - frac) if frac > 0 else float("nan")
        if self.tty:
            filled = int(round(frac * self.width))
            bar = "#" * filled + "-" * (self.width - filled)
            self.stream.write(
                f"\r{self.label} [{bar}] {done}/{total} {elapsed:6.1f}s eta {eta:5.0f}s"
            )
            self.stream.flush()
        else:
            decile = int(frac * 10)
            if decile != self._last_decile:
                self._last_decile = decile
                self.stream.write(f"{self.label}: {done}/{total} ({elapsed:.1f}s)\n")
                self.stream.flush()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
        return False
