"""Progress of a long run: a bar on a terminal, a line every few seconds in a log.

The jitted loops run in chunks of steps; between chunks the driver calls
``Progress.update(step, t, residual)``. On a terminal the bar is redrawn at most
5 times a second; into a file (a Snakemake rule's log) one line is written at
most every `log_every` seconds, so logs stay short.
"""
from __future__ import annotations

import sys
import time


class Progress:
    """note_prefix: what starts a `note` line (default: the label and 'note: ')."""

    def __init__(self, t_max: float, stream=None, log_every: float = 10.0, label: str = "",
                 note_prefix: str | None = None):
        self.t_max = t_max
        self.stream = sys.stderr if stream is None else stream
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every = 0.2 if self.tty else log_every
        self.label = label
        self.note_prefix = f"{label}note: " if note_prefix is None else note_prefix
        self.start = time.perf_counter()
        self.last = -1e30

    def update(self, step: int, t: float, residual: float, force: bool = False) -> None:
        now = time.perf_counter()
        if not force and now - self.last < self.every:
            return
        self.last = now
        frac = min(1.0, t / self.t_max) if self.t_max > 0 else 1.0
        text = f"{self.label}step {step}  t = {t:.4g} s  residual = {residual:.3g} Pa/m  ({now - self.start:.1f} s)"
        if self.tty:
            bar = "#" * int(30 * frac) + "." * (30 - int(30 * frac))
            self.stream.write(f"\r[{bar}] {text}")
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def note(self, text: str) -> None:
        """One line about the run before it steps (its cost once the time step is known)."""
        self.stream.write(f"{self.note_prefix}{text}\n")
        self.stream.flush()

    def close(self, step: int, t: float, residual: float, reason: str) -> None:
        self.update(step, t, residual, force=True)
        self.stream.write(("\n" if self.tty else "") + f"{self.label}stopped: {reason}\n")
        self.stream.flush()
