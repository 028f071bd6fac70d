"""Run files: the netCDF data contract (docs/data.md).

One run is one netCDF4 file:

- coordinates ``x2`` (m), ``t`` (s, snapshot times), ``t_wall`` (s, wall series),
  and the scalar coordinates ``scene scheme extension h hdx`` that identify it;
- profiles ``u(t, x2)``, ``lap(t, x2)`` (mu*<Lap u>, Pa/m), ``u_exact(x2)``,
  ``u_std(t, x2)`` (2D); wall series ``u_wall, lap_wall, u_wall_top,
  lap_wall_top (t_wall)``; the scalars of :data:`SCALARS`;
- global attributes: every :class:`~sphcore.params.RunParams` field, the run's
  outcome and the provenance of :func:`provenance`.

Every variable carries ``units`` (UDUNITS) and ``long_name``; coordinates have
no ``_FillValue``; the file follows CF-1.10. It is written with netCDF4 alone
(no xarray on a run's path), atomically (a temporary file in the same folder,
fsync, rename; removed again on any error or signal), and holds finite numbers
only. Every variable carries the checksum of its name, dimensions, type,
attributes and data (``checksum``); the file lists its variables (``variables``)
and carries the checksum of its global attributes (``attributes_checksum``), so
of that list too. Every reader (:func:`read`, :func:`check`, :func:`scalars` and
:func:`open_runs`, :func:`profiles`) reads a file one way, as stored, with
netCDF4 (:func:`_reading`: no CF decoding, which sphcore's files never ask for),
and verifies it (:func:`verify`), so a file damaged or changed after it was
written (a NaN written in place, two variables swapped by a rename, an edited
``units``, a ``scale_factor`` added) is refused by all of them, naming it and the
variable. A file is verified once per change: the verification record of its folder
(:data:`RECORD`) keeps the reading of each file that verified under the file's stamp
(size, mtime, ctime, inode), and :func:`check`, :func:`scalars` and :func:`open_runs`
take an unchanged file's reading from it (:func:`checked`); :func:`read` and
:func:`profiles`, which read the data, verify it every time. :func:`read` gives one
file as an xarray Dataset, :func:`open_runs` a folder (the scalars of every run along
``run``, every coordinate a level of its index) and :func:`profiles` the profiles of a
selection (per scheme, h and h/dx, in memory of the order of the files' size).
"""
from __future__ import annotations

import csv
import dataclasses
import datetime
import errno
import functools
import glob
import hashlib
import importlib.metadata
import json
import math
import os
import pathlib
import re
import signal
import socket
import stat
import subprocess
import sys
import tempfile
import time
import warnings
import zlib
from fractions import Fraction

import numpy as np

from . import extensions, slip, sources
from .errors import ParameterError
from .params import RunParams
from .version import __version__

#: (units, long_name) of every variable and coordinate of a run file.
VARIABLES = {
    "x2": ("m", "wall-normal position of the fluid nodes or layers"),
    "t": ("s", "snapshot time"),
    "t_wall": ("s", "time of the wall time series"),
    "u": ("m/s", "streamwise velocity (2D: u* at the layer centre plus the layer mean of u - u*)"),
    "lap": ("Pa/m", "viscous term mu*<Lap u> (2D: layer mean)"),
    "u_exact": ("m/s", "exact stationary velocity u*"),
    "u_std": ("m/s", "standard deviation of u - u* over the particles of the layer"),
    "u_wall": ("m/s", "velocity at the bottom wall x2 = 0 (particle schemes: U_B plus the deviation u - u* "
                      "extrapolated from the two nearest layers)"),
    "lap_wall": ("Pa/m", "mu*<Lap u> at the bottom wall x2 = 0"),
    "u_wall_top": ("m/s", "velocity at the top wall x2 = 1"),
    "lap_wall_top": ("Pa/m", "mu*<Lap u> at the top wall x2 = 1"),
    "slip": ("m/s", "wall slip velocity at stop, mean of both walls (particle schemes: the deviation "
                    "u - u* of the two nearest layers extrapolated to the wall)"),
    "slip_bottom": ("m/s", "slip velocity at the bottom wall at stop"),
    "slip_top": ("m/s", "slip velocity at the top wall at stop, relative to the wall"),
    **{f"slip_{e.name}": ("m/s", f"slip estimator {e.name}: {e.long_name}, mean of both walls, in the run's state")
       for e in slip.ESTIMATORS.values()},
    "u_mean": ("m/s", "mean of the layer velocity u over the run's time window"),
    "slip_std": ("m/s", "standard deviation over the time window of the slip time series (both walls, the linear "
                        "estimator of u_wall)"),
    "slip_drift": ("m/s", f"the {slip.HEADLINE} slip of the second half of the time window minus that of its first "
                          "half"),
    "v_rms_rel": ("1", "root mean square of the wall-normal velocity v over the fluid at stop, over the velocity "
                       "scale -gradP/(8 mu) + max |U_B| (wcsph)"),
    "rho_dev_max": ("1", "max |rho - rho0|/rho0 over the fluid at stop (wcsph)"),
    "err_max": ("m/s", "max |u - u*| over the fluid at stop"),
    "err_l2": ("m/s", "sqrt(mean((u - u*)^2)) over the fluid at stop"),
    "residual": ("Pa/m", "max |mu*<Lap u> - gradP| over the fluid at stop (eq. 18; wcsph: max rho |du/dt|, "
                         "the pressure force included)"),
    "steps": ("1", "time steps taken"),
    "dt": ("s", "time step"),
    "wall_time_s": ("s", "wall-clock time of the solve (no JIT compile, no I/O)"),
    "build_time_s": ("s", "wall-clock time of building the problem (operator assembly, lattices)"),
    "pairs": ("1", "pair interactions evaluated over the run"),
    "peak_memory_mb": ("1048576 byte", "peak resident memory of the process (MiB)"),
    "scene": ("1", "scene"),
    "scheme": ("1", "discretisation scheme"),
    "extension": ("1", "boundary extension"),
    "h": ("m", "smoothing length"),
    "hdx": ("1", "h/dx actually used"),
}

#: the scalar coordinates of a run file that name what it is (its other parameters are attributes)
RUN_KEY = ("scene", "scheme", "extension", "h", "hdx")
#: the slip estimators' variables, slip_<name> (`sphcore.slip.ESTIMATORS`; one is absent where it is
#: undefined, e.g. bulk without four layers 2h from both walls)
SLIP_ESTIMATORS = tuple(f"slip_{name}" for name in slip.ESTIMATORS)
#: the scalar variables of every run (slip_std, slip_drift: time-window runs; v_rms_rel, rho_dev_max: wcsph)
SCALARS = ("slip", "slip_bottom", "slip_top", *SLIP_ESTIMATORS, "slip_std", "slip_drift", "v_rms_rel", "rho_dev_max",
           "err_max", "err_l2", "residual", "steps", "dt", "wall_time_s", "build_time_s", "pairs", "peak_memory_mb")
PROFILES = ("u", "lap", "u_std")
SERIES = ("u_wall", "lap_wall", "u_wall_top", "lap_wall_top")

#: what :func:`read` insists on.
REQUIRED = ("x2", "t", "t_wall", "u", "lap", "u_exact", "u_wall", "lap_wall", "slip",
            "slip_bottom", "slip_top", "err_max", "err_l2", "residual", "steps", "dt",
            "wall_time_s", "pairs") + RUN_KEY

#: the dimensions of every variable of the contract (the rest are scalars)
DIMS = {"x2": ("x2",), "t": ("t",), "t_wall": ("t_wall",), "u_exact": ("x2",), "u_mean": ("x2",),
        **{name: ("t", "x2") for name in PROFILES}, **{name: ("t_wall",) for name in SERIES}}
TEXT = ("scene", "scheme", "extension")  # the string scalars; every other variable is a number
#: the coordinates of a run file: its dimensions and the scalars that name the run
COORDINATES = ("x2", "t", "t_wall") + RUN_KEY


def contract_problem(path, variables: dict) -> None:
    """Raise RunFileError naming `path` unless `variables` ({name: (dims, is_text)}) hold the
    contract: every REQUIRED name, each with its dimensions and kind (a scalar `steps` with a
    dimension, or a 1D `u`, would mislead every reader)."""
    missing = [name for name in REQUIRED if name not in variables]
    if missing:
        raise RunFileError(f"{path}: not a complete run file (missing {', '.join(missing)})")
    for name, (dims, text) in variables.items():
        if name not in VARIABLES:
            continue
        want = DIMS.get(name, ())
        if tuple(dims) != want:
            raise RunFileError(f"{path}: not a run file of the contract ({name} has dimensions {tuple(dims)}, "
                               f"expected {want})")
        if text != (name in TEXT):
            raise RunFileError(f"{path}: not a run file of the contract ({name} is "
                               f"{'text' if text else 'a number'}, expected {'text' if not text else 'a number'})")


#: attrs that :func:`selection.runs` puts on a file's Dataset as coordinates (the parameters a
#: file does not hold as variables, its outcome and provenance)
RUN_ATTRS = tuple(f.name for f in dataclasses.fields(RunParams) if f.name not in RUN_KEY) + (
    "hdx_requested", "dx", "stop_reason", "state", "dt_bound", "git_commit", "git_dirty", "created")
#: where a run of :func:`open_runs` comes from: its experiment and study (``grid`` or the report of
#: a case) and the case's name, from the manifest of its experiment ("" for a file no pipeline made)
ORIGIN = ("experiment", "study", "case")
#: the outcome and provenance of a run beside its parameters: ``hdx`` is the h/dx asked for (as in
#: RunParams and the config), ``hdx_used`` the one 1/dx = round(hdx/h) gives (the file's ``hdx``
#: variable), ``hdx_requested`` the file's name for ``hdx``; ``nodes`` the length of ``x2``
OUTCOME = ("hdx_used", "hdx_requested", "dx", "nodes", "stop_reason", "state", "diverged_reason", "dt_bound",
           "git_commit", "git_dirty", "created", "path")
#: the fields that do not change a run's numbers (results are bitwise identical at any thread count):
#: left out of :func:`run_key` and of :func:`other_parameters`
NOT_IN_KEY = ("threads",)
#: the manifest of an experiment's runs (written by the pipeline, read by :func:`open_runs`)
MANIFEST = "manifest.csv"
MANIFEST_COLUMNS = ("path", "experiment", "study", "case", "key")


class RunFileError(ValueError):
    """A run file that is missing, unreadable or incomplete; the message names it on one line."""


# -- provenance ---------------------------------------------------------------

def _git(*args: str) -> str | None:
    """Output of `git args` in the sphcore source tree, or None if git fails."""
    try:
        out = subprocess.run(["git", *args], cwd=pathlib.Path(__file__).parent,
                             capture_output=True, text=True, timeout=10, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip()


def _git_state() -> tuple[str, int]:
    """(HEAD commit, dirty 0/1) of the checkout sphcore is imported from; ("unknown", -1)
    when sphcore is not imported from a git checkout (e.g. an installed copy)."""
    top = _git("rev-parse", "--show-toplevel")
    if not top or pathlib.Path(top, "sphcore").resolve() != pathlib.Path(__file__).parent.resolve():
        return "unknown", -1
    commit = _git("rev-parse", "HEAD") or "unknown"
    # dirty: any change to tracked or new files, except the pipeline's own outputs
    status = _git("status", "--porcelain", "--", ":(top)", ":(top,exclude)results")
    return commit, (-1 if status is None else int(bool(status)))


def _utc_now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


@functools.lru_cache(maxsize=1)
def _static_provenance() -> dict:
    """The part of the provenance that a process does not change: git state and versions
    (asked once per process: a batch of runs pays the git calls once)."""
    commit, dirty = _git_state()
    versions = {f"{name.lower()}_version": importlib.metadata.version(name)
                for name in ("numpy", "numba", "xarray", "netCDF4", "scipy")}
    return {"sphcore_version": __version__, "git_commit": commit, "git_dirty": dirty, **versions,
            "host_cores": os.cpu_count() or -1}


def provenance() -> dict:
    """Where and with what a result was made, for runs, figures and tables alike: versions,
    git state, host cores, numba threads (when numba is loaded), creation time (ISO 8601 UTC)
    and ``Conventions``."""
    out = {**_static_provenance(), "created": _utc_now(), "Conventions": "CF-1.10"}
    if "numba" in sys.modules:
        out["threads"] = sys.modules["numba"].get_num_threads()
    return out


# -- RunResult -> contents ---------------------------------------------------------

def _attr_value(value):
    """A netCDF-storable attribute: booleans as 0/1, None as -1, sequences as
    numeric lists ("" when empty), anything else unknown as its str()."""
    if isinstance(value, (bool, np.bool_)):
        return int(value)
    if value is None:
        return -1
    if isinstance(value, (str, int, float, np.integer, np.floating)):
        return value.item() if isinstance(value, np.generic) else value
    if isinstance(value, (list, tuple, np.ndarray)):
        items = [_attr_value(v) for v in value]
        if not items:
            return ""
        if all(isinstance(v, (int, float)) for v in items):
            return items
        return ",".join(str(v) for v in items)
    return str(value)


def contents(result, command: str | None = None) -> tuple[dict, dict]:
    """(variables, attrs) of a RunResult's file: {name: (dims, value)} in file order (coordinates
    first) and the global attributes. Raises ValueError naming a variable holding a NaN or an inf."""
    p = result.params
    variables = {"x2": (("x2",), result.x2), "t": (("t",), result.t), "t_wall": (("t_wall",), result.t_wall),
                 "scene": ((), p.scene), "scheme": ((), p.scheme), "extension": ((), p.extension),
                 "h": ((), p.h), "hdx": ((), p.hdx_used),
                 "u": (("t", "x2"), result.u), "lap": (("t", "x2"), result.lap), "u_exact": (("x2",), result.u_exact)}
    if result.u_std is not None:
        variables["u_std"] = (("t", "x2"), result.u_std)
    if result.u_mean is not None:
        variables["u_mean"] = (("x2",), result.u_mean)
    for name in SERIES:
        variables[name] = (("t_wall",), getattr(result, name))
    for name in SCALARS:
        value = result.slips.get(name[5:]) if name in SLIP_ESTIMATORS else getattr(result, name)
        if value is not None:
            variables[name] = ((), np.int64(value) if name in ("steps", "pairs") else float(value))
    for name, (dims, value) in variables.items():
        if not isinstance(value, str):
            value = np.asarray(value, dtype=np.int64 if name in ("steps", "pairs") else float)
            if not np.all(np.isfinite(value)):
                raise ValueError(f"refusing to write a run with {_non_finite(value)} in {name!r}")
            variables[name] = (dims, value)
    attrs = {"title": f"sphcore run: {p.scene} flow, {p.scheme} scheme, {p.extension} wall, "
                      f"h = {p.h:g}, h/dx = {p.hdx_used:g}",
             **p.as_attrs(), **plugin_attrs(p.extension), **provenance()}  # below: the run's own values win
    attrs.update(hdx=p.hdx_used, hdx_requested=p.hdx, dx=p.dx, gradp=result.gradp, threads=p.threads,
                 stop_reason=result.stop_reason, dt_bound=result.dt_bound,
                 simulation_code=sources.hashes()["sim"])
    attrs["history"] = f"{attrs['created']} {command if command else f'sphcore.run({p!r})'}"
    attrs.update(result.extra_attrs)
    for name, value in attrs.items():
        if isinstance(value, (float, np.floating)) and not math.isfinite(value):
            raise ValueError(f"refusing to write a run with {value} in its attribute {name!r}")
    return variables, {k: _attr_value(v) for k, v in attrs.items()}


def to_dataset(result, command: str | None = None):
    """The xarray Dataset of a RunResult: what :func:`read` gives back after :func:`write`."""
    return _dataset(*_stored(*contents(result, command)))


def _stored(variables: dict, attrs: dict) -> tuple[dict, dict]:
    """What a run file holds for :func:`contents` (`variables`, `attrs`): {name: (dims, value,
    attributes)}, each variable with its units, long_name, coordinates (the data variables) and
    checksum, and the global attributes with the names of the variables and their checksum."""
    out = {}
    for name, (dims, value) in variables.items():
        own = dict(zip(("units", "long_name"), VARIABLES[name]))
        if name not in COORDINATES:
            own["coordinates"] = " ".join(RUN_KEY)
        out[name] = (dims, value, {**own, CHECKSUM: checksum(name, dims, value, own)})
    attrs = {**attrs, VARIABLE_NAMES: " ".join(variables)}
    return out, {**attrs, ATTRIBUTES_CHECKSUM: attributes_checksum(attrs)}


def _dataset(variables: dict, attrs: dict):
    """The xarray Dataset of what a run file holds ({name: (dims, value, attributes)} and the global
    attributes): COORDINATES its coordinates, as the data variables' ``coordinates`` say (which,
    as in xarray's reading, is then in no variable's attributes)."""
    import xarray as xr

    def variable(dims, value, own):
        return xr.Variable(dims, value, {k: v for k, v in own.items() if k != "coordinates"})

    return xr.Dataset({n: variable(*v) for n, v in variables.items() if n not in COORDINATES},
                      coords={n: variable(*v) for n, v in variables.items() if n in COORDINATES}, attrs=attrs)


# -- checksums: what sphcore wrote, verified by every reader -----------------------------------

CHECKSUM = "checksum"  # the attribute of every variable: the checksum of the variable (:func:`checksum`)
ATTRIBUTES_CHECKSUM = "attributes_checksum"  # the global attribute: the checksum of the other global ones
VARIABLE_NAMES = "variables"  # the global attribute: the names of the file's variables


def _crc(data: bytes) -> str:
    return f"crc32:{zlib.crc32(data):08x}"


def _attribute_items(attrs: dict, own: str) -> list:
    """[[name, value]] of the attributes `attrs` but `own` (their checksum), by name, as netCDF stores
    them: text as text, numbers as lists of numbers (a list of one number reads back as a number)."""
    return [[name, value if isinstance(value, str) else np.atleast_1d(np.asarray(value)).tolist()]
            for name, value in sorted(attrs.items()) if name != own]


def checksum(name: str, dims, value, attrs: dict) -> str:
    """'crc32:<8 hex digits>' of a variable: its name, dimensions, type, shape and attributes (`attrs`,
    all but its checksum) and its data (the UTF-8 text, or the little-endian bytes), so that a
    rename, a swap or an edited attribute changes it as a changed value does. CRC-32 finds damage
    and edits made without sphcore, not a forgery."""
    array = np.asarray(value)
    if isinstance(value, str) or array.dtype.kind in "OUS":
        kind, data = "text", str(array.item() if array.ndim == 0 else value).encode()
    else:
        little = array.dtype.newbyteorder("<")
        kind, data = little.str, np.ascontiguousarray(array, dtype=little).tobytes()
    head = json.dumps([name, list(dims), kind, list(array.shape), _attribute_items(attrs, CHECKSUM)])
    return _crc(head.encode() + data)


def attributes_checksum(attrs: dict) -> str:
    """The checksum of the global attributes `attrs` (but its own), the names of the variables
    (VARIABLE_NAMES) among them."""
    return _crc(json.dumps(_attribute_items(attrs, ATTRIBUTES_CHECKSUM)).encode())


def _non_finite(values) -> str:
    return "NaN" if np.isnan(np.asarray(values, dtype=float)).any() else "an inf"


def verify(path, variables: dict, attrs: dict) -> None:
    """Raise RunFileError naming `path` (and the variable) unless the file is what sphcore wrote:
    its global attributes `attrs` match their checksum, `variables` ({name: (dims, value,
    attributes)}, every variable of the file) are the ones they list (VARIABLE_NAMES), and each
    holds finite numbers (no run file holds a NaN or an inf) and matches its checksum (its name,
    dimensions, type, attributes and data: :func:`checksum`)."""
    changed = "damaged, or changed after sphcore wrote it"
    stored = attrs.get(ATTRIBUTES_CHECKSUM)
    if stored is None:
        raise RunFileError(f"{path}: no {ATTRIBUTES_CHECKSUM}: not a run file of this sphcore (run it again)")
    if stored != attributes_checksum(attrs):
        raise RunFileError(f"{path}: the global attributes do not match their checksum ({changed})")
    if VARIABLE_NAMES not in attrs:  # a file of an older sphcore, whose checksums covered the data alone
        raise RunFileError(f"{path}: no {VARIABLE_NAMES} attribute: not a run file of this sphcore (run it again)")
    listed = str(attrs[VARIABLE_NAMES]).split()
    differ = [f"{name} is gone" for name in listed if name not in variables]
    differ += [f"{name} was added" for name in variables if name not in listed]
    if differ:
        raise RunFileError(f"{path}: not the variables sphcore wrote ({', '.join(differ)}: {changed})")
    for name, (dims, value, own) in variables.items():
        numeric = not isinstance(value, str) and np.asarray(value).dtype.kind not in "OUS"
        if numeric and not np.all(np.isfinite(value)):
            raise RunFileError(f"{path}: {name} holds {_non_finite(value)}, which no run file does ({changed})")
        if CHECKSUM not in own:
            raise RunFileError(f"{path}: {name} has no checksum ({changed})")
        if own[CHECKSUM] != checksum(name, dims, value, own):
            raise RunFileError(f"{path}: {name} does not match its checksum (its name, dimensions, type, "
                               f"attributes or data: {changed})")


def _verified(path, nc) -> tuple[dict, dict]:
    """({name: (dims, value, attributes)} of every variable of an open netCDF4 Dataset, its global
    attributes), as stored (no masking or scaling) and verified (:func:`verify`)."""
    nc.set_auto_maskandscale(False)
    variables = {name: (var.dimensions, var[...], var.__dict__) for name, var in nc.variables.items()}
    attrs = nc.__dict__
    verify(path, variables, attrs)
    return variables, attrs


def _reading(path) -> tuple[dict, dict, dict]:
    """(variables, global attributes, sizes of x2, t, t_wall) of the run file `path`, opened with
    netCDF4, held against the contract and verified (:func:`_verified`): the one reading of every
    reader (docs/data.md). RunFileError naming it when it is not a run file sphcore wrote."""
    import netCDF4

    try:
        with netCDF4.Dataset(path) as nc:
            contract_problem(path, _netcdf_variables(nc))
            variables, attrs = _verified(path, nc)
            return variables, attrs, {d: len(nc.dimensions[d]) for d in ("x2", "t", "t_wall")}
    except RunFileError:
        raise
    except Exception as exc:  # netCDF4/HDF5 report corruption with many exception types
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise RunFileError(f"{path}: not a readable run file ({reason})") from None


# -- files --------------------------------------------------------------------

def check_output_path(path) -> None:
    """Raise ParameterError("out: cannot write to '<path>': <reason>") unless a new regular
    file can be written at `path` (absent, or a regular file that can be replaced: not
    immutable, append-only or another user's in a sticky folder), its name and its temporary
    name (:func:`temporary_prefix`) fit the file system, and its folder takes new files;
    creates nothing (a probe file with the temporary name comes and goes). Call it before any work."""
    text = os.fspath(path)
    path = pathlib.Path(text)

    def fail(reason):
        raise ParameterError(f"out: cannot write to '{path}': {reason}")

    if text in ("", "-"):
        fail("give a file name (standard output is not a netCDF file)")
    try:
        folder, missing = path.absolute().parent, []
        while not os.path.exists(folder):  # nearest existing ancestor (False for a name too long too)
            folder, missing = folder.parent, [folder.name, *missing]
        name_max = longest_name(folder)
        for name in (*missing, path.name):
            if len(os.fsencode(name)) > name_max:
                fail(f"the name '{name[:12]}...{name[-8:]}' is {len(os.fsencode(name))} bytes long, more than the "
                     f"{name_max} a file name may have here")
        if path.is_symlink():
            fail("is a symbolic link (refusing to replace it)")
        if path.exists():
            mode = path.stat().st_mode
            if stat.S_ISDIR(mode):
                fail("is a directory")
            if not stat.S_ISREG(mode):
                fail("is not a regular file (a device, pipe or socket)")
            why = _unreplaceable(path)
            if why:
                fail(why)
        if not folder.is_dir():
            fail(f"'{folder}' is not a directory")
        if not os.access(folder, os.W_OK | os.X_OK):
            fail(f"folder '{folder}' is not writable")
        fd, probe = tempfile.mkstemp(dir=folder, prefix=temporary_prefix(path.name, name_max), suffix=".tmp")
        os.close(fd)
        os.remove(probe)
    except OSError as exc:  # a path too long, a loop of links, a folder that cannot be searched
        fail(exc.strerror or str(exc))


def longest_name(folder) -> int:
    """The longest file name (bytes) the file system of `folder` takes."""
    try:
        return os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def _writer() -> str:
    """'HOST-PID' of this process (HOST: 8 hex digits of SHA-256 of the host's name; PID 7 digits at
    least, so that one name has one temporary stem), the part of a temporary name that says who
    writes it (:func:`_remove_stale`)."""
    return f"{hashlib.sha256(socket.gethostname().encode()).hexdigest()[:8]}-{os.getpid():07d}"


def temporary_prefix(name: str, name_max: int) -> str:
    """The start of the temporary name of a write of `name` by this process: '.NAME.HOST-PID.'
    (:func:`_writer`), NAME cut so that the whole temporary name (plus mkstemp's 8 characters and
    '.tmp') fits in `name_max` bytes."""
    stem, writer = name, _writer()
    while len(os.fsencode(f".{stem}.{writer}.")) + 12 > name_max:
        stem = stem[:-1]
    return f".{stem}.{writer}."


def _remove_stale(path: pathlib.Path) -> None:
    """Remove the temporary files a write of `path` left behind on this host when its process was
    killed (SIGKILL, a node lost: no handler ran): those whose writer (HOST-PID, :func:`temporary_prefix`)
    is this host's and no longer runs. Another host's are left alone (its processes cannot be asked)."""
    prefix = temporary_prefix(path.name, longest_name(path.parent))
    stem, host = prefix.rsplit(".", 2)[0] + ".", _writer().split("-")[0]
    for tmp in path.parent.glob(f"{glob.escape(stem)}{host}-*.tmp"):
        pid = tmp.name[len(stem) + len(host) + 1:].split(".")[0]
        if pid.isdigit() and not _running(int(pid)):
            tmp.unlink(missing_ok=True)


def _running(pid: int) -> bool:
    """True when process `pid` runs on this host (another user's too)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


#: FS_IOC_GETFLAGS (Linux) and the flags of a file that cannot be replaced (chattr +i, +a)
_GETFLAGS, _IMMUTABLE, _APPEND_ONLY = 0x80086601, 0x10, 0x20


def _unreplaceable(path: pathlib.Path) -> str | None:
    """Why the regular file `path` cannot be replaced by a rename, or None: immutable or append-only
    (Linux file attributes, where the file system has them), or another user's in a sticky folder."""
    try:
        import fcntl

        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        try:
            flags = bytearray(8)
            fcntl.ioctl(fd, _GETFLAGS, flags, True)
        finally:
            os.close(fd)
        value = int.from_bytes(flags[:4], sys.byteorder)
        if value & (_IMMUTABLE | _APPEND_ONLY):
            return f"is {'immutable' if value & _IMMUTABLE else 'append-only'} (chattr), so it cannot be replaced"
    except (ImportError, OSError):  # no such flags here, or the file cannot be opened to ask
        pass
    folder = path.absolute().parent.stat()
    uid = os.geteuid() if hasattr(os, "geteuid") else 0
    if folder.st_mode & stat.S_ISVTX and uid not in (0, folder.st_uid, path.stat().st_uid):
        return "belongs to another user in a sticky folder, so it cannot be replaced"
    return None


class Interrupted(BaseException):
    """SIGTERM or SIGHUP (the signal's name is the message): unwinds like KeyboardInterrupt, so a
    write's temporary file goes; the CLI exits with one line and status 128 + the signal."""


_Interrupted = Interrupted


def raise_interrupted(signum, frame):
    """A signal handler: raise Interrupted('SIGTERM')."""
    raise Interrupted(signal.Signals(signum).name)


_raise_interrupted = raise_interrupted


class DiskFullError(ValueError):
    """No space left on the device of a run file's folder: nothing was written, the old file is kept."""


def _netcdf(variables: dict, attrs: dict, path: str) -> None:
    """Write `contents` to `path` with netCDF4, as :func:`_stored` has it: no _FillValue on any
    variable (none holds a NaN), every variable with its checksum, the global attributes with theirs."""
    import netCDF4

    variables, attrs = _stored(variables, attrs)
    with netCDF4.Dataset(path, "w", format="NETCDF4") as nc:
        for name in ("x2", "t", "t_wall"):
            nc.createDimension(name, len(variables[name][1]))
        for name, (dims, value, own) in variables.items():
            var = nc.createVariable(name, str if isinstance(value, str) else value.dtype, dims, fill_value=False)
            var.setncatts(own)
            var[...] = np.array(value, dtype=object) if isinstance(value, str) else value
        nc.setncatts(attrs)


def write(result, path, command: str | None = None, same_run: bool = False) -> pathlib.Path:
    """Write a RunResult to `path`, atomically: a temporary file in the same folder, fsync,
    rename, so a killed run leaves no file that looks complete (and SIGTERM/SIGHUP/Ctrl-C
    leave no temporary file). Creates parent folders; raises ValueError on a NaN or a
    full disk (the old file, if any, is kept). With `same_run` (the pipeline's keyed run paths)
    it refuses to replace a run file of other parameters (:func:`check_replace`)."""
    variables, attrs = contents(result, command)
    check_output_path(path)
    if same_run:
        check_replace(path, result.params)
    path = pathlib.Path(path)
    made = [folder for folder in (path.parent, *path.parent.parents) if not folder.exists()]
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        _remove_stale(path)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=temporary_prefix(path.name, longest_name(path.parent)),
                                   suffix=".tmp")
    except OSError as exc:
        _remove_empty(made)
        if exc.errno == errno.ENOSPC:
            raise DiskFullError(f"no space left on device at '{path.parent}'") from None
        raise
    os.close(fd)
    handlers = {}
    if hasattr(signal, "SIGTERM"):
        try:
            handlers = {s: signal.signal(s, raise_interrupted) for s in (signal.SIGTERM, signal.SIGHUP)}
        except ValueError:  # not the main thread: leave the handlers alone
            handlers = {}
    need = (1 << 20) + sum(np.asarray(v).nbytes for _, v in variables.values() if not isinstance(v, str))
    try:
        _netcdf(variables, attrs, tmp)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual permissions
        os.replace(tmp, path)
    except (OSError, RuntimeError) as exc:
        # HDF5 reports ENOSPC as a generic 'HDF error', and as EACCES on a disk with no block
        # left: judge by the room left, before the temporary file gives its blocks back
        code = getattr(exc, "errno", None)
        full = code == errno.ENOSPC or ("HDF error" in str(exc) or code == errno.EACCES) and _disk_full(path.parent, need)
        pathlib.Path(tmp).unlink(missing_ok=True)
        _remove_empty(made)
        if full:
            raise DiskFullError(f"no space left on device at '{path.parent}'") from None
        raise
    except BaseException:
        pathlib.Path(tmp).unlink(missing_ok=True)
        _remove_empty(made)
        raise
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
    return path


def _remove_empty(folders) -> None:
    """Remove the folders a failed write made for its file, deepest first, where still empty."""
    for folder in folders:
        try:
            folder.rmdir()
        except OSError:
            return


def _disk_full(folder, need: int = 1 << 20) -> bool:
    """True when `folder` has less room than `need` bytes, what the run file needs (HDF5
    reports ENOSPC as a generic 'HDF error')."""
    try:
        stat_ = os.statvfs(folder)
        return stat_.f_bavail * stat_.f_frsize < need
    except OSError:
        return False


def run_params(attrs: dict) -> RunParams:
    """The RunParams of a run file, from its attributes (the inverse of `RunParams.as_attrs`)."""
    fields = {}
    for f in dataclasses.fields(RunParams):
        value = attrs[f.name]
        if f.name == "hdx":
            value = attrs["hdx_requested"]
        elif f.name == "stability_bound":
            value = bool(value)
        elif f.name == "wall_layers":
            value = None if value == -1 else int(value)
        elif f.name == "snapshot_times":
            value = tuple(np.atleast_1d(value).tolist()) if not isinstance(value, str) else ()
        elif isinstance(value, np.generic):
            value = value.item()
        fields[f.name] = value
    p = RunParams(**fields)
    coefficients = plugin_attrs(p.extension, with_module=False)
    recorded = {k: _attr_value(attrs.get(k)) for k in coefficients}
    if recorded != coefficients:  # another formula under the plug-in's name: another run
        raise ValueError(f"extension {p.extension}: the file's coefficients {recorded} are not those of the "
                         f"plug-in loaded ({coefficients})")
    return p


@functools.lru_cache(maxsize=None)  # a plan labels its few h and h/dx values thousands of times
def label(x: float) -> str:
    """A number as a file-name fraction: 0.05 -> '1-20', 512/15 -> '512-15', 20 -> '20', 1.5 -> '3-2'."""
    f = Fraction(x).limit_denominator(10 ** 6)
    if float(f) != x:
        f = Fraction(repr(x))
    return str(f.numerator) if f.denominator == 1 else f"{f.numerator}-{f.denominator}"


def _key_fields(p: RunParams) -> dict:
    """The fields of `p` that differ from the defaults of its scheme (as `cli.argv` writes them),
    NOT_IN_KEY and the fields the run ignores (`RunParams.ignored`) aside, as JSON values; scheme,
    extension, h and hdx always."""
    defaults, ignored = _defaults(p.scheme, p.extension, p.h, p.hdx), p.ignored
    out = {}
    for f in dataclasses.fields(RunParams):
        value = getattr(p, f.name)
        if f.name in NOT_IN_KEY or f.name in ignored or (value == getattr(defaults, f.name)
                                                         and f.default is not dataclasses.MISSING):
            continue
        out[f.name] = list(value) if isinstance(value, tuple) else value
    out.update(plugin_attrs(p.extension, with_module=False))
    return out


def plugin_attrs(name: str, with_module: bool = True) -> dict:
    """A plug-in extension's coefficients (``extension_<field>``, booleans as 0/1) and, with
    `with_module`, the module it came from (``extension_module``): what its run key and run file
    carry, so that another formula under the same name is another run (docs/data.md); an
    uncapped beta_max is the text "inf". {} for a built-in extension, whose key is its name alone."""
    if not extensions.is_plugin(name):
        return {}
    ext = extensions.get(name)
    out = {f"extension_{k}": float(v) if math.isfinite(v) else "inf" for k, v in ext.coefficients.items()}
    return {**out, "extension_module": ext.module} if with_module else out


@functools.lru_cache(maxsize=None)
def _defaults(scheme: str, extension: str, h: float, hdx: float) -> RunParams:
    """The RunParams of a scheme, extension, h and h/dx with every other field at its default (a
    plan keys thousands of runs on a few hundred of these)."""
    return RunParams(scheme=scheme, extension=extension, h=h, hdx=hdx)


def run_key(p: RunParams) -> str:
    """Ten hex digits of SHA-256 over every RunParams field of `p` that is not at its default (a
    field added later at its default leaves every key as it was), NOT_IN_KEY and the fields the run
    ignores aside (ASM's ghosts take no wall_volume): two runs that differ in any parameter that
    changes their numbers have different keys. Floats enter exactly (their repr)."""
    text = json.dumps(_key_fields(p), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:10]


def other_parameters(a: RunParams, b: RunParams) -> list[tuple]:
    """[(field, value in a, value in b)] of the fields in which `a` and `b` differ, NOT_IN_KEY and
    those both runs ignore aside (as :func:`run_key`: a file of the same run under another ignored
    value is the same run, and the pipeline neither remakes nor refuses to replace it)."""
    skip = set(NOT_IN_KEY) | (set(a.ignored) & set(b.ignored))
    return [(f.name, getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(RunParams)
            if f.name not in skip and getattr(a, f.name) != getattr(b, f.name)]


def as_recorded(p: RunParams) -> RunParams:
    """`p` as its run file records it (what :func:`stored_params` reads back): the gradient the scene
    used (the couette scene has none), as `contents` writes it."""
    from .scenes import from_params

    gradp = from_params(p).gradp
    return p if gradp == p.gradp else dataclasses.replace(p, gradp=gradp)


def describe_difference(differ: list[tuple], there: str = "there", here: str = "here") -> str:
    """'mu 0.744 there, 1 here; h ...' of :func:`other_parameters` (three fields at most)."""
    text = "; ".join(f"{name} {a!r} {there}, {b!r} {here}" for name, a, b in differ[:3])
    return text + ("; ..." if len(differ) > 3 else "")


def stored_params(path, attrs: dict) -> RunParams:
    """The RunParams a run file records, from its attributes (`attrs`, as :func:`check` returns
    them); RunFileError naming `path` when they cannot be read back."""
    try:
        return run_params(attrs)
    except (KeyError, TypeError, ValueError) as exc:
        raise RunFileError(f"{path}: its run parameters cannot be read ({' '.join(str(exc).split())})") from None


def check_replace(path, p: RunParams) -> None:
    """ParameterError("out: ...") when `path` is a run file of another run than `p` (a keyed run
    path of the pipeline must never change its content): call before any work. A file that is
    not a readable run file may be replaced."""
    path = pathlib.Path(path)
    if not path.is_file():
        return
    try:
        old = stored_params(path, check(path))
    except RunFileError:
        return
    differ = other_parameters(old, as_recorded(p))
    if differ:
        raise ParameterError(f"out: refusing to replace '{path}': it holds another run "
                             f"({describe_difference(differ)})")


def read(path):
    """One run file as an xarray Dataset, in memory (file closed), as every reader reads it
    (:func:`_reading`). Raises RunFileError naming the file if it is missing, unreadable (corrupt,
    truncated), lacks a variable of the contract, or is not what sphcore wrote (:func:`verify`)."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise RunFileError(f"{path}: no such run file")
    variables, attrs, _ = _reading(path)
    return _dataset(variables, attrs)


def check(path) -> dict:
    """Raise RunFileError naming `path` unless it opens as netCDF, holds every variable of the
    contract and is what sphcore wrote (:func:`verify`): the test of
    :func:`sphcore.pipeline.check_runs`, the reading of every reader (:func:`_reading`) without
    xarray, through the verification record (:func:`checked`). Returns the file's global attributes."""
    found = checked([path])[pathlib.Path(path)]
    if isinstance(found, RunFileError):
        raise found
    return found["attrs"]


def checked(paths, record: bool = True) -> dict:
    """{path: its reading or its RunFileError} of the run files `paths`: a reading is {"values":
    the run key and the scalars, "attrs": the global attributes, "sizes": of x2, t, t_wall} (:func:`_scan`
    without arrays). A file whose stamp (:func:`_stamp`) is the one its folder's verification
    record (:data:`RECORD`) holds for it is not opened: its reading is the recorded one. Every
    other file is read and verified (:func:`_reading`), and a reading that verified is recorded
    unless the file changed while it was read or its status is younger than :data:`SETTLE_S`
    (docs/data.md, "The verification record"). `record=False` reads every file and records nothing."""
    folders = {}
    for given in paths:  # a message names a file as it was given
        folders.setdefault(pathlib.Path(given).parent, {})[pathlib.Path(given)] = given
    out, reader = {}, _reader()
    for folder, group in folders.items():
        kept = _load_record(folder, reader) if record else {}
        fresh = {}
        for path, given in group.items():
            stamp = _stamp(path)
            entry = kept.get(path.name)
            if stamp is not None and entry is not None and entry[0] == stamp:
                out[path] = _from_entry(entry)
                continue
            try:
                out[path] = _scan(given)
            except RunFileError as exc:
                out[path] = exc
                continue
            settled = stamp is not None and time.time_ns() - stamp[2] > SETTLE_S * 1e9
            if record and settled and _stamp(path) == stamp:
                fresh[path.name] = _to_entry(stamp, out[path])
        if fresh:
            _write_record(folder, reader, {**kept, **fresh})
    return out


# -- the verification record: each run file's reading, kept under the file's stamp ---------------------

#: the file in a folder of run files that holds, for each of them that verified, its stamp and its
#: reading (docs/data.md, "The verification record"); a cache: deleting it costs one full reading
RECORD = ".sphcore-verified.json"
#: how old (seconds) a file's status must be for its reading to be recorded: file systems stamp
#: times at a coarse tick, so a second write within the tick of the first could keep the stamp
SETTLE_S = 2.0


def _stamp(path) -> list | None:
    """[size, mtime_ns, ctime_ns, inode, device] of `path`, None when it cannot be stat'ed. The
    ctime cannot be set by a user (``touch -d`` and ``os.utime`` set it to now), so any write,
    rename over, chmod or restored mtime changes the stamp."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return [st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino, st.st_dev]


@functools.lru_cache(maxsize=1)
def _reader() -> str:
    """What a recorded reading depends on: the simulation sources (this module's reading and
    checks among them, `sources.hashes`) and the netCDF4 and numpy that decoded it; a record of
    another reader is ignored."""
    versions = " ".join(f"{name} {importlib.metadata.version(name)}" for name in ("netCDF4", "numpy"))
    return f"{sources.hashes()['sim']} {versions}"


def _encoded(value):
    """An attribute as netCDF4 gives it, in JSON: text as is, a number or array as [dtype, value(s)]."""
    if isinstance(value, str):
        return value
    array = np.asarray(value)
    return [array.dtype.str, array.tolist()]


def _decoded(value):
    """The inverse of :func:`_encoded`: the same types netCDF4 gives (np.float64, np.ndarray ...)."""
    if isinstance(value, str):
        return value
    dtype, data = value
    return np.array(data, dtype=dtype) if isinstance(data, list) else np.dtype(dtype).type(data)


def _to_entry(stamp: list, scan: dict) -> list:
    return [stamp, {k: _encoded(v) for k, v in scan["attrs"].items()}, scan["values"], scan["sizes"]]


def _from_entry(entry: list) -> dict:
    _, attrs, values, sizes = entry
    return {"values": values, "attrs": {k: _decoded(v) for k, v in attrs.items()}, "arrays": {}, "sizes": sizes}


def _load_record(folder: pathlib.Path, reader: str) -> dict:
    """{file name: entry} of the verification record of `folder`; {} when there is none, it cannot
    be read or parsed, or it was made by another reader (:func:`_reader`)."""
    try:
        with open(folder / RECORD, encoding="utf-8") as f:
            record = json.load(f)
        return record["files"] if record.get("reader") == reader and isinstance(record.get("files"), dict) else {}
    except (OSError, ValueError, AttributeError, KeyError):
        return {}


def _write_record(folder: pathlib.Path, reader: str, files: dict) -> None:
    """Write the verification record of `folder` (:func:`write_cache`), its entries of files no
    longer there left out."""
    try:
        present = set(os.listdir(folder))
    except OSError:
        return
    text = json.dumps({"reader": reader, "files": {n: e for n, e in sorted(files.items()) if n in present}})
    write_cache(folder / RECORD, text.encode())


def write_atomic(path: pathlib.Path, data: bytes) -> None:
    """Write `data` to `path` atomically (a temporary file beside it with the usual permissions,
    renamed over it), its folder made if need be: a failure leaves the last file whole and no
    temporary file beside it, and is raised."""
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f"{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:  # the temporary file goes on any error or signal
        if tmp is not None:
            pathlib.Path(tmp).unlink(missing_ok=True)
        raise


def write_cache(path: pathlib.Path, data: bytes) -> None:
    """`write_atomic`, where a folder that takes no file keeps none: a cache (the verification
    record, the pipeline's plan and look record) loses nothing but time."""
    try:
        write_atomic(path, data)
    except OSError:
        pass


def _netcdf_variables(nc) -> dict:
    """{name: (dimensions, is_text)} of an open netCDF4 Dataset, for :func:`contract_problem`."""
    return {n: (v.dimensions, v.dtype is str or getattr(v.dtype, "kind", "") in "OUS")
            for n, v in nc.variables.items()}


def _run_attr(attrs: dict, name: str):
    """Attribute `name` of one run as a scalar (-1 if absent, lists comma-joined)."""
    value = _attr_value(attrs.get(name))
    return ",".join(map(str, value)) if isinstance(value, list) else value


def _scan(path, profiles: bool = False) -> dict:
    """The scalars, attrs and sizes (and with `profiles` the arrays) of one run file, as every reader
    reads it (:func:`_reading`: netCDF4 alone, every variable read and verified)."""
    variables, attrs, sizes = _reading(path)
    values = {n: _item(variables[n][1]) for n in (*RUN_KEY, *SCALARS) if n in variables}
    arrays = {n: np.asarray(variables[n][1]) for n in
              ("x2", "t", "t_wall", "u_exact", "u_mean", *PROFILES, *SERIES) if n in variables} if profiles else {}
    return {"values": values, "attrs": attrs, "arrays": arrays, "sizes": sizes}


def _item(value):
    """A scalar variable's value as a Python scalar (strings come back as str)."""
    return value if isinstance(value, str) else np.asarray(value).item()


def _coordinates(scans, paths, origins) -> dict:
    """{name: list along run} of every coordinate of :func:`scalars`: ORIGIN, every RunParams field
    (``hdx`` as requested; -1 where a file has no such attribute) and OUTCOME."""
    coords = {name: [origin[i] for origin in origins] for i, name in enumerate(ORIGIN)}
    for f in dataclasses.fields(RunParams):
        coords[f.name] = [_run_attr(s["attrs"], "hdx_requested" if f.name == "hdx" else f.name) for s in scans]
    coords["hdx_used"] = [s["values"]["hdx"] for s in scans]
    for name in ("hdx_requested", "dx", "stop_reason", "state", "dt_bound", "git_commit", "git_dirty", "created"):
        coords[name] = [_run_attr(s["attrs"], name) for s in scans]
    coords["diverged_reason"] = [str(s["attrs"].get("diverged_reason", "")) for s in scans]
    coords["nodes"] = [s["sizes"]["x2"] for s in scans]
    coords["path"] = [str(path) for path in paths]
    return coords


#: units and long names of the coordinates of :func:`scalars` that the run file names otherwise
STACKED = {"hdx": ("1", "h/dx requested"), "hdx_used": VARIABLES["hdx"]}


def _indexed(data: dict, coords: dict):
    """A Dataset along ``run`` whose coordinates (ORIGIN, the parameters, OUTCOME) all form its one
    index, so that ``sel`` takes any combination of them; units and long names on the variables."""
    import xarray as xr

    ds = xr.Dataset(data, coords={name: ("run", np.asarray(values)) for name, values in coords.items()})
    for name, var in ds.variables.items():
        if name in STACKED or name in VARIABLES:
            var.attrs.update(zip(("units", "long_name"), STACKED.get(name) or VARIABLES[name]))
    levels = [name for name in (*ORIGIN, *(f.name for f in dataclasses.fields(RunParams)), *OUTCOME) if name in coords]
    return ds.set_index(run=levels)


def _stack(scans, paths, origins):
    """The run-indexed scalars Dataset of `scans` (see :func:`scalars`)."""
    data = {}
    for name in SCALARS:
        values = [s["values"].get(name) for s in scans]
        if all(isinstance(v, int) for v in values):  # the counts (steps, pairs) stay integers
            data[name] = ("run", np.array(values, dtype=np.int64))
        else:
            data[name] = ("run", np.array([np.nan if v is None else v for v in values], dtype=float))
    return _indexed(data, _coordinates(scans, paths, origins))


def scalars(paths, origins=None):
    """The runs `paths` as one xarray Dataset along ``run``: every scalar variable (NaN where a
    run has none, e.g. v_rms_rel of any model but wcsph) and, as coordinates that together
    index ``run`` (``ds.sel`` takes any combination of them), ORIGIN (`origins`, {path: (experiment,
    study, case)}; "" where not given), every RunParams field (``hdx`` as requested) and OUTCOME
    (``hdx_used``, ``stop_reason``, the file ``path`` ...). A path given twice is one run. No
    profile is kept (see :func:`profiles`); a file unchanged since it verified is not opened
    (:func:`checked`)."""
    paths = sorted({pathlib.Path(p) for p in paths})
    if not paths:
        raise RunFileError("no run files given")
    origins = origins or {}
    found = checked(paths)
    for path in paths:
        if isinstance(found[path], RunFileError):
            raise found[path]
    return _stack([found[p] for p in paths], paths, [origins.get(p, ("", "", "")) for p in paths])


#: the first line of a manifest: how many runs it lists and the checksum of the lines below it
MANIFEST_HEAD = "# sphcore manifest of {runs} runs, {checksum} of the lines below"
MANIFEST_HEAD_PATTERN = re.compile(r"# sphcore manifest of (\d+) runs, (crc32:[0-9a-f]{8}) of the lines below\Z")


def read_manifest(path) -> dict:
    """{run file path: (experiment, study, case, key)} of an experiment's manifest (:data:`MANIFEST`,
    paths relative to its folder; `key` the :func:`recorded_key` of the run its file holds). Raises
    RunFileError naming it, in one line, when it cannot be read, is not a manifest, has a row
    without its five fields or was changed after it was written (its first line, MANIFEST_HEAD,
    counts its runs and carries the checksum of the lines below it: a manifest cut short is refused,
    not read as the manifest of a config of fewer runs)."""
    path = pathlib.Path(path)
    try:
        head, _, body = path.read_text(encoding="utf-8").partition("\n")
        rows = list(csv.reader(body.splitlines()))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise RunFileError(f"{path}: not a readable manifest ({' '.join(str(exc).split())})") from None
    stated = MANIFEST_HEAD_PATTERN.match(head)
    if not stated or not rows or tuple(rows[0]) != MANIFEST_COLUMNS:
        first = MANIFEST_HEAD.format(runs="N", checksum="crc32:...")
        raise RunFileError(f"{path}: not a manifest of sphcore runs (a first line {first!r}, then the columns "
                           f"{','.join(MANIFEST_COLUMNS)} expected)")
    for line, row in enumerate(rows[1:], 3):
        if len(row) != len(MANIFEST_COLUMNS) or not all(row[i] for i in (0, 1, 2, 4)):
            raise RunFileError(f"{path}: line {line} is not a row of {len(MANIFEST_COLUMNS)} fields ("
                               f"{', '.join(MANIFEST_COLUMNS)}; only case may be empty): {','.join(row)!r}")
    if int(stated[1]) != len(rows) - 1 or stated[2] != _crc(body.encode()):
        raise RunFileError(f"{path}: changed after it was written (its first line says {stated[1]} runs and "
                           f"{stated[2]}; it lists {len(rows) - 1}, {_crc(body.encode())})")
    return {path.parent / row[0]: tuple(row[1:]) for row in rows[1:]}


def manifest_text(rows) -> str:
    """The text of a manifest: MANIFEST_HEAD, then the CSV of `rows`, (path relative to the
    manifest's folder, experiment, study, case, key) tuples (:data:`MANIFEST_COLUMNS`)."""
    import io as text_io

    out = text_io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(MANIFEST_COLUMNS)
    writer.writerows(sorted(rows))
    body = out.getvalue()
    return MANIFEST_HEAD.format(runs=body.count("\n") - 1, checksum=_crc(body.encode())) + "\n" + body


def recorded_key(p: RunParams) -> str:
    """The run key (:func:`run_key`) of the parameters a run file of `p` records (:func:`as_recorded`;
    the key of its path but for a scene without a pressure gradient): a manifest's ``key``, which
    :func:`open_runs` holds against the file's own."""
    return run_key(as_recorded(p))


def _origins(paths, folder: pathlib.Path) -> tuple[dict, dict, list, list]:
    """({path: (experiment, study, case)} of the files `paths` a manifest lists or that no manifest
    governs, {path: key} of the listed ones, [the files the nearest manifest above them does not
    list], [the runs under `folder` that a manifest lists and no file holds]): a manifest governs
    the files of its folder and below."""
    manifests, origins, keys, stale = {}, {}, {}, []

    def nearest(where: pathlib.Path):
        if where not in manifests:
            candidate = where / MANIFEST
            parent = where.parent
            manifests[where] = (read_manifest(candidate) if candidate.is_file() else
                                None if parent == where else nearest(parent))
        return manifests[where]

    for path in paths:
        resolved = path.resolve()
        manifest = nearest(resolved.parent)
        if manifest is None:
            origins[path] = ("", "", "")
        elif resolved in manifest:
            experiment, study, case, keys[path] = manifest[resolved]
            origins[path] = (experiment, study, case)
        else:
            stale.append(path)
    top = folder.resolve()
    for where in [top, *(m.resolve().parent for m in folder.rglob(MANIFEST))]:
        nearest(where)
    listed = {run for manifest in manifests.values() if manifest for run in manifest}
    missing = sorted(run for run in listed if run.is_relative_to(top) and not run.exists())
    return origins, keys, stale, missing


class StaleRunsWarning(UserWarning):
    """:func:`open_runs` left out run files that no config of their experiment makes any more."""


class MissingRunsWarning(UserWarning):
    """:func:`open_runs` found no file for runs that the manifest of their experiment lists."""


def open_runs(folder):
    """Every run file under `folder` (recursively, ``*.nc``): :func:`scalars` of each along ``run``,
    with its experiment, study (``grid`` or the report of a case) and case from the manifest of
    its experiment (:data:`MANIFEST`, in the experiment's ``runs`` folder). A file the manifest
    does not list (a run of an earlier config, or one written there by hand) is left out, with one
    :class:`StaleRunsWarning`, and so is, with one :class:`MissingRunsWarning`, a run it lists whose
    file is missing (a pipeline not run to its end); a file under no manifest (runs of the command
    line) is read with experiment, study and case "". Profiles and wall series: :func:`profiles` of
    a selection, or :func:`read` of one ``path``. Raises RunFileError naming a missing folder, one
    without run files, a bad file, a bad manifest (:func:`read_manifest`) or a file that holds
    another run than the manifest's row of its path (its key: a file copied onto another's path)."""
    if isinstance(folder, (str, bytes)) and not folder.strip():  # Path('') is the working directory, .venv and all
        raise RunFileError(f"open_runs: the folder is an empty path {folder!r} (give the runs' folder; '.' for the "
                           "working directory)")
    folder = pathlib.Path(folder)
    if not folder.is_dir():
        raise RunFileError(f"{folder}: {'not a folder' if folder.exists() else 'no such folder'}")
    origins, keys, stale, missing = _origins(sorted(folder.rglob("*.nc")), folder)
    if stale:
        warnings.warn(f"open_runs: left out {len(stale)} run file(s) under {folder} that the manifest of their "
                      f"experiment does not list (made by an earlier config; e.g. {stale[0]})",
                      StaleRunsWarning, stacklevel=2)
    if missing:
        warnings.warn(f"open_runs: {len(missing)} run(s) under {folder} that the manifest of their experiment "
                      f"lists have no file (e.g. {missing[0]}): `snakemake all` makes them",
                      MissingRunsWarning, stacklevel=2)
    if not origins:
        raise RunFileError(f"{folder}: no run files (*.nc){' that its experiment makes' if stale else ''}")
    paths = sorted(origins)
    found = checked(paths)  # a file unchanged since it verified is not opened
    for path in paths:
        if isinstance(found[path], RunFileError):
            raise found[path]
        own = run_key(stored_params(path, found[path]["attrs"])) if path in keys else None  # as recorded already
        if own != keys.get(path):
            raise RunFileError(f"{path}: holds another run than the manifest lists at this path (the file's key "
                               f"{own}, the manifest's {keys[path]}: a run file copied or moved onto another's path)")
    return _stack([found[path] for path in paths], paths, [origins[path] for path in paths])


def _run_table(runs, caller: str) -> dict:
    """{coordinate: 1-D array along run} of a selection of :func:`scalars` or :func:`open_runs` in
    any shape (``sel`` of a full key leaves no ``run`` dimension); ValueError in one line otherwise."""
    import xarray as xr

    if not isinstance(runs, xr.Dataset):
        raise ValueError(f"{caller}: expected runs of sphcore.open_runs or io.scalars (an xarray Dataset), "
                         f"got {type(runs).__name__}")
    if "path" not in runs.coords or runs["path"].dims not in ((), ("run",)):
        raise ValueError(f"{caller}: the Dataset has no 'path' coordinate along 'run': select the runs from "
                         "sphcore.open_runs or io.scalars")
    n = runs.sizes.get("run", 1) if runs["path"].dims else 1
    if n == 0:
        raise ValueError(f"{caller}: the selection holds no run")
    table = {}
    for name, var in runs.coords.items():
        if var.dims == ("run",) and name != "run":
            table[name] = np.asarray(var.values)
        elif var.dims == () and name != "run":
            table[name] = np.repeat(np.asarray(var.values)[None], n)
    return table


def profiles(runs) -> dict:
    """The profiles and wall series of the runs of a selection of :func:`open_runs` (or
    :func:`scalars`), one Dataset per scheme, h and h/dx (the runs that share their nodes ``x2``),
    keyed ``"eulerian_h1-20_hdx512-15"`` (h and h/dx as in the run paths): ``u, lap, u_std (run,
    snapshot, x2)`` with the times ``t (run, snapshot)``, the wall series ``u_wall, ... (run,
    sample)`` with ``t_wall (run, sample)``, NaN-padded to the longest run of that key only, and
    the coordinates of the selection (``sel`` on any of them). Takes any selection, a single run
    (``sel`` of a full key) too; anything else is a ValueError in one line."""
    table = _run_table(runs, "io.profiles")
    groups = {}
    for i, (scheme, h, hdx) in enumerate(zip(table["scheme"], table["h"], table["hdx"])):
        groups.setdefault((str(scheme), float(h), float(hdx)), []).append(i)
    out = {}
    for scheme, h, hdx in sorted(groups, key=lambda k: (k[0], -k[1], k[2])):
        pick = groups[scheme, h, hdx]
        scans = [_scan(pathlib.Path(table["path"][i]), profiles=True) for i in pick]
        out[f"{scheme}_h{label(h)}_hdx{label(hdx)}"] = _profiles(scans, {n: v[pick] for n, v in table.items()})
    return out


def _profiles(scans, coords):
    """Profiles and wall series of runs on the same nodes, stacked along ``run``."""
    x2 = scans[0]["arrays"]["x2"]
    for scan, path in zip(scans, coords["path"]):
        if not np.array_equal(scan["arrays"]["x2"], x2):
            raise RunFileError(f"{path}: its nodes x2 differ from those of {coords['path'][0]} (same scheme, h, h/dx)")
    n_snap = max(s["sizes"]["t"] for s in scans)
    n_wall = max(s["sizes"]["t_wall"] for s in scans)

    def stacked(name, length):
        rows = [s["arrays"][name] for s in scans]
        out = np.full((len(rows), length) + rows[0].shape[1:], np.nan)
        for i, row in enumerate(rows):
            out[i, :len(row)] = row
        return out

    data = {"t": (("run", "snapshot"), stacked("t", n_snap)), "t_wall": (("run", "sample"), stacked("t_wall", n_wall)),
            "u_exact": (("run", "x2"), np.stack([s["arrays"]["u_exact"] for s in scans]))}
    if all("u_mean" in s["arrays"] for s in scans):  # time-window runs
        data["u_mean"] = (("run", "x2"), np.stack([s["arrays"]["u_mean"] for s in scans]))
    for name in PROFILES:
        if all(name in s["arrays"] for s in scans):
            data[name] = (("run", "snapshot", "x2"), stacked(name, n_snap))
    for name in SERIES:
        data[name] = (("run", "sample"), stacked(name, n_wall))
    return _indexed(data, coords).assign_coords(x2=("x2", x2, {"units": VARIABLES["x2"][0],
                                                             "long_name": VARIABLES["x2"][1]}))
