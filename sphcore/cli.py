"""Command line (docs/cli.md)::

    python -m sphcore run --scheme S --extension E --h H --hdx R [options] --out FILE.nc
    python -m sphcore batch [--threads N] "RUN OPTIONS --out A.nc" "RUN OPTIONS --out B.nc" ...
    python -m sphcore inspect FILE.nc
    python -m sphcore warmup            # fill numba's cache before parallel jobs

Numbers are plain decimals (0.05) or fractions (1/20, 512/15). A bad argument
exits with status 2 and one line on stderr naming it (in a batch, the run too): no
traceback, no file. Every option left out takes the :class:`~sphcore.params.RunParams`
default.
"""
from __future__ import annotations

import argparse
import collections
import contextlib
import dataclasses
import fractions
import os
import pathlib
import re
import shlex
import signal
import sys
import textwrap

import numpy as np

from . import budget, driver, extensions, integrators, io, kernels, registry, schemes
from .cost import START_S, count, duration, size
from .errors import ParameterError
from .params import (DEFAULTS, DENSITY, LAPLACIANS, LONG_RUN_S, SCENES, WALL_DENSITY, RunParams, _show,
                     check_resources, parse_number)


class UsageError(Exception):
    """A bad command line; the message is the one line printed to stderr."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (no usage dump) and exit 2 via main()."""

    def error(self, message):
        raise UsageError(f"{self.prog}: error: {' '.join(message.split())}")


def _number(text: str) -> float:
    try:
        return parse_number(text, "value")
    except ParameterError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("value: ")) from None


def _numbers(text: str) -> tuple:
    return tuple(_number(item) for item in text.split(",") if item.strip())


#: (flag, RunParams field, argparse keywords) of every `run` option beyond --out.
RUN_OPTIONS = (
    ("--scheme", "scheme", dict(required=True, metavar="|".join(schemes.SCHEMES), help="the discretisation:")),
    ("--extension", "extension", dict(required=True, metavar="|".join(extensions.REGISTRY),
                                      help="how the velocity is extended into the wall:")),
    ("--h", "h", dict(required=True, type=_number, help="smoothing length, e.g. 1/20")),
    ("--hdx", "hdx", dict(required=True, type=_number, help="h/dx requested, e.g. 512/15")),
    ("--scene", "scene", dict(metavar="|".join(SCENES), help="the flow:")),
    ("--gradp", "gradp", dict(type=_number, help="pressure gradient (Pa/m)")),
    ("--mu", "mu", dict(type=_number, help="dynamic viscosity (Pa s)")),
    ("--rho", "rho", dict(type=_number, help="density (kg/m^3)")),
    ("--u-top", "u_top", dict(type=_number, help="top-wall velocity, couette scene (m/s)")),
    ("--u-plug", "u_plug", dict(type=_number, help="uniform initial velocity, plug scene (m/s)")),
    ("--tol", "tol", dict(type=_number, help="stop when max|mu Lap u - gradP| <= tol (eq. 18); below |gradP|, "
                                              "which a fluid at rest would meet")),
    ("--t-max", "t_max", dict(type=_number, help="stop at this time (s)")),
    ("--c-visc", "c_visc", dict(type=_number, help="dt <= c_visc h^2/nu")),
    ("--c-force", "c_force", dict(type=_number, help="dt <= c_force sqrt(h/|f|)")),
    ("--dt-factor", "dt_factor", dict(type=_number, help="fraction of the operator stability limit")),
    ("--no-stability-bound", "stability_bound", dict(action="store_false",
                                                     help="ignore the operator stability bound")),
    ("--stability-estimate", "stability_estimate", dict(metavar="gershgorin|spectral",
                                                        help="operator bound: Gershgorin or the exact Euler limit")),
    ("--integrator", "integrator", dict(metavar="|".join(integrators.REGISTRY),
                                        help="the time integrator:")),
    ("--kernel", "kernel", dict(metavar="|".join(kernels.REGISTRY), help="the smoothing kernel:")),
    ("--support", "support", dict(type=_number, help="kernel support radius in units of h")),
    ("--kernel-dim", "kernel_dim", dict(type=int, help="dimension the kernel is normalised in")),
    ("--L1", "L1", dict(type=_number, help="strip length along x1, lagrangian (m)")),
    ("--model", "model", dict(metavar="|".join(sorted({m for s in schemes.SCHEMES.values() for m in s.models})),
                              help="the model of the scheme:")),
    ("--wall-layers", "wall_layers", dict(type=int, help="wall layers of ghost or dummy particles")),
    ("--snapshot-times", "snapshot_times", dict(type=_numbers, help="extra profile times, e.g. 0.05,0.1")),
    ("--threads", "threads", dict(type=int, help="numba threads")),
    ("--jitter", "jitter", dict(type=_number, help="particles: move the initial positions by up to this "
                                                   "fraction of dx")),
    ("--seed", "seed", dict(type=int, help="particles: random seed of the jitter")),
    ("--regulariser", "regulariser", dict(type=_number, help="particles: Morris's r^2 + c h^2 in the viscous "
                                                             "term (he uses 0.01)")),
    ("--gap", "gap", dict(type=_number, help="particles: the first particle of the bottom row this fraction of "
                                             "dx from the wall (a hard case for TAK)")),
    ("--c-sound-factor", "c_sound_factor", dict(type=_number, help="wcsph: sound speed c0 in units of the "
                                                                   "velocity scale (Mach number 1/factor)")),
    ("--background-pressure", "background_pressure", dict(type=_number, help="wcsph: p = c0^2 (rho - rho0) + "
                                                                             "this (Pa)")),
    ("--density", "density", dict(metavar="|".join(DENSITY), help="wcsph: density by the continuity equation "
                                                                  "or by summation (over fluid and walls, or the "
                                                                  "fluid alone)")),
    ("--wall-density", "wall_density", dict(metavar="|".join(WALL_DENSITY), help="wcsph: the wall points' pressure "
                                                                               "and density")),
    ("--cfl", "cfl", dict(type=_number, help="wcsph: dt <= cfl h/(c0 + max |u|)")),
    ("--wall-repulsion", "wall_repulsion", dict(type=_number, help="wcsph: strength K of the wall-normal "
                                                                   "repulsion K c0^2/d0 (1 - d/d0)^2 within "
                                                                   "d0 = dx/2 of a wall; 0: none")),
    ("--start", "start", dict(metavar="|".join(registry.STARTS), help="particles, wcsph: the initial positions:")),
    ("--window-start", "window_start", dict(type=_number, help="time-average slips and errors from t = W/(pi^2 "
                                                               "nu), W slowest-mode time constants, to the end")),
    ("--wall-offset", "wall_offset", dict(type=_number, help="fixed wall rows this fraction of dx further from "
                                                             "the fluid than the mirror line (-0.5: on the wall)")),
    ("--wall-volume", "wall_volume", dict(type=_number, help="a fixed wall point's volume over a fluid "
                                                             "particle's")),
    ("--laplacian", "laplacian", dict(metavar="|".join(LAPLACIANS), help="viscous operator: Morris's eq. (3) or "
                                                                          "the kernel's second derivative")),
)
FLAGS = {field: flag for flag, field, _ in RUN_OPTIONS} | {"out": "--out"}


def argv(p: RunParams) -> list:
    """The `run` options that make `p`: the inverse of the parser (every field that differs
    from its default for p's scheme; --threads and --out aside)."""
    defaults = RunParams(scheme=p.scheme, extension=p.extension, h=p.h, hdx=p.hdx)
    out = []
    for flag, field, kwargs in RUN_OPTIONS:
        value = getattr(p, field)
        if field == "threads" or (value == getattr(defaults, field) and not kwargs.get("required")):
            continue
        if kwargs.get("action") == "store_false":
            out.append(flag)
        elif isinstance(value, tuple):
            out.append(f"{flag}={','.join(number_text(v) for v in value)}")
        else:
            out.append(f"{flag}={number_text(value) if isinstance(value, float) else value}")
    if extensions.is_plugin(p.extension):
        out.append(f"--plugin={p.extension}={extensions.get(p.extension).module}")
    return out


def _plugin(text: str) -> tuple:
    """NAME=MODULE of --plugin -> (NAME, MODULE)."""
    name, sep, module = text.partition("=")
    if not sep or not name or not module:
        raise argparse.ArgumentTypeError(f"expected NAME=MODULE (a module name or a .py path), got {text!r}")
    return name, module


PLUGIN_HELP = ("load a wall condition of one's own: the module (a dotted name on sys.path, or a .py path) "
               "defines EXTENSION = sphcore.Extension(name=NAME, ...) (docs/extensions.md); repeat for several")


def _add_plugin_option(parser) -> None:
    parser.add_argument("--plugin", action="append", default=argparse.SUPPRESS, type=_plugin, metavar="NAME=MODULE",
                        help=PLUGIN_HELP)


def _load_plugins(args: argparse.Namespace, prog: str) -> None:
    """Register the --plugin extensions of `args` (UsageError naming the bad one)."""
    for name, module in getattr(args, "plugin", ()):
        try:
            extensions.load_plugin(name, module)
        except ValueError as exc:
            raise UsageError(f"{prog}: error: argument --plugin: {exc}") from None


def number_text(x: float) -> str:
    """x as the CLI reads it back exactly: a fraction where one is exact (1/15, 512/15, -3), else repr."""
    f = fractions.Fraction(x).limit_denominator(10 ** 6)
    return str(f) if float(f) == x else repr(x)


#: the choices of the options that are not registries, one line each
CHOICE_HELP = {
    "scene": {"poiseuille": "plane Poiseuille flow started from its exact solution (the paper)",
              "poiseuille_startup": "the same flow started from rest (Morris et al. 1997)",
              "couette": "the top wall moving at --u-top, no pressure gradient",
              "plug": "a uniform --u-plug that violates the wall condition (eq. 14)"},
    "stability_estimate": {"gershgorin": "Gershgorin's bound on the operator's largest eigenvalue",
                           "spectral": "the exact explicit-Euler limit (1D schemes)"},
    "density": {"continuity": "drho/dt by the continuity equation", "summation": "rho = sum of m W over fluid "
                "and wall points", "summation_fluid": "rho = sum of m W over the fluid alone (walls out of the sum)"},
    "start": {"raw": "the jittered lattice as drawn (rho = rho0)", "relaxed": "the jittered lattice relaxed "
              "with the flow off until it stops moving (docs/schemes.md), then the flow started on it"},
    "wall_density": {"adami": "p_w from the fluid's kernel average (Adami, Hu & Adams 2012), rho_w by the "
                     "equation of state", "fixed": "p_w = the background pressure, rho_w = rho0"},
}


def _choices(field: str) -> dict:
    """{choice: one line} of an option with named choices ({} for the others)."""
    if field == "scheme":
        return {s.name: s.description for s in schemes.SCHEMES.values()}
    if field == "extension":
        return {e.name: e.description for e in extensions.REGISTRY.values()}
    if field == "integrator":
        return {i.name: f"{i.description} ({_advanced_by(i)})" for i in integrators.REGISTRY.values()}
    if field == "model":
        out = {}
        for scheme in schemes.SCHEMES.values():
            for model in scheme.models.values():
                out.setdefault(model.name, [model.description, []])[1].append(scheme.name)
        return {name: f"{text} ({', '.join(owners)})" for name, (text, owners) in sorted(out.items())}
    if field == "kernel":
        return {name: (cls.__doc__ or name).strip().splitlines()[0] for name, cls in kernels.REGISTRY.items()}
    return CHOICE_HELP.get(field, {})


def _advanced_by(integrator) -> str:
    """The models an integrator advances: every one of its problem kind, or those with the primitives it needs."""
    if not integrator.needs:
        return f"{integrator.problem} models"
    models = [f"{m.scheme} {m.name}" for m in schemes.MODELS.values() if integrator.name in schemes.integrators_for(m)]
    return f"models with {', '.join(integrator.needs)}: {', '.join(models)}"


def _default(field: str) -> str:
    """The default of a RunParams field as the help shows it."""
    if field in ("model", "integrator"):
        attr = f"default_{field}"
        return "the scheme's: " + ", ".join(f"{s.name} {getattr(s, attr)}" for s in schemes.SCHEMES.values())
    value = DEFAULTS[field]
    if value is None:
        return "as many as the kernel support needs"
    if isinstance(value, bool):
        return "on; this flag turns it off" if value else "off"
    if value == ():
        return "none"
    return f"{value:g}" if isinstance(value, float) else str(value)


class _HelpFormatter(argparse.HelpFormatter):
    """Help whose line breaks are kept (each choice on a line of its own), the rest wrapped."""

    def _split_lines(self, text, width):
        return [part for line in text.splitlines()
                for part in (textwrap.wrap(line, width, subsequent_indent="    " if line.startswith("  ") else "")
                             or [""])]


def _add_run_options(parser, estimate: bool = False) -> None:
    """The run options; with `estimate` (`run`, not a batch's runs) --estimate too, and --out
    needed only without it."""
    for flag, field, kwargs in RUN_OPTIONS:
        lines = [kwargs["help"]] if "help" in kwargs else []
        lines += [f"  {name}: {text}" for name, text in _choices(field).items()]
        if not kwargs.get("required"):
            lines.append(f"(default: {_default(field)})")
        parser.add_argument(flag, dest=field, default=argparse.SUPPRESS,
                            **{**kwargs, "help": "\n".join(lines).replace("%", "%%")})
    _add_plugin_option(parser)
    parser.add_argument("--out", required=not estimate, help="output netCDF file")
    if estimate:
        parser.add_argument("--estimate", action="store_true",
                            help="print the plan (time steps, dt and the bound that set it, size, memory, time) "
                                 "and exit: nothing is run or written (docs/cli.md#what-a-run-costs)")


def _parser() -> _Parser:
    parser = _Parser(prog="sphcore", allow_abbrev=False,
                     description="SPH no-slip boundary study on plane Poiseuille flow.")
    commands = parser.add_subparsers(dest="command", required=True,
                                     metavar="{run,batch,inspect,warmup,registry,clean-cache}")
    _add_run_options(commands.add_parser("run", allow_abbrev=False, formatter_class=_HelpFormatter,
                                         help="run one simulation, write one netCDF file",
                                         description="Run one simulation and write one netCDF file (docs/cli.md). "
                                                     "Exit status: 0 written (--estimate: the plan printed); 3 "
                                                     "written, the run diverged; 1 failed, nothing written; 2 a "
                                                     "bad argument."), estimate=True)
    batch = commands.add_parser("batch", allow_abbrev=False,
                                help="several runs in one process, each given as one quoted string of run options")
    batch.add_argument("--threads", type=int, default=1, help="numba threads for every run")
    batch.add_argument("runs", nargs="+", metavar="RUN", help="'--scheme ... --out FILE' of one run")
    inspect = commands.add_parser("inspect", allow_abbrev=False, help="one-screen summary of a run file")
    inspect.add_argument("file")
    _add_plugin_option(inspect)
    warmup = commands.add_parser("warmup", help="compile every jitted loop into numba's cache (once, before "
                                               "parallel jobs)")
    warmup.add_argument("--kind", choices=schemes.KINDS, help="only the models of this kind (column: also the "
                                                              "driver's loops, so warm it first)")
    _add_plugin_option(commands.add_parser("registry", help="the registered schemes, models, integrators and "
                                                            "extensions, plug-ins loaded by --plugin too (Markdown)"))
    commands.add_parser("clean-cache", help="remove numba's compiled-code cache of sphcore (every source state)")
    return parser


def _run_parser() -> _Parser:
    parser = _Parser(prog="sphcore run", allow_abbrev=False, formatter_class=_HelpFormatter)
    _add_run_options(parser)
    return parser


def _flagged(exc: ParameterError) -> str:
    """'name: reason' from RunParams -> 'argument --flag: reason'."""
    name, sep, reason = str(exc).partition(":")
    return f"argument {FLAGS[name]}:{reason}" if sep and name in FLAGS else str(exc)


_SAID = set()


def _note(prog: str, text: str) -> None:
    """One note line on stderr, once per process (a batch of runs says a thing once)."""
    if text not in _SAID:
        _SAID.add(text)
        print(f"{prog}: note: {text}", file=sys.stderr)


def _set_threads(requested: int, prog: str) -> int:
    """numba threads, clipped to what numba was started with (`driver.threads_used`, said once);
    returns the number used."""
    import numba

    used = driver.threads_used(requested)
    if used != requested:
        _note(prog, f"--threads {requested} clipped to {used} (NUMBA_NUM_THREADS)")
    numba.set_num_threads(used)
    return used


def _prepare(args: argparse.Namespace, prog: str, threads: int | None = None, same_run: bool = False) -> tuple:
    """(RunParams, output path) of parsed run options, checked before any work (UsageError); with
    `same_run` (batch: the pipeline's keyed run paths) an existing run file of other parameters at
    the output is refused too."""
    fields = {k: v for k, v in vars(args).items() if k not in ("command", "out", "estimate", "plugin")}
    _load_plugins(args, prog)
    if threads is not None:
        fields["threads"] = threads
    try:
        params = RunParams(**fields)
        cost = check_resources(params)
        used = _set_threads(params.threads, prog)
        io.check_output_path(args.out)
        if same_run:
            io.check_replace(args.out, params)
    except ParameterError as exc:
        raise UsageError(f"{prog}: error: {_flagged(exc)}") from None
    for name, why in params.ignored.items():
        if getattr(params, name) != DEFAULTS[name]:
            _note(prog, f"{FLAGS[name]} {getattr(params, name):g} changes nothing: {why} (the run's key leaves it out)")
    if cost.seconds > LONG_RUN_S:
        print(f"{prog}: note: {args.out}: this run may take {cost.describe()}; a run that converges stops "
              "sooner (a rough estimate, docs/cli.md)", file=sys.stderr)
    return (params if used == params.threads else params.replace(threads=used)), args.out


#: the exit status of a run that diverged: its file is written, holding the last finite state
DIVERGED = 3


def _divergence(result) -> str:
    """Why a run diverged, in one line: the model's own reason (wcsph: a particle that crossed a
    wall line, ...) or the driver's rule (GROWTH_RULE)."""
    reason = result.extra_attrs.get("diverged_reason") or GROWTH_RULE
    return f"diverged at step {result.steps} (t = {result.steps * result.dt:.4g} s): {reason}"


def _run_one(params: RunParams, out: str, command: list, prog: str = "sphcore run", same_run: bool = False) -> int:
    """Run, then write `out`: 0, DIVERGED (written, the run diverged) or 1 (nothing written); a
    parameter found bad once the problem is built (the real time step, an initial state the model
    cannot evaluate) is a UsageError, nothing written."""
    from .progress import Progress

    progress = Progress(params.t_max, label=f"{params.scheme}/{params.extension}: ",
                        note_prefix=f"sphcore run: note: {out}: ")
    try:
        result = driver.run(params, progress)
    except ParameterError as exc:
        raise UsageError(f"{prog}: error: {_flagged(exc)}") from None
    for note in result.notes:
        _note("sphcore run", note)
    try:
        path = io.write(result, out, command=shlex.join(["python", "-m", "sphcore", *command]), same_run=same_run)
    except io.DiskFullError:
        print(f"sphcore run: error: no space left on device; nothing written to {out}", file=sys.stderr)
        return 1
    except ValueError as exc:
        print(f"sphcore run: error: {exc}; nothing written to {out}", file=sys.stderr)
        return 1
    except OSError as exc:  # what check_output_path could not foresee (the folder changed during the run)
        print(f"sphcore run: error: cannot write {out}: {exc.strerror or exc}; nothing written", file=sys.stderr)
        return 1
    print(f"{result.stop_reason}: steps={result.steps} slip={result.slip:.6g} "
          f"err_max={result.err_max:.3g} wall_time={result.wall_time_s:.3g} s")
    print(path)
    if result.stop_reason == "diverged":
        print(f"sphcore run: {_divergence(result)}; {path} keeps the last finite state (exit status {DIVERGED})",
              file=sys.stderr)
        return DIVERGED
    return 0


def _run(args: argparse.Namespace, argv: list) -> int:
    if args.estimate:
        return _estimate(args)
    if args.out is None:
        raise UsageError("sphcore run: error: the following arguments are required: --out (or give --estimate)")
    params, out = _prepare(args, "sphcore run")
    return _run_one(params, out, argv)


def _estimate(args: argparse.Namespace) -> int:
    """`run --estimate`: the run's parameters checked as for a run (a bad one: UsageError), then
    its plan printed (`driver.planned`: a column's problem is built for its real time step);
    nothing run or written (not even --out's probe)."""
    fields = {k: v for k, v in vars(args).items() if k not in ("command", "out", "estimate")}
    try:
        params = RunParams(**fields)
        est = driver.planned(params, check_resources(params))
    except ParameterError as exc:
        raise UsageError(f"sphcore run: error: {_flagged(exc)}") from None
    print(plan(params, est, args.out))
    return 0


def plan(p: RunParams, est, out: str | None = None) -> str:
    """The plan `run --estimate` prints for run `p` of estimate `est` (`params.estimate`): what is
    counted, the time step and the bound that set it among those considered, the steps, memory,
    the time on one thread and the process's start, and the machine's load now."""
    def seconds(dt):
        return f"{dt:.3g} s" if dt >= 0.1 else f"{dt * 1e3:.3g} ms"

    others = ", ".join(f"{name} {seconds(dt)}" for name, dt in est.bounds.items() if name != est.dt_bound)
    if est.dt <= 0:
        dt_line, steps_line = "none: the steady solve takes no time step", "none: one banded solve"
    else:
        explicit = registry.INTEGRATORS[p.integrator].fixed_dt is None or budget.first_step_only(p)
        dt_line = (f"{seconds(est.dt)}, set by the {est.dt_bound} bound{' of the built problem' if est.built else ''}"
                   + (f" (the others: {others})" if others and explicit else ""))
        if explicit and not est.built:
            dt_line += "; the built problem's operator bound can only lower it (the run then says so)"
        steps_line = ("1: the scheme's first step only (eq. 35)" if budget.first_step_only(p) else
                      f"at most {count(est.steps)} to t_max = {p.t_max:.4g} s (a run that converges, eq. 18, "
                      "stops sooner)")
    per_step = (est.seconds - est.build_s) / est.steps if est.steps else 0.0
    load, cores = os.getloadavg()[0], os.cpu_count() or 1
    lines = [
        f"plan       {p.scene} / {p.scheme} / {p.extension}   model {p.model}   integrator {p.integrator}"
        "   (nothing run, nothing written)",
        f"size       {est.what}",
        *([f"start      {est.note}"] if est.note else []),
        f"dt         {dt_line}",
        f"steps      {steps_line}",
        f"memory     about {size(est.memory)}",
        f"time       about {duration(est.seconds)} on one thread (build {seconds(est.build_s)}"
        + (f", {seconds(per_step)} a step" if est.steps else "") + f"), plus about {duration(START_S)} to start "
        "(imports, numba's cache; about a minute of compiling once the sources change)",
        f"machine    load average {load:.1f} on {cores} cores now"
        + (": a loaded machine stretches the wall time (1.1 to 4.9 times at 2 to 5 per core)"
           if load > cores else ""),
    ]
    if out is not None:
        lines.append(f"out        {out} (not written)")
    return "\n".join(lines)


def _batch(args: argparse.Namespace) -> int:
    """Every run checked first (a bad one stops the batch before any work, naming it; two runs
    may not write one file), then run in order; 0 when every file was written (a diverged run
    too: the pipeline's hard cases diverge on purpose)."""
    runs, outputs, folders = [], {}, {}  # {real path of an output: its run}, {each folder above one: its run}
    for i, text in enumerate(args.runs, 1):
        where = f"run {i} of {len(args.runs)} ({_show(text, 80)})"
        try:
            tokens = shlex.split(text)
            params, out = _prepare(_run_parser().parse_args(_glue_negative_values(tokens)), "sphcore batch",
                                   args.threads, same_run=True)
        except ValueError as exc:  # shlex: no closing quotation, no escaped character
            raise UsageError(f"sphcore batch: error: {where}: {exc}") from None
        except UsageError as exc:
            raise UsageError(f"sphcore batch: error: {where}: {str(exc).partition(': error: ')[2]}") from None
        real = os.path.realpath(out)
        same = outputs.setdefault(real, i)
        if same != i:
            raise UsageError(f"sphcore batch: error: {where}: argument --out: {out} is also the output of run "
                             f"{same}; each run needs a file of its own")
        above = [str(folder) for folder in pathlib.PurePath(real).parents]
        nested = folders.get(real) or next((outputs[f] for f in above if f in outputs), None)
        if nested is not None:  # one file would have to be the other's folder: found before any work
            inside = real in folders
            raise UsageError(f"sphcore batch: error: {where}: argument --out: {out} "
                             f"{'is a folder of' if inside else 'lies inside'} the output of run {nested} "
                             f"({runs[nested - 1][1]}); a run's file cannot be another's folder")
        folders.update((folder, i) for folder in above)
        runs.append((params, out, tokens, where))
    status = 0
    for params, out, tokens, where in runs:
        command = ["run", *tokens, f"--threads={params.threads}"]
        print(f"$ python -m sphcore {shlex.join(command)}", flush=True)
        try:
            code = _run_one(params, out, command, same_run=True)
        except UsageError as exc:
            raise UsageError(f"sphcore batch: error: {where}: {str(exc).partition(': error: ')[2]}") from None
        status = max(status, 0 if code == DIVERGED else code)
    return status


def _fmt(value) -> str:
    return f"{value:.6g}" if isinstance(value, float) else str(value)


#: the RunParams fields that `summary` shows on lines of their own (the others: "options")
SHOWN = ("scene", "scheme", "extension", "model", "integrator", "kernel", "support", "kernel_dim", "h", "hdx",
         "gradp", "mu", "rho", "tol", "t_max", "c_visc", "threads")
#: why the driver calls a state diverged, for a model that gives no reason of its own
GROWTH_RULE = "the velocity left 1e6 times its scale or stopped being finite"


def _options(attrs: dict) -> str:
    """The run's parameters that `summary` shows nowhere else and that differ from the defaults of
    its scheme ("all at their defaults" when none does)."""
    try:
        p = io.run_params(attrs)
    except (KeyError, TypeError, ValueError):
        return "? (the file's parameters cannot be read back)"
    defaults = RunParams(scheme=p.scheme, extension=p.extension, h=p.h, hdx=p.hdx)
    other = [f"{f.name} = {_fmt(getattr(p, f.name))}" for f in dataclasses.fields(RunParams)
             if f.name not in SHOWN and getattr(p, f.name) != getattr(defaults, f.name)]
    return "   ".join(other) if other else "all at their defaults"


def _model_lines(ds) -> list:
    """The lines of `summary` for a model's own diagnostics (docs/data.md): WCSPH's v_rms/U and
    max |rho - rho0|/rho0 at stop, with its sound speed; none for the other models."""
    if "rho_dev_max" not in ds:
        return []
    sound = (f"   c0 = {_fmt(ds.attrs['c0'])} m/s (Mach {_fmt(ds.attrs['mach'])})"
             if "c0" in ds.attrs and "mach" in ds.attrs else "")
    return [f"wcsph      v_rms/U = {_fmt(ds['v_rms_rel'].item())}   max |rho - rho0|/rho0 = "
            f"{_fmt(ds['rho_dev_max'].item())} at stop{sound}"]


def summary(ds) -> str:
    """The one-screen text of `inspect` for a run Dataset (the names of docs/data.md)."""
    v = {name: _fmt(ds[name].item()) for name in io.REQUIRED if ds[name].ndim == 0}
    a = collections.defaultdict(lambda: "?", {k: _fmt(value) for k, value in ds.attrs.items()})
    stop = f"{a['stop_reason']} after {v['steps']} steps (t = {_fmt(float(ds['t'][-1]))} s)"
    if a["stop_reason"] == "diverged":
        stop += f": {ds.attrs.get('diverged_reason') or GROWTH_RULE}; the file keeps the last finite state"
    missed = ds.attrs.get("snapshot_times_missed", "")
    lines = [
        f"run        {v['scene']} / {v['scheme']} / {v['extension']}   model {a['model']}"
        f"   integrator {a['integrator']}",
        f"kernel     {a['kernel']}, support {a['support']} h, normalised in {a['kernel_dim']}D",
        f"grid       h = {v['h']}   h/dx = {v['hdx']} (requested {a['hdx_requested']})"
        f"   dx = {a['dx']}   nodes = {ds.sizes['x2']}",
        f"physics    gradp = {a['gradp']} Pa/m   mu = {a['mu']} Pa s   rho = {a['rho']} kg/m^3",
        f"stopping   tol = {a['tol']} Pa/m   t_max = {a['t_max']} s   c_visc = {a['c_visc']}",
        f"options    {_options(ds.attrs)}",
        f"stop       {stop}",
        *([f"snapshots  not reached: {_fmt(missed)} s"] if len(np.atleast_1d(missed)) and missed != "" else []),
        f"dt         {v['dt']} s, set by {a['dt_bound']}",
        f"slip       bottom {v['slip_bottom']}   top {v['slip_top']}   mean {v['slip']} m/s",
        f"error      max {v['err_max']}   L2 {v['err_l2']} m/s",
        f"residual   {v['residual']} Pa/m",
        *_model_lines(ds),
        f"cost       wall time {v['wall_time_s']} s   pairs {v['pairs']}   threads {a['threads']}",
        f"made by    sphcore {a['sphcore_version']}   git {a['git_commit']}"
        f"{' (dirty)' if a['git_dirty'] == '1' else ''}   numba {a['numba_version']}",
        f"created    {a['created']}",
        f"history    {a['history']}",
    ]
    return "\n".join(lines)


def _inspect(args: argparse.Namespace) -> int:
    _load_plugins(args, "sphcore inspect")
    try:
        ds = io.read(args.file)
    except io.RunFileError as exc:
        print(f"sphcore inspect: error: {exc}", file=sys.stderr)
        return 1
    print(summary(ds))
    return 0


_NEGATIVE = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)


def _glue_negative_values(argv: list) -> list:
    """'--gradp -1/2' -> '--gradp=-1/2': argparse takes '-1/2' for an option otherwise."""
    out = []
    for token in argv:
        if out and out[-1].startswith("--") and "=" not in out[-1] and _NEGATIVE.match(token):
            out[-1] = f"{out[-1]}={token}"
        else:
            out.append(token)
    return out


@contextlib.contextmanager
def _signals_interrupt():
    """SIGTERM and SIGHUP raise io.Interrupted for the whole command, as Ctrl-C raises
    KeyboardInterrupt: the temporary file of a write goes, and main() exits with one line."""
    handlers = {}
    try:
        for sig in (signal.SIGTERM, signal.SIGHUP):
            handlers[sig] = signal.signal(sig, io.raise_interrupted)
    except (ValueError, AttributeError):  # not the main thread, or no such signal here
        pass
    try:
        yield
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, handler)


def _interruption(exc: BaseException) -> BaseException | None:
    """The KeyboardInterrupt or io.Interrupted behind `exc`: itself, or the context of the
    SystemError numba raises when a signal arrives inside a jitted call ('CPUDispatcher ...
    returned a result with an exception set')."""
    while exc is not None:
        if isinstance(exc, (KeyboardInterrupt, io.Interrupted)):
            return exc
        exc = exc.__context__ if isinstance(exc, SystemError) else None
    return None


def _quiet_stdout() -> None:
    """Point stdout at /dev/null: the reader went away, and the flush at exit must not complain."""
    with contextlib.suppress(Exception):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())


def main(argv: list | None = None) -> int:
    """Entry point of ``python -m sphcore``; returns the exit status: 0, 1 (a run or file
    failed), 2 (a bad argument), 130 (Ctrl-C), 143 (SIGTERM), 129 (SIGHUP), 141 (the reader of
    stdout went away: quietly)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    command = argv[0] if argv and not argv[0].startswith("-") else "sphcore"
    prog = f"sphcore {command}" if command != "sphcore" else command
    try:
        with _signals_interrupt():
            status = _main(argv)
            sys.stdout.flush()
            return status
    except UsageError as exc:
        print(exc, file=sys.stderr)
        return 2
    except BrokenPipeError:
        _quiet_stdout()
        return 128 + signal.SIGPIPE
    except (KeyboardInterrupt, io.Interrupted, SystemError) as exc:
        cause = _interruption(exc)
        if cause is None:
            raise
        name = "SIGINT" if isinstance(cause, KeyboardInterrupt) else str(cause)
        status = 128 + getattr(signal, name, signal.SIGTERM)
        where = "; the run being made was not written" if command in ("run", "batch") else ""
        with contextlib.suppress(Exception):
            sys.stdout.flush()
        bar = "\n" if getattr(sys.stderr, "isatty", lambda: False)() else ""  # end a progress bar's line
        print(f"{bar}{prog}: interrupted ({name}){where}", file=sys.stderr)
        return status


def _main(argv: list) -> int:
    args = _parser().parse_args(_glue_negative_values(argv))
    if args.command == "warmup":
        print("compiled: " + ", ".join(driver.warm_up(args.kind)))
        return 0
    if args.command == "batch":
        return _batch(args)
    if args.command == "registry":
        _load_plugins(args, "sphcore registry")
        print(schemes.describe([*extensions.entry_point_plugins(), *(n for n, _ in getattr(args, "plugin", ()))]),
              end="")
        return 0
    if args.command == "clean-cache":
        from . import cache

        removed, failed = cache.clean()
        for path in removed:
            print(f"removed {path}")
        for reason in failed:
            print(f"sphcore clean-cache: error: cannot remove {reason}", file=sys.stderr)
        return 1 if failed else 0
    return _run(args, argv) if args.command == "run" else _inspect(args)
