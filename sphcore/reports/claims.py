r"""The paper's sec. VII claims as a matrix: candidate causes x slip estimators (docs/reports.md).

The paper finds, for its 2D Lagrangian runs (h/dx = 2) against its eulerian
ones (h/dx = 512/15), that "the residual slip velocity has been increased by
the Lagrangian movement of the particles" for U0M, that for ASM "this
increment is almost negligible", and that TAK "shows an unexpected large
residual velocity". For each candidate cause and each slip estimator of
`sphcore.slip` this report computes, at every h, the ratio

    R = slip_e(lagrangian side of the candidate) / slip_e(its reference)

for U0M, ASM and TAK, both sides read by the same estimator e and in the same
state (:data:`CANDIDATES`): ``steady`` candidates (direct solves of the
stationary state, the row model's included) against the steady eulerian
column; ``window`` candidates (time means over a window that opens after 5
slowest-mode time constants) against the eulerian column over the same
window. The pattern appears in a (candidate, estimator) cell when the medians
over h give U0M >= 1 + UP, ASM within 1 +- SAME and TAK >= MUCH.

Off the lattice a candidate's slip at each h is the mean over its seeds, with
the 95 % interval of the mean (Student's t); a disorder candidate *changes* a
ratio when the lattice's ratio over the same window (``lattice_window``) lies
outside that interval.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd

from .. import plots, selection, slip, theory, writing
from . import answer

from .answer import EXTENSIONS, MUCH, SAME, UP  # the thresholds and extensions both reports read
ESTIMATORS = tuple(slip.ESTIMATORS)
#: the run attributes a candidate can sweep (one candidate per value)
SWEEPS = ("hdx_requested", "wall_offset", "wall_volume")


@dataclasses.dataclass(frozen=True)
class Candidate:
    """A cause to try: the label of its lagrangian-side runs (config.yaml, reports.lagrangian_claims),
    the label of its reference runs, the state both are in, the run attribute it sweeps (one
    candidate per value, `{value}` in its name) and the extension that stands in for TAK."""

    name: str
    label: str
    reference: str
    state: str
    sweep: str | None = None
    tak_as: str | None = None
    group: str = "setting"  # what kind of cause: setting, estimator-free geometry, wall points, operator, motion


CANDIDATES = (
    Candidate("the paper's setting: rows, h/dx = 2", "lattice", "eulerian", "steady"),
    Candidate("the eulerian column at h/dx = 2", "eulerian_hdx2", "eulerian", "steady", group="resolution"),
    Candidate("lagrangian h/dx = {value}", "hdx_sweep", "eulerian", "steady", sweep="hdx_requested",
              group="resolution"),
    Candidate("four wall rows (lagrangian only)", "four_rows", "eulerian", "steady", group="wall points"),
    Candidate("four wall rows on both sides (sec. VI)", "four_rows", "eulerian_four_rows", "steady",
              group="wall points"),
    Candidate("wall rows offset by {value} dx", "wall_offset", "eulerian", "steady", sweep="wall_offset",
              group="wall points"),
    Candidate("wall points of {value} x the fluid volume", "wall_volume", "eulerian", "steady", sweep="wall_volume",
              group="wall points"),
    Candidate("TAKC (the clamp) for TAK", "lattice", "eulerian", "steady", tak_as="TAKC", group="wall points"),
    Candidate("the kernel's second derivative (lagrangian only)", "kernel_laplacian", "eulerian", "steady",
              group="operator"),
    Candidate("the lattice, time-averaged", "lattice_window", "eulerian_window", "window", group="motion"),
    Candidate("the time step / 4", "dt_quarter", "eulerian_window", "window", group="motion"),
    Candidate("Morris's 0.01 h^2 term", "morris", "eulerian_window", "window", group="operator"),
    Candidate("disorder 0.1 dx", "jitter_0.1", "eulerian_window", "window", group="motion"),
    Candidate("disorder 0.3 dx", "jitter_0.3", "eulerian_window", "window", group="motion"),
    Candidate("WCSPH on the lattice", "wcsph", "eulerian_window", "window", group="motion"),
    Candidate("WCSPH, walls at a fixed density", "wcsph_fixed_walls", "eulerian_window", "window",
              group="wall points"),
    Candidate("WCSPH, walls out of the density sum", "wcsph_fluid_sum", "eulerian_window", "window",
              group="wall points"),
    Candidate("WCSPH, disorder 0.1 dx", "wcsph_jitter_0.1", "eulerian_window", "window", group="motion"),
    Candidate("WCSPH, disorder 0.3 dx", "wcsph_jitter_0.3", "eulerian_window", "window", group="motion"),
    Candidate("disorder 0.1 dx, relaxed", "relaxed_0.1", "eulerian_window", "window", group="motion"),
    Candidate("disorder 0.3 dx, relaxed", "relaxed_0.3", "eulerian_window", "window", group="motion"),
    Candidate("WCSPH, disorder 0.1 dx, relaxed", "wcsph_relaxed_0.1", "eulerian_window", "window", group="motion"),
    Candidate("WCSPH, disorder 0.3 dx, relaxed", "wcsph_relaxed_0.3", "eulerian_window", "window", group="motion"),
    Candidate("WCSPH, volumes m/rho of a density sum", "wcsph_summation", "eulerian_window", "window",
              group="wall points"),
    Candidate("WCSPH, volumes m/rho of a density sum, disorder 0.1 dx relaxed", "wcsph_summation_relaxed_0.1",
              "eulerian_window", "window", group="wall points"),
    Candidate("rows against the eulerian column at dx = 1/512", "lattice", "eulerian_dx512", "steady",
              group="resolution"),
    Candidate("the eulerian column with a 4h support", "eulerian_support4", "eulerian", "steady", group="operator"),
    Candidate("the paper's predictor-corrector, time-averaged", "lattice_window_pc", "eulerian_window", "window",
              group="motion"),
    Candidate("rows at the paper's stop rule", "lattice_stop", "eulerian_stop", "stop_rule", group="motion"),
    Candidate("the paper's predictor-corrector at its stop rule", "lattice_stop_pc", "eulerian_stop", "stop_rule",
              group="motion"),
)
#: disorder candidates and the candidate on the lattice, in the same state and model, they are judged against
DISORDER = {"jitter_0.1": "lattice_window", "jitter_0.3": "lattice_window",
            "relaxed_0.1": "lattice_window", "relaxed_0.3": "lattice_window",
            "wcsph_jitter_0.1": "wcsph", "wcsph_jitter_0.3": "wcsph",
            "wcsph_relaxed_0.1": "wcsph", "wcsph_relaxed_0.3": "wcsph",
            "wcsph_summation_relaxed_0.1": "wcsph_summation"}
#: the family-wise error rate of the disorder tests (Holm's step-down over all their cells)
ALPHA = 0.05
#: the half-width of the 95 % interval, relative to R, that a disorder cell should reach
TARGET = 0.03


def slips(runs, labels: dict) -> pd.DataFrame:
    """One row per run: its label, extension, h, state, seed, L1, the swept attributes and
    slip_<e> for every estimator e (NaN where the run has none)."""
    def column(name, kind):
        return [kind(v) for v in np.asarray(runs[name].values)]

    table = {"label": [labels[p] for p in column("path", str)], "extension": column("extension", str),
             "h": column("h", float), "state": column("state", str), "seed": column("seed", int),
             "jitter": column("jitter", float), "L1": column("L1", float)}
    table.update({name: column(name, float) for name in SWEEPS})
    table.update({e: column(f"slip_{e}", float) for e in ESTIMATORS})
    table["drift"] = column("slip_drift", float) if "slip_drift" in runs else [math.nan] * runs.sizes["run"]
    return pd.DataFrame(table)


def t_quantile(dof: int) -> float:
    """The 0.975 quantile of Student's t with `dof` degrees of freedom (scipy.special's stdtrit, what
    scipy.stats.t.ppf evaluates, without the second of import time of scipy.stats)."""
    from scipy import special

    return float(special.stdtrit(dof, 0.975))


def _interval(values: np.ndarray) -> tuple[float, float, float]:
    """(mean, low, high): the mean and its 95 % interval (Student's t; the mean alone for one value)."""
    mean = float(np.mean(values))
    if values.size < 2:
        return mean, mean, mean
    half = float(t_quantile(values.size - 1) * np.std(values, ddof=1) / math.sqrt(values.size))
    return mean, mean - half, mean + half


def _variants(table: pd.DataFrame, cand: Candidate):
    """(name, rows of the candidate's label) for each value of its sweep (one variant without one)."""
    mine = table[table.label == cand.label]
    if cand.sweep is None or mine.empty:
        yield cand.name, mine
        return
    for value in sorted(mine[cand.sweep].unique()):
        yield cand.name.format(value=f"{value:g}"), mine[mine[cand.sweep] == value]


def shown(table: pd.DataFrame) -> list:
    """The extensions the matrix reads: the paper's three claims' (EXTENSIONS), then every other
    extension of `table` in registry order (a plug-in's R beside theirs, docs/extensions.md), but
    those standing in for TAK in a candidate."""
    standins = {c.tak_as for c in CANDIDATES}
    return list(EXTENSIONS) + [e for e in plots.ordered_extensions(table.get("extension", ()))
                               if e not in EXTENSIONS and e not in standins]


def ratios_table(table: pd.DataFrame) -> pd.DataFrame:
    """R per candidate x estimator x extension x h, with the seeds, L1 and the 95 % interval of the
    lagrangian side off the lattice, for every extension :func:`shown` reads. A candidate whose runs
    (or reference runs) are absent, or whose runs are not in the candidate's state, is left out."""
    rows = []
    exts = shown(table)
    for cand in CANDIDATES:
        ref_all = table[(table.label == cand.reference) & (table.state == cand.state)]
        for name, mine in _variants(table, cand):
            rows += _not_in_state(name, cand, mine[mine.state != cand.state], ref_all, exts)
            mine = mine[mine.state == cand.state]
            for ext in exts:
                lag_ext = cand.tak_as if (cand.tak_as and ext == "TAK") else ext
                for h in sorted(mine[mine.extension == lag_ext].h.unique()):
                    lag = mine[(mine.extension == lag_ext) & np.isclose(mine.h, h, rtol=1e-9)]
                    ref = ref_all[(ref_all.extension == ext) & np.isclose(ref_all.h, h, rtol=1e-9)]
                    if ref.empty or lag.empty:
                        continue
                    reference_row = ref.iloc[0]
                    drift = float(np.mean(lag["drift"])) if "drift" in lag else math.nan
                    L1, h_label = float(lag.L1.iloc[0]), selection.fraction_label(h)
                    for e in ESTIMATORS:
                        values = lag[e].to_numpy(float)
                        reference = float(reference_row[e])
                        if np.isnan(values).any() or not math.isfinite(reference) or reference == 0.0:
                            continue
                        mean, low, high = _interval(values)
                        rows.append({"candidate": name, "label": cand.label, "group": cand.group,
                                     "estimator": e, "state": cand.state, "extension": ext,
                                     "lagrangian_extension": lag_ext, "h": h, "h_label": h_label,
                                     "L1": L1, "seeds": int(values.size),
                                     "slip_lagrangian": mean, "slip_reference": reference,
                                     "ratio": mean / reference, "ratio_low": low / reference,
                                     "ratio_high": high / reference,
                                     "drift": drift / reference if e == slip.HEADLINE else math.nan})
    return pd.DataFrame(rows)


def _not_in_state(name: str, cand: Candidate, runs: pd.DataFrame, ref_all: pd.DataFrame, exts: list) -> list[dict]:
    """Rows without a ratio (NaN) for a candidate's runs that ended in another state than the
    candidate's (a diverged WCSPH run), where the reference exists: the matrix then shows the
    candidate with that state instead of leaving it out."""
    rows = []
    for r in runs.itertuples():
        ext = "TAK" if cand.tak_as and r.extension == cand.tak_as else r.extension
        if ext not in exts or not np.isclose(ref_all.h, r.h, rtol=1e-9).any():
            continue
        rows += [{"candidate": name, "label": cand.label, "group": cand.group, "estimator": e, "state": r.state,
                  "extension": ext, "lagrangian_extension": r.extension, "h": r.h,
                  "h_label": selection.fraction_label(r.h), "L1": r.L1, "seeds": 1, "slip_lagrangian": math.nan,
                  "slip_reference": math.nan, "ratio": math.nan, "ratio_low": math.nan, "ratio_high": math.nan}
                 for e in ESTIMATORS]
    return rows


def claims(medians: dict) -> dict:
    """Which of the paper's three claims the medians {U0M, ASM, TAK} of R show, and all three."""
    out = {"U0M up": medians["U0M"] >= 1 + UP, "ASM about the same": abs(medians["ASM"] - 1) <= SAME,
           "TAK much larger": medians["TAK"] >= MUCH}
    out["pattern"] = all(out.values())
    return out


def matrix(ratios: pd.DataFrame) -> pd.DataFrame:
    """One row per (candidate, estimator): the state, the median R over h of U0M, ASM and TAK (and
    of every other extension of `ratios`, NaN where a candidate has none), the h range, and which
    of the paper's claims appear (0/1)."""
    rows = []
    order = list(dict.fromkeys(ratios["candidate"]))
    others = [e for e in shown(ratios) if e not in EXTENSIONS]
    by_extension = ratios.groupby(["candidate", "estimator", "extension"], sort=False)["ratio"]
    # np.median's: NaN if any ratio of the cell is NaN
    median = by_extension.median().where(by_extension.count() == by_extension.size())
    for (candidate, e), group in ratios.groupby(["candidate", "estimator"], sort=False):
        medians = {ext: float(median[candidate, e, ext]) for ext in EXTENSIONS + tuple(others)
                   if (candidate, e, ext) in median.index}
        if not set(EXTENSIONS) <= set(medians):
            continue
        hs = sorted(group.h.unique())
        rows.append({"candidate": candidate, "estimator": e, "state": ", ".join(dict.fromkeys(group.state)),
                     "group": group.group.iloc[0],
                     **{f"median_{x}": medians.get(x, math.nan) for x in EXTENSIONS + tuple(others)},
                     "h_range": f"{selection.fraction_label(hs[-1])} .. {selection.fraction_label(hs[0])}",
                     "seeds": int(group.seeds.max()), **{k: int(v) for k, v in claims(medians).items()}})
    out = pd.DataFrame(rows)
    out["_c"] = out.candidate.map({c: i for i, c in enumerate(order)})
    out["_e"] = out.estimator.map({e: i for i, e in enumerate(ESTIMATORS)})
    return out.sort_values(["_c", "_e"]).drop(columns=["_c", "_e"]).reset_index(drop=True)


def holm(p_values: np.ndarray) -> np.ndarray:
    """Holm's step-down adjusted p-values: the family-wise error rate of rejecting each hypothesis."""
    order = np.argsort(p_values)
    m = p_values.size
    adjusted = np.maximum.accumulate(np.minimum(1.0, (m - np.arange(m)) * p_values[order]))
    out = np.empty(m)
    out[order] = adjusted
    return out


def disorder_changes(ratios: pd.DataFrame) -> pd.DataFrame:
    """Per disorder candidate, estimator, extension and h: its R with the 95 % interval over seeds,
    the R of the lattice in the same state, the two-sided t-test's p-value of "the mean is the
    lattice's", Holm's adjusted p over every cell of the table, whether it changes (adjusted p <
    ALPHA), the interval's half-width relative to R and the seeds x L1 that would bring it to TARGET
    (the variance goes as 1/(seeds x L1)); for the headline ruler the window's drift (the mean over
    seeds of the second half's slip minus the first's, over the reference) and whether the window
    is stationary, the drift within the interval's half-width (1, else 0; -1 where not measured)."""
    from scipy import special

    rows = []
    labels = ratios.drop_duplicates("candidate").set_index("candidate")["label"]
    for candidate, label in labels.items():
        if label not in DISORDER:
            continue
        control = dict(list(ratios[ratios.label == DISORDER[label]].groupby(["estimator", "extension"])))
        for r in ratios[ratios.candidate == candidate].itertuples():
            c = control.get((r.estimator, r.extension))
            c = c[np.isclose(c.h, r.h, rtol=1e-9)] if c is not None else ()
            if len(c) == 0:
                continue
            lattice = float(c.ratio.iloc[0])
            half = 0.5 * (r.ratio_high - r.ratio_low)
            if r.seeds > 1 and half > 0:
                t_crit = t_quantile(r.seeds - 1)
                t = abs(r.ratio - lattice) / (half / t_crit)
                p = float(2.0 * special.stdtr(r.seeds - 1, -t))  # 2 P(T > t), T Student's with seeds - 1 dof
                need = math.ceil(r.seeds * r.L1 * (half / abs(r.ratio) / TARGET) ** 2)
            else:
                p, need = math.nan, math.nan
            drift = getattr(r, "drift", math.nan)
            rows.append({"candidate": candidate, "estimator": r.estimator, "extension": r.extension,
                         "h_label": r.h_label, "seeds": r.seeds, "L1": r.L1, "ratio": r.ratio,
                         "ratio_low": r.ratio_low, "ratio_high": r.ratio_high, "ratio_lattice": lattice,
                         "p": p, "half_width_rel": half / abs(r.ratio), "seeds_L1_for_target": need,
                         "drift": drift,
                         "stationary": int(abs(drift) <= half) if math.isfinite(drift) and half > 0 else -1})
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    tested = out.p.notna()
    out["p_holm"] = math.nan
    out.loc[tested, "p_holm"] = holm(out.p[tested].to_numpy(float))
    out["changed"] = (out.p_holm < ALPHA).astype(int)
    return out


def asm_against_eq32(table: pd.DataFrame, gradp: float, mu: float, moments) -> pd.DataFrame:
    """ASM's steady slip over eq. (32)'s -gradP h^2/(2 M0 mu), median over h, per estimator, for the
    lagrangian rows at h/dx = 2 and the eulerian column at 512/15: how far "ASM below eq. (32)"
    depends on the ruler."""
    rows = []
    for label, where in (("lattice", "lagrangian rows, h/dx = 2"), ("eulerian", "eulerian column, h/dx = 512/15")):
        sub = table[(table.label == label) & (table.extension == "ASM") & (table.state == "steady")]
        if sub.empty:
            continue
        eq32 = np.array([theory.asm_residual_slip(gradp, mu, h, moments) for h in sub.h])
        rows.append({"runs": where, **{e: float(np.median(sub[e].to_numpy(float) / eq32)) for e in ESTIMATORS}})
    return pd.DataFrame(rows)


# -- what holds --------------------------------------------------------------------------------

def holds(mat: pd.DataFrame, claim: str) -> tuple[list, list]:
    """(the candidates for which `claim` holds under every estimator, those under some only)."""
    per = mat.groupby("candidate", sort=False)[claim]
    return [c for c, v in per if v.all()], [c for c, v in per if v.any() and not v.all()]


def findings(mat: pd.DataFrame) -> list[str]:
    """The conclusions the matrix supports, as sentences: the (candidate, estimator) cells that show
    the whole pattern, and per claim the candidates for which it holds under every estimator, under
    some only, or under none."""
    lines = []
    hits = mat[mat.pattern == 1]
    if hits.empty:
        lines.append("No (candidate, estimator) pair gives the whole pattern.")
    else:
        cells = "; ".join(f"{c} read by {', '.join(g.estimator)}" for c, g in hits.groupby("candidate", sort=False))
        lines.append(f"The whole pattern appears for {len(hits)} of {len(mat)} (candidate, estimator) pairs: {cells}.")
    for claim in ("U0M up", "ASM about the same", "TAK much larger"):
        every, partly = holds(mat, claim)
        some = [f"{c} ({', '.join(mat[(mat.candidate == c) & (mat[claim] == 1)].estimator)})" for c in partly]
        lines.append(f"'{claim}' holds under every estimator for: {', '.join(every) or 'no candidate'}; "
                     f"under some estimators only for: {'; '.join(some) or 'no candidate'}.")
    return lines


# -- the figure -----------------------------------------------------------------------------------

#: the estimators' names on the matrix's axis: the paper's ruler and the core flow's named for what they read
RULER_NAMES = {"linear": "linear (paper)", "apparent_bulk": "apparent_bulk (core)"}


def plot_matrix(mat: pd.DataFrame):
    """Candidates (rows) x estimators (columns), one panel per extension's median R (colour: log10 R,
    the value written in the cell; a frame where the claim holds) and a fourth panel with the cells
    where the whole pattern appears."""
    import matplotlib.colors as mcolors

    plt = plots.pyplot()
    cands = list(dict.fromkeys(mat.candidate))
    ests = [e for e in ESTIMATORS if e in set(mat.estimator)]
    grid = {(r["candidate"], r["estimator"]): r for r in mat.to_dict("records")}
    fig, axes = plt.subplots(1, 4, figsize=(22, 0.38 * len(cands) + 2.6), sharey=True,
                             gridspec_kw={"width_ratios": [1, 1, 1, 0.8]})
    norm = mcolors.TwoSlopeNorm(vmin=-1.5, vcenter=0.0, vmax=3.0)
    claim_of = {"U0M": "U0M up", "ASM": "ASM about the same", "TAK": "TAK much larger"}
    titles = {"U0M": f"U0M: R (claim: R >= {1 + UP:g})", "ASM": f"ASM: R (claim: {1 - SAME:g} <= R <= {1 + SAME:g})",
              "TAK": f"TAK: R (claim: R >= {MUCH:g})"}
    for ax, ext in zip(axes, EXTENSIONS):
        values = np.full((len(cands), len(ests)), np.nan)
        for i, c in enumerate(cands):
            for j, e in enumerate(ests):
                if (c, e) in grid:
                    values[i, j] = grid[(c, e)][f"median_{ext}"]
        with np.errstate(invalid="ignore", divide="ignore"):
            shown = np.log10(np.where(values > 0, values, np.nan))
        cmap = plt.get_cmap("RdBu_r").copy()
        cmap.set_bad("0.7")  # R <= 0: the two sides slip in opposite directions
        image = ax.imshow(shown, cmap=cmap, norm=norm, aspect="auto")
        for i, c in enumerate(cands):
            for j, e in enumerate(ests):
                if (c, e) not in grid:
                    continue
                v = values[i, j]
                text = f"{v:.3g}" if abs(v) < 1e4 else f"{v:.0e}"
                ax.text(j, i, text, ha="center", va="center", fontsize=8,
                        color="white" if abs(norm(shown[i, j]) - 0.5) > 0.35 else "black")
                if grid[(c, e)][claim_of[ext]]:
                    ax.add_patch(plt.Rectangle((j - 0.48, i - 0.48), 0.96, 0.96, fill=False, lw=1.6, ec="k"))
        ax.set_title(titles[ext], fontsize=9)
        ax.set_xticks(range(len(ests)), [RULER_NAMES.get(e, e) for e in ests], rotation=45, ha="right", fontsize=8)
        if slip.HEADLINE in ests:  # the paper's ruler, framed along its whole column
            j = ests.index(slip.HEADLINE)
            ax.add_patch(plt.Rectangle((j - 0.5, -0.5), 1.0, len(cands), fill=False, lw=2.2, ec="#7b3294"))
    pattern = np.array([[grid[(c, e)]["pattern"] if (c, e) in grid else np.nan for e in ests]
                        for c in cands], dtype=float)
    axes[3].imshow(pattern, cmap=mcolors.ListedColormap(["0.93", "#1a9641"]), vmin=0, vmax=1, aspect="auto")
    for i in range(len(cands)):
        for j in range(len(ests)):
            if pattern[i, j] == 1:
                axes[3].text(j, i, "yes", ha="center", va="center", fontsize=8, color="white")
    axes[3].set_title("the whole pattern", fontsize=9)
    axes[3].set_xticks(range(len(ests)), ests, rotation=45, ha="right", fontsize=8)
    states = {c: s for c, s in zip(mat.candidate, mat.state)}
    axes[0].set_yticks(range(len(cands)), [f"{c}  [{states[c]}]" for c in cands], fontsize=8)
    cbar = fig.colorbar(image, ax=axes[:3], location="bottom", shrink=0.5, pad=0.9 / (0.36 * len(cands) + 2.6),
                        aspect=40)
    cbar.set_label("log10 R, R = median over h of slip(candidate) / slip(reference: the eulerian column at h/dx = "
                   "512/15 unless the candidate names its own; the same estimator, the same state); grey: R <= 0, or "
                   "no ratio (nan: the run diverged); purple frame: the paper's ruler, the wall value")
    fig.suptitle("The paper's sec. VII claims: candidate causes x slip estimators (frame: the claim holds)",
                 fontsize=11)
    return fig


def make(paths, outputs, options) -> None:
    labels = {p: meta["label"] for p, meta in options["cases"].items()}
    runs = selection.load_runs(paths)
    table = slips(runs, labels)
    ratios = ratios_table(table)
    mat = matrix(ratios)
    changes = disorder_changes(ratios)
    paper = runs.isel(run=np.flatnonzero(table.label.isin(["lattice", "eulerian"]).to_numpy()))  # the 3h kernel
    eq32 = asm_against_eq32(table, selection.common(runs, "gradp"), selection.common(runs, "mu"),
                            selection.moments_of(paper))
    lead = [f"Pattern: U0M median ratio >= {1 + UP:g}, ASM within {1 - SAME:g} ... {1 + SAME:g}, TAK >= {MUCH:g}. "
            "Both sides of each ratio are read by the same estimator, in the same state (steady: direct solves; "
            "window: time means after 5 slowest-mode time constants).", "", *[f"- {line}" for line in findings(mat)]]
    note = []
    if not changes.empty:
        moved = changes[changes.changed == 1]
        reached = changes[changes.half_width_rel <= TARGET]
        judged = changes[changes.stationary >= 0]
        moving = judged[judged.stationary == 0]
        where = sorted({f"{r.candidate} ({r.extension}, h = {r.h_label})" for r in moving.itertuples()})
        unsteady = f"; not in {', '.join(where)}: lengthen their window (t_max) before reading them" if where else ""
        note += [f"**Disorder against the lattice in the same state and model**: {len(moved)} of {len(changes)} "
                 f"(candidate, estimator, extension, h) ratios differ from the lattice's at a family-wise error "
                 f"rate of {ALPHA:g} (two-sided t-tests over the seeds, Holm's step-down over all {len(changes)} "
                 f"cells; {int(changes.seeds.min())} to {int(changes.seeds.max())} seeds, L1 = "
                 f"{', '.join(f'{v:g}' for v in sorted(changes.L1.unique()))}). {len(reached)} of them reach a 95 % "
                 f"interval of +-{TARGET:g} R; `seeds_L1_for_target` is the seeds x L1 that would (the variance "
                 f"goes as 1/(seeds x L1)). Stationarity, by the headline ruler: in {len(judged) - len(moving)} of "
                 f"{len(judged)} cells the window's two halves agree within the interval's half-width{unsteady}.", "",
                 writing.to_markdown(changes, formats={**{k: ".4g" for k in ("ratio", "ratio_low", "ratio_high",
                                                                              "ratio_lattice")},
                                                       "p": ".2g", "p_holm": ".2g", "half_width_rel": ".3f",
                                                       "drift": ".2g"}), ""]
    note += ["**The estimators** (docs/measurements.md; `linear` is the paper's wall value, the headline): "
             + "; ".join(f"`{e}`: {est.long_name}" for e, est in slip.ESTIMATORS.items()) + ".", ""]
    if not eq32.empty:
        note += ["**Steady ASM slip over eq. (32)**, median over h, per estimator", "",
                 writing.to_markdown(eq32, formats={e: ".4f" for e in ESTIMATORS})]
    writing.write_table(ratios, outputs["csv"], outputs["md"], "The paper's sec. VII claims: the median over h of "
                        "R = slip lagrangian / slip reference, per candidate cause and slip estimator (the CSV: R "
                        "at every h)", note="\n".join(note), md_table=mat,
                        md_formats={f"median_{e}": ".4g" for e in shown(ratios)}, lead="\n".join(lead))
    plots.save(plot_matrix(mat), outputs["pdf"], outputs["png"])
    if "answer_csv" in outputs:
        answer.make(ratios, mat, outputs)


# -- the matched-distance view ------------------------------------------------------------------

def matched_distance_table(datasets, labels: dict) -> pd.DataFrame:
    """u - u* against the distance from the wall in units of h, both walls averaged: one row per layer
    of every lagrangian run, beside the eulerian run of the same extension and h interpolated to the
    same distance (the eulerian column at 512/15 resolves the wall layer; no estimator in between)."""
    profiles = {}
    for path, ds in datasets:
        e = ds["u"].values[-1] - ds["u_exact"].values
        m = e.size // 2  # the layers are symmetric about the centre: layer j and N-1-j are d apart from a wall
        d, dev = ds["x2"].values[:m], 0.5 * (e[:m] + e[::-1][:m])
        h = float(ds.attrs["h"])
        profiles[(labels[path], ds.attrs["extension"], h)] = (d / h, dev, float(ds.attrs["hdx_requested"]))
    rows = []
    for (label, ext, h), (d, dev, hdx) in profiles.items():
        if label == "eulerian" or ("eulerian", ext, h) not in profiles:
            continue
        d_e, dev_e, hdx_e = profiles[("eulerian", ext, h)]
        for x, v in zip(d, dev):
            if x > 3.0:
                break
            fine = float(np.interp(x, d_e, dev_e))
            rows.append({"extension": ext, "h": h, "h_label": selection.fraction_label(h), "hdx_lagrangian": hdx,
                         "hdx_eulerian": hdx_e, "d_over_h": x, "dev_lagrangian": v, "dev_eulerian": fine,
                         "ratio": v / fine if fine else math.nan})
    return pd.DataFrame(rows), profiles


#: the legend's name of each side of the matched-distance view (the case labels of config.yaml)
PROFILE_NAMES = {"lattice": "rows (lagrangian, steady solve)", "eulerian": "eulerian column (steady solve)"}


def plot_matched_distance(profiles: dict):
    """u - u* against d/h from the wall, per extension: the lagrangian rows at h/dx = 2 (markers) beside
    the eulerian column at 512/15 (lines), one colour per h; ticks: the two layers the linear estimator
    reads at each h/dx; shaded: the bulk, where slip_apparent_bulk reads."""
    plt = plots.pyplot()
    fig, axes = plt.subplots(1, len(EXTENSIONS), figsize=(13, 4.2))
    hs = sorted({h for _, _, h in profiles}, reverse=True)
    styles = plots.h_styles(hs)  # colour and line style per h, so the h stay apart in grey
    markers = ["o", "s", "^", "D"]
    for ax, ext in zip(axes, EXTENSIONS):
        ax.axvspan(slip.BULK_FROM, 3.0, color="0.9", zorder=0, label="bulk (slip_apparent_bulk reads here)")
        for (label, e, h), (d, dev, hdx) in sorted(profiles.items()):
            if e != ext:
                continue
            keep = d <= 3.0
            name = (f"{PROFILE_NAMES.get(label, label)}, h/dx = {selection.fraction_label(hdx, 100)}, "
                    f"h = {selection.fraction_label(h)}")
            st = plots.h_style(styles, h)
            if label == "eulerian":
                ax.plot(d[keep], dev[keep], color=st["color"], ls=st["ls"], lw=1.2, label=name)
            else:
                ax.plot(d[keep], dev[keep], ls="none", marker=markers[hs.index(h) % len(markers)], color=st["color"],
                        ms=5, mfc="none", label=name)
                for x in d[:2]:  # where the linear estimator reads at this h/dx
                    ax.axvline(x, color="0.3", lw=0.6, ls=":")
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xlim(0.0, 3.0)
        ax.set_title(ext, fontsize=10)
        ax.set_xlabel("distance from the wall d/h")
    axes[0].set_ylabel("u - u* (m/s), both walls averaged")
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside lower center", ncol=3, fontsize=8)
    fig.suptitle("The stationary deviation next to the wall at matched distance: the lagrangian rows model (h/dx = 2) "
                 "beside the eulerian column (h/dx = 512/15); dotted: the layers the linear estimator reads",
                 fontsize=10)
    return fig


def make_profiles(paths, outputs, options) -> None:
    from .. import io

    labels = {p: meta["label"] for p, meta in options["cases"].items()}
    table, profiles = matched_distance_table([(p, io.read(p)) for p in paths], labels)
    summary = table.pivot_table(index=["extension", "h_label"], columns="d_over_h", values="ratio", sort=False)
    summary.columns = [f"d/h = {c:g}" for c in summary.columns]
    writing.write_table(table, outputs["csv"], outputs["md"], "u - u* at matched distance from the wall: lagrangian "
                        "rows (h/dx = 2) over the eulerian column (h/dx = 512/15) interpolated to the same distance",
                        note="Steady state on both sides, both walls averaged; the lagrangian layers within 3h of "
                        "the wall (the CSV has both deviations).", md_table=summary.reset_index(),
                        md_formats={c: ".4g" for c in summary.columns})
    plots.save(plot_matched_distance(profiles), outputs["pdf"], outputs["png"])
