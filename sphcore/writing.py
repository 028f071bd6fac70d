"""Writing tables: a CSV and its Markdown twin, both stamped with the sphcore version."""
from __future__ import annotations

import math
import pathlib

import numpy as np
import pandas as pd

from . import io
from .version import __version__


# -- tables on disk ---------------------------------------------------------------------

def stamp(prov: dict | None = None) -> str:
    """'made by sphcore <version>' (:func:`sphcore.io.provenance`): the stamp of every product. The
    git commit that made a product is in its provenance file (`products.write_provenance`), so that
    a reproduction that changes no number leaves the committed products as they were."""
    prov = io.provenance() if prov is None else prov
    return f"made by sphcore {prov.get('sphcore_version', __version__)}"


def _fmt(value, spec: str = ".5g") -> str:
    if isinstance(value, (float, np.floating)):
        return "" if math.isnan(value) else format(value, spec)
    return str(value)


def to_markdown(table: pd.DataFrame, columns=None, formats: dict | None = None) -> str:
    """A GitHub Markdown table of `table` (floats to 5 significant digits unless
    `formats` gives a column its own format spec, NaN blank)."""
    columns = list(table.columns) if columns is None else list(columns)
    formats = formats or {}
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for _, row in table.iterrows():
        lines.append("| " + " | ".join(_fmt(row[c], formats.get(c, ".5g")) for c in columns) + " |")
    return "\n".join(lines)


def write_table(table: pd.DataFrame, csv_path, md_path, title: str, note: str = "",
                md_columns=None, md_formats: dict | None = None, prov: dict | None = None,
                md_table: pd.DataFrame | None = None, lead: str = "") -> None:
    """Write `table` as CSV (first line ``# made by sphcore <version>``;
    read back with ``pd.read_csv(path, comment="#")``) and as Markdown (the same
    stamp in an HTML comment, then `title`, `lead`, the table and `note`); `md_table`: what the
    Markdown shows instead of `table` (a summary of a long CSV)."""
    line = stamp(prov)
    csv_path, md_path = pathlib.Path(csv_path), pathlib.Path(md_path)
    csv_path.parent.mkdir(parents=True, exist_ok=True)
    md_path.parent.mkdir(parents=True, exist_ok=True)
    with open(csv_path, "w", newline="") as f:
        f.write(f"# {line}\n")
        table.to_csv(f, index=False, float_format="%.10g")
    body = [f"<!-- {line} -->", f"**{title}**", ""] + ([lead, ""] if lead else [])
    body += [to_markdown(table if md_table is None else md_table, md_columns, md_formats), ""]
    if note:
        body += [note, ""]
    md_path.write_text("\n".join(body))
