"""Benchmarks, run as modules from the repository root (python -m benchmarks.NAME); not tests."""
from __future__ import annotations

import pathlib

from sphcore import io


def write_report(path, text: str) -> str:
    """Write a benchmark's Markdown report to `path` (`sphcore.io.write_atomic`: its folder made if
    needed, a temporary file renamed over it, so an interrupted benchmark leaves the last report
    whole); return the text."""
    io.write_atomic(pathlib.Path(path), text.encode())
    return text
