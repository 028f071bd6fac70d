"""A wall condition of one's own as a plug-in (docs/extensions.md, "Your own wall condition"): loading
and its one-line refusals, the run key and the run file, every scheme and model running it, the closed
forms from its coefficients, the CLI, the config and the looks of its curves. The whole tiny pipeline
with the worked example (examples/takeda_clamp2.py) is tests/test_workflow.py's."""
import copy
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

import sphcore
from sphcore import Extension, RunParams, cli, extensions, io, pipeline, plots, schemes, theory
from sphcore.schemes import probes
from conftest import PLUGINS  # tests/ is on sys.path (pytest imports conftest.py from there)

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = PLUGINS["TAKC2"]  # examples/takeda_clamp2.py, as tests/config.ci.yaml names it


@pytest.fixture(scope="module", autouse=True)
def loaded():
    extensions.load_plugins(PLUGINS)


def write_module(folder, text, name="mine.py") -> str:
    path = folder / name
    path.write_text(text)
    return str(path)


# -- loading ------------------------------------------------------------------------------------
def test_the_example_loads_by_path_and_the_test_plug_in_by_module_name():
    ext = extensions.get("TAKC2")
    assert (ext.takeda, ext.beta_max, ext.k_wall, ext.module) == (1.0, 2.0, 0.0, EXAMPLE)
    assert extensions.get("MIXED").module == "mixed_wall" and extensions.is_plugin("MIXED")
    assert not any(map(extensions.is_plugin, extensions.BUILTIN))
    assert extensions.load_plugin("TAKC2", EXAMPLE) is ext  # again: nothing changes


BAD_MODULES = [
    ("module not found", "TAKC3", "no_such_module_of_mine", "module 'no_such_module_of_mine' not found"),
    ("file not found", "TAKC3", "no/such/file.py", "module file 'no/such/file.py' not found"),
    ("no EXTENSION", "TAKC3", "json", "json defines no EXTENSION of type sphcore.Extension"),
    ("name mismatch", "TAKC3", EXAMPLE, "defines EXTENSION named 'TAKC2', not 'TAKC3'"),
    ("a built-in's name", "ASM", EXAMPLE, "plug-in ASM: the name of a built-in extension"),
    ("not an identifier", "my-wall", EXAMPLE, "plug-in name: must be a Python identifier"),
]


@pytest.mark.parametrize("what, name, module, words", BAD_MODULES, ids=[c[0] for c in BAD_MODULES])
def test_a_bad_plug_in_is_one_line_naming_it(what, name, module, words):
    with pytest.raises(ValueError) as info:
        extensions.load_plugin(name, module)
    assert words in str(info.value) and "\n" not in str(info.value)
    assert name not in extensions.REGISTRY or name == "ASM"


def test_a_module_that_fails_or_holds_the_wrong_type_is_one_line(tmp_path):
    broken = write_module(tmp_path, "raise RuntimeError('half-written\\nformula')\n")
    with pytest.raises(ValueError, match=r"^plug-in MINE: importing .* failed: RuntimeError: half-written formula$"):
        extensions.load_plugin("MINE", broken)
    wrong = write_module(tmp_path, "EXTENSION = {'name': 'MINE', 'k_wall': 1.0}\n", "wrong.py")
    with pytest.raises(ValueError, match="defines no EXTENSION of type sphcore.Extension \\(got dict\\)"):
        extensions.load_plugin("MINE", wrong)
    assert "MINE" not in extensions.REGISTRY


@pytest.mark.parametrize("fields, words", [
    (dict(name="2walls"), "name: must be a Python identifier"),
    (dict(name="class"), "name: must be a Python identifier"),
    (dict(description=""), "description: must be one non-empty line"),
    (dict(k_wall=math.nan), "k_wall: must be a finite number, got nan"),
    (dict(k_mirror=math.inf), "k_mirror: must be a finite number, got inf"),
    (dict(k_shepard="1"), "k_shepard: must be a finite number, got '1'"),
    (dict(takeda=True), "takeda: must be a finite number, got True"),
    (dict(beta_max=0.5), "beta_max: must be a number >= 1 or math.inf, got 0.5"),
    (dict(beta_max=math.nan), "beta_max: must be a number >= 1 or math.inf, got nan"),
    (dict(renormalise=1), "renormalise: must be True or False, got 1"),
])
def test_invalid_fields_are_refused_when_the_extension_is_made(fields, words):
    with pytest.raises(ValueError, match=f"^extension .*: {words.replace('(', '[(]').replace(')', '[)]')}"):
        Extension(**{"name": "MINE", "description": "mine", **fields})


def test_the_same_name_with_other_coefficients_is_refused(tmp_path):
    first = write_module(tmp_path, "from sphcore import Extension\n"
                                   "EXTENSION = Extension('EDITED', 'one', k_wall=1.0)\n", "one.py")
    second = write_module(tmp_path, "from sphcore import Extension\n"
                                    "EXTENSION = Extension('EDITED', 'two', k_wall=1.5)\n", "two.py")
    extensions.load_plugin("EDITED", first)
    try:
        with pytest.raises(ValueError, match="plug-in EDITED: already loaded from .*one.py with other coefficients"):
            extensions.load_plugin("EDITED", second)
    finally:
        del extensions.REGISTRY["EDITED"]


def test_an_installed_package_names_its_plug_ins_in_the_entry_point_group(tmp_path, monkeypatch):
    """A distribution's entry points ``[sphcore.extensions] EPWALL = ep_wall`` (what `pip install` of a
    package declaring them writes): found with sphcore, loaded like a --plugin."""
    write_module(tmp_path, "from sphcore import Extension\n"
                           "EXTENSION = Extension('EPWALL', 'from a package', k_wall=2.0, k_mirror=1.0)\n", "ep_wall.py")
    info = tmp_path / "my_walls-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: my-walls\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[sphcore.extensions]\nEPWALL = ep_wall\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert extensions.entry_point_plugins() == {"EPWALL": "ep_wall"}
    try:
        extensions.load_plugins(extensions.entry_point_plugins())
        assert extensions.get("EPWALL").coefficients == extensions.get("ASM").coefficients
    finally:
        extensions.REGISTRY.pop("EPWALL", None)


# -- the run key and the run file -----------------------------------------------------------------
#: io.run_key of built-in runs before plug-ins existed (commit 9b35ac5): their keys must not move
BUILTIN_KEYS = {("continuous", "U0M", 20.0): "9b32f9cb4e", ("continuous", "ADAMI", 20.0): "31af9ad85b",
                ("eulerian", "TAK", 512 / 15): "837a596582", ("lagrangian", "ASM", 2.0): "13d2b435ba",
                ("lagrangian", "TAKC", 2.0): "209ee11e38"}


def test_built_in_keys_are_as_before_and_a_plug_in_key_carries_its_coefficients():
    for (scheme, ext, hdx), key in BUILTIN_KEYS.items():
        assert io.run_key(RunParams(scheme=scheme, extension=ext, h=0.05, hdx=hdx)) == key
    p = RunParams(scheme="eulerian", extension="TAKC2", h=0.05, hdx=6)
    before = io.run_key(p)
    ext = extensions.REGISTRY["TAKC2"]
    try:
        extensions.REGISTRY["TAKC2"] = dataclasses.replace(ext, beta_max=2.5)  # the formula edited
        assert io.run_key(p) != before
    finally:
        extensions.REGISTRY["TAKC2"] = ext
    assert io.run_key(p) == before


def test_a_plug_in_run_file_records_its_formula_and_is_refused_under_another(tmp_path):
    p = RunParams(scheme="eulerian", extension="TAKC2", h=1 / 10, hdx=6, integrator="steady")
    path = tmp_path / "takc2.nc"
    io.write(sphcore.run(p), path)
    attrs = io.read(path).attrs
    assert attrs["extension_module"] == EXAMPLE and attrs["extension_beta_max"] == 2.0
    assert attrs["extension_takeda"] == 1.0 and attrs["extension_renormalise"] == 0.0
    assert io.run_params(attrs) == p
    ext = extensions.REGISTRY["TAKC2"]
    try:
        extensions.REGISTRY["TAKC2"] = dataclasses.replace(ext, beta_max=2.5)
        with pytest.raises(ValueError, match=r"extension TAKC2: the file's coefficients .* are not those of the "
                                             r"plug-in loaded"):
            io.run_params(attrs)
    finally:
        extensions.REGISTRY["TAKC2"] = ext


# -- every scheme and model runs it -----------------------------------------------------------
PHYS = dict(gradp=-4.0, mu=1.1, h=1 / 10)
MODELS = [dict(scheme="continuous", hdx=6, t_max=0.05), dict(scheme="continuous", hdx=6, integrator="steady"),
          dict(scheme="eulerian", hdx=6, t_max=0.05), dict(scheme="eulerian", hdx=6, integrator="steady"),
          dict(scheme="lagrangian", model="rows", hdx=2, t_max=0.05),
          dict(scheme="lagrangian", model="rows", hdx=2, integrator="steady"),
          dict(scheme="lagrangian", model="particles", hdx=2, L1=0.2, t_max=0.01),
          dict(scheme="lagrangian", model="wcsph", hdx=2, L1=0.2, t_max=0.01)]


@pytest.mark.parametrize("case", MODELS, ids=lambda c: f"{c['scheme']}-{c.get('model', '')}-{c.get('integrator', '')}")
def test_a_plug_in_of_a_built_in_s_coefficients_runs_bit_for_bit_as_the_built_in(case, tmp_path):
    """ASM's coefficients under another name, from a module of one's own: every model computes the same
    bits, so the schemes read the coefficients and never the name; the worked example runs too."""
    mine = write_module(tmp_path, "from sphcore import Extension\n"
                                  "EXTENSION = Extension('MYASM', 'ASM again', k_wall=2.0, k_mirror=1.0)\n")
    extensions.load_plugin("MYASM", mine)
    try:
        ours = sphcore.run(RunParams(extension="MYASM", tol=1e-12, **PHYS, **case))
        theirs = sphcore.run(RunParams(extension="ASM", tol=1e-12, **PHYS, **case))
        assert ours.steps == theirs.steps and ours.u.tobytes() == theirs.u.tobytes()
        assert np.ptp(ours.u[-1]) > 0  # a profile, not a zero state
        assert ours.u_wall.tobytes() == theirs.u_wall.tobytes()
    finally:
        del extensions.REGISTRY["MYASM"]
    example = sphcore.run(RunParams(extension="TAKC2", tol=1e-12, **PHYS, **case))
    assert example.stop_reason in ("t_max", "converged") and np.all(np.isfinite(example.u))


def test_a_model_that_cannot_take_a_term_refuses_it_in_one_line():
    with pytest.raises(sphcore.ParameterError, match=r"^laplacian: the kernel form is not available for MIXED in "
                                                     r"the rows model"):
        RunParams(scheme="lagrangian", model="rows", extension="MIXED", h=1 / 10, hdx=2, laplacian="kernel")
    with pytest.raises(sphcore.ParameterError, match="steady is undefined for continuous UNCAPPED"):
        uncapped = Extension("UNCAPPED", "Takeda with a dummy part", k_wall=0.5, takeda=0.5)
        extensions.register(uncapped)
        try:
            RunParams(scheme="continuous", extension="UNCAPPED", h=1 / 10, hdx=6, integrator="steady")
        finally:
            del extensions.REGISTRY["UNCAPPED"]


# -- the closed forms from the coefficients -----------------------------------------------------------
@pytest.mark.parametrize("coefficients", [dict(takeda=1.0, beta_max=2.0), dict(k_wall=1.5, k_mirror=0.5),
                                          dict(k_wall=0.5, takeda=0.5), dict(takeda=1.0, renormalise=True)])
def test_eq_10_to_12_from_the_coefficients_meet_the_continuous_wall_node(coefficients):
    """The affine form's closed form at the wall node (docs/extensions.md) against the continuous
    scheme's own wall node, built from the same coefficients, at every power p."""
    extensions.register(Extension("FORM", "a form under test", **coefficients))
    try:
        for p in (1, 2, 3):
            closed = theory.boundary_laplacian("FORM", p, 1 / 20)
            node = probes.continuous_wall_laplacian("FORM", p, 1 / 20, 20, "gaussian", 2, 3.0)
            assert abs(node - closed) * (1 / 20) ** 2 < 1e-12, (coefficients, p, node, closed)
    finally:
        del extensions.REGISTRY["FORM"]


def test_the_closed_form_keeps_the_built_ins_and_says_where_none_exists():
    m = theory.moments()
    assert theory.boundary_laplacian("TAKC2", 1, 0.1) == theory.boundary_laplacian("U0M", 1, 0.1) == 2 * m.M1 / 0.1
    assert theory.boundary_laplacian("ASM", 2, 0.1) == 0.0 and theory.boundary_laplacian("TAK", 1, 0.1) == 0.0
    assert theory.boundary_laplacian("TAKR", 2, 0.1) == 2 * m.K2 / (m.C0 / 2)
    for name, why in (("MIXED", "Shepard average"), ("ADAMI", "Shepard average")):
        with pytest.raises(ValueError, match=f"no closed form for extension '{name}': its {why}"):
            theory.boundary_laplacian(name, 1, 0.1)
    extensions.register(Extension("DRIFT", "moves a fluid at rest", k_wall=1.5))
    try:
        assert "does not keep a constant velocity" in theory.closed_form_missing(extensions.get("DRIFT"))
    finally:
        del extensions.REGISTRY["DRIFT"]


# -- the CLI ------------------------------------------------------------------------------------
def test_the_cli_runs_inspects_and_lists_a_plug_in(tmp_path, capsys):
    out = tmp_path / "a.nc"
    plugin = f"TAKC2={EXAMPLE}"
    assert cli.main(["run", "--plugin", plugin, "--scheme", "eulerian", "--extension", "TAKC2", "--h", "1/10",
                     "--hdx", "6", "--integrator", "steady", "--out", str(out)]) == 0
    assert io.read(out).attrs["extension_beta_max"] == 2.0
    capsys.readouterr()
    assert cli.main(["inspect", str(out), "--plugin", plugin]) == 0
    assert "eulerian / TAKC2" in capsys.readouterr().out
    assert cli.main(["registry", "--plugin", plugin]) == 0
    assert f"| TAKC2 | tau = 1, beta_max = 2 | Takeda clamped at beta <= 2 (plug-in example) (plug-in: {EXAMPLE}) |" \
        in capsys.readouterr().out.splitlines()
    assert cli.main(["registry"]) == 0
    assert "TAKC2" not in capsys.readouterr().out  # the page lists the plug-ins it is asked for, no others


@pytest.mark.parametrize("plugin, words", [("TAKC2", "expected NAME=MODULE"),
                                           ("TAKC3=" + EXAMPLE, "defines EXTENSION named 'TAKC2', not 'TAKC3'"),
                                           ("TAKC3=nowhere.py", "module file 'nowhere.py' not found")])
def test_a_bad_plugin_option_is_one_line_and_writes_nothing(plugin, words, tmp_path, capsys):
    out = tmp_path / "a.nc"
    assert cli.main(["run", "--plugin", plugin, "--scheme", "eulerian", "--extension", "TAKC3", "--h", "1/10",
                     "--hdx", "6", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "argument --plugin" in err and words in err and not out.exists()


# -- the config -----------------------------------------------------------------------------------
CI = yaml.safe_load((ROOT / "tests" / "config.ci.yaml").read_text())


@pytest.mark.parametrize("value, words", [
    ({"NEWWALL": "no_such_module_of_mine"}, "extensions.NEWWALL: plug-in NEWWALL: module 'no_such_module_of_mine' "
                                           "not found"),
    ({"ASM": "examples/takeda_clamp2.py"}, "extensions.ASM: plug-in ASM: the name of a built-in extension"),
    ({"NEWWALL": 3}, "extensions.NEWWALL: 3 is not a module name or a .py path"),
    ("examples/takeda_clamp2.py", "extensions: 'examples/takeda_clamp2.py' is not a mapping of NAME: module"),
])
def test_a_bad_extensions_key_is_one_config_error_before_any_job(value, words):
    config = copy.deepcopy(CI)
    config["extensions"] = value
    with pytest.raises(pipeline.ConfigError) as info:
        pipeline.load(config)
    assert str(info.value).startswith(f"config error: {words}")
    assert "\n" not in str(info.value)


def test_an_unloaded_plug_in_in_a_sweep_is_refused_naming_the_key():
    config = copy.deepcopy(CI)
    config["eulerian"]["extensions"] = ["U0M", "NOTLOADED"]
    with pytest.raises(pipeline.ConfigError, match=r"^config error: eulerian\.extensions\[1\]: 'NOTLOADED' is not"):
        pipeline.load(config)


def test_a_relative_path_is_read_from_the_working_directory_else_from_the_checkout(tmp_path, monkeypatch):
    """The same text names the example from any working directory (Snakemake's --directory, a moved
    checkout: the run commands carry the config's text, so no job reruns for the move); a file of that
    name in the working directory comes first."""
    monkeypatch.chdir(tmp_path)
    original = extensions.REGISTRY.pop("TAKC2")
    try:
        assert extensions.load_plugin("TAKC2", "examples/takeda_clamp2.py").beta_max == 2.0
        (tmp_path / "examples").mkdir()
        write_module(tmp_path / "examples", "from sphcore import Extension\n"
                                            "EXTENSION = Extension('TAKC2', 'mine', takeda=1.0, beta_max=3.0)\n",
                     "takeda_clamp2.py")
        extensions.REGISTRY.pop("TAKC2")
        assert extensions.load_plugin("TAKC2", "examples/takeda_clamp2.py").beta_max == 3.0
    finally:
        extensions.REGISTRY["TAKC2"] = original
    assert pipeline.plugins({"extensions": {"X": "mypkg.mywall", "Y": "y.py"}}) == {"X": "mypkg.mywall", "Y": "y.py"}


def test_the_worked_example_config_plans_the_battery_with_the_plug_in():
    """examples/takeda_clamp2.yaml over config.yaml (Snakemake merges a --configfile key by key): the
    plug-in's runs in every grid, figure 17, the tables and the stability, claims and convergence reports."""
    from snakemake.utils import update_config

    config = pipeline.read_yaml(ROOT / "config.yaml")
    update_config(config, pipeline.read_yaml(ROOT / "examples" / "takeda_clamp2.yaml"))
    plan = pipeline.load(config)
    assert plan.root == "results/takc2"
    by_product = {name: {plan.runs[p].extension for p in pr.inputs} for name, pr in plan.products.items()}
    for name in ("fig17", "slip_fits", "first_step_slip", "speed_vs_error", "stability", "lagrangian_claims",
                 "convergence_map"):
        assert "TAKC2" in by_product[name], name
    grid = {plan.runs[p].scheme for scheme in plan.grid.values() for p in scheme if plan.runs[p].extension == "TAKC2"}
    assert grid == {"continuous", "eulerian", "lagrangian"}


# -- the looks --------------------------------------------------------------------------------------
def test_plug_ins_take_looks_of_their_own_in_registry_order():
    looks = {e: plots.ext_style(e) for e in extensions.REGISTRY}
    builtin_colors = {looks[e]["color"] for e in extensions.BUILTIN}
    plugins = [e for e in extensions.REGISTRY if extensions.is_plugin(e)]
    assert set(PLUGINS) <= set(plugins)
    assert all(looks[e]["color"] not in builtin_colors for e in plugins)
    assert len({looks[e]["color"] for e in plugins}) == len(plugins)
    assert plots.ext_style("TAKC2") == looks["TAKC2"]  # the same in every figure
    assert plots.ext_label("TAKC2") == "TAKC2 (plug-in)" and plots.ext_label("TAKC") == "TAKC (beyond the paper)"
    assert plots.ordered_extensions(["MIXED", "ZZZ", "TAKC2", "ASM", "TAKC2"]) == \
        ["ASM", *(e for e in plugins if e in PLUGINS), "ZZZ"]  # the built-ins, the plug-ins as loaded, the rest


def test_the_registry_page_lists_the_built_ins_with_their_coefficients():
    page = schemes.describe()
    assert "| ASM | k_U = 2, k_m = 1 | antisymmetric mirror / ghost particles (eq. 11) |" in page
    assert "| TAKC | tau = 1, beta_max = 1.5 |" in page and "TAKC2" not in page
    assert "| TAKC2 | tau = 1, beta_max = 2 |" in schemes.describe(["TAKC2"])


@pytest.mark.parametrize("name", ["U0M", "ASM", "TAKC", "ADAMI", "TAKC2", "MIXED"])
def test_eq_14_from_the_coefficients_meets_the_continuous_wall_node_of_a_plug(name):
    """A uniform u = U_B + jump (the plug scene): the wall node's first Laplacian against eq. (14)'s
    -k jump M0/h^2, k = 1 + k_m + k_s + tau (beta_max - 1), from the coefficients."""
    r = sphcore.run(RunParams(scheme="continuous", extension=name, h=1 / 20, hdx=20, scene="plug", u_plug=0.5,
                              t_max=1e-4))
    closed = theory.discontinuous_wall_laplacian(name, 0.5, 1 / 20)
    assert r.lap_wall[0] / r.params.mu == pytest.approx(closed, rel=1e-3 if extensions.get(name).renormalise else 1e-12)
