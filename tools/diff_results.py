"""Compare the tables and reports of two pipeline outputs: the numbers must agree, timings aside.

    python tools/diff_results.py OLD_RESULTS NEW_RESULTS [--rtol 1e-9]
    python tools/diff_results.py --rev HEAD results/paper     # the committed tables against the ones here

Reads every CSV under {tables,reports}/ of both folders (an experiment's folder,
``results/paper``, of two checkouts, or of a git revision and the working tree),
matches rows by their non-numeric columns (scheme, extension, case,
...) and the run parameters h, hdx, and compares every column both have:
numbers to a relative tolerance (default 1e-9: what a change of summation order
moves) of the larger of the two values or of the column's largest magnitude, so that
round-off near zero is not a difference (a rerun on another machine turned a Couette slip of
5.6e-19 into 2.8e-19 where the column holds slips up to 0.045), text exactly.
Timing columns (wall, build and total time, memory, benchmark seconds, the Pareto
flag that depends on them) are left out. Prints one line per
difference and a summary; exits 1 if any table differs (a key repeated more often on one side
too), 0 otherwise, and 2, with one line, for a folder, revision or table it cannot read or an
--rtol outside [0, 1).
"""
from __future__ import annotations

import argparse
import collections
import io as io_text
import pathlib
import subprocess
import sys

import numpy as np
import pandas as pd

TIMINGS = {"wall_time_s", "build_time_s", "total_time_s", "peak_memory_mb", "bench_s", "max_rss_mb", "pareto"}
KEYS = ("scheme", "extension", "integrator", "case", "model", "scene", "stop_reason", "h", "hdx", "p", "c_visc",
        "hdx_requested", "dx")


class Unreadable(Exception):
    """A folder, revision or table that cannot be compared: one line, exit status 2."""


def _parse(text_or_path, where: str) -> pd.DataFrame:
    try:
        return pd.read_csv(text_or_path, comment="#")
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, OSError) as exc:
        raise Unreadable(f"{where}: not a readable CSV table ({type(exc).__name__}: {str(exc).splitlines()[0]})") \
            from None


def _read(path: pathlib.Path) -> pd.DataFrame:
    return _parse(path, str(path))


def compare(old: pd.DataFrame, new: pd.DataFrame, name: str, rtol: float) -> list[str]:
    """Differences between two versions of one table, one line each."""
    keys = [k for k in KEYS if k in old.columns and k in new.columns]
    problems = []
    if len(old) != len(new):
        problems.append(f"{name}: {len(old)} rows before, {len(new)} after")
    old = old.set_index(keys).sort_index() if keys else old
    new = new.set_index(keys).sort_index() if keys else new
    # rows are matched by their keys: a key may repeat (runs of one configuration), but as often on both sides
    before, after = collections.Counter(map(str, old.index)), collections.Counter(map(str, new.index))
    if old.index.has_duplicates or new.index.has_duplicates:
        uneven = sorted(k for k in set(before) | set(after) if before[k] != after[k])
        if uneven:
            return problems + [f"{name}: {len(uneven)} keys repeat a different number of times before and after, so "
                               f"their rows cannot be matched (e.g. {uneven[0]}: {before[uneven[0]]} -> "
                               f"{after[uneven[0]]})"]
    missing = old.index.difference(new.index)
    if len(missing):
        problems.append(f"{name}: rows gone: {list(missing)[:5]}")
    common_rows = old.index.intersection(new.index)
    for column in sorted((set(old.columns) & set(new.columns)) - TIMINGS):
        a, b = old.loc[common_rows, column], new.loc[common_rows, column]
        if pd.api.types.is_numeric_dtype(a) and pd.api.types.is_numeric_dtype(b):
            x, y = a.to_numpy(float), b.to_numpy(float)
            # round-off near zero is no difference: a value is compared to the column's largest finite one too
            magnitudes = np.abs(np.concatenate([x, y]))
            scale = magnitudes[np.isfinite(magnitudes)].max(initial=0.0)
            same = np.isclose(x, y, rtol=rtol, atol=rtol * scale) | (np.isnan(x) & np.isnan(y))
            if not same.all():
                i = int(np.argmax(~same))
                with np.errstate(invalid="ignore"):  # inf - inf: a NaN, which nanmax leaves out
                    worst = float(np.nanmax(np.abs(x - y) / np.maximum(np.abs(x), 1e-300)))
                problems.append(f"{name}.{column}: {int((~same).sum())} values differ (max rel {worst:.2e}; "
                                f"e.g. {a.index[i]}: {x[i]!r} -> {y[i]!r})")
        elif not (a.fillna("").astype(str).to_numpy() == b.fillna("").astype(str).to_numpy()).all():
            # blank on both sides is the same text (pandas 3 keeps NaN through astype(str))
            problems.append(f"{name}.{column}: text differs")
    gone = sorted(set(old.columns) - set(new.columns) - TIMINGS)
    if gone:
        problems.append(f"{name}: columns gone: {gone}")
    return problems


def _committed(rev: str, folder: pathlib.Path) -> dict:
    """{path relative to `folder`: DataFrame} of the CSVs under `folder` at git revision `rev`."""
    def git(*args):
        done = subprocess.run(["git", *args], cwd=folder, capture_output=True, text=True)
        if done.returncode:
            raise Unreadable(f"git {' '.join(args[:2])}: {done.stderr.strip().splitlines()[-1] if done.stderr else 'failed'}")
        return done.stdout

    prefix = git("rev-parse", "--show-prefix").strip()
    names = git("ls-tree", "-r", "--name-only", "--full-name", rev, "--", ".").split()
    return {pathlib.PurePosixPath(name).relative_to(prefix.rstrip("/")) if prefix else pathlib.PurePosixPath(name):
            _parse(io_text.StringIO(git("show", f"{rev}:{name}")), f"{rev}:{name}")
            for name in names if name.endswith(".csv")}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", type=pathlib.Path, nargs="+", metavar="FOLDER",
                        help="OLD NEW, or NEW with --rev")
    parser.add_argument("--rev", help="compare the CSVs committed at this git revision under NEW with NEW's")
    parser.add_argument("--rtol", type=float, default=1e-9)
    args = parser.parse_args(argv)
    if len(args.folders) != (1 if args.rev else 2):
        parser.error("give OLD and NEW, or --rev REV and NEW")
    if not 0 <= args.rtol < 1:
        parser.error(f"--rtol: {args.rtol:g} hides or invents differences; give 0 <= rtol < 1")
    for what, folder in zip(("NEW",) if args.rev else ("OLD", "NEW"), args.folders):
        if not folder.is_dir():
            parser.error(f"{what} {folder}: not a folder")
    try:
        return _compare_all(args)
    except Unreadable as exc:
        print(f"diff_results: {exc}", file=sys.stderr)
        return 2


def _compare_all(args) -> int:
    new = args.folders[-1]
    if args.rev:
        old = _committed(args.rev, new)
        where = f"{args.rev}:{new}"
    else:
        old = {path.relative_to(args.folders[0]): _read(path) for path in sorted(args.folders[0].glob("*/*.csv"))}
        where = str(args.folders[0])
    problems, compared = [], 0
    tables = {rel: table for rel, table in old.items() if rel.parts[0] in ("tables", "reports")}
    for rel, table in sorted(tables.items()):
        other = new / rel
        if not other.exists():
            problems.append(f"{rel}: missing in {new}")
            continue
        problems += compare(table, _read(other), str(rel), args.rtol)
        compared += 1
    if not tables:
        problems.append(f"no table under {where}/{{tables,reports}}: nothing compared")
    for line in problems:
        print(line)
    print(f"{compared} tables compared ({where} against {new}), {len(problems)} differences (rtol {args.rtol:g}, "
          "timings aside)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
