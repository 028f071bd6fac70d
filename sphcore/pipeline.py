r"""The pipeline's logic (docs/pipeline.md): config -> RunParams -> run files -> jobs, and the products.

The Snakefile and ``workflow/rules/*.smk`` only turn a :class:`Plan` into rules:

- :func:`load` validates the config against the JSON schema (filling in its
  defaults; the scheme, extension and integrator choices come from sphcore's
  registries), expands every sweep into RunParams and checks each of them,
  naming the config key of the first bad value (:class:`ConfigError`), before
  any job runs;
- a config names its *experiment*: every path it makes lies under
  ``results/{experiment}/`` (:attr:`Plan.root`), and the experiment of
  config.yaml (the paper's) is only ever written by a config that makes the
  same runs and products;
- :attr:`Plan.runs` maps each run file to its RunParams; the path carries a key
  of the parameters (:func:`sphcore.io.run_key`), so two runs of other
  parameters never share a path;
- :func:`check_runs` finds the runs that must be made (missing, damaged, made
  by other simulation code, holding another run), and :meth:`Plan.jobs` groups
  those into jobs, each one process (``python -m sphcore batch``) writing one
  netCDF file per run: a run already made is never made again;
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
import itertools
import json
import math
import os
import pathlib
import pickle
import re
import shlex
import string

import psutil

from . import cli, driver, extensions, integrators, io, schemes, sources
from .io import label
from .params import SCENES, Estimate, ParameterError, RunParams, check_resources, parse_number

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "workflow" / "schemas" / "config.schema.yaml"
BASE_CONFIG = "config.yaml"  # the workflow's own config, the paper's experiment
RESULTS = "results"  # every experiment's folder is results/{experiment}
#: the committed folders of results/ that are no experiment (tests/test_pipeline.py keeps this the
#: list of them): a config may not name its experiment after one (the paper's is config.yaml's)
RESERVED = {"reports": "the committed reports of the benchmarks"}
GRID_SCHEMES = ("continuous", "eulerian", "lagrangian")
#: sweep keys that are not RunParams fields: plural aliases, case metadata
ALIASES = {"extensions": "extension", "integrators": "integrator"}
CASE_KEYS = ("expect", "measure", "label")
#: reports that write a second report of their own runs: the sec. VII answer of the claims matrix
ANSWERS = {"lagrangian_claims": "lagrangian_answer", "lagrangian_claims_full": "lagrangian_answer_full"}
#: run options the plan turns into RunParams fields: t_max_modes, the end in slowest-mode time
#: constants, becomes t_max (s) of the config's physics (:func:`params`)
PLAN_FIELDS = {"t_max_modes"}
FIELDS = {f.name for f in dataclasses.fields(RunParams)}
#: the run options that are numbers, which the config may write as fractions ("1/1000"): a case name
#: labels them as it labels h ('1-1000'), whichever way they are written
NUMBERS = {f.name for f in dataclasses.fields(RunParams) if f.type == "float"} | PLAN_FIELDS
#: a particle run of more than this many particles is a job of its own, with two threads
HEAVY_MODELS, HEAVY_PARTICLES = ("particles", "wcsph"), 5000
#: reports that are lists of independent cases: a disabled scheme takes its
#: cases out; every other report compares its cases and is not made without one of its schemes
CASE_LISTS = ("stability",)
#: the names of experiments and cases: file names that stay in their folder
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*\Z")
NAME_RULE = "letters, digits, '_', '-' and '.', starting with a letter or a digit"
#: a Slurm job asks for this many times the estimated seconds of its runs, plus the margin
#: (minutes: the process start, the imports and numba's cache loads; the estimate is good to 2x)
RUNTIME_FACTOR, RUNTIME_MARGIN_MIN = 2.0, 5
RUN_RULE = "runs_"  # a job's rule is named RUN_RULE + its name


#: the longest path (bytes, the working directory's included) the pipeline makes: PATH_MAX on Linux
PATH_MAX = 4096


class ConfigError(ValueError):
    """A bad config value; the message is 'config error: <key>: <reason>' on one line."""


def fail(key: str, reason: str):
    raise ConfigError(f"config error: {key}: {reason}")


# -- numbers and names -----------------------------------------------------------------

def number(value, key: str) -> float:
    try:
        return parse_number(value, key)
    except ParameterError as exc:
        raise ConfigError(f"config error: {exc}") from None


def check_name(text, key: str, what: str) -> str:
    """`text` if it is a NAME (a file name that stays in its folder), else a ConfigError."""
    if not isinstance(text, str) or not NAME.match(text):
        fail(key, f"{what} {text!r} may hold only {NAME_RULE}")
    return text


def case_name(pattern: str, labels: dict, key: str) -> str:
    """A case's file name: its `pattern` with each ``{field}`` replaced by the run's label of that
    field ('{extension}_h{h}' -> 'ASM_h1-20'); the pattern and the name must be NAMEs."""
    try:
        parts = list(string.Formatter().parse(pattern))
    except ValueError as exc:
        fail(key, f"case name {pattern!r} is not a name with {{field}} placeholders ({exc})")
    literal = "".join(text for text, *_ in parts)
    if re.search(r"[^A-Za-z0-9_.-]", literal):
        fail(key, f"case name {pattern!r} may hold only {NAME_RULE}, and {{field}} placeholders")
    fields = [(field, conversion, spec) for _, field, spec, conversion in parts if field is not None]
    for field, conversion, spec in fields:
        if not field or conversion or spec or field not in labels:
            what = f"{{{field}}}" if field else "{}"
            fail(key, f"case name {pattern!r}: {what} is not a run option the case sets "
                      f"(placeholders: {', '.join(f'{{{n}}}' for n in sorted(labels))})")
    return check_name("".join(text + (labels[field] if field is not None else "") for text, field, _, _ in parts),
                      key, "case name")


def check_length(path: str, key: str, name_max: int) -> str:
    """`path` (relative to the working directory) if each of its names fits `name_max` bytes (the
    file system's, `io.longest_name`) and the whole, from the root, PATH_MAX; else a ConfigError
    naming `key`: found when the config is read, not by the job that would write it."""
    def cut(text):
        return text if len(text) <= 60 else f"{text[:30]}...{text[-20:]}"

    for part in path.split("/"):
        size = len(os.fsencode(part))
        if size > name_max:
            fail(key, f"makes the file name '{cut(part)}', {size} bytes long, more than the {name_max} a name may "
                      "have here; shorten it")
    size = len(os.fsencode(os.path.abspath(path)))
    if size >= PATH_MAX:
        fail(key, f"makes the path '{cut(path)}', {size} bytes long from {cut(os.getcwd())}, more than the "
                  f"{PATH_MAX - 1} a path may have; shorten it")
    return path


# -- schema ---------------------------------------------------------------------------

def read_yaml(path) -> dict:
    """A YAML file's contents, as yaml.safe_load reads them (with libyaml's loader where PyYAML
    has it: the same types, read several times faster)."""
    import yaml

    return yaml.load(pathlib.Path(path).read_text(), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))


def config_reader(original):
    """Snakemake's reader of config files (``snakemake.common.configfile._load_configfile``: JSON, else
    YAML through yte on PyYAML's pure-Python loader, 0.27 s for config.yaml) made faster for a YAML
    file without yte templating: libyaml's safe loader (as in :func:`read_yaml`) reads it into the same
    mapping in 13 ms. A JSON file (read first, as Snakemake does), a yte template (``__use_yte__``),
    a file libyaml's safe loader refuses (a Python tag, bad YAML) and anything not a path are read
    by `original`, as before."""
    import collections

    def read(configpath_or_obj, filetype="Config"):
        if isinstance(configpath_or_obj, (str, pathlib.Path)):
            try:
                text = pathlib.Path(configpath_or_obj).read_text(encoding="utf-8")
            except (OSError, UnicodeDecodeError):
                return original(configpath_or_obj, filetype)
            try:
                return json.loads(text, object_pairs_hook=collections.OrderedDict)
            except ValueError:
                pass
            import yaml

            try:
                value = yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
            except yaml.YAMLError:
                value = None
            if isinstance(value, dict) and "__use_yte__" not in value:
                return value
        return original(configpath_or_obj, filetype)

    return read


def schema() -> dict:
    """The config schema with the registries' choices filled in."""
    sch = read_yaml(SCHEMA)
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
        missing = err.message.split(chr(39))[1]
        described = err.schema.get("properties", {}).get(missing, {}).get("description")
        return f"{join(missing)}: missing (a required key{f': {described}' if described else ''})"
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
    if err.validator == "pattern" and err.schema.get("description"):
        return f"{key}: {err.instance!r} is not {err.schema['description']}"
    return f"{key}: {err.message}"


#: the most values a config may hold with its YAML aliases expanded (config.yaml holds about
#: 1850): nested aliases grow a config exponentially (8 levels of 9 make 4e7 values)
MAX_CONFIG_VALUES = 200_000


def expanded_size(value, key: str = "config", memo: dict | None = None, open_: set | None = None) -> int:
    """How many values `value` holds with every YAML alias expanded, counted once per shared
    object (linear in the file); a ConfigError for an alias that contains itself."""
    memo = {} if memo is None else memo
    open_ = set() if open_ is None else open_
    if not isinstance(value, (dict, list, tuple)):
        return 1
    if id(value) in open_:
        fail(key, "a YAML alias contains itself")
    if id(value) not in memo:
        open_.add(id(value))
        items = value.items() if isinstance(value, dict) else enumerate(value)
        memo[id(value)] = 1 + sum(expanded_size(v, f"{key}.{k}", memo, open_) for k, v in items)
        open_.discard(id(value))
    return memo[id(value)]


def plugins(config: dict) -> dict:
    """{name: module} of a config's ``extensions`` (its plug-ins, docs/extensions.md), as written:
    `extensions.load_plugin` reads a relative .py path from the working directory, else from the
    checkout, in this process and in every job. ConfigError for a value that is no mapping of names
    to text."""
    given = config.get("extensions", {}) if isinstance(config, dict) else {}
    if not isinstance(given, dict):
        fail("extensions", f"{given!r} is not a mapping of NAME: module")
    for name, module in given.items():
        if not isinstance(module, str) or not module.strip():
            fail(f"extensions.{name}", f"{module!r} is not a module name or a .py path")
    return dict(given)


def load_plugins(config: dict) -> None:
    """Register a config's plug-ins (:func:`plugins`): ConfigError naming the bad one, before any job."""
    for name, module in plugins(config).items():
        try:
            extensions.load_plugin(str(name), module)
        except ValueError as exc:
            fail(f"extensions.{name}", str(exc))


def check_size(config: dict) -> None:
    """ConfigError when `config` holds more than MAX_CONFIG_VALUES values with its aliases expanded."""
    size = expanded_size(config)
    if size > MAX_CONFIG_VALUES:
        raise ConfigError(f"config error: the config holds {size:.3g} values with its YAML aliases expanded, more "
                          f"than {MAX_CONFIG_VALUES} (aliases nested in aliases?)")


def validate(config: dict) -> dict:
    """A copy of `config` checked against the schema, with its defaults filled in; its plug-ins
    (``extensions``) are loaded first, so that its sweeps may name them."""
    import jsonschema

    load_plugins(config)
    check_size(config)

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


def canonical(value):
    """`value` with every mapping's keys sorted: equal options in another key order compare and
    print the same (Snakemake compares a job's params by their repr)."""
    if isinstance(value, dict):
        return {k: canonical(value[k]) for k in sorted(value, key=str)}
    if isinstance(value, (list, tuple)):
        return type(value)(canonical(v) for v in value)
    return value


def in_registry_order(names, registry) -> list:
    """`names` in the order of `registry`: a product draws its extensions (integrators) in one
    order, so that the config's lists in another order change none of its options."""
    order = list(registry)
    return sorted(names, key=order.index)


def first_difference(a, b, key: str = "") -> str | None:
    """The first key at which two configs differ, with both values, or None when they are equal."""
    if isinstance(a, dict) and isinstance(b, dict):
        for name in sorted(set(a) | set(b), key=str):
            where = f"{key}.{name}" if key else str(name)
            if name not in a or name not in b:
                return f"{where} ({'absent' if name not in a else 'set'} here, "\
                       f"{'absent' if name not in b else 'set'} in {BASE_CONFIG})"
            found = first_difference(a[name], b[name], where)
            if found:
                return found
        return None
    return None if a == b else f"{key} ({a!r} here, {b!r} in {BASE_CONFIG})"


# -- sweeps ---------------------------------------------------------------------------------

def sweep(spec: dict, key: str) -> list[tuple[dict, dict]]:
    """Every combination of a sweep's list values: [(fields, labels)], labels the file-name
    text of each field (numbers as fractions, '1-20')."""
    fields = {}
    for name, value in spec.items():
        if name in CASE_KEYS:
            continue
        field = ALIASES.get(name, name)
        if field not in FIELDS | PLAN_FIELDS:
            fail(f"{key}.{name}", f"not a run option (known: {', '.join(sorted(FIELDS | PLAN_FIELDS))})")
        fields[field] = value
    lists = [n for n, v in fields.items() if isinstance(v, list) and n != "snapshot_times"]
    out = []
    for combo in itertools.product(*(fields[n] for n in lists)):
        one = dict(fields, **dict(zip(lists, combo)))
        labels = {n: (label(number(v, f"{key}.{n}")) if n in NUMBERS or isinstance(v, (int, float)) and
                      not isinstance(v, bool) else str(v)) for n, v in one.items()}
        out.append((one, labels))
    return out


def params(fields: dict, physics: dict, key: str, keys: dict | None = None,
           available: float | None = None) -> tuple[RunParams, Estimate]:
    """(the RunParams of one run, what it costs): config physics, then the run's own
    fields; a bad value (or a run past this machine's memory, `available` bytes or psutil's,
    `params.check_resources`) becomes a ConfigError naming the key: `keys` maps a field to its
    key where that is not `key.field`."""
    values = {**physics, **fields}
    if "t_max_modes" in values:  # the run's end in slowest-mode time constants: the physics sets t_max
        if "t_max" in fields:
            fail(f"{key}.t_max_modes", "give t_max (s) or t_max_modes, not both")
        modes = number(values.pop("t_max_modes"), f"{key}.t_max_modes")
        values["t_max"] = modes * driver.mode_time(number(values["rho"], "physics.rho"),
                                                   number(values["mu"], "physics.mu"))
    if isinstance(values.get("snapshot_times"), list):
        values["snapshot_times"] = tuple(values["snapshot_times"])
    try:
        p = RunParams(**values)
        return p, check_resources(p, available)
    except ParameterError as exc:
        name, _, reason = str(exc).partition(":")
        where = key if name not in physics or name in fields else "physics"
        run = " ".join(f"{k}={values[k]}" for k in ("scheme", "extension", "h", "hdx") if k in values)
        fail((keys or {}).get(name, f"{where}.{name}"), f"{reason.strip()} (run {run})")
    except TypeError as exc:
        fail(key, str(exc))


# -- the plan --------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class Placement:
    """Which job a run belongs to (the same whichever runs are made with it), and what it costs."""

    job: str
    threads: int = 1
    heavy: bool = False  # a particle run of its own: more memory and time, no Slurm group
    kind: str = "column"  # the model kind (schemes.KINDS): which numba warm-up it waits for
    priority: int = 0  # Snakemake starts the ready jobs of higher priority first (set by `Plan._prioritise`)
    seconds: float = 0.0  # params.estimate: at most this long (a run that converges stops sooner)
    memory: float = 0.0  # bytes, params.estimate


@dataclasses.dataclass
class Job:
    """Several runs in one process: `python -m sphcore batch` writes one file per run."""

    name: str
    root: str  # the experiment's folder
    runs: list = dataclasses.field(default_factory=list)  # run file paths
    threads: int = 1
    heavy: bool = False
    kind: str = "column"
    priority: int = 0
    seconds: float = 0.0
    memory: float = 0.0
    remake: bool = False  # some of its runs' files exist but must be made again (see `check_runs`)

    @property
    def rule(self) -> str:
        """Its rule's name (workflow/rules/runs.smk)."""
        return RUN_RULE + self.name

    @property
    def warm(self) -> str:
        """The file its numba warm-up writes (workflow/rules/runs.smk)."""
        return f"{self.root}/runs/.numba_warmup_{self.kind}.done"

    @property
    def mem_mb(self) -> int:
        """MB a cluster should grant: 1.5 times the largest estimate of its runs, at least 1000."""
        return max(1000, math.ceil(1.5 * self.memory / 2 ** 20))

    @property
    def runtime(self) -> int:
        """Minutes a cluster should grant: RUNTIME_FACTOR times the estimated seconds, plus the margin."""
        return math.ceil(RUNTIME_FACTOR * self.seconds / 60) + RUNTIME_MARGIN_MIN

    @property
    def group(self) -> str | None:
        """Light jobs share Slurm submissions (the profile's group-components); ignored locally."""
        return None if self.heavy else "runs"

    @property
    def log(self) -> str:
        return f"{self.root}/logs/runs/{self.name}.log"

    @property
    def benchmark(self) -> str:
        return f"{self.root}/benchmarks/runs/{self.name}.tsv"

    def describe(self) -> str:
        """One line for the terminal: how many runs, on how many threads, logged where."""
        threads = f" on {self.threads} threads" if self.threads > 1 else ""
        return f"{self.rule}: {len(self.runs)} run{'s' if len(self.runs) != 1 else ''}{threads}, log {self.log}"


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
    provenance: str = ""  # the file recording the commit and sources that made it (not committed)

    @property
    def caption(self) -> str:
        return f"workflow/report/{self.name}.rst"

    def labels(self) -> dict:
        """How the HTML report lists it: a figure by its number and what it draws, the others by name."""
        if self.kind != "figure":
            return {self.kind: self.name.replace("_", " ")}
        panels = self.options.get("panels", [self.options])
        extensions = [e for p in panels for e in ([p["extension"]] if "extension" in p else p.get("extensions", []))]
        return {"figure": f"Fig. {int(self.name.removeprefix('fig')):2d}",  # ' 6' sorts before '10'
                "scheme": ", ".join(dict.fromkeys(p["scheme"] for p in panels)),
                "extension": ", ".join(dict.fromkeys(extensions))}

    def describe(self) -> str:
        """One line for the terminal: what it reads and writes."""
        files = list(self.outputs.values())
        stem = files[0].rsplit(".", 1)[0]
        kinds = ", .".join(f.rsplit(".", 1)[1] for f in files)
        return f"{self.name}: {len(self.inputs)} run files -> {stem}.{kinds}"


class Plan:
    """Every run file, job and product a config asks for (see the module docstring)."""

    def __init__(self, config: dict):
        self.config = config = validate(config)
        self.experiment = check_name(config["experiment"], "experiment", "experiment name")
        if self.experiment.casefold() in RESERVED:
            reserved = self.experiment.casefold()
            fail("experiment", f"{self.experiment!r} is reserved: {RESULTS}/{reserved}/ holds {RESERVED[reserved]}; "
                               "name another experiment")
        self.root = f"{RESULTS}/{self.experiment}"
        self.name_max = io.longest_name(".")  # every path the plan makes is checked against it (check_length)
        check_length(self.manifest, "experiment", self.name_max)
        self.base_experiment = None  # config.yaml's, the paper's (set by `load`)
        self.physics = {k: number(v, f"physics.{k}") if k in NUMBERS else v for k, v in config["physics"].items()}
        self.runs: dict[str, RunParams] = {}
        self.origin: dict[str, tuple[str, str]] = {}  # path -> (study, case): "grid" or the report's name
        self.placement: dict[str, Placement] = {}
        self.products: dict[str, Product] = {}
        self.available = psutil.virtual_memory().available  # the memory every run is held against
        self.key = self.look_record = None  # set by `load` with a cache: check_runs keeps its look record
        self._manifest = None
        self._grid()
        self._figures()
        self._tables()
        self._reports()
        self._prioritise()

    # runs -----------------------------------------------------------------------
    def enabled(self, scheme: str) -> bool:
        return scheme not in GRID_SCHEMES or bool(self.config[scheme].get("enabled", True))

    def _add(self, p: RunParams, cost: Estimate, path: str, job: str, key: str, study: str, case: str = "",
             threads: int = 1, heavy: bool = False) -> str:
        if path in self.runs and self.runs[path] != p:
            fail(key, f"{path} is asked for twice with different options")
        if not pathlib.PurePosixPath(path).is_relative_to(f"{self.root}/runs") or ".." in path.split("/"):
            fail(key, f"{path} would lie outside the experiment's folder {self.root}/runs")
        if path not in self.runs:
            job = re.sub(r"\W", "_", job)
            for made in (path, Job(job, self.root).log, Job(job, self.root).benchmark):
                check_length(made, key, self.name_max)
            self.runs[path] = p
            self.origin[path] = (study, case)
            kind = schemes.get(p.scheme).model(p.model).kind
            self.placement[path] = Placement(job, threads, heavy, kind, seconds=cost.seconds, memory=cost.memory)
        return path

    def grid_path(self, p: RunParams) -> str:
        """{root}/runs/grid/{scheme}/{extension}/{integrator}/h{h}_hdx{hdx}_{key}.nc"""
        return (f"{self.root}/runs/grid/{p.scheme}/{p.extension}/{p.integrator}/"
                f"h{label(p.h)}_hdx{label(p.hdx)}_{io.run_key(p)}.nc")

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
            p, cost = params({**extra, **fields}, self.physics, key, keys, self.available)
            out.append(self._add(p, cost, self.grid_path(p), f"{p.scheme}_{p.integrator}", key, "grid",
                                 threads=int(block.get("threads", 1))))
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
        """Report cases: {name pattern: sweep}; each run is {root}/runs/cases/{group}/{name}_{key}.nc,
        its name the pattern formatted with the run's labels ('{extension}_h{h}', :func:`case_name`)."""
        out = []
        names = set()
        for pattern, spec in cases.items():
            if not self.enabled({**defaults, **spec}.get("scheme", "")):
                continue
            for fields, labels in sweep({**defaults, **spec}, f"{key}.{pattern}"):
                name = case_name(pattern, labels, f"{key}.{pattern}")
                if name in names:
                    fail(f"{key}.{pattern}", f"two cases are named {name!r}")
                names.add(name)
                p, cost = params(fields, self.physics, f"{key}.{pattern}", available=self.available)
                path = f"{self.root}/runs/cases/{group}/{name}_{io.run_key(p)}.nc"
                heavy = p.model in HEAVY_MODELS and p.n_cells * p.n_cells * p.L1 > HEAVY_PARTICLES
                # one job per (report, scheme, model); the particle models' runs take seconds, not
                # milliseconds, so theirs are split by extension as well (both cores busy)
                job = (f"{group}_{name}" if heavy else f"{group}_{p.scheme}_{p.model}_{p.extension}"
                       if p.model in HEAVY_MODELS else f"{group}_{p.scheme}_{p.model}")
                self._add(p, cost, path, job, f"{key}.{pattern}", group, name, 2 if heavy else 1, heavy)
                out.append((path, {"name": name, **{k: spec[k] for k in CASE_KEYS if k in spec}}))
        return out

    def _prioritise(self):
        """Each run's priority, once every run is placed: 2 for the particle-kind runs (rows,
        particles, wcsph: the long ones); 1 for the grid's (most products read them) and for the
        column runs of a study that also holds particle-kind runs (its reports wait for the long
        jobs anyway, and a column job of seconds started after every other job held them back:
        the sec. VII claims report, the pipeline's longest product, started 80 s after its last
        particle job had ended); 0 for the other cases'."""
        first = {"grid"} | {self.origin[path][0] for path, where in self.placement.items() if where.kind == "particles"}
        for path, where in self.placement.items():
            level = 2 if where.kind == "particles" else 1 if self.origin[path][0] in first else 0
            self.placement[path] = dataclasses.replace(where, priority=level)

    def jobs(self, pending: dict | None = None) -> dict[str, Job]:
        """The jobs that make the runs of `pending` ({run: why it must be made}, :func:`check_runs`;
        every run of the plan by default): each run goes to the job of its placement, whichever
        other runs are made with it; a job some of whose files exist (damaged, made by other code)
        is marked `remake`."""
        out: dict[str, Job] = {}
        for path in sorted(self.runs if pending is None else pending):
            where = self.placement[path]
            job = out.setdefault(where.job, Job(where.job, self.root, threads=where.threads, heavy=where.heavy,
                                                kind=where.kind, priority=where.priority))
            job.runs.append(path)
            job.seconds += where.seconds
            job.memory = max(job.memory, where.memory)
            job.remake |= pending is not None and pending[path] != MISSING
        return out

    # products -----------------------------------------------------------------------
    def _product(self, name, kind, inputs, outputs, options, code=("post",), on_demand=False):
        for path in (*outputs.values(), f"{self.root}/provenance/{name}.json"):
            check_length(path, "experiment", self.name_max)  # the product's names are sphcore's own
        self.products[name] = Product(name, kind, sorted(set(inputs)), outputs, canonical(options), code, on_demand,
                                      f"{self.root}/provenance/{name}.json")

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
            self._product(name, "figure", runs, {"pdf": f"{self.root}/figures/{name}.pdf",
                                                 "png": f"{self.root}/figures/{name}.png"}, options)

    def _selection_options(self, panel: dict, key: str) -> dict:
        """A figure panel's selection as plain values (numbers parsed; a list of h or h/dx sorted:
        it selects runs, whose order the figure sets; extensions and integrators in the registries'
        order, in which the figure draws them) plus its plot options."""
        out = {}
        for k, v in panel.items():
            if k in ("h", "hdx", "t_max_plot"):
                out[k] = sorted(number(x, f"{key}.{k}") for x in v) if isinstance(v, list) else number(v, f"{key}.{k}")
            elif k in ("extensions", "integrators"):  # drawn in the registry's order, whichever the config's
                out[k] = in_registry_order(v, extensions.REGISTRY if k == "extensions" else integrators.REGISTRY)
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
            outputs = {"csv": f"{self.root}/tables/{name}.csv", "md": f"{self.root}/tables/{name}.md"}
            if name == "laplacian_boundary":
                hs = [number(h, f"tables.{name}.h[{i}]") for i, h in enumerate(entry["h"])]
                options = {"extensions_": in_registry_order(entry["extensions"], extensions.REGISTRY),
                           "powers": sorted(entry["powers"]), "hs": sorted(hs, reverse=True),  # coarse to fine
                           "hdx_continuous": number(entry["hdx_continuous"], f"tables.{name}.hdx_continuous"),
                           "hdx_eulerian": number(entry["hdx_eulerian"], f"tables.{name}.hdx_eulerian"),
                           **{k: self.physics[k] for k in ("kernel", "kernel_dim", "support")}}
                for i, h in enumerate(options["hs"]):  # the probes assemble operators: check them too
                    for scheme in ("continuous", "eulerian"):
                        params({"scheme": scheme, "extension": "U0M", "h": h, "hdx": options[f"hdx_{scheme}"]},
                               self.physics, f"tables.{name}.h[{i}]", available=self.available)
                self._product(name, "table", [], outputs, options, code=("sim", "post"))
            else:
                self._product(name, "table", self._table_runs(name), outputs, {})

    def _reports(self):
        reports = self.config.get("reports") or {}
        for name, entry in reports.items():
            defaults = entry.get("defaults", {})
            if name not in CASE_LISTS and not all(self.enabled({**defaults, **spec}.get("scheme", ""))
                                                  for spec in entry["cases"].values()):
                continue
            cases = self.case_runs(name, entry["cases"], defaults, f"reports.{name}")
            outputs = self._report_outputs(name)
            if name in ANSWERS:  # the claims matrix also tells its answer one change at a time
                outputs |= {f"answer_{k}": v for k, v in self._report_outputs(ANSWERS[name]).items()}
            self._product(name, "report", [p for p, _ in cases], outputs,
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

    def _report_outputs(self, name: str) -> dict:
        """csv + md (the table) and pdf + png (the figure)."""
        return {ext: f"{self.root}/reports/{name}.{ext}" for ext in ("csv", "md", "pdf", "png")}

    # the manifest: which files this config makes -------------------------------------------
    @property
    def manifest(self) -> str:
        """The experiment's manifest (`sphcore.io.read_manifest`): every run file of the plan."""
        return f"{self.root}/runs/{io.MANIFEST}"

    def manifest_text(self) -> str:
        """The manifest's text (made once: the cached plan keeps it)."""
        if self._manifest is None:
            folder = pathlib.PurePosixPath(self.manifest).parent
            self._manifest = io.manifest_text((str(pathlib.PurePosixPath(path).relative_to(folder)), self.experiment,
                                               *origin, io.recorded_key(self.runs[path]))
                                              for path, origin in self.origin.items())
        return self._manifest

    def same_as(self, other: "Plan") -> bool:
        """True when both plans make the same runs and the same products from them."""
        return self.runs == other.runs and self.products == other.products

    # what Snakemake needs ------------------------------------------------------------------
    def argv(self, path: str) -> str:
        """The `python -m sphcore run` arguments of one run file (shell-quoted, one string)."""
        return shlex.join(cli.argv(self.runs[path]) + [f"--out={path}"])

    def argvs(self, paths):
        """A Snakemake params function: the `argv` of each of `paths`, made only for a job that
        Snakemake puts in its DAG (a look at a complete tree never builds the command lines of the
        runs it does not need)."""
        return lambda wildcards: [self.argv(path) for path in paths]

    def outputs(self) -> list[str]:
        """Every file `snakemake all` makes: the grid runs, the manifest and every product's outputs
        and runs, but those of the products made on demand (and the runs only they read)."""
        made = [pr for pr in self.products.values() if not pr.on_demand]
        runs = {p for scheme in self.grid.values() for p in scheme} | {p for pr in made for p in pr.inputs}
        return sorted(runs | {self.manifest} | {f for pr in made for f in pr.outputs.values()})

    def targets(self, pending) -> list[str]:
        """The inputs of the rule `all`: :meth:`outputs` but the run files made already that a
        product among them reads (its rule names them, and Snakemake need not look at them twice).
        The runs of `pending` (:func:`check_runs`) stay: Snakemake makes a missing input of a
        product whose files are up to date only when a target asks for it."""
        read = {p for pr in self.products.values() if not pr.on_demand for p in pr.inputs}
        return [f for f in self.outputs() if f not in read or f in pending]

    def made_by_all(self) -> tuple[list[str], list[Product]]:
        """The run files and the products `snakemake all` makes (docs/pipeline.md#what-all-makes):
        each distinct run file of :meth:`outputs` once, and every product not made on demand. The
        manifest lists every run of the plan, those only the on-demand products read too."""
        outputs = set(self.outputs())
        return [p for p in self.runs if p in outputs], [pr for pr in self.products.values() if not pr.on_demand]

    def counts(self) -> str:
        """What `snakemake all` makes, in the words its terminal line and the docs' quotes share:
        '1469 run files and 25 figures, tables and reports', with what is left to be made on demand."""
        runs, products = self.made_by_all()
        text = f"{len(runs)} run files and {len(products)} figures, tables and reports"
        on_demand = [pr.name for pr in self.products.values() if pr.on_demand]
        if on_demand:
            more = len(set(self.runs) - set(runs))
            text += f" ({', '.join(on_demand)} on demand: {more} run files more)"
        return text

    @staticmethod
    def report_outputs(product: Product, report) -> dict:
        """The product's outputs with Snakemake's `report` wrapping the one shown in the HTML
        report (the PNG, else the CSV), captioned by workflow/report/{name}.rst."""
        shown = "png" if "png" in product.outputs else "csv"
        category = {"figure": "Figures of the paper", "table": "Tables", "report": "Beyond the paper"}[product.kind]
        return {k: report(v, caption=f"../report/{product.name}.rst", category=category, labels=product.labels())
                if k == shown else v for k, v in product.outputs.items()}


def standalone(overrides: dict) -> bool:
    """Whether the --configfile configs stand without config.yaml (`standalone: true`): what
    --replace-workflow-config does, which Snakemake does not pass on to a cluster's job steps."""
    value = overrides.get("standalone", False)
    if not isinstance(value, bool):
        fail("standalone", f"{value!r} is not true or false")
    return value


def load(config: dict, basedir=None, cache=None) -> Plan:
    """The Plan of a config; basedir (the workflow's folder) must be the checkout sphcore is
    imported from, so that the source hashes cover the code the jobs run. The experiment of
    the workflow's config.yaml is refused to a config that makes other runs or products.

    With `cache` (a folder), the plan is kept there under :func:`plan_key` and read back by the
    next call whose key is the same (:func:`cached_plan`; docs/pipeline.md, "A look that does
    nothing"): the same Plan, none of its checks done again."""
    base_dir = ROOT if basedir is None else pathlib.Path(basedir).resolve()
    if base_dir != ROOT:
        raise ConfigError(f"config error: sphcore is imported from {ROOT}, not from this workflow's "
                          f"checkout {base_dir}")
    if cache is None:
        return _load(config, base_dir)
    key = plan_key(config, base_dir)
    name = config.get("experiment")
    path = pathlib.Path(cache, f"plan-{name}.pickle") if isinstance(name, str) and NAME.match(name) else None
    plan = cached_plan(path, key) if path else None
    if plan is None:
        plan = _load(config, base_dir)
        plan.manifest_text()  # kept with the plan: a look does not write it again
        if path:
            io.write_cache(path, pickle.dumps((key, plan), protocol=pickle.HIGHEST_PROTOCOL))
    plan.key, plan.look_record = key, pathlib.Path(cache, f"look-{plan.experiment}.json").resolve()
    return plan


def _load(config: dict, base_dir: pathlib.Path) -> Plan:
    plan = Plan(config)
    base_config = read_yaml(base_dir / BASE_CONFIG)
    plan.base_experiment = paper = base_config.get("experiment")
    if plan.experiment != paper and plan.experiment.casefold() == str(paper).casefold():
        fail("experiment", f"{plan.experiment!r} differs from {paper!r}, the experiment of {BASE_CONFIG}, only in "
                           "case (one folder where names ignore case): name another experiment")
    if plan.experiment == paper and plan.config != validate(base_config):
        base = Plan(base_config)
        if not plan.same_as(base):
            fail("experiment", f"{plan.experiment!r} is the experiment of {BASE_CONFIG}, and this config makes other "
                               f"runs or products than it does ({first_difference(plan.config, base.config)}): "
                               f"name its own experiment (experiment: NAME) to write {RESULTS}/NAME instead")
    return plan


# -- the cached plan: a look that does nothing builds none (docs/pipeline.md) ------------------

#: where the Snakefile keeps each experiment's plan and look record, in Snakemake's own folder of
#: the working directory (a cache: deleting it costs one plan and one reading of each run file)
CACHE = ".snakemake/sphcore"
#: what a cached plan is, in :func:`plan_key`: a sphcore that pickles another Plan changes it
CACHE_FORMAT = 1


def plan_key(config: dict, base_dir: pathlib.Path) -> str:
    """SHA-256 of everything a Plan of `config` is made from, beside the config itself (its repr:
    every key, value, type and order): every sphcore source (`sources.everything`, the cost
    estimate's included), the config schema and config.yaml's bytes, the extensions registered
    (the built-in ones, the installed and the config's plug-ins with their coefficients: the
    config's are loaded here, ConfigError naming a bad one), the Python, jsonschema and PyYAML
    versions, the checkout and the working directory (the lengths `check_length` checks) and its
    file system. Not in it: the memory free now (a look that makes runs plans afresh, the
    Snakefile)."""
    import hashlib
    import importlib.metadata
    import sys

    load_plugins(config)
    check_size(config)
    parts = (CACHE_FORMAT, sys.version, sources.everything(), *(hashlib.sha256(p.read_bytes()).hexdigest() for p in
             (SCHEMA, base_dir / BASE_CONFIG)), [repr(e) for e in extensions.REGISTRY.values()],
             [importlib.metadata.version(n) for n in ("jsonschema", "PyYAML")], str(ROOT), os.getcwd(),
             os.stat(".").st_dev, repr(config))
    return hashlib.sha256(repr(parts).encode()).hexdigest()


def cached_plan(path: pathlib.Path, key: str) -> Plan | None:
    """The Plan kept in `path` under `key`; None when there is none, it was kept under another
    key, or it cannot be read (cut short, damaged, of classes no longer there): then it is built."""
    try:
        with open(path, "rb") as f:
            kept, plan = pickle.load(f)
        return plan if kept == key and isinstance(plan, Plan) else None
    except Exception:  # noqa: BLE001  (any damage: a pickle cut short raises almost anything)
        return None


def short_of_memory(plan: Plan, pending) -> bool:
    """True when `plan` came from the cache (:func:`load`) and a run of `pending` needs more memory
    than this machine has free now (its Placement's estimate): a plan built now refuses it."""
    if plan.key is None or not pending:
        return False
    return max(plan.placement[run].memory for run in pending) > psutil.virtual_memory().available


def check_folder(plan: Plan, root=".") -> None:
    """ConfigError, before any job, unless every file of the experiment is written into its own
    folder: neither ``results/{experiment}`` under `root` nor anything in it may be a symbolic link
    (``results/mine -> paper`` would write the paper's figures), and the folder may not lie in the
    folder of another experiment of this checkout (the paper's, or a RESERVED one; `plan` as
    :func:`load` makes it): a link to another disk goes above it (``results -> /scratch/results``).
    Every folder of it must be writable (or, before its first run, the nearest folder above it): a
    read-only one is refused here, not when Snakemake's first job fails on it. Lists the folder and
    reads no file (docs/pipeline.md: ms for the paper's) and changes nothing."""
    folder = pathlib.Path(root, plan.root)
    why = "the pipeline writes an experiment only into a folder of its own: remove the link or name another experiment"
    if folder.is_symlink():
        fail("experiment", f"{folder} is a symbolic link (to {os.readlink(folder)}); {why}")
    where = folder.resolve()
    for other in sorted({plan.base_experiment, *RESERVED} - {plan.experiment, None}):
        theirs = (ROOT / RESULTS / other).resolve()
        if where == theirs or theirs in where.parents:
            fail("experiment", f"{folder} is {where}, inside {theirs}, the folder of experiment {other!r}; {why}")
    nearest = folder
    while not nearest.is_dir() and nearest != nearest.parent:  # the folder the first write makes folders in
        nearest = nearest.parent
    folders = [str(nearest)]
    while folders:
        where = folders.pop()
        if not os.access(where, os.W_OK | os.X_OK):
            read_only = os.statvfs(where).f_flag & os.ST_RDONLY
            fail("experiment", f"{where} is not writable ({'a read-only file system' if read_only else 'no permission'})"
                               f": the experiment's files are written into it; make it writable or work elsewhere")
        if not pathlib.Path(where).is_relative_to(folder):
            continue
        with os.scandir(where) as entries:
            for entry in entries:
                if entry.is_symlink():
                    fail("experiment", f"{entry.path} is a symbolic link (to {os.readlink(entry.path)}); {why}")
                if entry.is_dir(follow_symlinks=False):
                    folders.append(entry.path)


def check_manifest(plan: Plan, root=".") -> None:
    """RunFileError in one line when the experiment's manifest under `root` exists and
    :func:`sphcore.io.read_manifest` refuses it (edited or cut short after it was written, a row
    without its fields): Snakemake would take the file for up to date and `open_runs` refuse it.
    A manifest of another config, or of a sphcore before the manifests' first line (the bare
    columns), is written again by its rule (its lines changed)."""
    path = pathlib.Path(root, plan.manifest)
    if path.exists():
        if path.read_bytes() == plan.manifest_text().encode():  # this plan's own manifest (a look at a complete tree)
            return
        try:
            io.read_manifest(path)
        except io.RunFileError as exc:
            with open(path, "rb") as f:
                if f.readline().rstrip(b"\n") == ",".join(io.MANIFEST_COLUMNS).encode():
                    return
            raise io.RunFileError(f"{exc}; remove it, and `snakemake all` writes it again") from None


#: why a run must be made when it has no file
MISSING = "missing"


def runs_of_jobs(plan: Plan, rules) -> list[str]:
    """The run files of the jobs whose rules (:attr:`Job.rule`) are among `rules`."""
    return [path for path, where in plan.placement.items() if RUN_RULE + where.job in rules]


def read_look_record(plan: Plan, key: str) -> dict:
    """{run file: its stamp} of the look record of `plan` (:func:`check_runs`) when it was kept
    under `key`; {} when there is none, it is of another key, or it cannot be read."""
    if plan.look_record is None:
        return {}
    try:
        kept = json.loads(plan.look_record.read_text())
        made = kept["made"] if kept["key"] == key else {}
        return made if isinstance(made, dict) else {}
    except (OSError, ValueError, KeyError, TypeError):
        return {}


def check_runs(plan: Plan, root=".", stream=None, code: str | None = None, paths=None) -> dict[str, str]:
    """{run file: why it must be made} of the runs of `plan` (or of `paths` among them) under `root`
    whose file is missing (MISSING), damaged or incomplete (`io.check`; one warning line each),
    made by other simulation code than `code` (`sources.hashes`; the file records its own), or
    holding another run than the plan's (a default changed). Every other run is made already and
    is not made again. Opens only the files changed since they verified (`io.checked`, the
    verification record of docs/data.md) and changes no run file (a dry run may call it).

    A plan of `load` with a cache keeps a *look record* (:attr:`Plan.look_record`): the stamp
    (`io._stamp`: size, times, inode, device) of each run file this check found made, once that
    stamp is SETTLE_S old, under the plan's key, `code`, the reader of the files and `root`. A file
    whose stamp is the recorded one is made, and not looked at again; any other is checked as above."""
    import sys
    import time

    stream = sys.stderr if stream is None else stream
    out, other_code, other_runs = {}, [], []
    stamps = {run: io._stamp(os.path.join(root, run)) for run in (plan.runs if paths is None else paths)}
    key = f"{plan.key} {code} {io._reader()} {os.path.abspath(root)}"
    made = read_look_record(plan, key)
    known = {run for run, stamp in stamps.items() if stamp is not None and made.get(run) == stamp}
    runs = {run: pathlib.Path(root, run) for run in stamps if run not in known}  # to check
    found = io.checked([path for run, path in runs.items() if stamps[run] is not None])
    for run, path in runs.items():
        if path not in found:
            out[run] = MISSING
            continue
        try:
            if isinstance(found[path], io.RunFileError):
                raise found[path]
            attrs = found[path]["attrs"]
            stored = io.stored_params(path, attrs)
        except io.RunFileError as exc:
            out[run] = f"damaged ({exc})"
            print(f"sphcore: warning: {exc}; its job makes it again", file=stream)
            continue
        differ = io.other_parameters(stored, io.as_recorded(plan.runs[run]))
        if differ:
            out[run] = f"holds another run ({io.describe_difference(differ, 'in the file', 'in the config')})"
            other_runs.append(run)
        elif code is not None and attrs.get("simulation_code") != code:
            out[run] = f"made by other simulation code ({attrs.get('simulation_code', 'not recorded')})"
            other_code.append(run)
    if plan.look_record is not None:  # the runs found made, once their stamps settled (io.SETTLE_S)
        now = time.time_ns()
        made_now = {run: stamp for run, stamp in stamps.items() if stamp is not None and run not in out and
                    (run in known or now - stamp[2] > io.SETTLE_S * 1e9 and io._stamp(runs[run]) == stamp)}
        if paths is not None:  # the runs of some jobs: the others as recorded
            made_now = {**{run: stamp for run, stamp in made.items() if run not in stamps}, **made_now}
        if made_now != made:
            io.write_cache(plan.look_record, json.dumps({"key": key, "made": made_now}).encode())
    if other_code:
        print(f"sphcore: {len(other_code)} run file(s) were made by other simulation code (e.g. {other_code[0]}): "
              "their jobs make them again", file=stream)
    if other_runs:
        print(f"sphcore: warning: {len(other_runs)} run file(s) hold another run than the config's (e.g. "
              f"{other_runs[0]}: {out[other_runs[0]]}): their jobs make them again", file=stream)
    return out
