r"""Numbers in the prose, made from the results (docs/quotes.md).

Every number about a result that README.md, docs/*.md or a caption
(workflow/report/*.rst) states sits in a *quote*: a named piece of text that a
function registered here makes from the pipeline's committed results (the CSV
files under results/) or from sphcore's theory. The file carries the text
between two markers,

    Markdown  <!-- quote:NAME -->...<!-- /quote:NAME -->     (inside a sentence, or around lines)
    RST       .. quote:NAME        (on its own line; the text, blank lines around it)
              .. /quote:NAME

and ``python -m sphcore.quotes --write`` (``make quotes``; ``make all`` runs it
after the pipeline) rewrites the text between them from the results.
``python -m sphcore.quotes`` lists every stale quote and exits with status 1;
tests/test_quotes.py runs the same check, so a number edited by hand, or a
result that moved without the prose following it, fails ``make test``.

A new quote is one function and one pair of markers::

    @quote("speed_steps")
    def _(r):
        row = r.row("reports/speed_vs_error", scheme="eulerian", integrator="euler", h=1/60)
        return f"{row.steps} steps"

``r`` (:class:`Results`) reads results/NAME.csv once; :func:`num` writes a
number the way the prose does (0.0023, 95.8, 1.8e-3).
"""
from __future__ import annotations

import argparse
import math
import pathlib
import re
import sys
from typing import Callable

import numpy as np
import pandas as pd

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: the files that carry quotes (globs relative to the repository root)
FILES = ("README.md", "docs/*.md", "workflow/report/*.rst")
NAME = r"[A-Za-z0-9_.-]+"
MARKERS = {
    ".md": re.compile(rf"<!-- quote:(?P<name>{NAME}) -->(?P<body>.*?)<!-- /quote:(?P=name) -->", re.S),
    ".rst": re.compile(rf"^\.\. quote:(?P<name>{NAME})[ \t]*\n(?P<body>.*?)^\.\. /quote:(?P=name)[ \t]*$",
                       re.S | re.M),
}
OPEN = {".md": re.compile(rf"<!-- /?quote:({NAME}) -->"), ".rst": re.compile(rf"^\.\. /?quote:({NAME})", re.M)}

#: name -> function(Results) -> text
QUOTES: dict[str, Callable] = {}


class QuoteError(ValueError):
    """A quote that cannot be made: unknown name, unmatched marker, missing result."""


def quote(name: str):
    """Register the decorated function as the maker of quote `name`."""
    def register(fn):
        if name in QUOTES:
            raise QuoteError(f"quote {name!r} is registered twice")
        QUOTES[name] = fn
        return fn
    return register


# -- reading the results ----------------------------------------------------------------

class Results:
    """The committed results a quote reads: ``r("tables/slip_fits")`` is results/tables/slip_fits.csv
    as a DataFrame (read once)."""

    def __init__(self, root=ROOT):
        self.root = pathlib.Path(root)
        self._tables: dict[str, pd.DataFrame] = {}

    def __call__(self, name: str) -> pd.DataFrame:
        if name not in self._tables:
            path = self.root / "results" / f"{name}.csv"
            if not path.is_file():
                raise QuoteError(f"{path.relative_to(self.root)} does not exist (run the pipeline first)")
            self._tables[name] = pd.read_csv(path, comment="#", keep_default_na=False, na_values=[""])
        return self._tables[name]

    def rows(self, name: str, **where) -> pd.DataFrame:
        """The rows of results/NAME.csv whose columns equal `where` (floats to a relative 1e-9)."""
        table = self(name)
        mask = np.ones(len(table), dtype=bool)
        for column, value in where.items():
            if column not in table:
                raise QuoteError(f"results/{name}.csv has no column {column!r}")
            have = table[column]
            if isinstance(value, (float, int, np.number)) and not isinstance(value, bool):
                mask &= np.isclose(pd.to_numeric(have, errors="coerce"), float(value), rtol=1e-9, atol=0.0)
            else:
                mask &= (have.astype(str) == str(value)).to_numpy()
        return table[mask]

    def row(self, name: str, **where) -> pd.Series:
        """The one row of results/NAME.csv that matches `where` (an error unless exactly one does)."""
        found = self.rows(name, **where)
        if len(found) != 1:
            raise QuoteError(f"results/{name}.csv: {len(found)} rows match {where}, expected one")
        return found.iloc[0]


# -- writing numbers as the prose does ------------------------------------------------------

def num(x: float, sig: int = 3) -> str:
    """`x` to `sig` significant digits: fixed point from 1e-3 to 1e5 (0.0023, 95.8, 4377), else
    a short exponent (1.8e-3, 3e-8, 2.5e+6 -> 2.5e6)."""
    x = float(x)
    if x == 0 or not math.isfinite(x):
        return f"{x:g}"
    mantissa, exponent = f"{x:.{sig - 1}e}".split("e")
    exponent = int(exponent)
    if -3 <= exponent < 5:
        return f"{x:.{max(sig - 1 - exponent, 0)}f}"
    return f"{mantissa}e{exponent}"


def pct(x: float, sig: int = 2) -> str:
    """A fraction as a percentage: 0.0013 -> '0.13 %'."""
    return f"{num(100.0 * x, sig)} %"


def md_table(table: pd.DataFrame, formats: dict | None = None) -> str:
    """A Markdown table of `table` (every cell through its column's format function, str by default)."""
    formats = formats or {}
    lines = ["| " + " | ".join(table.columns) + " |", "|" + "---|" * len(table.columns)]
    for _, row in table.iterrows():
        lines.append("| " + " | ".join(formats.get(c, str)(row[c]) for c in table.columns) + " |")
    return "\n".join(lines)


# -- the files -------------------------------------------------------------------------------

def files(root=ROOT) -> list[pathlib.Path]:
    root = pathlib.Path(root)
    return sorted({p for pattern in FILES for p in root.glob(pattern) if p.suffix in MARKERS})


def _body(kind: str, old: str, text: str) -> str:
    """The text as it sits between the markers: RST blank lines around it; Markdown inline unless
    it has several lines or the old text started on a line of its own."""
    text = text.strip("\n")
    if kind == ".rst":
        return f"\n{text}\n\n"
    return f"\n{text}\n" if "\n" in text or old.startswith("\n") else text


def render(text: str, kind: str, results: Results, where: str = "") -> str:
    """`text` with every quote rewritten from `results`."""
    names = [m.group(1) for m in OPEN[kind].finditer(text)]
    spans = [m.group("name") for m in MARKERS[kind].finditer(text)]
    for name in set(names):
        if names.count(name) != 2 * spans.count(name):
            raise QuoteError(f"{where}: quote {name!r} has an unmatched marker")
    unknown = sorted(set(spans) - set(QUOTES))
    if unknown:
        raise QuoteError(f"{where}: quote {unknown[0]!r} is not registered (sphcore.quotes)")

    def rewrite(m):
        body = _body(kind, m.group("body"), QUOTES[m.group("name")](results))
        return text[m.start(0):m.start("body")] + body + text[m.end("body"):m.end(0)]

    return MARKERS[kind].sub(rewrite, text)


def stale(root=ROOT) -> list[str]:
    """'FILE: NAME' for every quote whose text differs from what the results make."""
    root, results, out = pathlib.Path(root), Results(root), []
    for path in files(root):
        kind, rel = path.suffix, path.relative_to(root).as_posix()
        old = path.read_text()
        new = render(old, kind, results, rel)
        if new != old:
            before = {m.group("name"): m.group("body") for m in MARKERS[kind].finditer(old)}
            after = {m.group("name"): m.group("body") for m in MARKERS[kind].finditer(new)}
            out += [f"{rel}: {name}" for name in before if before[name] != after.get(name)]
    return out


def write(root=ROOT) -> list[str]:
    """Rewrite every stale quote in place; returns the files changed."""
    root, results, changed = pathlib.Path(root), Results(root), []
    for path in files(root):
        old = path.read_text()
        new = render(old, path.suffix, results, path.relative_to(root).as_posix())
        if new != old:
            path.write_text(new)
            changed.append(path.relative_to(root).as_posix())
    return changed


def unused(root=ROOT) -> list[str]:
    """Registered quotes that no file carries."""
    used = {m.group("name") for path in files(root) for m in MARKERS[path.suffix].finditer(path.read_text())}
    return sorted(set(QUOTES) - used)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sphcore.quotes", description=__doc__.split("\n\n")[0])
    parser.add_argument("--write", action="store_true", help="rewrite the stale quotes in place")
    parser.add_argument("--root", default=str(ROOT), help="the repository (default: this checkout)")
    args = parser.parse_args(argv)
    try:
        if args.write:
            for name in write(args.root):
                print(f"rewrote {name}")
            return 0
        old = stale(args.root)
    except QuoteError as exc:
        print(f"quotes: {exc}", file=sys.stderr)
        return 2
    for line in old:
        print(f"stale: {line}")
    if old:
        print("run `python -m sphcore.quotes --write` (make quotes)", file=sys.stderr)
    return 1 if old else 0



# -- the quotes, by the product whose results they read ----------------------------------------
# (sphcore.quotes is in no source hash of the pipeline: editing a quote reruns nothing)

# speed_vs_error (sphcore.reports.speed)

SPEED_CASE = dict(scheme="eulerian", extension="U0M", h=1 / 60, hdx_requested=20)


@quote("speed_integrators")
def _(r):
    """The three integrators of one eulerian configuration: steps, solve and build time, error."""
    names = {"euler": "explicit Euler", "implicit": "backward Euler (`implicit`)", "steady": "`steady`"}
    rows = [r.row("reports/speed_vs_error", **SPEED_CASE, integrator=i) for i in names]
    table = pd.DataFrame({"integrator": [names[x.integrator] for x in rows], "steps": [x.steps for x in rows],
                          "solve": [f"{num(x.wall_time_s, 2)} s" for x in rows],
                          "build": [f"{num(x.build_time_s, 2)} s" for x in rows],
                          "max abs(u - u*)": [num(x.err_max, 3) for x in rows],
                          "distance to the steady state": [num(x.dist_steady, 2) for x in rows]})
    return md_table(table)


if __name__ == "__main__":
    raise SystemExit(main())
