r"""Boundary extensions: how the field is continued into the wall (docs/extensions.md).

Every extension is one small registered object. All of them share one
affine form for the value given to a wall point b seen from fluid point a
(wall velocity U_B, fluid distance d_a > 0, wall depth d_b > 0):

.. math::

    u_b = k_U U_B - k_m u(\text{mirror of } b) - k_s \tilde u(x_b)
          + \tau\,[(1-\beta) u_a + \beta U_B],
    \qquad \beta = \min(\beta_{max}, 1 + d_b/d_a),

where :math:`\tilde u` is the Shepard average of the fluid field at x_b.
The schemes only ever evaluate this form, so they never branch on a name.

========  =====================================  ==============================
name      paper                                  coefficients
========  =====================================  ==============================
U0M       dummy particles, eq. (10)              k_U = 1
ASM       ghost particles, eq. (11)              k_U = 2, k_m = 1
TAK       Takeda et al. 1994, eq. (12)           tau = 1, beta_max = inf
TAKR      re-normalised Takeda, ref. [11]        TAK, Laplacian / Gamma_a
TAKC      Morris et al. 1997 (beyond paper)      tau = 1, beta_max = 1.5
ADAMI     Adami, Hu & Adams 2012 (beyond paper)  k_U = 2, k_s = 1
========  =====================================  ==============================

TAK gives u_b - u_a = -(1 + d_b/d_a)(u_a - U_B): the extension is linear
through U_B at the wall (paper Fig. 4). TAKR divides the TAK Laplacian by
Gamma_a = sum_{b in fluid} V_b W_ab (continuous: the integral of W over the
fluid), which makes it exact on quadratic profiles (paper sec. V, last
paragraph): our reconstruction of ref. [11].

A user's own wall condition of this form is a *plug-in*: a module outside the
package defining ``EXTENSION = Extension(...)``, loaded by :func:`load_plugin`
(docs/extensions.md, "Your own wall condition").
"""
from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import keyword
import math
import pathlib

import numpy as np

from . import registry


@dataclasses.dataclass(frozen=True)
class Extension:
    name: str
    description: str
    k_wall: float = 0.0
    k_mirror: float = 0.0
    k_shepard: float = 0.0
    takeda: float = 0.0
    beta_max: float = math.inf
    renormalise: bool = False
    #: where a plug-in came from (the module name or .py path :func:`load_plugin` read); None: built in
    module: str | None = None

    def __post_init__(self):
        problem = invalid(self)
        if problem:
            raise ValueError(f"extension {self.name!r}: {problem}")

    @property
    def coefficients(self) -> dict:
        """The affine form's coefficients by field name: what makes the extension (its run key)."""
        return {f: getattr(self, f) for f in COEFFICIENTS}

    @property
    def wall_points(self) -> str:
        """'mirror': wall points are mirror images of fluid points (ghosts,
        rebuilt as the fluid moves); 'lattice': a fixed wall lattice."""
        return "mirror" if self.k_mirror else "lattice"

    @property
    def singular_at_wall(self) -> bool:
        """True if beta -> infinity as d_a -> 0 (uncapped Takeda)."""
        return bool(self.takeda) and not math.isfinite(self.beta_max)

    def without_takeda(self) -> "Extension":
        """The form with its Takeda term taken out (tau = 0): what remains of it on a node on the
        wall, where uncapped Takeda's term is its limit d_a -> 0 (`sphcore.schemes.continuous`)."""
        return dataclasses.replace(self, takeda=0.0)

    def beta(self, d_a, d_b):
        """Takeda factor beta = min(beta_max, 1 + d_b/d_a) (Morris 1997 clamp if finite)."""
        d_a = np.asarray(d_a, dtype=float)
        with np.errstate(divide="ignore"):
            return np.minimum(self.beta_max, 1.0 + np.asarray(d_b, dtype=float) / d_a)

    def pair_coefficients(self, d_a, d_b):
        """Coefficients of u_b - u_a = c_U U_B + c_self u_a + c_m u_mirror + c_s u_shepard.

        Vectorised over (d_a, d_b); returns four arrays of their broadcast shape.
        """
        beta = self.beta(d_a, d_b) if self.takeda else np.zeros(np.broadcast(d_a, d_b).shape)
        c_U = self.k_wall + self.takeda * beta
        c_self = -1.0 + self.takeda * (1.0 - beta)
        shape = np.shape(beta)
        return (np.broadcast_to(c_U, shape), np.broadcast_to(c_self, shape),
                np.full(shape, -self.k_mirror), np.full(shape, -self.k_shepard))

    def as_numba(self) -> np.ndarray:
        """The coefficients as a float array for jitted loops:
        [k_wall, k_mirror, k_shepard, takeda, beta_max, renormalise]."""
        return np.array([self.k_wall, self.k_mirror, self.k_shepard, self.takeda,
                         self.beta_max if math.isfinite(self.beta_max) else 1e300,
                         float(self.renormalise)])


def describe_coefficients(ext: Extension) -> str:
    """The coefficients that are not at their defaults, as the docs write them: 'k_U = 2, k_m = 1'."""
    names = {"k_wall": "k_U", "k_mirror": "k_m", "k_shepard": "k_s", "takeda": "tau", "beta_max": "beta_max",
             "renormalise": "renormalised"}
    defaults = Extension("x", "x").coefficients
    parts = [names[k] if isinstance(v, bool) else f"{names[k]} = {v:g}" for k, v in ext.coefficients.items()
             if v != defaults[k] and not (k == "beta_max" and not ext.takeda)]
    return ", ".join(parts) or "none (u_b = 0)"


#: the fields of the affine form, in the order of :meth:`Extension.as_numba`
COEFFICIENTS = ("k_wall", "k_mirror", "k_shepard", "takeda", "beta_max", "renormalise")


def invalid(ext) -> str | None:
    """Why `ext`'s fields do not make an extension of the affine form (one line), or None."""
    if not isinstance(ext.name, str) or not ext.name.isidentifier() or keyword.iskeyword(ext.name):
        return f"name: must be a Python identifier (letters, digits, '_'), got {ext.name!r}"
    if not isinstance(ext.description, str) or not ext.description.strip() or "\n" in ext.description:
        return f"description: must be one non-empty line, got {ext.description!r}"
    for field in ("k_wall", "k_mirror", "k_shepard", "takeda"):
        value = getattr(ext, field)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return f"{field}: must be a finite number, got {value!r}"
    b = ext.beta_max
    if isinstance(b, bool) or not isinstance(b, (int, float)) or math.isnan(b) or b < 1.0:
        return f"beta_max: must be a number >= 1 or math.inf, got {b!r}"
    if not isinstance(ext.renormalise, bool):
        return f"renormalise: must be True or False, got {ext.renormalise!r}"
    if ext.module is not None and not isinstance(ext.module, str):
        return f"module: must be a string or None, got {ext.module!r}"
    return None


REGISTRY: dict[str, Extension] = registry.EXTENSIONS


def register(ext: Extension) -> Extension:
    REGISTRY[ext.name] = ext
    return ext


register(Extension("U0M", "dummy particles at the wall velocity (eq. 10)", k_wall=1.0))
register(Extension("ASM", "antisymmetric mirror / ghost particles (eq. 11)", k_wall=2.0, k_mirror=1.0))
register(Extension("TAK", "Takeda et al. 1994 imaginary particles (eq. 12)", takeda=1.0))
register(Extension("TAKR", "re-normalised Takeda, ref. [11] (our reconstruction)", takeda=1.0,
                   renormalise=True))
register(Extension("TAKC", "Takeda with the Morris 1997 clamp beta <= 1.5 (beyond the paper)",
                   takeda=1.0, beta_max=1.5))
register(Extension("ADAMI", "Adami, Hu & Adams 2012: 2 U_B - Shepard fluid average (beyond the paper)",
                   k_wall=2.0, k_shepard=1.0))

PAPER = ("U0M", "ASM", "TAK", "TAKR")
#: the extensions of the package; every other one in REGISTRY is a plug-in
BUILTIN = tuple(REGISTRY)
#: the entry-point group a package names its plug-ins in (name = "module:attribute" or "module")
ENTRY_POINTS = "sphcore.extensions"


def is_plugin(name: str) -> bool:
    return name not in BUILTIN


#: the folder of the checkout sphcore is imported from: a relative .py path not in the working
#: directory is read from here (examples/takeda_clamp2.py), so that the same text names the same
#: file from any working directory and from a moved checkout (the pipeline's run commands carry it)
CHECKOUT = pathlib.Path(__file__).resolve().parents[1]


def load_plugin(name: str, module: str) -> Extension:
    """Import `module` (a dotted module name importable on sys.path, or the path of a .py file:
    absolute, or relative to the working directory, else to :data:`CHECKOUT`), take its ``EXTENSION`` and register it as
    `name`; loading the same plug-in again is a no-op. ValueError, one line naming the bad value,
    for a module that cannot be imported, defines no EXTENSION of type Extension, names another
    extension, or takes a built-in's name."""
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"plug-in name: must be a Python identifier, got {name!r}")
    if name in BUILTIN:
        raise ValueError(f"plug-in {name}: the name of a built-in extension ({', '.join(BUILTIN)}); choose another")
    if not isinstance(module, str) or not module.strip():
        raise ValueError(f"plug-in {name}: module must be a module name or a .py path, got {module!r}")
    ext = _plugin_extension(name, module, _import(name, module))
    known = REGISTRY.get(name)
    if known is not None and known.coefficients == ext.coefficients:
        return known
    if known is not None:
        raise ValueError(f"plug-in {name}: already loaded from {known.module} with other coefficients "
                         f"({known.coefficients}); {module} gives {ext.coefficients}")
    return register(ext)


def _import(name: str, module: str):
    try:
        if module.endswith(".py"):
            path = pathlib.Path(module)
            if not path.is_absolute() and not path.is_file():
                path = CHECKOUT / module
            if not path.is_file():
                raise ValueError(f"plug-in {name}: module file {module!r} not found (in {pathlib.Path.cwd()} "
                                 f"nor in {CHECKOUT})")
            spec = importlib.util.spec_from_file_location(f"sphcore_plugin_{name}", path)
            mod = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(mod)
            return mod
        return importlib.import_module(module)
    except ValueError:
        raise
    except ModuleNotFoundError as exc:
        raise ValueError(f"plug-in {name}: module {module!r} not found ({exc})") from None
    except Exception as exc:  # the user's module failed while importing: say how, on one line
        raise ValueError(f"plug-in {name}: importing {module!r} failed: {type(exc).__name__}: "
                         f"{' '.join(str(exc).split())}") from None


def _plugin_extension(name: str, module: str, mod) -> Extension:
    ext = getattr(mod, "EXTENSION", None)
    if not isinstance(ext, Extension):
        raise ValueError(f"plug-in {name}: {module} defines no EXTENSION of type sphcore.Extension "
                         f"(got {type(ext).__name__}); only the affine form of docs/extensions.md can be a plug-in")
    if ext.name != name:
        raise ValueError(f"plug-in {name}: {module} defines EXTENSION named {ext.name!r}, not {name!r}")
    return dataclasses.replace(ext, module=module)


def load_plugins(plugins: dict) -> list:
    """:func:`load_plugin` for every {name: module} of `plugins`, in their order."""
    return [load_plugin(name, module) for name, module in plugins.items()]


def entry_point_plugins() -> dict:
    """{name: module} of the installed packages' plug-ins (entry-point group ``sphcore.extensions``,
    each ``NAME = "package.module"``)."""
    from importlib.metadata import entry_points

    return {ep.name: ep.value.partition(":")[0] for ep in entry_points(group=ENTRY_POINTS)}


def get(name: str) -> Extension:
    try:
        return REGISTRY[name]
    except KeyError:
        raise ValueError(f"extension: unknown {name!r} (choose from {', '.join(REGISTRY)})") from None
