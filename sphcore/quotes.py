r"""Numbers in the prose, made from the results (docs/quotes.md).

Every number about a result that README.md, docs/*.md or a caption
(workflow/report/*.rst) states sits in a *quote*: a named piece of text that a
function registered here makes from the pipeline's committed results (the CSV
files under results/{experiment}/) or from sphcore's theory. The file carries the text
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

``r`` (:class:`Results`) reads results/{experiment}/NAME.csv once; :func:`num` writes a
number the way the prose does (0.0023, 95.8, 1.8e-3).
"""
from __future__ import annotations

import argparse
import collections
import functools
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
#: the quotes of this machine's timings: current while their text is the results' but for numbers
#: within TIMING_FACTOR of the results' (a rerun on a noisy machine rewrites no prose; docs/quotes.md)
TIMINGS: set[str] = set()
TIMING_FACTOR = 2.0


class QuoteError(ValueError):
    """A quote that cannot be made: unknown name, unmatched marker, missing result."""


def quote(name: str, timing: bool = False):
    """Register the decorated function as the maker of quote `name`; `timing`: its numbers are
    wall times of this machine, or follow from them (TIMINGS)."""
    def register(fn):
        if name in QUOTES:
            raise QuoteError(f"quote {name!r} is registered twice")
        QUOTES[name] = fn
        if timing:
            TIMINGS.add(name)
        return fn
    return register


# -- reading the results ----------------------------------------------------------------

#: the Plans this process made, by `sphcore.pipeline.plan_key` (`Results.plan`)
_PLANS: dict = {}


class Results:
    """The committed results a quote reads, those of config.yaml's experiment:
    ``r("tables/slip_fits")`` is results/paper/tables/slip_fits.csv as a DataFrame (read once)."""

    def __init__(self, root=ROOT):
        self.root = pathlib.Path(root)
        from .pipeline import NAME, NAME_RULE

        experiment = self.config().get("experiment")
        if not isinstance(experiment, str) or not experiment:
            raise QuoteError(f"{self.root / 'config.yaml'} names no experiment (experiment: NAME)")
        if not NAME.match(experiment):  # results/../x would read outside results/
            raise QuoteError(f"{self.root / 'config.yaml'}: experiment {experiment!r} may hold only {NAME_RULE}")
        self.folder = pathlib.Path("results") / experiment
        self._tables: dict[str, pd.DataFrame] = {}
        self._once: dict[str, object] = {}

    def once(self, key: str, make):
        """make(), computed once per Results: what several quotes derive from the same tables."""
        if key not in self._once:
            self._once[key] = make()
        return self._once[key]

    def made(self, name: str) -> str:
        """What quote `name` says from these results (made once, however many files carry it)."""
        return self.once("quote " + name, lambda: QUOTES[name](self))

    def __call__(self, name: str) -> pd.DataFrame:
        if name not in self._tables:
            path = self.root / self.folder / f"{name}.csv"
            if not path.is_file():
                raise QuoteError(f"{path.relative_to(self.root)} does not exist (run the pipeline first)")
            self._tables[name] = pd.read_csv(path, comment="#", keep_default_na=False, na_values=[""])
        return self._tables[name]

    def rows(self, name: str, **where) -> pd.DataFrame:
        """The rows of NAME.csv whose columns equal `where` (floats to a relative 1e-9)."""
        table = self(name)
        mask = np.ones(len(table), dtype=bool)
        for column, value in where.items():
            if column not in table:
                raise QuoteError(f"{self.folder}/{name}.csv has no column {column!r}")
            have = table[column]
            if isinstance(value, (float, int, np.number)) and not isinstance(value, bool):
                mask &= np.isclose(pd.to_numeric(have, errors="coerce"), float(value), rtol=1e-9, atol=0.0)
            else:
                mask &= (have.astype(str) == str(value)).to_numpy()
        return table[mask]

    def config(self) -> dict:
        """The pipeline's config.yaml (the parameters the results were made with)."""
        import yaml

        path = self.root / "config.yaml"
        if not path.is_file():
            raise QuoteError(f"{path} {'is not a file' if path.exists() else 'does not exist'}: --root must be a "
                             "checkout of the project")
        try:  # libyaml's safe loader where PyYAML has it: yaml.safe_load's types, several times faster
            config = yaml.load(read(path), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
        except yaml.YAMLError as exc:
            where = getattr(exc, "problem_mark", None)
            raise QuoteError(f"{path}: not YAML ({getattr(exc, 'problem', None) or type(exc).__name__}"
                             f"{f', line {where.line + 1}' if where else ''})") from None
        if not isinstance(config, dict):
            raise QuoteError(f"{path} is not a mapping of the pipeline's config")
        return config

    @functools.cached_property
    def plan(self):
        """config.yaml's `sphcore.pipeline.Plan`, made once per process for the same config and
        sources (`pipeline.plan_key`): every Results of a `stale` and a `write` shares it, read only."""
        from . import pipeline

        config = self.config()
        key = pipeline.plan_key(config, pipeline.ROOT)
        if key not in _PLANS:
            _PLANS[key] = pipeline.load(config)
        return _PLANS[key]

    def row(self, name: str, **where) -> pd.Series:
        """The one row of NAME.csv that matches `where` (an error unless exactly one does)."""
        found = self.rows(name, **where)
        if len(found) != 1:
            raise QuoteError(f"{self.folder}/{name}.csv: {len(found)} rows match {where}, expected one")
        return found.iloc[0]


# -- writing numbers as the prose does ------------------------------------------------------

def num(x: float, sig: int = 3) -> str:
    """`x` to `sig` significant digits: fixed point from 1e-3 to 1e5 (0.0023, 95.8, 4377), else
    a short exponent (1.8e-3, 3e-8, 2.5e+6 -> 2.5e6)."""
    x = float(x)
    if not math.isfinite(x):  # a blank or an inf in a result: no prose is written from it
        raise QuoteError(f"{x:g} is not a finite number")
    if x == 0:
        return "0"
    mantissa, exponent = f"{x:.{sig - 1}e}".split("e")
    exponent = int(exponent)
    if -3 <= exponent < 5:
        return f"{x:.{max(sig - 1 - exponent, 0)}f}"
    return f"{mantissa}e{exponent}"


def pct(x: float, sig: int = 2) -> str:
    """A fraction as a percentage: 0.0013 -> '0.13 %'."""
    return f"{num(100.0 * x, sig)} %"


def agree(x: float, sig: int = 1) -> str:
    """How closely two numbers agree, from their relative difference `x`: 'exactly', 'to 3e-8',
    'to 0.13 %'."""
    x = abs(float(x))
    return "exactly" if x == 0 else f"to {num(x, sig)}" if x < 1e-4 else f"to {pct(x, max(sig, 2))}"


#: how the prose says what a run did
OUTCOME = {"converged": "converges", "t_max": "runs to t_max", "diverged": "diverges"}
OUTCOMES = {"converged": "converge", "t_max": "run to t_max", "diverged": "diverge"}


def md_table(table: pd.DataFrame, formats: dict | None = None) -> str:
    """A Markdown table of `table` (every cell through its column's format function, str by default)."""
    formats = formats or {}
    lines = ["| " + " | ".join(table.columns) + " |", "|" + "---|" * len(table.columns)]
    for _, row in table.iterrows():
        lines.append("| " + " | ".join(formats.get(c, str)(row[c]) for c in table.columns) + " |")
    return "\n".join(lines)


# -- the files -------------------------------------------------------------------------------

def read(path: pathlib.Path) -> str:
    """The text of a file that carries quotes, or a QuoteError naming it."""
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise QuoteError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise QuoteError(f"{path}: {exc.strerror}") from None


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


#: any number of a quote's text, an integer too (a timing quote's numbers are compared one by one)
NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w])")


def same_timing(old: str, new: str) -> bool:
    """`old` says what `new` says, but for positive numbers within TIMING_FACTOR of each other."""
    if NUMBER.sub("#", old.strip()) != NUMBER.sub("#", new.strip()):
        return False
    for a, b in zip(map(float, NUMBER.findall(old)), map(float, NUMBER.findall(new))):
        if a != b and not (a > 0 and b > 0 and max(a / b, b / a) <= TIMING_FACTOR):
            return False
    return True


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
        try:
            made = results.made(m.group("name"))
        except QuoteError:
            raise
        except Exception as exc:  # a result the quote cannot read: one line naming the quote
            raise QuoteError(f"{where}: quote {m.group('name')!r}: {type(exc).__name__}: {exc}") from exc
        body = _body(kind, m.group("body"), made)
        if m.group("name") in TIMINGS and same_timing(m.group("body"), body):
            return m.group(0)
        return text[m.start(0):m.start("body")] + body + text[m.end("body"):m.end(0)]

    return MARKERS[kind].sub(rewrite, text)


def stale(root=ROOT) -> list[str]:
    """'FILE: NAME' for every quote whose text differs from what the results make."""
    root, results, out = pathlib.Path(root), Results(root), []
    for path in files(root):
        kind, rel = path.suffix, path.relative_to(root).as_posix()
        old = read(path)
        new = render(old, kind, results, rel)
        if new != old:
            before = {m.group("name"): m.group("body") for m in MARKERS[kind].finditer(old)}
            after = {m.group("name"): m.group("body") for m in MARKERS[kind].finditer(new)}
            out += [f"{rel}: {name}" for name in before if before[name] != after.get(name)]
    return out


def write(root=ROOT) -> list[str]:
    """Rewrite every stale quote in place, all or nothing: every file is made first, and none is
    written if one quote cannot be made; each file is replaced atomically. Returns the files changed."""
    root, results = pathlib.Path(root), Results(root)
    made = {}
    for path in files(root):
        old = read(path)
        new = render(old, path.suffix, results, path.relative_to(root).as_posix())
        if new != old:
            made[path] = new
    for path, new in made.items():
        tmp = path.with_name(f".{path.name}.quotes-tmp")
        try:
            tmp.write_text(new, encoding="utf-8")  # as `read` reads it
            tmp.replace(path)
        except BaseException:  # a full disk or a signal leaves no temporary file
            tmp.unlink(missing_ok=True)
            raise
    return [path.relative_to(root).as_posix() for path in made]


def unused(root=ROOT) -> list[str]:
    """Registered quotes that no file carries."""
    used = {m.group("name") for path in files(root) for m in MARKERS[path.suffix].finditer(read(path))}
    return sorted(set(QUOTES) - used)


#: a decimal number as prose writes one (0.0023, 95.8, 1.8e-3, 3e-8); integers and fractions are not caught
DECIMAL = re.compile(r"(?<![\w.])-?(?:\d+\.\d+(?:e[-+]?\d+)?|\d+e[-+]?\d+)(?![\w.])")


def bare_numbers(text: str, kind: str) -> list[str]:
    """The decimal numbers of `text` outside its quotes (a hand-typed result would be one)."""
    return DECIMAL.findall(MARKERS[kind].sub("", text))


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

def frac(x: float) -> str:
    """1/20, 512/15, 2 (h and h/dx as the prose writes them)."""
    from .selection import fraction_label

    return fraction_label(float(x))


def _kernel():
    from . import kernels

    return kernels.moments(kernels.make())


def _floor(gradp: float, mu: float) -> float:
    """The truncated kernel's stationary error at the channel centre, |1/(2 K2) - 1| max u*."""
    from . import theory

    return abs(theory.interior_stationary_factor(_kernel()) - 1.0) * -gradp / (8.0 * mu)


def _physics(r) -> tuple[float, float]:
    fits = r("tables/slip_fits")
    return float(fits["gradp"].iloc[0]), float(fits["mu"].iloc[0])


# the kernel (docs/kernel.md, docs/measurements.md) ------------------------------------------

@quote("kernel_moments")
def _(r):
    import math

    m = _kernel()
    return (f"M1 = {m.M1:.6f} = 1/sqrt(pi) - {num(1 / math.sqrt(math.pi) - m.M1, 3)}, C2 = {m.C2:.6f}")


@quote("kernel_kp_identity")
def _(r):
    m = _kernel()
    worst = max(abs(m.K2 - m.C0 / 2) / (m.C0 / 2), abs(m.K3 - m.C1) / m.C1)
    return num(worst, 2)


@quote("kernel_lap_x2")
def _(r):
    from . import theory

    return f"4 K2 = {theory.interior_laplacian_x2(_kernel()):.6f}"


@quote("kernel_floor_factor")
def _(r):
    from . import theory

    return f"{num(theory.interior_stationary_factor(_kernel()) - 1, 2)} u*"


@quote("naive_bias_paper_values")
def _(r):
    gradp, mu = _physics(r)
    return f"{num(0.75 * -gradp / (2 * mu), 3)} dx^2"


def _naive_bias(r) -> float:
    """The naive estimator's bias over A dx^2, measured on every particle run of slip_estimators."""
    est = r("tables/slip_estimators")
    return float(est[est.scheme != "continuous"]["bias_over_A_dx2"].median())


@quote("naive_bias_h2")
def _(r):
    gradp, mu = _physics(r)
    bias = _naive_bias(r) * -gradp / (2 * mu) / 4  # dx = h/2
    eq32 = float(r("tables/slip_fits")["eq32_coefficient"].dropna().iloc[0])
    return f"{num(bias, 4)} h^2 at h/dx = 2, {num(bias / eq32, 2)} of eq. (32)'s {num(eq32, 4)} h^2"


@quote("naive_bias")
def _(r):
    return (f"{num(_naive_bias(r), 2)} A dx^2 (A = -gradP/(2 mu)) to every slip whatever the scheme did: "
            + QUOTES["naive_bias_h2"](r))


@quote("stop_rule_mode")
def _(r):
    import math

    physics = r.config()["physics"]
    return f"{num(physics['tol'] / (physics['mu'] * math.pi ** 2), 2)} m/s"


@quote("kernel_floor")
def _(r):
    gradp, mu = _physics(r)
    return f"{num(_floor(gradp, mu), 2)} m/s"


# slip_fits, first_step_slip, laplacian_boundary, slip_estimators (sphcore.tables) -------------

def _fit(r, scheme, ext, state="stop_rule"):
    return r.row("tables/slip_fits", scheme=scheme, extension=ext, state=state)


@quote("eq32_coefficient")
def _(r):
    return num(float(r("tables/slip_fits")["eq32_coefficient"].dropna().iloc[0]), 4)


@quote("slip_fits_table")
def _(r):
    fits = r("tables/slip_fits")
    table = fits[["scheme", "extension", "hdx_label", "state", "a", "b", "r2", "h_range", "n"]].copy()
    table["a/eq32"] = fits["a_over_eq32"]
    return md_table(table, {"a": lambda x: num(x, 5), "b": lambda x: num(x, 5), "r2": lambda x: f"{x:.8f}",
                            "a/eq32": lambda x: "" if pd.isna(x) else f"{x:.5f}", "n": lambda x: str(int(x))})


def _same_hdx2(r, ext):
    """Lagrangian rows over the eulerian column at the same h/dx = 2 (tak_question), per h."""
    tq = r("reports/tak_question")
    lag = tq[(tq.scheme == "lagrangian") & (tq.model == "rows") & (tq.extension == ext) & (tq.hdx_requested == 2)]
    eul = tq[(tq.scheme == "eulerian") & (tq.extension == ext) & (tq.hdx_requested == 2)].set_index("h")["slip"]
    return lag.set_index("h")["slip"] / eul.reindex(lag["h"]).to_numpy()


@quote("slip_fits_findings")
def _(r):
    c, e, lag = (_fit(r, s, "ASM") for s in ("continuous", "eulerian", "lagrangian"))
    hdx2 = _same_hdx2(r, "ASM")
    dev = float(np.max(np.abs(hdx2 - 1)))
    lt, et = _fit(r, "lagrangian", "TAK"), _fit(r, "eulerian", "TAK")
    est = r("tables/slip_estimators")
    naive = lambda s, hdx: float(est[(est.scheme == s) & (est.extension == "TAK")  # noqa: E731
                                     & np.isclose(est.hdx, hdx)]["naive"].iloc[0])
    h_est = frac(est["h"].iloc[0])
    tq = r("reports/tak_question")
    g2 = float(tq[(tq.scheme == "eulerian") & (tq.extension == "TAK") & (tq.hdx_requested == 2)]["g"].median())
    u = [_fit(r, s, "U0M") for s in ("continuous", "eulerian", "lagrangian")]
    takc, adami = _fit(r, "eulerian", "TAKC"), _fit(r, "eulerian", "ADAMI")
    side = "below" if lag.a_over_eq32 < 1 else "above"
    return "\n".join([
        f"- **ASM and eq. (32).** At the stop rule the fit's a follows eq. (32) {agree(1 - c.a_over_eq32)} on the "
        f"continuous wall node (a/eq32 = {c.a_over_eq32:.5f}) and {agree(1 - e.a_over_eq32)} in the eulerian "
        f"column at h/dx = {e.hdx_label} ({e.a_over_eq32:.5f}).",
        f"- **Lagrangian ASM is {pct(abs(1 - lag.a_over_eq32), 2)} {side} eq. (32)** (a/eq32 = "
        f"{lag.a_over_eq32:.5f}, rows at h/dx = {lag.hdx_label}). The eulerian column at the same h/dx = 2 gives "
        f"{'the same slip' if dev < 0.01 else 'a slip'} {agree(dev)} at h = "
        f"{', '.join(frac(h) for h in hdx2.index)} (tak_question): by the paper's ruler (the wall value) the departure from eq. (32) "
        "comes with the resolution h/dx, not with the particle motion (one change at a time: sec. VII below).",
        f"- **TAK's wall slip, by the paper's ruler, comes with the resolution h/dx.** Lagrangian TAK, "
        f"a = {num(lt.a, 5)}, is {num(lt.a / et.a, 2)} times "
        f"eulerian TAK at h/dx = {et.hdx_label} (a = {num(et.a, 5)}); by the naive estimator, at h = {h_est}, "
        f"{num(naive('lagrangian', 2) / naive('eulerian', 512 / 15), 3)} times (slip_estimators). Its slip "
        f"is (-gradP/mu) dx^2 g(h/dx), with g = {num(g2, 3)} at h/dx = 2 (tak_question below). The apparent "
        "slip of the core flow, a second measure, is the same for TAK and ASM (sec. VII below).",
        f"- **U0M keeps an O(h) term** (eq. 27): b = {num(u[0].b, 3)} (continuous), {num(u[1].b, 3)} (eulerian) "
        f"and {num(u[2].b, 3)} (lagrangian rows).",
        "- **No fit for continuous TAK, nor for TAKR.** " + _first_step_text(r),
        f"- **Beyond the paper.** TAKC (Takeda clamped at 1.5, Morris's) keeps an O(h) term "
        f"{'like U0M' if takc.b > 0.3 * u[1].b else 'smaller than U0M'}'s (b = {num(takc.b, 3)}, eulerian), "
        f"and ADAMI a smaller one (b = {num(adami.b, 2)}).",
    ])


def _first_step_text(r) -> str:
    """Which runs stop after one step: continuous TAK (first step only) and TAKR (eq. 18 at once)."""
    speed = r("reports/speed_vs_error")
    own = speed[speed.integrator.isin(["euler", "leapfrog"])]
    takr = own[own.extension == "TAKR"]
    once = sorted(set(takr[takr.state == "first_step"].scheme))
    every = all((takr[takr.scheme == s].state == "first_step").all() for s in once)
    return (f"Continuous TAK runs its first step only (eq. 13, the figure below). TAKR, started from u*, meets "
            f"eq. (18) at its first step {'in every' if every else 'in some'} run of the "
            f"{', '.join(once[:-1]) + ' and ' + once[-1] if len(once) > 1 else ''.join(once)} grids "
            f"(max |mu <Lap u> - gradP| is below tol at once), so it has no residual slip "
            f"to fit: its rows of the grids are first-step states.")


@quote("first_step_findings")
def _(r):
    t = r("tables/first_step_slip")
    cont, eul = t[t.scheme == "continuous"], t[t.scheme == "eulerian"]
    exact = float(np.max(np.abs(cont.dv1_over_truncated - 1)))

    def printed(ext):
        d = np.abs(cont[cont.extension == ext].dv1_over_printed - 1)
        if d.max() < 1e-12:
            return "nothing"
        return pct(d.min()) if np.isclose(d.min(), d.max(), rtol=0.05) else f"{pct(d.min())} to {pct(d.max())}"

    u0m = cont[(cont.extension == "U0M")].sort_values("h").iloc[-1]
    low = {e: pct(float(np.max(np.abs(eul[eul.extension == e].dv1_over_truncated - 1))), 2)
           for e in ("U0M", "ASM", "TAK")}
    return (f"- **First-step slips** (`results/paper/tables/first_step_slip.md`). On the continuous wall node they equal "
            f"the truncated kernel's eq. (22), (28), (35) {agree(exact)}. Against the formulas as printed, with "
            f"the paper's M1 = 1/sqrt(pi), they differ by {printed('U0M')} (U0M), {printed('ASM')} (ASM) and "
            f"{printed('TAK')} (TAK, whose 1 - K2 replaces the printed 1/2): at h = {frac(u0m.h)}, eq. (22) as "
            f"printed gives {num(u0m.printed, 6)} m/s, the run {num(u0m.dv1, 6)}. In the eulerian column "
            f"(h/dx = {eul.hdx_label.iloc[0]}) they are within {low['U0M']} (U0M), {low['ASM']} (ASM) and "
            f"{low['TAK']} (TAK) of the truncated kernel's, extrapolated from the two nearest layers.")


@quote("wall_value_findings")
def _(r):
    t = r("tables/laplacian_boundary")
    c = float(np.max(np.abs(t.continuous_minus_truncated_h2)))
    e = float(np.max(np.abs(t.eulerian_minus_truncated_h2)))
    p = float(np.nanmax(np.abs(t.truncated_minus_printed_h2)))
    u0m = t[(t.extension == "U0M") & (t.p == 1)].sort_values("h").iloc[-1]
    return (f"- **Wall values of <Lap u>** (`results/paper/tables/laplacian_boundary.md`). They equal eq. (10)-(12) with "
            f"the truncated kernel to {num(c, 1)} h^-2 on the continuous wall node and {num(e, 1)} h^-2 in the "
            f"eulerian sum (h/dx = {frac(t.hdx_eulerian.iloc[0])}). The printed forms differ from the truncated "
            f"kernel's by up to {num(p, 2)} h^-2: U0M p = 1 at h = {frac(u0m.h)} is {u0m.printed:.5f} as printed "
            f"and {u0m.truncated:.5f} with the truncated kernel.")


# the figures' captions and the stop rule (fig09, fig12, fig16; speed_vs_error) -------------------

@quote("stop_rule_findings")
def _(r):
    speed = r("reports/speed_vs_error")
    euler = speed[(speed.integrator == "euler") & speed.dist_steady.notna() & (speed.state == "stop_rule")]
    lo, hi = euler.loc[euler.dist_steady.idxmin()], euler.loc[euler.dist_steady.idxmax()]
    asm = speed[(speed.scheme == "continuous") & (speed.extension == "ASM") & (speed.integrator == "euler")]
    steps = sorted(set(asm.steps))
    gradp, mu = _physics(r)
    return (f"The stop rule ends continuous ASM after {steps[0]}" + (f" to {steps[-1]}" if len(steps) > 1 else "")
            + f" steps. Its state is not the stationary one: over the explicit Euler runs of the grids it lies "
            f"max|u - u_steady| = {num(lo.dist_steady, 2)} ({lo.scheme} {lo.extension}, h = {frac(lo.h)}) to "
            f"{num(hi.dist_steady, 2)} m/s ({hi.scheme} {hi.extension}, h = {frac(hi.h)}) from the steady "
            f"solve, the slowest diffusion mode's share. In the stationary state the error is the residual slip at "
            f"the walls plus an interior floor that no h removes: the truncated kernel's interior "
            f"<Lap x^2> = 4 K2 is not 2, so u settles at u*/(2 K2), off by |1/(2 K2) - 1| u* = "
            f"{num(_floor(gradp, mu), 2)} m/s at the channel centre (dotted in the figures).")


@quote("fig16_vs_fig12")
def _(r):
    speed = r("reports/speed_vs_error")
    worst = 0.0
    for integ in ("euler", "steady"):
        e = speed[(speed.scheme == "eulerian") & (speed.extension == "ASM") & (speed.integrator == integ)
                  & np.isclose(speed.hdx_requested, 512 / 15)].set_index("h")["err_max"]
        c = speed[(speed.scheme == "continuous") & (speed.extension == "ASM") & (speed.integrator == integ)
                  ].set_index("h")["err_max"]
        common = [h for h in e.index if h <= 0.05 + 1e-12 and np.isclose(c.index, h).any()]
        worst = max(worst, max(abs(e[h] / c[c.index[np.isclose(c.index, h)]].iloc[0] - 1) for h in common))
    return (f"At every h of the figure the maximum error is within {pct(worst)} of the continuous scheme's "
            f"(Fig. 12), at the stop rule and at the stationary state: the sums change the boundary behaviour as "
            f"little as the paper says, and Fig. 16 looks like Fig. 12.")


@quote("eulerian_wall_layers")
def _(r):
    import math

    fits = r("tables/slip_fits")
    hdx = float(fits[fits.scheme == "eulerian"]["hdx"].iloc[0])
    # docs/schemes.md: ceil(R h/dx) wall layers fill the kernel's support R h = 3h
    return (f"The eulerian wall is ceil(3 h/dx) = {math.ceil(3 * hdx)} layers deep at h/dx = {frac(hdx)}, where the "
            f"paper (sec. VI) adds four rows, which cannot fill the kernel's 3h support at that h/dx.")


@quote("fig10_eq32")
def _(r):
    eq32 = float(r("tables/slip_fits")["eq32_coefficient"].dropna().iloc[0])
    return f"the paper quotes 3.25 h^2; with the kernel's M0 and the paper's gradP and mu it is {num(eq32, 4)} h^2"


# continuous_tak, convergence_map, tak_question (sphcore.reports) ----------------------------------

@quote("continuous_tak_takr")
def _(r):
    t = r("reports/continuous_tak")
    v = t[t.step == 1].groupby("extension")["wall_velocity"].first()
    return (f"TAKR's first-step slip, {num(v['TAKR'], 2)} m/s, is {num(v['TAKR'] / v['TAK'], 2)} of TAK's, "
            f"{num(v['TAK'], 3)} m/s, so the same law rises above the eq. (12) value only that much closer to "
            f"the wall.")


@quote("tak_question_caption")
def _(r):
    s = _tak_slips(r)
    return (f"At the Lagrangian runs' h/dx = 2 the TAK slip is {num(s['rows'] / s['eulerian_far'], 2)} times its "
            f"h/dx = 512/15 value (h = 1/20: {num(s['rows'], 3)} against {num(s['eulerian_far'], 3)} m/s, both by "
            f"the deviation estimator); the 2D particles give the row model's slip "
            f"{agree(s['particles'] / s['rows'] - 1)} and the eulerian column's at the same h/dx = 2 "
            f"{agree(s['rows'] / s['eulerian_2'] - 1)}.")


@quote("convergence_caption")
def _(r):
    table = r("reports/convergence_map")
    tak = table[table.extension == "TAK"].set_index(["h", "hdx"])
    asm = table[table.extension == "ASM"].set_index(["h", "hdx"])
    same = int(((tak.err_max / asm.err_max - 1).abs() < 1e-9).sum())
    return (f"The error max of u - u* is at least {num(float((table.err_max / table.floor).min()), 2)} times the "
            f"truncated kernel's {num(float(table.floor.max()), 2)} m/s in every cell, which no h or dx removes "
            f"(the interior settles at u*/(2 K2)), so the bottom row is the error beyond that profile. TAK's and ASM's stationary states agree to "
            f"{num(float(tak.interior_minus_asm.max()), 1)} m/s farther than 3h from the walls, so their err_max "
            f"in the CSV, at the centre, are the same in {same} of {len(tak)} cells although TAK's slip is far "
            f"smaller.")


def _convergence_orders(r):
    """The convergence map's table and its median order of one extension along one path ('h' at
    fixed h/dx, 'dx' at fixed h), as the prose prints it."""
    from .reports import convergence

    table = r("reports/convergence_map")
    summary = convergence.summary_table(convergence.orders_table(table)).set_index(["extension", "path"])

    def order(ext, path, key="order_slip"):
        row = summary.loc[(ext, path)]
        if key == "order_slip" and row.slip_sign_changes == row.fits:
            return "none (the slip changes sign)"
        return f"{row[key]:.2f}" if np.isfinite(row[key]) else "none"

    return table, summary, order


@quote("convergence_lead")
def _(r):
    table, _, order = _convergence_orders(r)
    paper = ("U0M", "ASM", "TAK")
    return (f"the slip falls like h^p at a fixed h/dx with p = {' / '.join(order(e, 'h') for e in paper)} "
            f"(U0M / ASM / TAK, the eulerian column's steady solves, median over h/dx = {frac(table.hdx.min())} "
            f"... {frac(table.hdx.max())}), and at a fixed h it changes with dx "
            f"only for TAK (order {order('TAK', 'dx')} in dx; {' and '.join(order(e, 'dx') for e in paper[:2])} "
            "for U0M and ASM)")


@quote("convergence_findings")
def _(r):
    table, summary, order = _convergence_orders(r)
    lines = [f"- **{ext}:** slip order {order(ext, 'h')} in h and {order(ext, 'dx')} in dx; wall error "
             f"max|u - u*/(2 K2)| order {order(ext, 'h', 'order_err_walls')} in h."
             for ext in summary.index.get_level_values(0).unique()]
    tak = table[table.extension == "TAK"].set_index(["h", "hdx"])
    asm = table[table.extension == "ASM"].set_index(["h", "hdx"])
    ratio = (tak.err_max / asm.err_max - 1).abs()
    same = ratio[ratio < 1e-9]
    differ = ratio.index[ratio >= 1e-9]
    floor = float(table["floor"].max())
    over = table.err_max / table.floor
    below = table[over < 1]
    lines.append(f"- **The floor.** The truncated kernel's interior profile u*/(2 K2) is {num(floor, 2)} m/s off u* "
                 f"at the centre whatever h or dx; err_max over it ranges {num(float(over.min()), 3)} to "
                 f"{num(float(over.max()), 3)} over the map"
                 + (f" (below 1 only for {', '.join(sorted(set(below.extension)))}, in {len(below)} cells)" if len(below)
                    else "") + ", so the map fits the orders of the error beyond it, max|u - u*/(2 K2)|.")
    wall_sets_it = bool((asm.err_max[differ] > tak.err_max[differ]).all())
    neg = table[table.slip < 0]
    h_all = max((h for h in sorted({h for h, _ in ratio.index}) if all(
        (hh, x) in same.index for hh, x in ratio.index if hh <= h)), default=None)
    more = len(same) - sum(1 for hh, _ in ratio.index if h_all is not None and hh <= h_all)
    lines.append(f"- **TAK and ASM share their stationary state beyond the kernel's reach:** farther than 3h from "
                 f"the walls they differ by at most {num(float(tak.interior_minus_asm.max()), 1)} m/s. Their err_max, "
                 f"at the centre, agree {agree(float(same.max()) if len(same) else 1.0)} on {len(same)} of "
                 f"{len(ratio)} cells (every cell of h <= {frac(h_all)}" + (f", and {more} more" if more else "") + "), "
                 f"though TAK's slip is a median "
                 f"{num(float((asm.slip / tak.slip).median()), 2)} times smaller"
                 + ("; on the others ASM's larger wall error sets its err_max." if wall_sets_it else "."))
    if len(neg):
        lines.append(f"- **A negative slip:** {', '.join(sorted(set(neg.extension)))} at "
                     + ", ".join(sorted({f'h/dx = {frac(x)}' for x in neg.hdx})) + f" (down to {num(neg.slip.min(), 2)}"
                     " m/s); no order is fitted through the change of sign.")
    return "\n".join(lines)


def _tak_slips(r, h: float = 1 / 20) -> dict:
    """TAK at h (tak_question): the lagrangian row model's and 2D particles' slips at h/dx = 2 (the
    particles' NaN without that case) and the eulerian column's at h/dx = 2 and 512/15."""
    tq = r("reports/tak_question")
    tak = tq[(tq.extension == "TAK") & np.isclose(tq.h, h)]
    e = tak[tak.scheme == "eulerian"]
    parts = tak[tak.model == "particles"]
    return {"rows": float(tak[(tak.model == "rows") & (tak.hdx_requested == 2)]["slip"].iloc[0]),
            "particles": float(parts.slip.iloc[0]) if len(parts) else float("nan"),
            "eulerian_2": float(e[e.hdx_requested == 2]["slip"].iloc[0]),
            "eulerian_far": float(e[np.isclose(e.hdx_requested, 512 / 15)]["slip"].iloc[0])}


@quote("tak_question_findings")
def _(r):
    tq = r("reports/tak_question")
    e = tq[(tq.scheme == "eulerian") & (tq.extension == "TAK")]
    g = e.groupby("hdx_requested")["g"].median()
    spread = float((e.groupby("hdx_requested")["g"].max() / e.groupby("hdx_requested")["g"].min() - 1).max())
    pick = [x for x in (1.5, 2, 8, 512 / 15, 64) if np.isclose(g.index, x).any()]
    gs = ", ".join(f"{num(g[g.index[np.isclose(g.index, x)]].iloc[0], 3)} ({frac(x)})" for x in pick)
    h = 1 / 20
    s = _tak_slips(r, h)
    particles = (f"; the 2D particles give the row model's slip {agree(s['particles'] / s['rows'] - 1)}"
                 if np.isfinite(s["particles"]) else "")
    return "\n".join([
        f"- **TAK's wall slip, by the paper's ruler, comes with the resolution h/dx:** v = (-gradP/mu) dx^2 "
        f"g(h/dx). The curves of every h collapse in panel "
        f"(b), to {pct(spread, 1)} at each h/dx: g = {gs}.",
        "- **ASM's slip is an h effect** (eq. 32).",
        f"- **One change at a time, the particle motion does not cause it.** At h = {frac(h)}, h/dx = 2 the "
        f"lagrangian TAK slip "
        f"({num(s['rows'], 3)} m/s, the row model{particles}) equals the eulerian column's at the same h/dx "
        f"{agree(s['rows'] / s['eulerian_2'] - 1)}. It is {num(s['rows'] / s['eulerian_far'], 2)} times the "
        f"eulerian slip at h/dx = 512/15 ({num(s['eulerian_far'], 3)} m/s).",
    ])


# lagrangian_claims (sphcore.reports.claims) ---------------------------------------------------

#: the estimators the claims table of docs/results.md shows: the paper's wall value (the headline), the Shepard wall value,
#: the apparent bulk slip (a second measure)
CLAIMS_SHOWN = ("linear", "shepard", "apparent_bulk")


def _claims(r):
    from .reports import claims

    ratios = r("reports/lagrangian_claims")
    return claims, ratios, r.once("claims matrix", lambda: claims.matrix(ratios))


def _three(row) -> str:
    if row.state == "diverged":
        return "diverged"
    return " / ".join(num(row[f"median_{e}"], 3) for e in ("U0M", "ASM", "TAK"))


@quote("claims_table")
def _(r):
    claims, _, mat = _claims(r)
    rows = []
    for candidate, group in mat.groupby("candidate", sort=False):
        cells = {e: group[group.estimator == e] for e in CLAIMS_SHOWN}
        if any(c.empty for c in cells.values()):
            continue
        hits = ", ".join(group[group.pattern == 1].estimator) or "none"
        rows.append({"candidate": candidate, "state": group.state.iloc[0],
                     **{e: _three(cells[e].iloc[0]) for e in CLAIMS_SHOWN}, "pattern under": hits})
    return md_table(pd.DataFrame(rows))


@quote("claims_findings")
def _(r):
    claims, ratios, mat = _claims(r)
    hits = mat[mat.pattern == 1]
    setting = mat[mat.candidate == claims.CANDIDATES[0].name].set_index("estimator")
    lines = []
    if hits.empty:
        lines.append(f"- **No (candidate, estimator) pair of the {len(mat)} gives the whole pattern.**")
    else:
        cells = "; ".join(f"{c} (read by {', '.join(g.estimator)})" for c, g in hits.groupby("candidate", sort=False))
        lines.append(f"- **The whole pattern appears in {len(hits)} of {len(mat)} (candidate, estimator) pairs:** "
                     f"{cells}. None of them is the paper's setting.")
    far = [e for e in setting.index if setting.loc[e, "TAK much larger"]]
    near = [e for e in setting.index if not setting.loc[e, "TAK much larger"]]
    lines.append(
        f"- **The paper's setting, by the paper's ruler.** Rows at h/dx = 2 over the eulerian column at 512/15 "
        f"(U0M / ASM / TAK): {_three(setting.loc['linear'])} by the wall value (linear, the paper's slip); "
        f"{_three(setting.loc['naive'])} naive, {_three(setting.loc['quadratic'])} quadratic, "
        f"{_three(setting.loc['shepard'])} by the Shepard wall value, and {_three(setting.loc['apparent_bulk'])} "
        f"by the apparent bulk slip (the core flow's, a second measure). TAK's extrapolated wall velocity is "
        f"'much larger' under {', '.join(far)} (the rulers that read the layers next to the wall) and not under "
        f"{', '.join(near)} (which read the core flow).")
    for claim, words in (("U0M up", "U0M larger"), ("ASM about the same", "ASM about the same"),
                         ("TAK much larger", "TAK much larger")):
        every, some = claims.holds(mat, claim)
        lines.append(f"- **{words}** holds under every estimator for {len(every)} candidate(s)"
                     f"{': ' + '; '.join(every) if every else ''}; under some estimators only for {len(some)}.")
    changes = claims.disorder_changes(ratios)
    if not changes.empty:
        moved = changes[changes.changed == 1]
        lines.append(f"- **Disorder** (L1 = {', '.join(num(v, 2) for v in sorted(changes.L1.unique()))}, "
                     f"{int(changes.seeds.min())} to {int(changes.seeds.max())} seeds): the disordered runs' mean "
                     f"differs from the same model on the lattice, at a family-wise error rate of {claims.ALPHA:g} "
                     f"(t-tests, Holm over all {len(changes)} cells), in {len(moved)} of {len(changes)} "
                     "(candidate, estimator, extension, h) cells"
                     + (": " + "; ".join(f"{c}, {x} by {', '.join(g.estimator)}" for (c, x), g in
                                         moved.groupby(["candidate", "extension"], sort=False)) if len(moved) else "")
                     + ".")
    return "\n".join(lines)


def _answer(r) -> list[str]:
    from .reports import answer

    _, _, mat = _claims(r)
    table = r("reports/lagrangian_answer")
    return r.once("answer findings", lambda: answer.findings(answer.summary(table), table, answer.patterns(mat)))


@quote("answer_findings")
def _(r):
    return "\n".join(f"- {line}" for line in _answer(r)[2:])


@quote("answer_lead")
def _(r):
    return " ".join(_answer(r)[:2])


@quote("claims_eq32")
def _(r):
    from . import theory

    claims, ratios, _ = _claims(r)
    gradp, mu = _physics(r)
    rows = ratios[(ratios.label == "lattice") & (ratios.extension == "ASM") & (ratios.state == "steady")]
    sides = {"the rows (h/dx = 2)": "slip_lagrangian", "the eulerian column (512/15)": "slip_reference"}
    parts = []
    for where, column in sides.items():
        cells = []
        for e in claims.ESTIMATORS:
            sub = rows[rows.estimator == e]
            if not sub.empty:
                eq32 = np.array([theory.asm_residual_slip(gradp, mu, h, _kernel()) for h in sub.h])
                cells.append(f"{e} {num(float(np.median(sub[column].to_numpy() / eq32)), 3)}")
        parts.append(f"{where}: {', '.join(cells)}")
    return "; ".join(parts)


# speed_vs_error (sphcore.reports.speed) --------------------------------------------------------

SPEED_CASE = dict(scheme="eulerian", extension="U0M", h=1 / 60, hdx_requested=20)


@quote("speed_integrators", timing=True)
def _(r):
    """The three integrators of one eulerian configuration: steps, times, state and error."""
    names = {"euler": "explicit Euler", "implicit": "backward Euler (`implicit`)", "steady": "`steady`"}
    rows = [r.row("reports/speed_vs_error", **SPEED_CASE, integrator=i) for i in names]
    table = pd.DataFrame({"integrator": [names[x.integrator] for x in rows], "steps": [x.steps for x in rows],
                          "solve": [f"{num(x.wall_time_s, 2)} s" for x in rows],
                          "build": [f"{num(x.build_time_s, 2)} s" for x in rows],
                          "state": [x.state for x in rows],
                          "max abs(u - u*)": [num(x.err_max, 3) for x in rows],
                          "distance to the steady state": [num(x.dist_steady, 2) for x in rows]})
    return md_table(table)


@quote("speed_findings", timing=True)
def _(r):
    speed = r("reports/speed_vs_error")
    ratio = (speed.build_time_s / speed.wall_time_s).groupby(speed.scheme).median()
    front = speed[speed.pareto == 1]
    parts = []
    for (scheme, st), g in front.groupby(["scheme", "state"], sort=False):
        exts = ", ".join(dict.fromkeys(g.sort_values("err_max").extension))
        span = (num(g.err_max.min(), 2) if num(g.err_max.min(), 2) == num(g.err_max.max(), 2)
                else f"{num(g.err_max.min(), 2)} to {num(g.err_max.max(), 2)}")
        parts.append(f"{scheme} `{st}`: {exts} ({span} m/s)")
    one = speed[speed.state == "first_step"]
    return (f"The build is a median {num(ratio.get('continuous', float('nan')), 2)} times the solve for the continuous "
            f"runs, {num(ratio.get('eulerian', float('nan')), 2)} for the eulerian ones, so the cost is the time to "
            f"the answer, build plus solve. The fronts, one per scheme and state (`pareto`): "
            + "; ".join(parts) + f". The {len(one)} runs that stop after one step (continuous TAK, TAKR from u*, "
            f"backward Euler's one long step) are on none: their error, down to {num(one.err_max.min(), 1)} m/s, "
            f"is that of u* plus one step, not of an answer.")


# stability, startup, couette (sphcore.reports.stability, scenes) -------------------------------------

@quote("stability_findings")
def _(r):
    t = r("reports/stability").set_index("case")
    ok = int(t.ok.sum())

    def case(name, column, sig=2):
        return num(float(t.loc[name, column]), sig)

    lines = [f"`results/paper/reports/stability.md` holds {len(t)} cases; {ok} have their expected outcome, and "
             f"{int(t.any_nan.sum())} files hold a NaN.", ""]
    if {"tak_hdx512-15", "tak_hdx64"} <= set(t.index):
        both = {t.loc["tak_hdx512-15", "outcome"], t.loc["tak_hdx64", "outcome"]}
        free = {t.loc["tak_hdx512-15_no_bound", "outcome"], t.loc["tak_hdx64_no_bound", "outcome"]}
        lines.append(f"- **TAK at large h/dx.** At h/dx = 512/15 and 64 it {' / '.join(OUTCOME[o] for o in both)} "
                     f"under the operator bound (dt = {case('tak_hdx512-15', 'dt')} and {case('tak_hdx64', 'dt')} s). "
                     f"Without the bound it {' / '.join(OUTCOME[o] for o in free)}, after "
                     f"{int(t.loc['tak_hdx512-15_no_bound', 'steps'])} and {int(t.loc['tak_hdx64_no_bound', 'steps'])} "
                     f"steps, and its files hold no NaN.")
    dt = t[t.index.str.startswith("dt")]
    if len(dt):
        lines.append(f"- **dt at the explicit-Euler limit.** At 0.9 and 1.1 times the exact limit (the assembled "
                     f"operator's largest eigenvalue) the {len(dt) // 2} extensions "
                     f"{' / '.join(sorted(OUTCOMES[o] for o in set(dt[dt.index.str.startswith('dt0.9')].outcome)))} and "
                     f"{' / '.join(sorted(OUTCOMES[o] for o in set(dt[dt.index.str.startswith('dt1.1')].outcome)))}.")
    plug = t[t.index.str.startswith("plug") & t.measured.notna()]
    if len(plug):
        lines.append("- **Plug data (eq. 14).** The wall Laplacian is " + " and ".join(
            f"{row.measured:.4g} ({row.extension}, h = {frac(row.h)})" for _, row in plug.iterrows())
            + f", the theory's {agree(float(np.max(np.abs(plug.measured / plug.theory - 1))))}. The paper "
            "prints the 1/h^2 term with the opposite sign; `theory.discontinuous_wall_laplacian` derives it.")
    if {"tak_near_wall", "takc_near_wall"} <= set(t.index):
        lines.append(f"- **A particle near the wall.** With a particle 1e-3 dx from the wall, TAK "
                     f"(1 + d_b/d_a ~ 1e3) {OUTCOME[t.loc['tak_near_wall', 'outcome']]} under the operator bound, with "
                     f"dt = {case('tak_near_wall', 'dt')} s; TAKC's clamp holds the factor at 1.5 and its dt stays "
                     f"{case('takc_near_wall', 'dt')} s.")
    for name, text, verbs in (("particles_jitter0.5", "Particles at disorder 0.5 dx", OUTCOMES),
                              ("wcsph_jitter0.5", "WCSPH at disorder 0.5 dx", OUTCOME),
                              ("wcsph_jitter0.5_no_repulsion", "WCSPH at disorder 0.5 dx without the wall repulsion",
                               OUTCOME),
                              ("wcsph_mach0.5", "WCSPH at Ma = 0.5", OUTCOME)):
        if name in t.index:
            row = t.loc[name]
            why = f" at step {int(row.steps)}: {row.diverged_reason}" if row.outcome == "diverged" else ""
            extra = (f", max |rho - rho0|/rho0 = {num(row.rho_dev_max, 2)}" if np.isfinite(row.rho_dev_max)
                     and row.outcome != "diverged" else "")
            lines.append(f"- **{text}** {verbs[row.outcome]}{why}{extra}.")
    wc = [n for n in ("wcsph_dt1x", "wcsph_dt2x", "wcsph_dt4x") if n in t.index]
    if wc:
        lines.append("- **WCSPH dt against the acoustic bound** (c0 = 80 U, so that the bound binds; the wall "
                     "repulsion off): " + "; ".join(
            f"at {n[-2:]} it {OUTCOME[t.loc[n, 'outcome']]}" + (f" at step {int(t.loc[n, 'steps'])}" if t.loc[n, 'outcome'] ==
                                                    "diverged" else f", v_rms/U = {case(n, 'v_rms_rel')}") for n in wc)
            + ".")
    return "\n".join(lines)


@quote("startup_caption")
def _(r):
    t = r("reports/startup")
    at = lambda s, e, h: float(t[(t.scheme == s) & (t.extension == e) & np.isclose(t.h, h)]["err_t0.1"].iloc[0])  # noqa: E731
    return (f"at t = 0.1 s the eulerian ASM error is {num(at('eulerian', 'ASM', 1 / 40), 3)} of max u* at h = 1/40, "
            f"h/dx = 20 ({num(at('eulerian', 'ASM', 1 / 20), 2)} at 1/20, {num(at('eulerian', 'ASM', 1 / 10), 2)} at "
            f"1/10); lagrangian rows {num(at('lagrangian', 'ASM', 1 / 40), 2)} at h = 1/40")


@quote("couette_caption")
def _(r):
    t = r("reports/couette")
    lines = t[t.extension.isin(["ASM", "TAK", "TAKR"])]
    u0m = t[(t.extension == "U0M") & (t.scheme == "eulerian")].sort_values("h").iloc[0]
    cont = t[(t.extension == "U0M") & (t.scheme == "continuous")]
    return (f"U0M's wall Laplacian is -U_top 2 M1/h (eq. 10, p = 1) on the continuous wall node, "
            f"{agree(float(np.max(np.abs(cont.lap_top_t0 / cont.theory_p1 - 1))))}; ASM, TAK and TAKR keep the line, "
            f"their slip at most {num(float(np.max(np.abs(lines.slip_top))), 2)} m/s. The eulerian U0M value, "
            f"{num(u0m.lap_top_t0, 4)} against eq. (10)'s {num(u0m.theory_p1, 4)} at h = {frac(u0m.h)}, is measured "
            f"at the first layer, dx/2 from the wall, where the kernel's integral gives {num(u0m.theory_at_d, 4)}; "
            f"the same sum probed at the wall gives {num(u0m.probe_at_wall, 4)}")


@quote("couette_caption_rst")
def _(r):
    return QUOTES["couette_caption"](r) + "."


# the pipeline (sphcore.pipeline) ---------------------------------------------------------------

def _made_by_all(r):
    """The run jobs and the products of config.yaml's plan that `snakemake all` makes
    (`pipeline.Plan.made_by_all`: the on-demand products and the runs only they read left out)."""
    from . import pipeline

    def make():
        runs, products = r.plan.made_by_all()
        return list(r.plan.jobs(dict.fromkeys(runs, pipeline.MISSING)).values()), products

    return r.once("made by all", make)


@quote("plan_runs_jobs")
def _(r):
    jobs, _ = _made_by_all(r)
    return f"{sum(len(j.runs) for j in jobs)} run files in {len(jobs)} run jobs"


@quote("plan_counts")
def _(r):
    """What `snakemake all` says it makes (the Snakefile's `all` rule prints the same Plan.counts)."""
    return r.plan.counts()


@quote("plan_all")
def _(r):
    jobs, products = _made_by_all(r)
    kinds = collections.Counter(pr.kind for pr in products)
    warmups = len({j.warm for j in jobs})
    return (f"the run files of {len(jobs)} run jobs, {warmups} numba warm-ups and {len(products)} products: "
            f"{kinds['figure']} figures, {kinds['table']} tables and {kinds['report']} reports")


@quote("plan_requests")
def _(r):
    """What `snakemake all`'s run jobs ask a cluster for: each its own limit (pipeline.Job.runtime)
    on its threads."""
    jobs, _ = _made_by_all(r)
    return f"the {len(jobs)} run jobs ask for {sum(j.runtime * j.threads for j in jobs)} core-minutes in all"


if __name__ == "__main__":
    raise SystemExit(main())
