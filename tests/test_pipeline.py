"""sphcore.pipeline: config -> RunParams -> run files -> jobs and products, without Snakemake."""
import copy
import dataclasses
import io as text_io
import os
import re
import shlex
from pathlib import Path

import pytest
import yaml

from sphcore import RunParams, cli, extensions, io, pipeline, sources

ROOT = Path(__file__).resolve().parents[1]
CI = yaml.safe_load((ROOT / "tests" / "config.ci.yaml").read_text())
FULL = yaml.safe_load((ROOT / "config.yaml").read_text())


@pytest.fixture(scope="module")
def plan():
    return pipeline.load(CI)


def test_labels_are_exact_fractions():
    assert pipeline.label(1 / 20) == "1-20" and pipeline.label(512 / 15) == "512-15"
    assert pipeline.label(20.0) == "20" and pipeline.label(1.5) == "3-2" and pipeline.label(0.1234567) != ""
    assert pipeline.label(1 / 7) == "1-7"


def test_sweep_is_every_combination_with_labels():
    runs = pipeline.sweep({"scheme": "eulerian", "extensions": ["ASM", "TAK"], "h": ["1/10", 0.05], "hdx": 20},
                          "x")
    assert len(runs) == 4
    fields, labels = runs[-1]
    assert fields == {"scheme": "eulerian", "extension": "TAK", "h": 0.05, "hdx": 20}
    assert labels["h"] == "1-20" and labels["extension"] == "TAK" and labels["hdx"] == "20"
    with pytest.raises(pipeline.ConfigError, match=r"^config error: x\.colour: not a run option"):
        pipeline.sweep({"scheme": "eulerian", "colour": 1}, "x")


def test_argv_is_the_inverse_of_the_cli(plan):
    """Every run of the plan: its command line parses back to the same RunParams, a plug-in's with the
    module it is loaded from (the tiny config runs one), so that a job on any node loads it too."""
    plugins = 0
    for path, p in plan.runs.items():
        tokens = shlex.split(plan.argv(path))
        args = cli._run_parser().parse_args(cli._glue_negative_values(tokens))
        fields = {k: v for k, v in vars(args).items() if k not in ("out", "plugin")}
        assert RunParams(**fields) == p.replace(threads=1) and args.out == path
        if extensions.is_plugin(p.extension):
            plugins += 1
            assert vars(args)["plugin"] == [(p.extension, CI["extensions"][p.extension])]  # as the config says
        else:
            assert "plugin" not in vars(args)
    assert plugins > 0


def _find(plan, study=None, **fields):
    """The one run of `plan` (of `study`, when given) whose parameters have `fields`."""
    found = [path for path, p in plan.runs.items() if all(getattr(p, k) == v for k, v in fields.items())
             and study in (None, plan.origin[path][0])]
    assert len(found) == 1, (fields, found)
    return found[0]


def test_grid_runs_and_their_paths(plan):
    grid = plan.grid
    cont = CI["continuous"]
    # continuous TAK and TAKR have no steady state (first step only): the grid skips that combination
    n_cont = len(cont["h"]) * len(cont["hdx"]) * (len(cont["extensions"]) * len(cont["integrators"]) - 2)
    assert len(grid["continuous"]) == n_cont
    path = _find(plan, scheme="continuous", extension="ASM", integrator="steady", h=1 / 15)
    assert path in grid["continuous"] and plan.origin[path] == ("grid", "")
    assert re.fullmatch(r"results/ci/runs/grid/continuous/ASM/steady/h1-15_hdx6_[0-9a-f]{10}\.nc", path), path
    assert path.endswith(f"_{io.run_key(plan.runs[path])}.nc")
    p = plan.runs[_find(plan, scheme="lagrangian", extension="TAK", h=0.1, model="rows", L1=0.2)]
    assert (p.model, p.L1, p.gradp, p.mu) == ("rows", 0.2, CI["physics"]["gradp"], CI["physics"]["mu"])


def test_a_grid_sweeps_the_lagrangian_integrators():
    config = copy.deepcopy(CI)
    config["lagrangian"]["integrators"] = ["leapfrog", "predictor_corrector"]
    plan = pipeline.load(config)
    path = _find(plan, scheme="lagrangian", extension="TAK", h=0.1, integrator="predictor_corrector")
    assert "/grid/lagrangian/TAK/predictor_corrector/" in path and plan.runs[path].model == "rows"
    assert len(plan.grid["lagrangian"]) == 2 * len(pipeline.load(CI).grid["lagrangian"])


def test_every_path_lies_in_the_experiment_folder(plan):
    assert plan.root == "results/ci"
    for path in plan.outputs():
        assert path.startswith("results/ci/") and ".." not in path.split("/"), path
    for product in plan.products.values():
        assert product.provenance == f"results/ci/provenance/{product.name}.json"


def test_every_run_is_in_exactly_one_job(plan):
    jobs = plan.jobs()
    in_jobs = [path for job in jobs.values() for path in job.runs]
    assert sorted(in_jobs) == sorted(plan.runs) and len(set(in_jobs)) == len(in_jobs)
    assert all(len(job.runs) >= 1 and job.name.isidentifier() for job in jobs.values())
    heavy = [j for j in jobs.values() if j.heavy]
    assert all(len(j.runs) == 1 and j.group is None and j.threads == 2 for j in heavy)
    big = plan.runs[_find(plan, scheme="lagrangian", extension="ASM", model="particles", tol=1e-9)].replace(
        h=1 / 60, L1=1.0)
    assert big.n_cells ** 2 * big.L1 > pipeline.HEAVY_PARTICLES  # 14400 particles: a job of its own


def test_a_run_goes_to_the_same_job_whatever_is_made_with_it(plan):
    """The jobs of some runs are those runs in the jobs of the whole plan: adding or making one run
    never moves another, and a job remakes existing files only when asked to."""
    every = plan.jobs()
    some = sorted(plan.runs)[::3]
    part = plan.jobs({path: pipeline.MISSING for path in some})
    for name, job in part.items():
        assert set(job.runs) <= set(every[name].runs) and not job.remake
        assert job.warm == every[name].warm and job.priority == every[name].priority
    assert sorted(p for j in part.values() for p in j.runs) == some
    damaged = plan.jobs({some[0]: "damaged (truncated)"})
    assert [j.remake for j in damaged.values()] == [True]


def test_jobs_start_in_the_order_their_products_need_them():
    """Priorities of the paper's config: the particle-kind jobs first (2), then the grid's and the
    column jobs of a study that also holds particle runs (1: its reports wait for the long jobs
    anyway, so its short column job must not start last), then the other cases' (0)."""
    plan = pipeline.load(FULL)
    jobs = plan.jobs()
    beside = {plan.origin[p][0] for p, w in plan.placement.items() if w.kind == "particles"}
    assert {"lagrangian_claims", "tak_question", "stability", "startup"} <= beside
    for job in jobs.values():
        study = {plan.origin[p][0] for p in job.runs}
        assert len(study) == 1, job.name
        level = 2 if job.kind == "particles" else 1 if study & ({"grid"} | beside) else 0
        assert job.priority == level, (job.name, job.priority, level)
    assert jobs["lagrangian_claims_eulerian_column"].priority == 1
    assert jobs["convergence_map_eulerian_column"].priority == 0  # a study of column runs alone


def test_a_job_asks_a_cluster_for_what_its_runs_are_estimated_to_cost(plan):
    from sphcore.params import estimate

    for job in plan.jobs().values():
        seconds = sum(estimate(plan.runs[p]).seconds for p in job.runs)
        memory = max(estimate(plan.runs[p]).memory for p in job.runs)
        assert job.runtime == -(-pipeline.RUNTIME_FACTOR * seconds // 60) + pipeline.RUNTIME_MARGIN_MIN
        assert job.mem_mb >= 1.5 * memory / 2 ** 20 and job.mem_mb >= 1000


def test_cases_are_named_by_their_pattern(plan):
    stability = plan.products["stability"]
    names = {plan.origin[p][1] for p in stability.inputs}
    assert {"tak_no_bound", "plug", "long_lagrangian", "dt0.9_eulerian_ASM", "dt1.1_eulerian_TAK"} <= names
    plug = next(p for p in stability.inputs if plan.origin[p] == ("stability", "plug"))
    assert stability.options["cases"][plug] == {"expect": "converged", "measure": "wall_laplacian", "name": "plug"}
    assert re.fullmatch(r"results/ci/runs/cases/stability/plug_[0-9a-f]{10}\.nc", plug)
    p = plan.runs[next(path for path, o in plan.origin.items() if o == ("startup", "eulerian_ASM_h1-15"))]
    assert p.scene == "poiseuille_startup" and p.snapshot_times == (0.05, 0.1)  # the report's defaults


def test_products_list_their_runs_and_outputs(plan):
    figures = [n for n, p in plan.products.items() if p.kind == "figure"]
    assert figures == [f"fig{n:02d}" for n in range(6, 18)]
    fig16 = plan.products["fig16"]
    assert {plan.runs[p].integrator for p in fig16.inputs} == {"euler", "steady"}  # stop rule and stationary
    assert fig16.outputs == {"pdf": "results/ci/figures/fig16.pdf", "png": "results/ci/figures/fig16.png"}
    assert plan.products["laplacian_boundary"].inputs == [] and "sim" in plan.products["laplacian_boundary"].code
    grid = {p for g in plan.grid.values() for p in g}
    jittered = {p for p, r in plan.runs.items() if r.jitter > 0 and plan.origin[p][0] != "stability"}
    assert jittered and set(plan.products["speed_vs_error"].inputs) == grid | jittered
    assert set(plan.outputs()) >= set(plan.runs) | set(fig16.outputs.values()) | {plan.manifest}


@pytest.mark.slow
def test_the_full_config_plans_the_same_runs_as_before():
    """config.yaml: the 330 grid runs of before plus continuous ADAMI (18 runs: 3 h x 6 h/dx)."""
    plan = pipeline.load(FULL)
    assert sum(len(g) for g in plan.grid.values()) == 348 and plan.root == "results/paper"
    assert 10 * len(plan.jobs()) < len(plan.runs)  # many cheap runs per job (1012 runs in 32 jobs)


@pytest.mark.slow
@pytest.mark.parametrize("mu", [0.1, 0.3, 3.0])
def test_another_viscosity_plans_the_whole_config_with_its_windows_in_mode_times(mu):
    """config.yaml at mu far from the paper's, nothing else changed: every run plans (the on-demand
    reports' too), and each window runs from window_start to t_max_modes slowest-mode time
    constants 1/(pi^2 nu) of that viscosity."""
    plan = pipeline.load({**FULL, "experiment": "other", "physics": {**FULL["physics"], "mu": mu}})
    windowed = [p for p in plan.runs.values() if p.window_start > 0]
    assert windowed and len(plan.runs) == len(pipeline.load(FULL).runs)
    mode = FULL["physics"]["rho"] / (3.141592653589793 ** 2 * mu)
    assert max(abs(p.t_max / (7 * mode) - 1) for p in windowed) < 1e-15 and all(p.mu == mu for p in windowed)
    assert {p.window_start for p in windowed} == {5.0}


def test_t_max_modes_sets_t_max_from_the_physics():
    config = copy.deepcopy(CI)
    config["reports"]["startup"]["cases"]["x"] = {"scheme": "eulerian", "extension": "ASM", "h": "1/10", "hdx": 6,
                                                  "t_max_modes": 2, "tol": 1e-12}
    for mu in (0.5, 2.0):
        config["physics"]["mu"] = mu
        plan = pipeline.load(config)
        (p,) = [p for path, p in plan.runs.items() if "/startup/x_" in path]
        assert p.t_max == pytest.approx(2 * config["physics"]["rho"] / (3.141592653589793 ** 2 * mu), rel=1e-15)


def _reordered(config):
    """`config` with every mapping's keys in reverse order and the grids' lists reversed, every
    figure's (h, extensions, integrators) and laplacian_boundary's too: a figure draws its
    extensions in the registry's order, whichever order the config lists them in."""
    def flip(value):
        if isinstance(value, dict):
            return {k: flip(value[k]) for k in reversed(list(value))}
        return value

    out = flip(copy.deepcopy(config))
    for scheme in ("continuous", "eulerian", "lagrangian"):
        for key in ("extensions", "h", "hdx", "integrators"):
            if key in out[scheme]:
                out[scheme][key] = list(reversed(out[scheme][key]))
    for entry in out["figures"].values():
        for panel in entry.get("panels", [entry]):
            for key in ("extensions", "h", "integrators"):
                if isinstance(panel.get(key), list):
                    panel[key] = list(reversed(panel[key]))
    for key in ("extensions", "h", "powers"):
        table = out["tables"]["laplacian_boundary"]
        if key in table:
            table[key] = list(reversed(table[key]))
    return out


def test_an_equal_config_in_another_order_plans_the_same(plan):
    again = pipeline.load(yaml.safe_load(yaml.safe_dump(_reordered(CI), sort_keys=True)))
    assert again.same_as(plan) and again.manifest_text() == plan.manifest_text()
    assert {n: (j.runs, [again.argv(p) for p in j.runs]) for n, j in again.jobs().items()} == \
        {n: (j.runs, [plan.argv(p) for p in j.runs]) for n, j in plan.jobs().items()}
    assert {n: repr(p.options) for n, p in again.products.items()} == {n: repr(p.options) for n, p in plan.products.items()}


def test_a_run_key_covers_every_parameter_but_the_threads():
    """Changing any RunParams field (read from dataclasses.fields: a new field is covered as it
    comes) changes the key; the threads do not, nor the fields a run ignores (RunParams.ignored:
    ASM's wall_volume, the seed without a jitter, ...); a field at its default is not in the key."""
    base = RunParams(scheme="lagrangian", extension="U0M", h=0.1, hdx=2, model="wcsph")
    assert io._key_fields(RunParams(scheme="eulerian", extension="ASM", h=0.05, hdx=20)) == \
        {"scheme": "eulerian", "extension": "ASM", "h": 0.05, "hdx": 20.0}
    for f in dataclasses.fields(RunParams):
        value = getattr(base, f.name)
        other = copy.copy(base)
        required = {"scheme": "eulerian", "extension": "TAK", "h": 0.05, "hdx": 4.0}  # the defaults need them valid
        changed = (required[f.name] if f.name in required else not value if isinstance(value, bool) else
                   value + 1 if isinstance(value, int) else
                   value + 0.125 if isinstance(value, float) else f"{value}_x" if isinstance(value, str) else
                   (0.5,) if isinstance(value, tuple) else 7)
        object.__setattr__(other, f.name, changed)  # the key reads the values, valid or not
        assert (io.run_key(other) == io.run_key(base)) == (f.name in io.NOT_IN_KEY + tuple(base.ignored)), f.name
    assert io.NOT_IN_KEY == ("threads",)
    assert set(base.ignored) == {"seed", "u_top", "u_plug"}  # no jitter, the poiseuille scene
    # each field a run ignores keys the runs that use it, and only those
    for changes, used, unused in ((dict(jitter=0.1), "seed", "u_top"), (dict(scene="couette"), "u_top", "u_plug"),
                                  (dict(scene="plug"), "u_plug", "u_top"),
                                  (dict(extension="ASM"), None, "wall_volume")):
        run = base.replace(**changes)
        for name in (used, unused):
            if name is not None:
                other = copy.copy(run)
                object.__setattr__(other, name, getattr(run, name) + 0.125)
                assert (io.run_key(other) == io.run_key(run)) == (name == unused), (changes, name)


def _bad(edit):
    bad = copy.deepcopy(CI)
    edit(bad)
    return bad


def _bomb(levels: int) -> dict:
    """What yaml.safe_load makes of `l{i}: &l{i} [*l{i-1}, ... 9 times]`: shared lists, 9**levels values."""
    level = list(range(9))
    for _ in range(levels):
        level = [level] * 9
    return {"deep": level}


def _loop() -> list:
    loop = []
    loop.append(loop)
    return loop


BAD = {
    "negative h": (lambda c: c["continuous"]["h"].__setitem__(0, -1), "continuous.h[0]"),
    "unknown extension": (lambda c: c["eulerian"].__setitem__("extensions", ["XYZ"]), "eulerian.extensions[0]"),
    "hdx below 1": (lambda c: c["eulerian"].__setitem__("hdx", [0.5]), "eulerian.hdx[0]"),
    "missing key": (lambda c: c["physics"].pop("mu"), "physics.mu"),
    "string for a number": (lambda c: c["physics"].__setitem__("gradp", "steep"), "physics.gradp"),
    "h too large as a fraction": (lambda c: c["figures"]["fig06"].__setitem__("h", "2/3"), "figures.fig06.h"),
    "unknown key": (lambda c: c["physics"].__setitem__("gradP", -1.0), "physics.gradP"),
    "too few cells": (lambda c: c["eulerian"].update(h=["3/10"], hdx=[1]), "eulerian.hdx"),
    "bad case option": (lambda c: c["reports"]["stability"]["cases"]["plug"].__setitem__("tol", -1),
                        "reports.stability.plug.tol"),
    "unknown case name field": (lambda c: c["reports"]["startup"]["cases"].__setitem__(
        "{colour}", {"scheme": "eulerian", "extension": "ASM", "h": "1/10", "hdx": 6}), "reports.startup.{colour}"),
    "hdx overflowing 1/dx": (lambda c: c["eulerian"].__setitem__("hdx", [1e308]), "eulerian.hdx"),
    "t_max of 1e300 s": (lambda c: c["physics"].__setitem__("t_max", 1e300), "physics.t_max"),
    "kernel_dim 2.0": (lambda c: c["physics"].__setitem__("kernel_dim", 2.0), "physics.kernel_dim"),
    "a table's hdx, run by run": (lambda c: c["tables"]["first_step_slip"].update(h=["3/10"], hdx={"eulerian": 2}),
                                  "tables.first_step_slip.hdx.eulerian"),
    "stability_bound as text": (lambda c: c["reports"]["stability"]["cases"]["tak_no_bound"].__setitem__(
        "stability_bound", "false"), "reports.stability.cases.tak_no_bound.stability_bound"),
    "stability_bound as text in defaults": (lambda c: c["reports"]["stability"].__setitem__(
        "defaults", {"stability_bound": "no"}), "reports.stability.defaults.stability_bound"),
    "kernel_dim 2.0 in a case": (lambda c: c["reports"]["stability"]["cases"]["plug"].__setitem__("kernel_dim", 2.0),
                                 "reports.stability.cases.plug.kernel_dim"),
    "past the machine's memory": (lambda c: c["eulerian"].__setitem__("hdx", [1e6]), "eulerian.hdx"),
    "an integrator the model has no primitives for": (lambda c: c["lagrangian"].update(
        model="particles", integrators=["predictor_corrector"]), "lagrangian.integrator"),
    "an experiment name that climbs out": (lambda c: c.__setitem__("experiment", "../elsewhere"), "experiment"),
    "an experiment name with a slash": (lambda c: c.__setitem__("experiment", "a/b"), "experiment"),
    "no experiment": (lambda c: c.pop("experiment"), "experiment"),
    "YAML aliases nested 8 deep": (lambda c: c["reports"]["stability"].__setitem__("options", _bomb(8)), "the config"),
    "a YAML alias that contains itself": (lambda c: c["reports"]["stability"].__setitem__("options", _loop()),
                                          "config.reports.stability.options"),
    "t_max and t_max_modes": (lambda c: c["reports"]["stability"]["cases"]["plug"].update(t_max=1, t_max_modes=3),
                              "reports.stability.plug.t_max_modes"),
    "t_max_modes of 0": (lambda c: c["reports"]["stability"]["cases"]["plug"].__setitem__("t_max_modes", 0),
                         "reports.stability.cases.plug.t_max_modes"),
    "t_max_modes as text": (lambda c: c["reports"]["stability"]["cases"]["plug"].__setitem__("t_max_modes", "long"),
                            "reports.stability.cases.plug.t_max_modes"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_config_names_the_key(case):
    edit, key = BAD[case]
    with pytest.raises(pipeline.ConfigError) as info:
        pipeline.load(_bad(edit))
    message = str(info.value)
    assert message.startswith(f"config error: {key}") and "\n" not in message, message


def test_the_schema_takes_its_choices_from_the_registries():
    from sphcore import extensions, integrators, schemes

    defs = pipeline.schema()["$defs"]
    assert defs["extension"]["enum"] == list(extensions.REGISTRY)
    assert defs["scheme"]["enum"] == list(schemes.SCHEMES)
    assert defs["integrator"]["enum"] == list(integrators.REGISTRY)


def test_source_hashes_split_simulation_and_post_processing():
    hashes = sources.hashes()
    assert set(hashes) == {"sim", "post", "report"} and len(set(hashes.values())) == 3


def test_every_jitted_loop_is_simulation_code_whose_hash_names_numbas_cache():
    """numba's cache folder is named by the simulation code's hash (docs/design.md#numba), which is
    sound only while no module outside that hash (post-processing, reports, UNHASHED) defines a
    jitted function: an edit there would otherwise load stale compiled code."""
    import importlib

    from numba.core.registry import CPUDispatcher

    from sphcore import cache

    def jitted(path):  # the module's own jitted functions (sphcore.__main__, the CLI's entry, is not imported)
        name = ".".join(("sphcore", *path.relative_to(sources.PACKAGE).with_suffix("").parts)).removesuffix(".__init__")
        if name == "sphcore.__main__":
            return []
        return [key for key, value in vars(importlib.import_module(name)).items()
                if isinstance(value, CPUDispatcher) and value.py_func.__module__ == name]

    groups = sources.groups()
    outside = [*groups["post"], *groups["report"], *(sources.PACKAGE / name for name in sources.UNHASHED)]
    assert len(outside) == len(sources.POST_FILES) + len(groups["report"]) + len(sources.UNHASHED) > 10
    assert {path.name: jitted(path) for path in outside} == {path.name: [] for path in outside}
    inside = {path.name: jitted(path) for path in groups["sim"]}
    assert "block_rates" in inside["wcsph_loops.py"] and "exp_neg" in inside["particle_loops.py"]  # it sees them
    if cache._state["keyed"]:
        assert cache._state["folder"].name == sources.hashes()["sim"]


def test_the_schema_knows_every_figure_and_report_and_no_other():
    """The config names only products sphcore can make (the schema lists them, so that a typo
    fails before any job): the same names as plots.FIGURES and products' reports."""
    from sphcore import plots, products

    sch = yaml.safe_load(pipeline.SCHEMA.read_text())
    assert set(sch["properties"]["figures"]["properties"]) == set(plots.FIGURES)
    assert set(sch["properties"]["reports"]["properties"]) | {"speed_vs_error"} == set(products._reports())


@pytest.mark.slow
def test_the_paper_experiment_takes_only_the_paper_config():
    """A config that makes other runs or products cannot be experiment 'paper' (config.yaml's):
    it would write over the committed results. The same config in another order can."""
    other = copy.deepcopy(FULL)
    other["physics"]["mu"] = 1.0
    with pytest.raises(pipeline.ConfigError) as info:
        pipeline.load(other)
    message = str(info.value)
    assert message.startswith("config error: experiment: 'paper' is the experiment of config.yaml") and \
        "physics.mu (1.0 here, 0.744 in config.yaml)" in message and "\n" not in message, message
    assert pipeline.load({**other, "experiment": "mu1"}).root == "results/mu1"
    assert pipeline.load(_reordered(FULL)).root == "results/paper"


def test_every_product_has_a_caption(plan):
    full = pipeline.load(FULL)
    for name in set(plan.products) | set(full.products):
        assert (ROOT / "workflow" / "report" / f"{name}.rst").exists(), name


def test_check_runs_finds_what_to_make_and_changes_nothing(plan, tmp_path, make_result):
    """A missing, truncated or incomplete file, one of another run, one made by other simulation
    code: each is a run to make, with its reason; a good file is not; no run file is moved or
    written (a dry run calls it), only the folders' verification records may be."""
    import sphcore

    good, truncated, incomplete, other, old_code, absent = (
        _find(plan, "grid", scheme="eulerian", extension=e, h=h, integrator="euler")
        for e, h in (("ASM", 0.1), ("ASM", 1 / 15), ("U0M", 0.1), ("U0M", 1 / 15), ("TAK", 0.1), ("TAK", 1 / 15)))
    for path in (good, truncated, other, old_code):
        (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
        io.write(sphcore.run(plan.runs[path] if path != other else plan.runs[path].replace(mu=2.0)), tmp_path / path)
    data = (tmp_path / truncated).read_bytes()
    (tmp_path / truncated).write_bytes(data[: len(data) // 2])
    io.to_dataset(make_result()).drop_vars("slip").to_netcdf(tmp_path / incomplete)
    def files():
        return {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*") if p.is_file() and p.name != io.RECORD}

    before = files()
    stream = text_io.StringIO()
    paths = [good, truncated, incomplete, other, old_code, absent]
    code = io.check(tmp_path / good)["simulation_code"]
    found = pipeline.check_runs(plan, tmp_path, stream, code=code, paths=paths)
    assert set(found) == {truncated, incomplete, other, absent}
    assert found[absent] == pipeline.MISSING
    assert found[truncated].startswith("damaged (") and found[incomplete].startswith("damaged (")
    assert found[other].startswith("holds another run (mu 2.0 in the file, 1.1 in the config")
    assert old_code not in found  # made by this code
    assert pipeline.check_runs(plan, tmp_path, stream, code="0" * 16, paths=[old_code])[old_code].startswith(
        "made by other simulation code")
    lines = stream.getvalue().splitlines()
    assert [line.startswith("sphcore: warning: ") for line in lines[:2]] == [True, True] and len(lines) == 4, lines
    assert files() == before  # nothing touched


def test_the_manifest_lists_every_run_with_its_study(plan, tmp_path):
    path = tmp_path / plan.manifest
    path.parent.mkdir(parents=True)
    path.write_text(plan.manifest_text())
    listed = io.read_manifest(path)
    assert {str(p.relative_to(tmp_path)) for p in listed} == set(plan.runs)
    for run, (study, case) in plan.origin.items():
        assert listed[tmp_path / run] == ("ci", study, case, io.recorded_key(plan.runs[run]))


@pytest.mark.parametrize("value, expected", [(True, True), (False, False), (None, "error"), ("yes", "error"),
                                             (1, "error")])
def test_standalone_is_true_or_false(value, expected):
    if expected == "error":
        with pytest.raises(pipeline.ConfigError, match=r"^config error: standalone: .* is not true or false$"):
            pipeline.standalone({"standalone": value})
    else:
        assert pipeline.standalone({"standalone": value}) is expected
    assert pipeline.standalone({}) is False


@pytest.mark.slow
def test_the_terminal_the_docs_and_the_quotes_count_the_same_run_files_and_products():
    """config.yaml has a product made on demand: `all` leaves it and the runs only it reads out, and
    every count of what `all` makes (Plan.counts, the Snakefile's line, the quotes) is of distinct
    run files and of the products `all` makes."""
    import pathlib

    from sphcore import quotes

    root = pathlib.Path(__file__).resolve().parents[1]
    r = quotes.Results(root)
    runs, products = r.plan.made_by_all()
    assert len(set(runs)) == len(runs) == len(set(r.plan.outputs()) & set(r.plan.runs)) < len(r.plan.runs)
    assert quotes.QUOTES["plan_counts"](r) == r.plan.counts()
    assert r.plan.counts().startswith(f"{len(runs)} run files and {len(products)} figures, tables and reports")
    assert quotes.QUOTES["plan_runs_jobs"](r).startswith(f"{len(runs)} run files in ")
    assert f" and {len(products)} products: " in quotes.QUOTES["plan_all"](r)
    assert 'f"all: {PLAN.counts()} in {ROOT}"' in (root / "Snakefile").read_text()


def test_the_reserved_names_are_the_committed_folders_of_results_but_the_papers():
    """pipeline.RESERVED lists every committed folder of results/ that is not config.yaml's experiment
    (a config may not name its experiment after one; the paper's is refused unless its config is
    config.yaml's)."""
    import subprocess

    proc = subprocess.run(["git", "ls-files", "results"], cwd=pipeline.ROOT, capture_output=True, text=True)
    if proc.returncode != 0 or not proc.stdout:
        pytest.skip("not a git checkout")
    committed = {Path(line).parts[1] for line in proc.stdout.splitlines() if len(Path(line).parts) > 2}
    paper = yaml.safe_load((pipeline.ROOT / "config.yaml").read_text())["experiment"]
    assert set(pipeline.RESERVED) == committed - {paper}


# -- the cached plan and the look record (docs/pipeline.md, "A look that does nothing") ----------

@pytest.fixture
def builds(monkeypatch):
    """The configs `pipeline.load` builds a Plan of (not read from its cache), in order."""
    made = []
    build = pipeline._load

    def counted(config, base_dir):
        made.append(config)
        return build(config, base_dir)

    monkeypatch.setattr(pipeline, "_load", counted)
    return made


def test_a_cached_plan_is_the_plan_a_build_makes(tmp_path, builds):
    first = pipeline.load(CI, cache=tmp_path)
    again = pipeline.load(CI, cache=tmp_path)
    fresh = pipeline.load(CI)
    assert len(builds) == 2  # the first look and the load without a cache; not the second look
    assert again.same_as(fresh) and again.manifest_text() == fresh.manifest_text()
    assert again.config == fresh.config and again.jobs().keys() == fresh.jobs().keys() and again.key == first.key


def _plugin_file(path, beta_max):
    path.write_text((ROOT / "examples" / "takeda_clamp2.py").read_text().replace("beta_max=2.0",
                                                                                  f"beta_max={beta_max}"))
    return str(path)


def _edited_config(config, tmp_path, monkeypatch):
    config["continuous"]["h"] = [*config["continuous"]["h"], "1/12"]


def _edited_source(config, tmp_path, monkeypatch):  # as if a sphcore module (e.g. cost.py) were edited
    monkeypatch.setattr(sources, "everything", lambda: "0" * 16)


def _edited_plugin(config, tmp_path, monkeypatch):  # its file edited; a new process registers it again
    _plugin_file(tmp_path / "plug.py", 1.75)
    monkeypatch.delitem(extensions.REGISTRY, "TAKC2")


def _edited_base_config(config, tmp_path, monkeypatch):
    copy_ = tmp_path / "config.yaml"
    copy_.write_text((ROOT / "config.yaml").read_text() + "\n# an edit\n")
    monkeypatch.setattr(pipeline, "BASE_CONFIG", str(copy_))


def _edited_schema(config, tmp_path, monkeypatch):
    copy_ = tmp_path / "schema.yaml"
    copy_.write_text(pipeline.SCHEMA.read_text() + "\n# an edit\n")
    monkeypatch.setattr(pipeline, "SCHEMA", copy_)


@pytest.mark.parametrize("edit", [_edited_config, _edited_source, _edited_plugin, _edited_base_config, _edited_schema],
                         ids=["config", "a source", "a plug-in's coefficient", "config.yaml", "the schema"])
def test_a_stale_cached_plan_is_built_again(edit, tmp_path, builds, monkeypatch):
    config = copy.deepcopy(CI)
    config["extensions"] = {"TAKC2": _plugin_file(tmp_path / "plug.py", 2.0)}
    first = pipeline.load(config, cache=tmp_path / "cache")
    edit(config, tmp_path, monkeypatch)
    again = pipeline.load(config, cache=tmp_path / "cache")
    assert len(builds) == 2 and again.key != first.key
    fresh = pipeline.load(config)
    assert again.same_as(fresh) and again.manifest_text() == fresh.manifest_text()
    assert pipeline.load(config, cache=tmp_path / "cache").key == again.key and len(builds) == 3  # kept again
    if edit is _edited_plugin:  # the plug-in's runs are other runs: their keys carry its coefficients
        assert {p for p, r in fresh.runs.items() if r.extension == "TAKC2"}.isdisjoint(first.runs)
    if edit is _edited_config:
        assert len(set(again.runs) - set(first.runs)) == 8


@pytest.mark.parametrize("damage", [
    lambda path: path.write_bytes(path.read_bytes()[: path.stat().st_size // 2]),  # cut short
    lambda path: path.write_bytes(b"not a pickle"),
    lambda path: path.write_bytes(pipeline.pickle.dumps(("0" * 64, {"not": "a plan"}))),
    lambda path: path.write_bytes(pipeline.pickle.dumps((pipeline.plan_key(CI, ROOT), {"not": "a plan"}))),
    lambda path: path.write_bytes(path.read_bytes().replace(b"sphcore.pipeline", b"sphcore.pipelinX")),  # no class
], ids=["cut short", "garbage", "another key", "no plan", "a class gone"])
def test_a_damaged_cached_plan_is_ignored_and_written_again(damage, tmp_path, builds):
    pipeline.load(CI, cache=tmp_path)
    damage(tmp_path / "plan-ci.pickle")
    again = pipeline.load(CI, cache=tmp_path)
    assert len(builds) == 2 and again.same_as(pipeline.load(CI))
    pipeline.load(CI, cache=tmp_path)
    assert len(builds) == 3  # the load without a cache; the cache was written again


def test_a_cache_that_cannot_be_written_costs_only_time(tmp_path, builds):
    (tmp_path / "file").write_text("")
    for _ in range(2):
        assert pipeline.load(CI, cache=tmp_path / "file" / "cache").same_as(pipeline.load(CI))
    assert len(builds) == 4 and [p.name for p in tmp_path.iterdir()] == ["file"]


def test_a_changed_run_file_is_found_though_the_look_record_holds_it(tmp_path, monkeypatch):
    """The look record spares a look the verification of each file whose stamp it holds; a file
    changed since (its data, an attribute, another run renamed onto its name, deleted), even with
    its size and mtime as they were, is verified again and found."""
    import netCDF4

    import sphcore

    monkeypatch.setattr(io, "SETTLE_S", 0.0)
    plan = pipeline.load(CI, cache=tmp_path / "cache")
    runs = [_find(plan, "grid", scheme="eulerian", extension=e, h=h, integrator="euler")
            for e, h in (("ASM", 0.1), ("ASM", 1 / 15), ("U0M", 0.1), ("U0M", 1 / 15), ("TAK", 0.1))]
    for path in runs:
        (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
        io.write(sphcore.run(plan.runs[path]), tmp_path / path)
    code = sources.hashes()["sim"]
    assert pipeline.check_runs(plan, tmp_path, code=code, paths=runs) == {}
    read = []
    checked = io.checked
    monkeypatch.setattr(io, "checked", lambda paths, *a, **k: read.extend(paths) or checked(paths, *a, **k))
    assert pipeline.check_runs(plan, tmp_path, code=code, paths=runs) == {} and read == []  # none read again

    data, attr, renamed, onto, deleted = (tmp_path / p for p in runs)
    for path, change in ((data, lambda nc: nc["u"].__setitem__(slice(None), nc["u"][:] + 1.0)),
                         (attr, lambda nc: nc.setncattr("mu", 2.0))):
        st = path.stat()
        with netCDF4.Dataset(path, "a") as nc:
            change(nc)
        os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    os.replace(renamed, onto)
    deleted.unlink()
    found = pipeline.check_runs(plan, tmp_path, text_io.StringIO(), code=code, paths=runs)
    assert set(found) == {runs[0], runs[1], runs[2], runs[3], runs[4]}, found
    assert found[runs[2]] == found[runs[4]] == pipeline.MISSING and found[runs[3]].startswith("holds another run")
    assert found[runs[0]].startswith("damaged (") and found[runs[1]].startswith(("damaged (", "holds another run"))
    assert set(read) == {data, attr, onto}


def test_the_config_reader_reads_what_snakemake_s_reads_and_leaves_it_the_rest(tmp_path):
    from snakemake.common import configfile

    original = configfile._load_configfile
    read = pipeline.config_reader(original)
    for path in (ROOT / "config.yaml", ROOT / "tests" / "config.ci.yaml"):
        assert read(str(path)) == original(str(path)) and read(path) == original(path)
    as_json = tmp_path / "c.yaml"
    as_json.write_text('{"experiment": "x", "n": 1e5}')  # JSON first, as Snakemake: 1e5 a float, not YAML's text
    assert read(as_json) == original(as_json) and read(as_json)["n"] == 1e5
    asked = []
    sentinel = pipeline.config_reader(lambda path, filetype="Config": asked.append(path) or {"by": "original"})
    others = {"yte": "__use_yte__: true\nn: ?(1 + 1)\n", "python tag": "n: !!python/tuple [1, 2]\n",
              "bad": "a: [1\n", "a list": "- 1\n"}
    for name, text in others.items():
        (tmp_path / f"{name}.yaml").write_text(text)
        assert sentinel(str(tmp_path / f"{name}.yaml")) == {"by": "original"}, name
    assert read(tmp_path / "yte.yaml") == {"n": 2}
    assert len(asked) == len(others)


def test_all_names_the_runs_to_make_and_leaves_the_made_ones_to_the_products_that_read_them(plan):
    """Snakemake makes a missing input of a product whose files are up to date only when a target
    asks for it: the rule all names every run to make, and no run made already that a product reads."""
    runs, products = plan.made_by_all()
    read = {p for pr in products for p in pr.inputs}
    pending = {runs[0]: pipeline.MISSING, runs[-1]: "damaged (...)"}
    targets = plan.targets(pending)
    assert set(runs) - set(targets) == read - set(pending) and set(pending) <= set(targets)
    assert set(targets) - set(runs) == set(plan.outputs()) - set(runs)  # the manifest and every product's files
    assert set(plan.targets(dict.fromkeys(runs, pipeline.MISSING))) == set(plan.outputs())
