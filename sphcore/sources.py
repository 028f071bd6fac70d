"""Which sphcore sources a result depends on: hashes of the simulation, post-processing and report code.

A run file records the hash of the simulation code that made it, and the pipeline
remakes a run whose file records another one (docs/pipeline.md#what-reruns-what);
a figure, table or report reruns when the hash of its own code changes.
"""
from __future__ import annotations

import functools
import hashlib
import pathlib

PACKAGE = pathlib.Path(__file__).resolve().parent
#: the post-processing modules: editing them redraws the products and reruns no simulation
POST_FILES = ("plots.py", "selection.py", "tables.py", "writing.py", "products.py", "pipeline.py", "sources.py")
#: code whose edits change no run file and no product: the numbers quoted in the prose
#: (docs/quotes.md) and the cost estimate (docs/cli.md, "What a run costs"), which only decides
#: refusals, notes and a cluster job's requests
UNHASHED = ("quotes.py", "cost.py")
REPORTS = "reports"  # the folder of the report modules


def _digest(paths) -> str:
    h = hashlib.sha256()
    for path in paths:
        h.update(path.relative_to(PACKAGE).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def groups() -> dict:
    """The sources of each hash: the simulation code ("sim": every sphcore module but the
    post-processing, report and UNHASHED ones), the post-processing code ("post") and the report
    code ("report"), each a sorted list of paths."""
    files = sorted(p for p in PACKAGE.rglob("*.py") if p.name not in UNHASHED)
    post = [p for p in files if p.name in POST_FILES and p.parent == PACKAGE]
    report = [p for p in files if p.relative_to(PACKAGE).parts[0] == REPORTS]
    sim = [p for p in files if p not in post and p not in report]
    return {"sim": sim, "post": post, "report": report}


@functools.lru_cache(maxsize=1)
def hashes() -> dict:
    """SHA-256 (16 hex digits) of each group of sources (`groups`), as the sources are on disk when
    first asked (once per process)."""
    return {name: _digest(paths) for name, paths in groups().items()}


@functools.lru_cache(maxsize=1)
def everything() -> str:
    """SHA-256 (16 hex digits) of every sphcore source, the UNHASHED ones included: what a plan is
    made from (`pipeline.plan_key`)."""
    return _digest(sorted(PACKAGE.rglob("*.py")))
