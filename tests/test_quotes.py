"""sphcore.quotes: every number about a result in README.md, docs/ and the captions is made from
the committed results, so a number edited by hand or a result that moved fails here."""
import re
import shutil

import pandas as pd
import pytest

from sphcore import quotes

ROOT = quotes.ROOT


@pytest.mark.slow
def test_every_quote_is_current():
    stale = quotes.stale()
    assert not stale, "stale quotes; run `python -m sphcore.quotes --write`:\n" + "\n".join(stale)


def test_every_registered_quote_is_carried_by_a_file():
    assert quotes.unused() == []


def _copy(tmp_path):
    """The files that carry quotes and the results they read, in a scratch repository."""
    for pattern in quotes.FILES + ("config.yaml", "results/paper/tables/*.csv", "results/paper/reports/*.csv"):
        for path in ROOT.glob(pattern):
            target = tmp_path / path.relative_to(ROOT)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(path, target)
    return tmp_path


@pytest.mark.slow
def test_one_plan_serves_every_look_of_a_process_at_the_same_config(tmp_path):
    """Each stale/write makes a Results; all those of one config share one Plan (made once, keyed by
    pipeline.plan_key); the same config written in another key order is another key, another Plan."""
    import yaml

    root = _copy(tmp_path)
    first = quotes.Results(root).plan
    assert quotes.Results(root).plan is first and quotes.Results(root).plan.runs == first.runs
    config = root / "config.yaml"
    mapping = yaml.safe_load(config.read_text())
    config.write_text(yaml.safe_dump(dict(reversed(list(mapping.items()))), sort_keys=False))
    again = quotes.Results(root).plan
    assert again is not first and again.runs == first.runs


def _first_quote_with_a_digit(text):
    for m in quotes.MARKERS[".md"].finditer(text):
        if re.search(r"\d", m.group("body")):
            return m
    raise AssertionError("README.md carries no quote with a number")


@pytest.mark.slow
def test_a_readme_number_edited_by_hand_fails_and_write_restores_it(tmp_path):
    root = _copy(tmp_path)
    readme = root / "README.md"
    text = readme.read_text()
    m = _first_quote_with_a_digit(text)
    digit = re.search(r"\d", m.group("body"))
    at = m.start("body") + digit.start()
    readme.write_text(text[:at] + str((int(text[at]) + 1) % 10) + text[at + 1:])
    assert quotes.stale(root) == [f"README.md: {m.group('name')}"]
    assert quotes.main(["--root", str(root)]) == 1
    assert quotes.write(root) == ["README.md"]
    assert readme.read_text() == text and quotes.stale(root) == []


@pytest.mark.slow
def test_a_result_that_moved_leaves_its_quote_stale(tmp_path):
    root = _copy(tmp_path)
    csv = root / "results" / "paper" / "reports" / "speed_vs_error.csv"
    head, body = csv.read_text().split("\n", 1)
    table = pd.read_csv(csv, comment="#")
    table["wall_time_s"] *= 3.0  # a slower machine, say
    csv.write_text(head + "\n" + table.to_csv(index=False))
    assert "docs/results.md: speed_integrators" in quotes.stale(root)


def _snapshot(root):
    return {p: p.read_bytes() for p in quotes.files(root)}


@pytest.mark.slow
def test_write_is_all_or_nothing_when_a_result_is_missing(tmp_path):
    """A missing CSV: exit 2, one line naming it, and no file rewritten (though other quotes are stale)."""
    root = _copy(tmp_path)
    readme = root / "README.md"
    m = _first_quote_with_a_digit(readme.read_text())
    readme.write_text(readme.read_text().replace(m.group(0), m.group(0).replace(m.group("body"), "0")))
    (root / "results/paper/reports/continuous_tak.csv").unlink()
    before = _snapshot(root)
    with pytest.raises(quotes.QuoteError, match="continuous_tak.csv does not exist"):
        quotes.write(root)
    assert quotes.main(["--write", "--root", str(root)]) == 2 and _snapshot(root) == before


@pytest.mark.slow
@pytest.mark.parametrize("bad", ["inf", ""])
def test_a_blank_or_an_inf_in_a_result_writes_no_prose(tmp_path, bad):
    root = _copy(tmp_path)
    csv = root / "results/paper/tables/slip_fits.csv"
    lines = csv.read_text().splitlines()
    at = next(i for i, line in enumerate(lines) if not line.startswith("#"))
    head, row = lines[at].split(","), lines[at + 2].split(",")
    row[head.index("a")] = bad
    lines[at + 2] = ",".join(row)
    csv.write_text("\n".join(lines) + "\n")
    before = _snapshot(root)
    assert quotes.main(["--write", "--root", str(root)]) == 2 and _snapshot(root) == before
    with pytest.raises(quotes.QuoteError, match="not a finite number"):
        quotes.num(float(bad or "nan"))


@pytest.mark.parametrize("case", ["no checkout", "no experiment", "config not a mapping", "a page not UTF-8",
                                  "config not YAML", "config a folder", "an experiment that climbs out"])
def test_a_bad_root_is_one_line_and_exit_2(tmp_path, case, capsys):
    root = tmp_path / "repo"
    if case == "config a folder":
        (root / "config.yaml").mkdir(parents=True)
    elif case != "no checkout":
        (root / "docs").mkdir(parents=True)
        (root / "config.yaml").write_text({"no experiment": "physics: {}\n", "config not a mapping": "- 1\n",
                                           "config not YAML": "experiment: [paper\n",
                                           "an experiment that climbs out": "experiment: ../x\n"}.get(
            case, "experiment: paper\n"))
    if case == "a page not UTF-8":
        (root / "docs" / "bad.md").write_bytes(b"x \xff\xfe y")
    assert quotes.main(["--root", str(root)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("quotes: ") and "\n" not in err and "Traceback" not in err, err


@pytest.mark.slow
def test_a_rerun_on_a_slower_machine_rewrites_no_prose(tmp_path, monkeypatch):
    """Timing quotes (quotes.TIMINGS) stay as they are while every time is within TIMING_FACTOR of
    the results' (the test above: 3 times slower is stale)."""
    root = _copy(tmp_path)
    with monkeypatch.context() as exact:  # every quote as these results make it, the timings to the digit
        exact.setattr(quotes, "TIMINGS", set())
        quotes.write(root)
    csv = root / "results" / "paper" / "reports" / "speed_vs_error.csv"
    head, body = csv.read_text().split("\n", 1)
    table = pd.read_csv(csv, comment="#")
    table[["wall_time_s", "build_time_s"]] *= 1.6
    csv.write_text(head + "\n" + table.to_csv(index=False))
    before = {p: p.read_text() for p in quotes.files(root)}
    assert quotes.stale(root) == [] and quotes.write(root) == []
    assert {p: p.read_text() for p in quotes.files(root)} == before


def test_same_timing_compares_the_words_exactly_and_the_numbers_within_the_factor():
    assert quotes.same_timing("took 0.50 s in 4377 steps", "took 0.91 s in 4377 steps")
    assert not quotes.same_timing("took 0.50 s in 4377 steps", "took 1.1 s in 4377 steps")
    assert not quotes.same_timing("took 0.50 s, ASM first", "took 0.50 s, TAK first")
    assert not quotes.same_timing("down to 0 s", "down to 0.1 s") and quotes.same_timing("0 s", "0 s")
    assert {"speed_integrators", "speed_findings"} <= quotes.TIMINGS


@pytest.fixture
def toy(monkeypatch):
    monkeypatch.setattr(quotes, "QUOTES", {"pi": lambda r: "3.14", "rows": lambda r: "| a |\n|---|\n| 1 |"})
    return quotes.Results()


def test_markdown_quotes_inline_and_over_lines(toy):
    text = "pi is <!-- quote:pi -->3<!-- /quote:pi --> here\n<!-- quote:rows -->\nold\n<!-- /quote:rows -->\n"
    assert quotes.render(text, ".md", toy) == ("pi is <!-- quote:pi -->3.14<!-- /quote:pi --> here\n"
                                               "<!-- quote:rows -->\n| a |\n|---|\n| 1 |\n<!-- /quote:rows -->\n")
    empty = "<!-- quote:pi --><!-- /quote:pi -->"
    assert quotes.render(empty, ".md", toy) == "<!-- quote:pi -->3.14<!-- /quote:pi -->"


def test_rst_quotes_are_comment_lines_with_blank_lines_around_the_text(toy):
    text = "Caption.\n\n.. quote:pi\n.. /quote:pi\n\nMore.\n"
    assert quotes.render(text, ".rst", toy) == "Caption.\n\n.. quote:pi\n\n3.14\n\n.. /quote:pi\n\nMore.\n"


@pytest.mark.parametrize("text, message", [
    ("<!-- quote:nope -->1<!-- /quote:nope -->", "'nope' is not registered"),
    ("<!-- quote:pi -->3.14 and no end", "'pi' has an unmatched marker"),
])
def test_bad_markers_are_one_line_errors(toy, text, message):
    with pytest.raises(quotes.QuoteError, match=message):
        quotes.render(text, ".md", toy, "README.md")


def test_a_missing_result_is_an_error_naming_the_file(tmp_path):
    """The results are those of config.yaml's experiment (another name: another folder)."""
    (tmp_path / "config.yaml").write_text("experiment: mu1\n")
    with pytest.raises(quotes.QuoteError, match="results/mu1/reports/speed_vs_error.csv does not exist"):
        quotes.Results(tmp_path)("reports/speed_vs_error")


@pytest.mark.parametrize("x, sig, text", [
    (0.0023, 2, "0.0023"), (95.83, 3, "95.8"), (4377, 3, "4377"), (0.0018, 2, "0.0018"),
    (1.8e-4, 2, "1.8e-4"), (3.04e-8, 1, "3e-8"), (2.5e6, 2, "2.5e6"), (-5.9e-8, 2, "-5.9e-8"),
    (0.99874, 5, "0.99874"), (0.0, 3, "0"),
])
def test_numbers_are_written_as_the_prose_writes_them(x, sig, text):
    assert quotes.num(x, sig) == text


#: the sections whose numbers are results, (file, heading): each from its heading to the next one
#: (the models' test tolerances are not among them yet)
RESULT_SECTIONS = (("README.md", "## The answer, in short"), ("README.md", "## The answer, one change at a time"),
                   ("README.md", "## The paper's figures"),
                   ("docs/results.md", "**The slip of the particle schemes.**"), ("docs/results.md", "## Sec. VII:"),
                   ("docs/results.md", "## The paper's open question"),
                   ("docs/results.md", "## Slip and error as h"), ("docs/results.md", "## Speed against error"),
                   ("docs/results.md", "## Stability on hard cases"), ("docs/results.md", "## Scenes beyond the paper"))
#: decimal numbers the prose may type: every number of config.yaml (an input), and these
TYPED = {"3.25": "the paper's printed coefficient of eq. (32)", "0.08": "the time axis of the paper's Fig. 8",
         "1.05": "the claims' threshold for a larger U0M slip (sphcore.reports.claims.UP)",
         "0.9": "the claims' band for ASM about the same, 1 - SAME", "1.1": "the same band's upper end, 1 + SAME",
         "0.25": "the answer's wider band for ASM, sphcore.reports.answer.WIDE_SAME"}


def _section(text, start):
    at = text.index(start)
    ends = ("\n## ",) if start.startswith("**") else ("\n## ", "\n### ")
    return text[at:min([text.find(e, at + len(start)) for e in ends if text.find(e, at + len(start)) > 0]
                       + [len(text)])]


def test_no_result_is_typed_by_hand_in_the_results_sections_and_the_captions():
    """A decimal number outside a quote is an input (config.yaml), one of TYPED, or a result typed
    by hand: make it a quote (docs/quotes.md)."""
    allowed = set(quotes.DECIMAL.findall((ROOT / "config.yaml").read_text())) | set(TYPED)
    texts = {f"{page} {s}": (_section((ROOT / page).read_text(), s), ".md") for page, s in RESULT_SECTIONS}
    texts |= {p.name: (p.read_text(), ".rst") for p in (ROOT / "workflow" / "report").glob("*.rst")}
    typed = {where: bad for where, (text, kind) in texts.items()
             if (bad := sorted(set(quotes.bare_numbers(text, kind)) - allowed))}
    assert not typed, typed


def test_bare_numbers_sees_only_what_is_outside_the_quotes():
    text = "u = 0.0023 m/s <!-- quote:x -->1.8e-3<!-- /quote:x --> at 3e-8, h = 1/20, 26 steps, v1.2.3"
    assert quotes.bare_numbers(text, ".md") == ["0.0023", "3e-8"]


# -- the benchmark page's lines: typed from their reports, checked against them ---------------

#: a decimal number as the prose prints it, a ratio's trailing x and a full stop allowed ("7.8x", "2.0-2.3x")
PRINTED = re.compile(r"(?<![\w.])(?:\d+\.\d+(?:e[-+]?\d+)?|\d+e[-+]?\d+)(?=x?(?!\w|\.\d))")
#: any number of a report: its integers too (pair counts, table slots)
REPORTED = re.compile(r"(?<![\w.])\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w])")


def _rounds_to(printed: str, values) -> bool:
    """Some value of `values` prints as `printed` at its digits (half a unit of its last digit)."""
    mantissa, _, exponent = printed.partition("e")
    half_unit = 0.5 * 10.0 ** (int(exponent or 0) - len(mantissa.partition(".")[2]))
    return any(abs(v - float(printed)) <= half_unit * (1 + 1e-9) for v in values)


def _report_values(report: str) -> list[float]:
    return [float(v) for v in REPORTED.findall((ROOT / report).read_text())]


def _benchmark_bullets(page: str) -> list[tuple[str, str]]:
    section = _section(page, "## Benchmarks")
    bullets = re.split(r"\n- ", section)[1:]
    named = [(re.search(r"results/reports/(bench_\w+)\.md", b), b) for b in bullets]
    assert all(m for m, _ in named), "a Benchmarks bullet that names no results/reports/bench_*.md"
    return [(m.group(0), b) for m, b in named]


def test_the_benchmark_page_numbers_are_those_of_their_reports():
    """The benchmarks write Markdown reports (results/reports/bench_*.md), not the pipeline's CSVs:
    each bullet of docs/benchmarks.md names its report, and every decimal number it prints is a number of that
    report at the bullet's digits, so a number edited by hand, or a report rerun under it, fails."""
    off = {}
    for report, bullet in _benchmark_bullets((ROOT / "docs" / "benchmarks.md").read_text()):
        values = _report_values(report)
        if missing := [x for x in PRINTED.findall(bullet) if not _rounds_to(x, values)]:
            off[report] = missing
    assert not off, off


def test_a_benchmark_number_edited_by_hand_fails():
    report, bullet = _benchmark_bullets((ROOT / "docs" / "benchmarks.md").read_text())[0]
    values = _report_values(report)
    printed = PRINTED.findall(bullet)[0]
    assert _rounds_to(printed, values)
    wrong = f"{float(printed) * 1.7:.{len(printed.partition('e')[0].partition('.')[2])}f}"
    assert not _rounds_to(wrong, values), (printed, wrong)
    assert _rounds_to("2.0", [2.04]) and not _rounds_to("2.0", [2.06]) and _rounds_to("3.1e6", [3110400])


def test_a_benchmark_report_is_replaced_whole_or_not_at_all(tmp_path, monkeypatch):
    """write_report renames a finished temporary file over the report: a failure before the rename
    leaves the last report as it was and no temporary file beside it."""
    import os
    import sys

    sys.path.insert(0, str(ROOT))  # the benchmarks package, beside sphcore
    from benchmarks import write_report

    report = tmp_path / "reports" / "bench_x.md"
    assert write_report(report, "# first\n") == "# first\n" and report.read_text() == "# first\n"

    def fail(*args):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        write_report(report, "# second\n")
    assert report.read_text() == "# first\n" and sorted(p.name for p in report.parent.iterdir()) == ["bench_x.md"]
