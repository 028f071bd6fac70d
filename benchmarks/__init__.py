"""Benchmarks, run as modules from the repository root (python -m benchmarks.NAME); not tests."""
from __future__ import annotations

import os
import pathlib
import tempfile


def write_report(path, text: str) -> str:
    """Write a benchmark's Markdown report to `path` (its folder made if needed) atomically: a
    temporary file beside it renamed over it, so an interrupted benchmark leaves the last report
    whole; return the text."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f"{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        pathlib.Path(tmp).unlink(missing_ok=True)
        raise
    return text
