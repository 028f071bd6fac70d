# Helpers shared by runs.smk, figures.smk and tables.smk (functions only, as in
# the snakemake-workflow-template): config validation, run paths, and what
# each figure and table needs.
import hashlib
import os
import sys
from fractions import Fraction
from pathlib import Path

from snakemake.exceptions import WorkflowError
from snakemake.logging import logger
from snakemake.utils import validate

BASEDIR = Path(workflow.basedir)

# Every job imports the sphcore of this checkout, the one the source hashes
# below cover (also when another copy is installed in the environment).
sys.path.insert(0, str(BASEDIR))
os.environ.update(PYTHONPATH=os.pathsep.join(
    [str(BASEDIR)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))

import sphcore  # noqa: E402
from sphcore import extensions as sph_extensions  # noqa: E402
from sphcore import runner as sph_runner  # noqa: E402
from sphcore.params import ParameterError, RunParams, parse_number  # noqa: E402

if Path(sphcore.__file__).resolve().parent != (BASEDIR / "sphcore").resolve():
    raise WorkflowError(f"sphcore is imported from {Path(sphcore.__file__).parent}, "
                        f"not from this checkout {BASEDIR / 'sphcore'}")

FIGURES = [f"fig{n:02d}" for n in range(6, 18)]
TABLES = ["laplacian_boundary", "first_step_slip", "slip_fits"]
SCHEMES = ["continuous", "eulerian", "lagrangian"]
DEFAULT_INTEGRATOR = {"continuous": "euler", "eulerian": "euler", "lagrangian": "leapfrog"}
PHYSICS_FLAGS = {  # config physics key -> CLI flag (SPEC section 9)
    "gradp": "--gradp", "mu": "--mu", "rho": "--rho", "u_top": "--u-top", "tol": "--tol",
    "t_max": "--t-max", "kernel": "--kernel", "support": "--support", "kernel_dim": "--kernel-dim",
    "c_visc": "--c-visc", "c_force": "--c-force", "dt_factor": "--dt-factor",
}


# -- source hashes: edits to the code rerun exactly the jobs they affect ------------------

def _hash_files(paths) -> str:
    digest = hashlib.sha256()
    for path in sorted(paths):
        digest.update(path.relative_to(BASEDIR).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


SPH = BASEDIR / "sphcore"
#: analysis and plotting code: editing it reruns figures and tables, never a simulation
POST_FILES = ("plots.py", "analysis.py", "reports.py")
#: the simulation code: every sphcore/*.py and sphcore/schemes/*.py but POST_FILES
SIM_HASH = _hash_files([p for p in [*SPH.glob("*.py"), *SPH.glob("schemes/*.py")]
                        if p.relative_to(SPH).as_posix() not in POST_FILES])
POST_HASH = _hash_files([SPH / name for name in ("plots.py", "analysis.py")])
REPORT_HASH = _hash_files([SPH / name for name in ("reports.py", "analysis.py", "plots.py")])
ALL_HASH = _hash_files([*SPH.glob("*.py"), *SPH.glob("schemes/*.py")])
MATPLOTLIBRC = str(BASEDIR / "workflow" / "matplotlibrc")


# -- config validation (before any job runs) -------------------------------------------------

def _key(path) -> str:
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _join(key, name) -> str:
    return f"{key}.{name}" if key else str(name)


def _schema_message(err) -> str:
    """One line naming the config key of a jsonschema ValidationError."""
    key = _key(err.absolute_path)
    if err.validator == "required":
        missing = err.message.split("'")[1] if "'" in err.message else err.message
        return f"{_join(key, missing)}: missing (a required key)"
    if err.validator == "additionalProperties":
        known = sorted(err.schema.get("properties", {}))
        extra = sorted(set(err.instance) - set(known))
        return f"{_join(key, ', '.join(extra))}: unknown key (known: {', '.join(known)})"
    described = err
    while described.parent is not None and list(described.parent.absolute_path) == list(err.absolute_path):
        described = described.parent
    if described.validator in ("anyOf", "oneOf") and described.schema.get("description"):
        return f"{key}: {described.instance!r} is not {described.schema['description']}"
    if err.validator == "enum":
        return f"{key}: {err.instance!r} is not one of {', '.join(map(str, err.validator_value))}"
    return f"{key}: {err.message}"


def validate_config(config) -> None:
    """The JSON schema (with defaults), then every run the config implies
    through sphcore.RunParams; raises WorkflowError naming the key."""
    try:
        validate(config, str(BASEDIR / "workflow" / "schemas" / "config.schema.yaml"))
    except WorkflowError as exc:
        cause = exc.__context__
        if cause is None or not hasattr(cause, "absolute_path"):
            raise
        raise WorkflowError(f"config error: {_schema_message(cause)}") from None
    for scheme in SCHEMES:
        if enabled(scheme):
            for key, run in grid_runs(scheme, with_keys=True):
                check_run(run, key)
    for name in FIGURES:
        for key, run in figure_selection(name, with_keys=True):
            check_run(run, key)
    for name in ("first_step_slip", "slip_fits"):
        for scheme in config["tables"][name]["hdx"]:
            _number(config["tables"][name]["hdx"][scheme], f"tables.{name}.hdx.{scheme}")
    lb = config["tables"]["laplacian_boundary"]
    for i, h in enumerate(lb["h"]):
        for which in ("continuous", "eulerian"):
            check_run(dict(scheme=which, extension=lb["extensions"][0], h=_number(h, f"tables.laplacian_boundary.h[{i}]"),
                           hdx=_number(lb[f"hdx_{which}"], f"tables.laplacian_boundary.hdx_{which}"),
                           integrator=DEFAULT_INTEGRATOR[which]),
                      {"h": f"tables.laplacian_boundary.h[{i}]", "hdx": f"tables.laplacian_boundary.hdx_{which}",
                       "extension": "tables.laplacian_boundary.extensions"})


def _number(value, key) -> float:
    try:
        return parse_number(value, key)
    except ParameterError as exc:
        raise WorkflowError(f"config error: {exc}") from None


def run_params(run) -> RunParams:
    """The RunParams of one run (a dict scheme/extension/h/hdx/integrator) under config physics."""
    phys = config["physics"]
    extra = {"L1": _number(config["lagrangian"]["L1"], "lagrangian.L1"),
             "model": config["lagrangian"]["model"]} if run["scheme"] == "lagrangian" else {}
    return RunParams(scene=phys["scene"], scheme=run["scheme"], extension=run["extension"], h=run["h"],
                     hdx=run["hdx"], integrator=run["integrator"],
                     **{k: phys[k] for k in PHYSICS_FLAGS}, **extra)


def check_run(run, keys) -> None:
    """Build the run's RunParams and check the combination; a ParameterError becomes a
    WorkflowError naming the config key (keys maps RunParams fields to config keys)."""
    try:
        p = run_params(run)
        sph_runner.check_combination(p)
    except ParameterError as exc:
        name, _, reason = str(exc).partition(":")
        key = keys.get(name) or (f"physics.{name}" if name in config["physics"] else
                                 f"lagrangian.{name}" if name == "L1" else name)
        where = f" (run {run['scheme']} {run['extension']} h={run['h']:.6g} hdx={run['hdx']:.6g} " \
                f"{run['integrator']})"
        raise WorkflowError(f"config error: {key}: {reason.strip()}{where}") from None


# -- runs and their files ------------------------------------------------------------

def label(value) -> str:
    """A number as a file-name fraction: 0.05 and '1/20' -> '1-20', 512/15 -> '512-15', 20 -> '20'."""
    text = repr(value) if isinstance(value, float) else str(value).replace(" ", "")
    f = Fraction(text)
    return str(f.numerator) if f.denominator == 1 else f"{f.numerator}-{f.denominator}"


def unlabel(text) -> float:
    """The number of a file-name label ('1-20' -> 0.05), as sphcore.params.parse_number reads it."""
    return parse_number(text.replace('-', '/'), "label")


def run_path(run) -> str:
    """results/runs/{scene}/{scheme}/{extension}/{integrator}/h{h}_hdx{hdx}.nc (SPEC section 8)."""
    return (f"results/runs/{config['physics']['scene']}/{run['scheme']}/{run['extension']}/"
            f"{run['integrator']}/h{label(run['h_text'])}_hdx{label(run['hdx_text'])}.nc")


def _run(scheme, extension, h, hdx, integrator=None) -> dict:
    return {"scheme": scheme, "extension": extension, "h": parse_number(h, "h"), "hdx": parse_number(hdx, "hdx"),
            "h_text": h, "hdx_text": hdx, "integrator": integrator or DEFAULT_INTEGRATOR[scheme]}


def enabled(scheme) -> bool:
    return bool(config[scheme].get("enabled", True))


def grid_runs(scheme, with_keys=False):
    """Every run of a scheme's sweep grid: extensions x h x hdx x integrators."""
    grid = config[scheme]
    out = []
    for ext in grid["extensions"]:
        for i, h in enumerate(grid["h"]):
            for j, hdx in enumerate(grid["hdx"]):
                for integ in grid["integrators"]:
                    run = _run(scheme, ext, _number(h, f"{scheme}.h[{i}]"), _number(hdx, f"{scheme}.hdx[{j}]"),
                               integ)
                    run["h_text"], run["hdx_text"] = h, hdx
                    if scheme == "continuous" and integ == "steady" and sph_extensions.get(ext).singular_at_wall:
                        continue  # undefined (sec. III.D): continuous TAK runs its first step only
                    keys = {"h": f"{scheme}.h[{i}]", "hdx": f"{scheme}.hdx[{j}]", "extension": f"{scheme}.extensions",
                            "integrator": f"{scheme}.integrators", "scheme": scheme}
                    out.append((keys, run) if with_keys else run)
    return out


def figure_selection(name, with_keys=False):
    """The runs figure `name` draws, from its config entry (fig17: its enabled panels)."""
    entry = config["figures"][name]
    panels = entry["panels"] if "panels" in entry else [entry]
    out = []
    for k, panel in enumerate(panels):
        base = f"figures.{name}" + (f".panels[{k}]" if "panels" in entry else "")
        if not enabled(panel["scheme"]):
            if "panels" in entry:
                continue
            raise WorkflowError(f"config error: {base}.scheme: {panel['scheme']} runs are disabled "
                                f"({panel['scheme']}.enabled: false)")
        exts = panel["extensions"] if "extensions" in panel else [panel["extension"]]
        hs = panel["h"] if isinstance(panel["h"], list) else [panel["h"]]
        for i, h in enumerate(hs):
            hkey = f"{base}.h[{i}]" if isinstance(panel["h"], list) else f"{base}.h"
            run = _run(panel["scheme"], None, _number(h, hkey), _number(panel["hdx"], f"{base}.hdx"),
                       panel.get("integrator"))
            for ext in exts:
                one = dict(run, extension=ext, h_text=h, hdx_text=panel["hdx"])
                keys = {"h": hkey, "hdx": f"{base}.hdx", "extension": f"{base}.extension",
                        "integrator": f"{base}.integrator", "scheme": f"{base}.scheme"}
                out.append((keys, one) if with_keys else one)
    return out


def figure_runs(name):
    return sorted({run_path(r) for r in figure_selection(name)})


def figure_options(name) -> dict:
    """Keyword arguments of sphcore.plots.figNN: the selection as plain floats."""
    entry = config["figures"][name]

    def panel_options(panel):
        opts = {"scheme": panel["scheme"], "hdx": parse_number(panel["hdx"], "hdx"),
                "integrator": panel.get("integrator") or DEFAULT_INTEGRATOR[panel["scheme"]]}
        if "extensions" in panel:
            opts["extensions"] = list(panel["extensions"])
        else:
            opts["extension"] = panel["extension"]
        if name not in ("fig10", "fig17"):
            opts["h"] = ([parse_number(h, "h") for h in panel["h"]] if isinstance(panel["h"], list)
                         else parse_number(panel["h"], "h"))
        if panel.get("t_max_plot"):
            opts["t_max_plot"] = parse_number(panel["t_max_plot"], "t_max_plot")
        if panel.get("title"):
            opts["title"] = panel["title"]
        return opts

    if "panels" in entry:
        return {"panels": [panel_options(p) for p in entry["panels"] if enabled(p["scheme"])]}
    return panel_options(entry)


def table_selection(name):
    """Runs of first_step_slip / slip_fits: per scheme listed (and enabled), the grid's
    h at the table's hdx, for the table's extensions that the grid has."""
    table = config["tables"][name]
    out = []
    for scheme, hdx in table["hdx"].items():
        if not enabled(scheme):
            continue
        grid = config[scheme]
        for ext in table["extensions"]:
            if ext not in grid["extensions"]:
                continue
            for h in grid["h"]:
                out.append(_run(scheme, ext, h, hdx))
    return out


def table_runs(name):
    return sorted({run_path(r) for r in table_selection(name)})


def all_runs():
    runs = [r for s in SCHEMES if enabled(s) for r in grid_runs(s)]
    runs += [r for name in FIGURES for r in figure_selection(name)]
    runs += [r for name in ("first_step_slip", "slip_fits") for r in table_selection(name)]
    return sorted({run_path(r) for r in runs})


def run_args(wildcards) -> list:
    """The CLI arguments of one run (SPEC section 9), every physics value from config."""
    phys = config["physics"]
    args = [f"--scene={wildcards.scene}", f"--scheme={wildcards.scheme}", f"--extension={wildcards.extension}",
            f"--integrator={wildcards.integrator}", f"--h={wildcards.h.replace('-', '/')}",
            f"--hdx={wildcards.hdx.replace('-', '/')}"]
    args += [f"{flag}={phys[key]}" for key, flag in PHYSICS_FLAGS.items()]
    if wildcards.scheme == "lagrangian":
        args += [f"--L1={config['lagrangian']['L1']}", f"--model={config['lagrangian']['model']}"]
    return args


def run_threads(wildcards) -> int:
    return int(config[wildcards.scheme]["threads"])


def laplacian_boundary_options() -> dict:
    """Keyword arguments of sphcore.analysis.laplacian_boundary_table from config."""
    t = config["tables"]["laplacian_boundary"]
    phys = config["physics"]
    return {"extensions_": list(t["extensions"]), "powers": list(t["powers"]),
            "hs": [parse_number(h, "h") for h in t["h"]],
            "hdx_continuous": parse_number(t["hdx_continuous"], "hdx_continuous"),
            "hdx_eulerian": parse_number(t["hdx_eulerian"], "hdx_eulerian"),
            "kernel": phys["kernel"], "kernel_dim": phys["kernel_dim"], "support": phys["support"]}
