r"""The sec. VII answer, one change at a time (docs/reports.md, "The sec. VII answer").

The claims matrix (`claims`) sets every candidate against the eulerian column at
the paper's h/dx = 512/15. This report reads the same ratios as a chain of single
changes, each the quotient of two runs that differ in one thing only, both read by
the same estimator in the same state:

    Q = slip(after the change) / slip(before it) = R(after) / R(before),

R the claims matrix's ratio over the shared reference (or R itself where the
"before" is that reference). The paper's own ruler, the wall value (``linear``),
leads; the apparent slip of the core flow (``apparent_bulk``) is the second
measure. The steps:

(a) particle motion: the row model against the eulerian column at the same
    h/dx = 2; WCSPH on the lattice against the rows; the predictor-corrector
    leap-frog of the paper against the kick-drift-kick;
(b) resolution: the eulerian column at h/dx = 2 against 512/15, and the rows
    against the column at the fixed dx = 1/512;
(c) disorder, v = 0 and WCSPH, raw and relaxed, against the same model on the
    lattice, with the 95 % interval over seeds, at each h;
(d) the wall construction (rows offset, wall volumes, density-sum volumes) against
    the paper's setting, and whether its product with (b) gives the paper's pattern
    under this project's thresholds (`UP`, `SAME`, `MUCH`),
    with the ASM band at +-10 % and at +-25 %;
(e) the denominator: the eulerian column with a kernel support of 4h against 3h.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .. import plots, writing

UP, SAME, MUCH = 0.05, 0.10, 10.0  # this project's thresholds of the paper's claims (`claims` reads them here)
EXTENSIONS = ("U0M", "ASM", "TAK")

RULERS = ("linear", "apparent_bulk")
WIDE_SAME = 0.25  # the looser ASM band the answer also reads

#: (step, what changes, the candidate after, the candidate before; None: the shared reference itself)
STEPS = (
    ("a", "motion on the lattice: rows / eulerian column, both h/dx = 2",
     "the paper's setting: rows, h/dx = 2", "the eulerian column at h/dx = 2"),
    ("a", "WCSPH (v, rho, pressure) / rows, on the lattice", "WCSPH on the lattice", "the lattice, time-averaged"),
    ("a", "the paper's predictor-corrector / kick-drift-kick (window)",
     "the paper's predictor-corrector, time-averaged", "the lattice, time-averaged"),
    ("a", "the paper's predictor-corrector / kick-drift-kick (stop rule)",
     "the paper's predictor-corrector at its stop rule", "rows at the paper's stop rule"),
    ("b", "resolution: eulerian h/dx = 2 / 512/15", "the eulerian column at h/dx = 2", None),
    ("b", "resolution and motion: rows h/dx = 2 / eulerian 512/15 (the paper's comparison)",
     "the paper's setting: rows, h/dx = 2", None),
    ("b", "rows h/dx = 2 / eulerian at a fixed dx = 1/512", "rows against the eulerian column at dx = 1/512", None),
    ("c", "v = 0 particles, disorder 0.1 dx raw / rows", "disorder 0.1 dx", "the lattice, time-averaged"),
    ("c", "v = 0 particles, disorder 0.3 dx raw / rows", "disorder 0.3 dx", "the lattice, time-averaged"),
    ("c", "v = 0 particles, disorder 0.1 dx relaxed / rows", "disorder 0.1 dx, relaxed", "the lattice, time-averaged"),
    ("c", "v = 0 particles, disorder 0.3 dx relaxed / rows", "disorder 0.3 dx, relaxed", "the lattice, time-averaged"),
    ("c", "WCSPH, disorder 0.1 dx raw / WCSPH lattice", "WCSPH, disorder 0.1 dx", "WCSPH on the lattice"),
    ("c", "WCSPH, disorder 0.3 dx raw / WCSPH lattice", "WCSPH, disorder 0.3 dx", "WCSPH on the lattice"),
    ("c", "WCSPH, disorder 0.1 dx relaxed / WCSPH lattice", "WCSPH, disorder 0.1 dx, relaxed", "WCSPH on the lattice"),
    ("c", "WCSPH, disorder 0.3 dx relaxed / WCSPH lattice", "WCSPH, disorder 0.3 dx, relaxed", "WCSPH on the lattice"),
    ("d", "wall rows offset by +0.25 dx / the paper's setting", "wall rows offset by 0.25 dx",
     "the paper's setting: rows, h/dx = 2"),
    ("d", "wall rows offset by +0.5 dx / the paper's setting", "wall rows offset by 0.5 dx",
     "the paper's setting: rows, h/dx = 2"),
    ("d", "wall points of 0.5 x the fluid volume / the paper's setting", "wall points of 0.5 x the fluid volume",
     "the paper's setting: rows, h/dx = 2"),
    ("d", "WCSPH volumes m/rho of a density sum / WCSPH", "WCSPH, volumes m/rho of a density sum",
     "WCSPH on the lattice"),
    ("e", "the reference: eulerian 512/15, kernel support 4h / 3h", "the eulerian column with a 4h support", None),
)
#: the candidates of (d) that are read as a whole against the reference: do they give the paper's pattern?
CONSTRUCTIONS = ("the paper's setting: rows, h/dx = 2", "wall rows offset by 0.25 dx", "wall rows offset by 0.5 dx",
                 "wall points of 0.5 x the fluid volume", "rows against the eulerian column at dx = 1/512")


COLUMNS = ["step", "change", "ruler", "extension", "h", "h_label", "state", "seeds", "L1", "Q", "Q_low", "Q_high"]


def _side(ratios: pd.DataFrame, candidate: str, ruler: str) -> pd.DataFrame:
    sub = ratios[(ratios.candidate == candidate) & (ratios.estimator == ruler)]
    return sub.set_index(["extension", "h"])


def steps_table(ratios: pd.DataFrame) -> pd.DataFrame:
    """One row per step, ruler, extension and h: Q with its 95 % interval (the seeds of the
    'after' side; the 'before' side of a disorder step is on the lattice, one run), the seeds and L1."""
    rows = []
    for step, what, after, before in STEPS:
        for ruler in RULERS:
            num = _side(ratios, after, ruler)
            den = None if before is None else _side(ratios, before, ruler)
            for (ext, h), r in num.iterrows():
                if den is not None and (ext, h) not in den.index:
                    continue
                scale = 1.0 if den is None else float(den.loc[(ext, h), "ratio"])
                if not math.isfinite(scale) or scale == 0.0:
                    continue
                rows.append({"step": step, "change": what, "ruler": ruler, "extension": ext, "h": h,
                             "h_label": r.h_label, "state": r.state, "seeds": int(r.seeds), "L1": r.L1,
                             "Q": r.ratio / scale, "Q_low": r.ratio_low / scale, "Q_high": r.ratio_high / scale})
    return pd.DataFrame(rows, columns=COLUMNS)


def summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per step and ruler: the median Q over h of U0M, ASM and TAK, the h range and the seeds."""
    rows = []
    for (step, change, ruler), g in table.groupby(["step", "change", "ruler"], sort=False):
        row = {"step": step, "change": change, "ruler": ruler, "state": g.state.iloc[0]}
        for ext in EXTENSIONS:
            e = g[g.extension == ext]
            row[ext] = float(np.median(e.Q)) if len(e) else math.nan
        row["h"] = ", ".join(g.drop_duplicates("h").sort_values("h", ascending=False).h_label)
        row["seeds"] = int(g.seeds.max())
        rows.append(row)
    return pd.DataFrame(rows)


def patterns(mat: pd.DataFrame) -> pd.DataFrame:
    """For the constructions of (d) and the paper's setting, under the paper's ruler: the medians of R
    and the claims with the ASM band at +-SAME and at +-WIDE_SAME."""
    rows = []
    for cand in CONSTRUCTIONS:
        m = mat[(mat.candidate == cand) & (mat.estimator == "linear")]
        if m.empty:
            continue
        r = m.iloc[0]
        med = {e: float(r[f"median_{e}"]) for e in EXTENSIONS}
        up, much = med["U0M"] >= 1 + UP, med["TAK"] >= MUCH
        rows.append({"candidate": cand, **{f"R_{e}": med[e] for e in EXTENSIONS},
                     f"pattern (ASM +-{SAME:g})": int(up and much and abs(med["ASM"] - 1) <= SAME),
                     f"pattern (ASM +-{WIDE_SAME:g})": int(up and much and abs(med["ASM"] - 1) <= WIDE_SAME)})
    return pd.DataFrame(rows)


def findings(summ: pd.DataFrame, table: pd.DataFrame, pat: pd.DataFrame) -> list[str]:
    """The answer in sentences, each from the numbers of the table it names."""
    lin = summ[summ.ruler == "linear"].set_index("change")

    def three(change):
        r = lin.loc[change]
        return " / ".join(f"{r[e]:.4g}" for e in EXTENSIONS)

    out = []
    paper, alone = ("resolution and motion: rows h/dx = 2 / eulerian 512/15 (the paper's comparison)",
                    "resolution: eulerian h/dx = 2 / 512/15")
    if paper in lin.index and alone in lin.index:
        apart = max(abs(lin.loc[paper, e] / lin.loc[alone, e] - 1) for e in EXTENSIONS)
        verdict = (f"they agree to {100 * apart:.2g} %: on the lattice the particle motion adds nothing, (a), and "
                   "the paper's numbers are those of its resolution h/dx next to the wall, (b)" if apart < 0.01 else
                   f"they differ by up to {100 * apart:.2g} %, what the particle motion adds, (a)")
        out.append(f"The paper's comparison, rows at h/dx = 2 over the eulerian column at 512/15, gives {three(paper)} "
                   f"(U0M / ASM / TAK) by its own ruler; the resolution alone, the eulerian column at h/dx = 2 over "
                   f"512/15, gives {three(alone)}: {verdict}.")
        tak = table[(table.step == "c") & (table.ruler == "linear") & (table.extension == "TAK")
                    & table.change.str.startswith("WCSPH")]
        raw, relaxed = tak[tak.change.str.contains("raw")], tak[tak.change.str.contains("relaxed")]
        if len(raw) and len(relaxed):
            a, b = raw.loc[raw.Q.idxmax()], relaxed.loc[relaxed.Q.idxmax()]
            out.append(f"Off the lattice WCSPH raises TAK's wall slip further: by up to {a.Q:.3g} times from a raw "
                       f"jitter ({a.change.split(' / ')[0]}, h = {a.h_label}) and up to {b.Q:.3g} times from a "
                       f"relaxed one ({b.change.split(' / ')[0]}, h = {b.h_label}), (c).")
    motion = [c for c in lin.index if lin.loc[c, "step"] == "a"]
    if motion:
        worst = max(abs(lin.loc[c, e] - 1) for c in motion for e in EXTENSIONS if math.isfinite(lin.loc[c, e]))
        out.append(f"(a) Particle motion on the lattice changes the paper's slip (the wall value, U0M / ASM / TAK) by "
                   f"at most {100 * worst:.2g} %: " + "; ".join(f"{c}: {three(c)}" for c in motion) + ".")
    res = [c for c in lin.index if lin.loc[c, "step"] == "b"]
    if res:
        out.append("(b) Resolution carries the paper's numbers: " + "; ".join(f"{c}: {three(c)}" for c in res) + ".")
    dis = table[(table.step == "c") & (table.ruler == "linear")]
    if len(dis):
        parts = []
        for change, g in dis.groupby("change", sort=False):
            at = []
            for h_label, gh in g.sort_values("h", ascending=False).groupby("h_label", sort=False):
                cells = " / ".join(f"{r.Q:.3g} +- {0.5 * (r.Q_high - r.Q_low):.2g}" for r in gh.itertuples())
                at.append(f"{cells} at h = {h_label} ({int(gh.seeds.max())} seeds x L1 = {gh.L1.iloc[0]:g})")
            parts.append(f"{change}: " + "; ".join(at))
        out.append("(c) Disorder against the same model on the lattice, U0M / ASM / TAK with the 95 % half-width "
                   "over seeds: " + ". ".join(parts) + ".")
    con = [c for c in lin.index if lin.loc[c, "step"] == "d"]
    if con:
        out.append("(d) The wall construction against the paper's setting: " + "; ".join(
            f"{c}: {three(c)}" for c in con) + ".")
    if len(pat):
        gives = lambda col: ", ".join(pat[pat[col] == 1].candidate) or "none"  # noqa: E731
        narrow, wide = pat.columns[-2], pat.columns[-1]
        out.append(f"Read against eulerian 512/15 by the wall value, the paper's pattern (this project's thresholds: "
                   f"U0M >= {1 + UP:g}, TAK >= {MUCH:g}, ASM within +-{SAME:g}) appears for: {gives(narrow)}; with "
                   f"ASM within +-{WIDE_SAME:g}, for: {gives(wide)}.")
    den = [c for c in lin.index if lin.loc[c, "step"] == "e"]
    if den:
        out.append(f"(e) The denominator: {den[0]}: {three(den[0])} (the reference's own sensitivity to the "
                   "kernel's truncation).")
    return out


#: the figure's short names of the steps
SHORT = {
    "motion on the lattice: rows / eulerian column, both h/dx = 2": "rows / column, both h/dx = 2",
    "WCSPH (v, rho, pressure) / rows, on the lattice": "WCSPH / rows, lattice",
    "the paper's predictor-corrector / kick-drift-kick (window)": "paper's leap-frog / KDK, window",
    "the paper's predictor-corrector / kick-drift-kick (stop rule)": "paper's leap-frog / KDK, stop rule",
    "resolution: eulerian h/dx = 2 / 512/15": "column h/dx 2 / 512/15",
    "resolution and motion: rows h/dx = 2 / eulerian 512/15 (the paper's comparison)":
        "rows 2 / column 512/15 (paper)",
    "rows h/dx = 2 / eulerian at a fixed dx = 1/512": "rows 2 / column dx = 1/512",
    "v = 0 particles, disorder 0.1 dx raw / rows": "v = 0, 0.1 dx raw",
    "v = 0 particles, disorder 0.3 dx raw / rows": "v = 0, 0.3 dx raw",
    "v = 0 particles, disorder 0.1 dx relaxed / rows": "v = 0, 0.1 dx relaxed",
    "v = 0 particles, disorder 0.3 dx relaxed / rows": "v = 0, 0.3 dx relaxed",
    "WCSPH, disorder 0.1 dx raw / WCSPH lattice": "WCSPH, 0.1 dx raw",
    "WCSPH, disorder 0.3 dx raw / WCSPH lattice": "WCSPH, 0.3 dx raw",
    "WCSPH, disorder 0.1 dx relaxed / WCSPH lattice": "WCSPH, 0.1 dx relaxed",
    "WCSPH, disorder 0.3 dx relaxed / WCSPH lattice": "WCSPH, 0.3 dx relaxed",
    "wall rows offset by +0.25 dx / the paper's setting": "wall rows +0.25 dx",
    "wall rows offset by +0.5 dx / the paper's setting": "wall rows +0.5 dx",
    "wall points of 0.5 x the fluid volume / the paper's setting": "wall volume 0.5",
    "WCSPH volumes m/rho of a density sum / WCSPH": "WCSPH volumes m/rho",
    "the reference: eulerian 512/15, kernel support 4h / 3h": "column 512/15: support 4h / 3h",
}
GROUPS = {"a": "(a) motion", "b": "(b) resolution", "c": "(c) disorder (h = 1/10)", "d": "(d) wall construction",
          "e": "(e) reference"}


def plot(table: pd.DataFrame):
    """One row per step (the paper's ruler), Q of U0M, ASM and TAK on a log axis: the median over h,
    and for the disorder steps the mean at the h with the most seeds x L1 and its 95 % interval."""
    plt = plots.pyplot()
    lin = table[table.ruler == "linear"]
    changes = list(dict.fromkeys(lin.change))
    fig, ax = plt.subplots(figsize=(7.5, 0.27 * len(changes) + 1.6))
    offsets = {"U0M": -0.2, "ASM": 0.0, "TAK": 0.2}
    for ext in EXTENSIONS:
        style = plots.ext_style(ext)
        for i, change in enumerate(changes):
            g = lin[(lin.change == change) & (lin.extension == ext)]
            if g.empty:
                continue
            y = i + offsets[ext]
            with_seeds = g[g.seeds > 1]
            if len(with_seeds):
                r = with_seeds.assign(n=with_seeds.seeds * with_seeds.L1).sort_values("n").iloc[-1]
                q = r.Q
                ax.plot([max(r.Q_low, 0.3), r.Q_high], [y, y], "-", color=style["color"], lw=1.2)
            else:
                q = float(np.median(g.Q))
            ax.plot([q], [y], marker=style["marker"], color=style["color"], ms=5, ls="none",
                    mfc="white" if ext == "ASM" else style["color"], label=ext if i == 0 else None)
    ax.axvline(1.0, color="0.3", lw=0.8, ls="--")
    ax.set_xscale("log")
    ax.set_xlim(0.3, 300.0)
    ax.set_yticks(range(len(changes)), [SHORT.get(c, c) for c in changes], fontsize=8)
    ax.set_ylim(len(changes) - 0.5, -0.5)
    step_of = [lin[lin.change == c].step.iloc[0] for c in changes]
    for i, step in enumerate(step_of):
        if i == 0 or step != step_of[i - 1]:
            if i:
                ax.axhline(i - 0.5, color="0.6", lw=0.6)
            ax.text(290.0, i - 0.45, GROUPS[step], ha="right", va="top", fontsize=8, color="0.25")
    ax.set_xlabel("Q = wall slip after the change / before it (the wall value, linear);\n"
                  "median over h; disorder: h = 1/10 with its 95 % interval over 10 seeds", fontsize=8)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=3, fontsize=8, frameon=False)
    ax.set_title("Sec. VII, one change at a time, read by the paper's ruler", fontsize=10)
    return fig


def make(ratios: pd.DataFrame, mat: pd.DataFrame, outputs: dict) -> None:
    table = steps_table(ratios)
    summ = summary(table)
    pat = patterns(mat)
    lead = "\n".join(f"- {line}" for line in findings(summ, table, pat))
    note = ["**The paper's pattern under its ruler**, R = slip / slip(eulerian 512/15), median over h", "",
            writing.to_markdown(pat, formats={f"R_{e}": ".4g" for e in EXTENSIONS})] if len(pat) else []
    writing.write_table(table, outputs["answer_csv"], outputs["answer_md"], "The sec. VII answer, one change at a "
                        "time: Q = slip after / slip before, the same estimator and state on both sides (the CSV: "
                        "every h and both rulers; here the median over h)", note="\n".join(note), md_table=summ,
                        md_formats={e: ".4g" for e in EXTENSIONS}, lead=lead)
    plots.save(plot(table), outputs["answer_pdf"], outputs["answer_png"])
