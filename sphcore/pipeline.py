r"""The pipeline's logic (docs/pipeline.md): config -> RunParams -> run files -> jobs, and the products.

The Snakefile and ``workflow/rules/*.smk`` only turn a :class:`Plan` into rules:

- :func:`load` validates the config against the JSON schema (filling in its
  defaults; the scheme, extension and integrator choices come from sphcore's
  registries), expands every sweep into RunParams and checks each of them,
  naming the config key of the first bad value (:class:`ConfigError`), before
  any job runs;
- :attr:`Plan.runs` maps each run file to its RunParams; :attr:`Plan.jobs`
  groups the runs into jobs, each one process (``python -m sphcore batch``)
  writing one netCDF file per run;
- :attr:`Plan.products` lists every figure, table and report with the run files
  it reads and the files it writes (`sphcore.products` makes them).

A *sweep* is a mapping of RunParams fields in which some values are lists: it
stands for every combination of them (``{scheme: eulerian, extension: [ASM,
TAK], h: ["1/10", "1/20"], hdx: 20}`` is four runs). Numbers are read once,
by `sphcore.params.parse_number` (decimals or fractions like 1/20).
"""
from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import pathlib
import re
import shlex
from fractions import Fraction

from . import cli, extensions, integrators, schemes
from .params import SCENES, ParameterError, RunParams, check_resources, parse_number

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "workflow" / "schemas" / "config.schema.yaml"
GRID_SCHEMES = ("continuous", "eulerian", "lagrangian")
#: sweep keys that are not RunParams fields: plural aliases, case metadata
ALIASES = {"extensions": "extension", "integrators": "integrator"}
CASE_KEYS = ("expect", "measure", "label")
FIELDS = {f.name for f in dataclasses.fields(RunParams)}
#: a particle run of more than this many particles is a job of its own, with two threads
HEAVY_MODELS, HEAVY_PARTICLES = ("particles", "wcsph"), 5000
#: reports that are lists of independent cases: a disabled scheme takes its
#: cases out; every other report compares its cases and is not made without one of its schemes
CASE_LISTS = ("stability",)
#: code whose edits rerun the runs, the figures and tables, the reports (the rest of sphcore/)
POST_FILES = ("plots.py", "selection.py", "tables.py", "writing.py", "products.py", "pipeline.py")
#: code that makes neither a run nor a product (the numbers quoted in the prose, docs/quotes.md)
PROSE_FILES = ("quotes.py",)


class ConfigError(ValueError):
    """A bad config value; the message is 'config error: <key>: <reason>' on one line."""


def fail(key: str, reason: str):
    raise ConfigError(f"config error: {key}: {reason}")


# -- numbers and labels -------------------------------------------------------------

def number(value, key: str) -> float:
    try:
        return parse_number(value, key)
    except ParameterError as exc:
        raise ConfigError(f"config error: {exc}") from None


def label(x: float) -> str:
    """A number as a file-name fraction: 0.05 -> '1-20', 512/15 -> '512-15', 20 -> '20', 1.5 -> '3-2'."""
    f = Fraction(x).limit_denominator(10 ** 6)
    if float(f) != x:
        f = Fraction(repr(x))
    return str(f.numerator) if f.denominator == 1 else f"{f.numerator}-{f.denominator}"


# -- schema ---------------------------------------------------------------------------

def schema() -> dict:
    """The config schema with the registries' choices filled in."""
    import yaml

    sch = yaml.safe_load(SCHEMA.read_text())
    defs = sch["$defs"]
    defs["extension"]["enum"] = list(extensions.REGISTRY)
    defs["scheme"]["enum"] = list(schemes.SCHEMES)
    defs["integrator"]["enum"] = list(integrators.REGISTRY)
    defs["model"]["enum"] = sorted({m for s in schemes.SCHEMES.values() for m in s.models})
    defs["scene"]["enum"] = list(SCENES)
    return sch


def _path(parts) -> str:
    out = ""
    for part in parts:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _schema_message(err) -> str:
    """One line naming the config key of a jsonschema ValidationError."""
    key = _path(err.absolute_path)
    join = (lambda name: f"{key}.{name}" if key else str(name))
    if err.validator == "required":
        return f"{join(err.message.split(chr(39))[1])}: missing (a required key)"
    if err.validator == "additionalProperties":
        known = sorted(err.schema.get("properties", {}))
        extra = sorted(set(err.instance) - set(known))
        return f"{join(', '.join(extra))}: unknown key (known: {', '.join(known)})"
    described = err
    while described.parent is not None and list(described.parent.absolute_path) == list(err.absolute_path):
        described = described.parent
    if described.validator in ("anyOf", "oneOf") and described.schema.get("description"):
        return f"{key}: {described.instance!r} is not {described.schema['description']}"
    if err.validator == "enum":
        return f"{key}: {err.instance!r} is not one of {', '.join(map(str, err.validator_value))}"
    return f"{key}: {err.message}"


def validate(config: dict) -> dict:
    """A copy of `config` checked against the schema, with its defaults filled in."""
    import jsonschema

    base = jsonschema.Draft202012Validator

    def with_defaults(validator, properties, instance, sch):
        if isinstance(instance, dict):
            for name, sub in properties.items():
                if "default" in sub and name not in instance:
                    instance[name] = copy.deepcopy(sub["default"])
        yield from base.VALIDATORS["properties"](validator, properties, instance, sch)

    # JSON Schema counts 2.0 as an integer; RunParams does not (a kernel_dim of 2.0 would fail
    # every job): integers are Python ints here
    types = base.TYPE_CHECKER.redefine(
        "integer", lambda checker, instance: isinstance(instance, int) and not isinstance(instance, bool))
    checker = jsonschema.validators.extend(base, {"properties": with_defaults}, type_checker=types)(schema())
    config = copy.deepcopy(config)
    errors = sorted(checker.iter_errors(config), key=lambda e: list(map(str, e.absolute_path)))
    if errors:
        raise ConfigError(f"config error: {_schema_message(errors[0])}")
    return config


# -- sweeps ---------------------------------------------------------------------------------

def sweep(spec: dict, key: str) -> list[tuple[dict, dict]]:
    """Every combination of a sweep's list values: [(fields, labels)], labels the file-name
    text of each field (numbers as fractions, '1-20')."""
    fields = {}
    for name, value in spec.items():
        if name in CASE_KEYS:
            continue
        field = ALIASES.get(name, name)
        if field not in FIELDS:
            fail(f"{key}.{name}", f"not a run option (known: {', '.join(sorted(FIELDS))})")
        fields[field] = value
    lists = [n for n, v in fields.items() if isinstance(v, list) and n != "snapshot_times"]
    out = []
    for combo in itertools.product(*(fields[n] for n in lists)):
        one = dict(fields, **dict(zip(lists, combo)))
        labels = {n: (label(number(v, f"{key}.{n}")) if n in ("h", "hdx") or isinstance(v, (int, float)) and
                      not isinstance(v, bool) else str(v)) for n, v in one.items()}
        out.append((one, labels))
    return out


def params(fields: dict, physics: dict, key: str, keys: dict | None = None) -> RunParams:
    """The RunParams of one run: config physics, then the run's own fields; a bad value (or a
    run past this machine's memory, `params.check_resources`) becomes a ConfigError naming the
    key: `keys` maps a field to its key where that is not `key.field` (a table's hdx)."""
    values = {**physics, **fields}
    if isinstance(values.get("snapshot_times"), list):
        values["snapshot_times"] = tuple(values["snapshot_times"])
    try:
        p = RunParams(**values)
        check_resources(p)
        return p
    except ParameterError as exc:
        name, _, reason = str(exc).partition(":")
        where = key if name not in physics or name in fields else "physics"
        run = " ".join(f"{k}={values[k]}" for k in ("scheme", "extension", "h", "hdx") if k in values)
        fail((keys or {}).get(name, f"{where}.{name}"), f"{reason.strip()} (run {run})")
    except TypeError as exc:
        fail(key, str(exc))


# -- the plan --------------------------------------------------------------------------------

@dataclasses.dataclass
class Job:
    """Several runs in one process: `python -m sphcore batch` writes one file per run."""

    name: str
    runs: list = dataclasses.field(default_factory=list)  # run file paths
    threads: int = 1
    heavy: bool = False  # a particle run of its own: more memory and time, no Slurm group
    kind: str = "column"  # the model kind of its runs (schemes.KINDS): which warm-up it waits for
    priority: int = 0  # Snakemake starts the ready jobs of higher priority first: the long ones

    @property
    def warm(self) -> str:
        """The file its numba warm-up writes (workflow/rules/runs.smk)."""
        return f"results/runs/numba_warmup_{self.kind}.done"

    @property
    def mem_mb(self) -> int:
        return 4000 if self.heavy else 1000

    @property
    def runtime(self) -> int:
        """Minutes a cluster should grant the job."""
        return 120 if self.heavy else 20

    @property
    def group(self) -> str | None:
        """Light jobs share Slurm submissions (the profile's group-components); ignored locally."""
        return None if self.heavy else "runs"

    @property
    def log(self) -> str:
        return f"results/logs/runs/{self.name}.log"

    @property
    def benchmark(self) -> str:
        return f"results/benchmarks/runs/{self.name}.tsv"


@dataclasses.dataclass
class Product:
    """A figure, table or report: the run files it reads, the files it writes, its options."""

    name: str
    kind: str  # figure | table | report
    inputs: list
    outputs: dict
    options: dict
    code: tuple = ("post",)  # whose code hash reruns it
    on_demand: bool = False  # not part of `snakemake all`: made by its own rule (`snakemake -j2 NAME`)

    @property
    def caption(self) -> str:
        return f"workflow/report/{self.name}.rst"


class Plan:
    """Every run file, job and product a config asks for (see the module docstring)."""

    def __init__(self, config: dict):
        self.config = config = validate(config)
        phys = dict(config["physics"])
        self.physics = phys
        self.runs: dict[str, RunParams] = {}
        self.jobs: dict[str, Job] = {}
        self.products: dict[str, Product] = {}
        self._grid()
        self._figures()
        self._tables()
        self._reports()

    # runs -----------------------------------------------------------------------
    def enabled(self, scheme: str) -> bool:
        return scheme not in GRID_SCHEMES or bool(self.config[scheme].get("enabled", True))

    def _add(self, p: RunParams, path: str, job: str, key: str, threads: int = 1, heavy: bool = False,
             grid: bool = False) -> str:
        if path in self.runs and self.runs[path] != p:
            fail(key, f"{path} is asked for twice with different options")
        if path not in self.runs:
            self.runs[path] = p
            kind = schemes.get(p.scheme).model(p.model).kind
            # first the particle-kind jobs (rows, particles, wcsph: the long ones), then the grids'
            # (most products read them), then the cases'
            priority = 2 if kind == "particles" else 1 if grid else 0
            new = Job(re.sub(r"\W", "_", job), threads=threads, heavy=heavy, kind=kind, priority=priority)
            self.jobs.setdefault(job, new).runs.append(path)
        return path

    def grid_path(self, p: RunParams) -> str:
        """results/runs/{scene}/{scheme}/{extension}/{integrator}/h{h}_hdx{hdx}.nc"""
        return (f"results/runs/{p.scene}/{p.scheme}/{p.extension}/{p.integrator}/"
                f"h{label(p.h)}_hdx{label(p.hdx)}.nc")

    def grid_runs(self, spec: dict, key: str, skip_undefined: bool = False, keys: dict | None = None) -> list[str]:
        """The run files of a sweep over the grid's options (physics, the scheme's L1 and model);
        `keys`: the config keys of fields not at `key.field` (see :func:`params`)."""
        out = []
        scheme = spec.get("scheme")
        block = self.config.get(scheme, {}) if scheme in GRID_SCHEMES else {}
        extra = {k: block[k] for k in ("L1", "model") if k in block}
        for fields, _ in sweep(spec, key):
            if skip_undefined and self._undefined(fields):
                continue
            p = params({**extra, **fields}, self.physics, key, keys)
            out.append(self._add(p, self.grid_path(p), f"{p.scheme}_{p.integrator}", key,
                                 int(block.get("threads", 1)), grid=True))
        return out

    @staticmethod
    def _undefined(fields) -> bool:
        scheme = schemes.get(fields["scheme"])
        integ = integrators.get(fields.get("integrator", scheme.default_integrator))
        return schemes.undefined(scheme, extensions.get(fields["extension"]), integ) is not None

    def _grid(self):
        self.grid = {}
        for scheme in GRID_SCHEMES:
            if not self.enabled(scheme):
                continue
            block = self.config[scheme]
            spec = {"scheme": scheme, "extension": block["extensions"], "h": block["h"], "hdx": block["hdx"],
                    "integrator": block.get("integrators", [schemes.get(scheme).default_integrator])}
            self.grid[scheme] = self.grid_runs(spec, scheme, skip_undefined=True)

    def case_runs(self, group: str, cases: dict, defaults: dict, key: str) -> list[tuple[str, dict]]:
        """Report cases: {name pattern: sweep}; each run is results/runs/cases/{group}/{name}.nc,
        its name the pattern formatted with the run's labels ('{extension}_h{h}')."""
        out = []
        for pattern, spec in cases.items():
            if not self.enabled({**defaults, **spec}.get("scheme", "")):
                continue
            for fields, labels in sweep({**defaults, **spec}, f"{key}.{pattern}"):
                try:
                    name = pattern.format(**labels)
                except KeyError as exc:
                    fail(f"{key}.{pattern}", f"the name uses {exc}, which the case does not set")
                p = params(fields, self.physics, f"{key}.{pattern}")
                path = f"results/runs/cases/{group}/{name}.nc"
                if path in self.runs:
                    fail(f"{key}.{pattern}", f"two cases are named {name!r}")
                heavy = p.model in HEAVY_MODELS and p.n_cells * p.n_cells * p.L1 > HEAVY_PARTICLES
                # one job per (report, scheme, model); the particle models' runs take seconds, not
                # milliseconds, so theirs are split by extension as well (both cores busy)
                job = (f"{group}_{name}" if heavy else f"{group}_{p.scheme}_{p.model}_{p.extension}"
                       if p.model in HEAVY_MODELS else f"{group}_{p.scheme}_{p.model}")
                self._add(p, path, job, f"{key}.{pattern}", 2 if heavy else 1, heavy)
                out.append((path, {k: spec[k] for k in CASE_KEYS if k in spec}))
        return out

    # products -----------------------------------------------------------------------
    def _product(self, name, kind, inputs, outputs, options, code=("post",), on_demand=False):
        self.products[name] = Product(name, kind, sorted(set(inputs)), outputs, options, code, on_demand)

    def _figures(self):
        for name, entry in self.config["figures"].items():
            panels = entry["panels"] if "panels" in entry else [entry]
            runs, opts = [], []
            for k, panel in enumerate(panels):
                key = f"figures.{name}" + (f".panels[{k}]" if "panels" in entry else "")
                if not self.enabled(panel["scheme"]):
                    if "panels" in entry:
                        continue
                    fail(f"{key}.scheme", f"{panel['scheme']} runs are disabled ({panel['scheme']}.enabled: false)")
                sel = {k2: v for k2, v in panel.items() if ALIASES.get(k2, k2) in FIELDS}
                runs += self.grid_runs(sel, key)
                opts.append(self._selection_options(panel, key))
            options = {"panels": opts} if "panels" in entry else opts[0]
            self._product(name, "figure", runs, {"pdf": f"results/figures/{name}.pdf",
                                                 "png": f"results/figures/{name}.png"}, options)

    def _selection_options(self, panel: dict, key: str) -> dict:
        """A figure panel's selection as plain values (numbers parsed) plus its plot options."""
        out = {}
        for k, v in panel.items():
            if k in ("h", "hdx", "t_max_plot"):
                out[k] = [number(x, f"{key}.{k}") for x in v] if isinstance(v, list) else number(v, f"{key}.{k}")
            else:
                out[k] = v
        return out

    def _table_runs(self, name: str) -> list[str]:
        """Runs of a table over the grids: per listed scheme, the grid's h at the table's hdx,
        for the table's extensions that the grid has."""
        table = self.config["tables"][name]
        runs = []
        for scheme, hdx in table["hdx"].items():
            if not self.enabled(scheme):
                continue
            grid = self.config[scheme]
            exts = [e for e in table["extensions"] if e in grid["extensions"]]
            if exts:
                runs += self.grid_runs({"scheme": scheme, "extension": exts, "h": table.get("h", grid["h"]),
                                        "hdx": hdx}, f"tables.{name}", keys={"hdx": f"tables.{name}.hdx.{scheme}"})
        return runs

    def _tables(self):
        for name, entry in self.config["tables"].items():
            outputs = {"csv": f"results/tables/{name}.csv", "md": f"results/tables/{name}.md"}
            if name == "laplacian_boundary":
                options = {"extensions_": entry["extensions"], "powers": entry["powers"],
                           "hs": [number(h, f"tables.{name}.h[{i}]") for i, h in enumerate(entry["h"])],
                           "hdx_continuous": number(entry["hdx_continuous"], f"tables.{name}.hdx_continuous"),
                           "hdx_eulerian": number(entry["hdx_eulerian"], f"tables.{name}.hdx_eulerian"),
                           **{k: self.physics[k] for k in ("kernel", "kernel_dim", "support")}}
                for i, h in enumerate(options["hs"]):  # the probes assemble operators: check them too
                    for scheme in ("continuous", "eulerian"):
                        params({"scheme": scheme, "extension": "U0M", "h": h, "hdx": options[f"hdx_{scheme}"]},
                               self.physics, f"tables.{name}.h[{i}]")
                self._product(name, "table", [], outputs, options, code=("sim", "post"))
            else:
                self._product(name, "table", self._table_runs(name), outputs, {})

    def _reports(self):
        reports = self.config.get("reports") or {}
        if not reports:
            return
        for name, entry in reports.items():
            defaults = entry.get("defaults", {})
            if name not in CASE_LISTS and not all(self.enabled({**defaults, **spec}.get("scheme", ""))
                                                  for spec in entry["cases"].values()):
                continue
            cases = self.case_runs(name, entry["cases"], defaults, f"reports.{name}")
            self._product(name, "report", [p for p, _ in cases], self._report_outputs(name),
                          {"cases": {p: meta for p, meta in cases}, **entry.get("options", {})},
                          code=("post", "report"), on_demand=entry.get("on_demand", False))
        # every grid run, and the runs off the lattice of the comparing reports (their seeds averaged;
        # not the hard cases of a list such as stability, each its own odd configuration, nor the
        # runs of the reports made on demand)
        hard_cases = {p for name in CASE_LISTS if name in self.products for p in self.products[name].inputs}
        in_all = {p for pr in self.products.values() if not pr.on_demand for p in pr.inputs}
        runs = [p for scheme in self.grid.values() for p in scheme] + [
            p for p, r in self.runs.items() if r.jitter > 0 and p not in hard_cases and p in in_all]
        self._product("speed_vs_error", "report", runs, self._report_outputs("speed_vs_error"), {},
                      code=("post", "report"))

    @staticmethod
    def _report_outputs(name: str) -> dict:
        """csv + md (the table) and pdf + png (the figure)."""
        return {ext: f"results/reports/{name}.{ext}" for ext in ("csv", "md", "pdf", "png")}

    # what Snakemake needs ------------------------------------------------------------------
    def argv(self, path: str) -> str:
        """The `python -m sphcore run` arguments of one run file (shell-quoted, one string)."""
        return shlex.join(cli.argv(self.runs[path]) + [f"--out={path}"])

    def outputs(self) -> list[str]:
        """Every file `snakemake all` makes: the grid runs and every product's outputs and runs, but
        those of the products made on demand (and the runs only they read)."""
        made = [pr for pr in self.products.values() if not pr.on_demand]
        runs = {p for scheme in self.grid.values() for p in scheme} | {p for pr in made for p in pr.inputs}
        return sorted(runs | {f for pr in made for f in pr.outputs.values()})

    @staticmethod
    def report_outputs(product: Product, report) -> dict:
        """The product's outputs with Snakemake's `report` wrapping the one shown in the HTML
        report (the PNG, else the CSV), captioned by workflow/report/{name}.rst."""
        shown = "png" if "png" in product.outputs else "csv"
        category = {"figure": "Figures", "table": "Tables", "report": "Reports"}[product.kind]
        return {k: report(v, caption=f"../report/{product.name}.rst", category=category) if k == shown else v
                for k, v in product.outputs.items()}


def load(config: dict, basedir=None) -> Plan:
    """The Plan of a config; basedir (the workflow's folder) must be the checkout sphcore is
    imported from, so that the source hashes cover the code the jobs run."""
    if basedir is not None and pathlib.Path(basedir).resolve() != ROOT:
        raise ConfigError(f"config error: sphcore is imported from {ROOT}, not from this workflow's "
                          f"checkout {pathlib.Path(basedir).resolve()}")
    return Plan(config)


def check_runs(plan: Plan, root=".", stream=None) -> list[str]:
    """Move every existing run file of `plan` (under `root`) that is not a complete run file
    (`io.check`: truncated, damaged, a variable missing) aside to NAME.nc.corrupt, with one
    warning line each on `stream` (stderr), so that Snakemake reruns its job instead of taking
    it as up to date. Returns the paths moved. Called by the Snakefile when it is read."""
    import sys

    from . import io

    stream = sys.stderr if stream is None else stream
    moved = []
    for run in plan.runs:
        path = pathlib.Path(root, run)
        if not path.is_file():
            continue
        try:
            io.check(path)
        except io.RunFileError as exc:
            aside = path.with_name(path.name + ".corrupt")
            path.replace(aside)
            print(f"sphcore: warning: {exc}; moved to {aside.name} so that its job reruns", file=stream)
            moved.append(run)
    return moved


def source_hashes() -> dict:
    """SHA-256 (16 hex digits) of the simulation code (every sphcore module but the
    post-processing ones), the post-processing code and the report code."""
    root = ROOT / "sphcore"
    files = sorted(p for p in root.rglob("*.py") if p.name not in PROSE_FILES)

    def digest(paths):
        h = hashlib.sha256()
        for path in paths:
            h.update(path.relative_to(root).as_posix().encode())
            h.update(path.read_bytes())
        return h.hexdigest()[:16]

    post = [p for p in files if p.name in POST_FILES]
    report = [p for p in files if p.relative_to(root).parts[0] == "reports"]
    return {"sim": digest([p for p in files if p not in post and p not in report]), "post": digest(post),
            "report": digest(report)}

