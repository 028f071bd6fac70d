"""numba's on-disk cache of sphcore's jitted loops (docs/design.md#numba).

The cache lives in ``$XDG_CACHE_HOME/sphcore/numba/<simulation hash>`` (``~/.cache`` without
XDG_CACHE_HOME), one folder per state of the simulation code (``sources.hashes()["sim"]``, which
covers every module with a jitted loop): numba invalidates a cached function when *its own* file
changes, not when a jitted function it calls from another module does, and a stale cross-module
cache can crash. A NUMBA_CACHE_DIR set by the user is used as it is.

A cache is a speed-up, never a reason for a run to fail. :func:`isolate` (called by `sphcore.jit`,
which every module with a jitted loop imports before numba) and the hooks it puts into numba make sure that

- an unwritable folder (a read-only HOME, a full disk) falls back to a folder in the temporary
  directory, and with none writable caching is off for the process;
- numba never falls back to caching in ``sphcore/__pycache__``, which is not keyed by the
  simulation hash (a sphcore function that cannot be cached in the chosen folder is compiled
  uncached);
- a damaged cache file (truncated, half-written) is removed and its function recompiled, and
  a cache that cannot be written (disk full) leaves the compiled code in memory;

each with one warning line on stderr per process. ``python -m sphcore clean-cache`` (or
``make clean``) removes every cache folder of sphcore.
"""
from __future__ import annotations

import os
import pathlib
import shutil
import sys
import tempfile

_state = {"folder": None, "keyed": False, "warned": set()}


def warn(kind: str, message: str) -> None:
    """One line on stderr, once per process and kind."""
    if kind in _state["warned"]:
        return
    _state["warned"].add(kind)
    print(f"sphcore: warning: {message}", file=sys.stderr, flush=True)


def base() -> pathlib.Path:
    """The folder holding every source state's cache: $XDG_CACHE_HOME/sphcore/numba."""
    return pathlib.Path(os.environ.get("XDG_CACHE_HOME") or pathlib.Path.home() / ".cache") / "sphcore" / "numba"


def fallback_base() -> pathlib.Path:
    """Where the cache goes when base() cannot be written: the temporary directory, per user."""
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    return pathlib.Path(tempfile.gettempdir()) / f"sphcore-numba-{uid}"


def _writable(folder: pathlib.Path) -> str | None:
    """None if files can be made in `folder` (created if need be), else why not."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError as exc:
        return exc.strerror or str(exc)
    return None


def isolate(source_hash: str) -> str | None:
    """Point numba's cache at a writable folder named by `source_hash` and install the hooks;
    returns the folder, or None when caching is off for this process."""
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user and user == os.environ.get("SPHCORE_NUMBA_CACHE_DIR"):
        user = None  # inherited from a sphcore parent process, whose sources may differ: choose anew
    first = pathlib.Path(user) if user else base() / source_hash
    folder = first
    reason = _writable(folder)
    if reason is not None:
        folder = fallback_base() / source_hash
        if _writable(folder) is None:
            warn("folder", f"numba's cache folder {first} is not writable ({reason}); caching in {folder} instead")
        else:
            warn("folder", f"numba's cache folder {first} is not writable ({reason}), nor is {folder}: "
                           "compiling without a cache")
            folder = None  # the hooks leave every sphcore function uncached
    if folder is not None:
        os.environ["NUMBA_CACHE_DIR"] = os.environ["SPHCORE_NUMBA_CACHE_DIR"] = str(folder)
        if "numba" in sys.modules:  # imported before us: its config has been read already
            sys.modules["numba"].config.CACHE_DIR = str(folder)
    _state["folder"] = folder
    _state["keyed"] = folder is not None and folder != pathlib.Path(user or "")  # named by source_hash
    _install_hooks()
    return None if folder is None else str(folder)


def _ours(py_func) -> bool:
    return (getattr(py_func, "__module__", "") or "").split(".")[0] == "sphcore"


def _locator():
    """numba's locator of sphcore's functions in a cache folder named by the simulation hash: the
    file's folder in the package (``sphcore/schemes``), and not, as numba's own locators, a hash of
    the file's absolute path. The folder's name already holds the hash of every module with a jitted loop, and numba
    keys each entry on the hash of the file's content and of the function's bytecode, so a second
    copy of the same sources (another clone, a worktree) loads the first one's compiled code. In a
    NUMBA_CACHE_DIR of the user's, which holds every source state, numba's own locator keeps each
    copy's files apart (the stale cross-module case of the module doc)."""
    from numba.core import caching, config

    package = pathlib.Path(__file__).resolve().parent.parent

    class SourceStateLocator(caching.UserProvidedCacheLocator):
        def __init__(self, py_func, py_file):
            super().__init__(py_func, py_file)
            within = pathlib.Path(py_file).resolve().parent.relative_to(package)
            self._cache_path = os.path.join(config.CACHE_DIR, *within.parts)

        @classmethod
        def from_function(cls, py_func, py_file):
            if not (_state["keyed"] and _ours(py_func) and pathlib.Path(py_file).resolve().is_relative_to(package)):
                return None  # numba's own locators
            return super().from_function(py_func, py_file)

    return SourceStateLocator


def _install_hooks() -> None:
    from numba.core import caching, dispatcher

    if getattr(dispatcher.Dispatcher.enable_caching, "_sphcore", False):
        return
    caching.CacheImpl._locator_classes.insert(0, _locator())
    enable_caching = dispatcher.Dispatcher.enable_caching
    load_overload = caching.Cache.load_overload
    save_overload = caching.Cache.save_overload

    def guarded_enable_caching(self):
        """cache=True of a sphcore function: cached in the chosen folder or not at all."""
        if not _ours(self.py_func):
            return enable_caching(self)
        folder = _state["folder"]
        if folder is None:
            return None  # caching is off: the dispatcher keeps its NullCache
        try:
            cache = caching.FunctionCache(self.py_func)
        except Exception as exc:  # numba: "cannot cache function ...: no locator available"
            warn("locator", f"numba cannot cache in {folder} ({exc}); compiling without a cache")
            return None
        if not os.path.abspath(cache.cache_path).startswith(os.path.abspath(folder)):
            warn("locator", f"numba cannot cache in {folder} (it chose {cache.cache_path}); "
                            "compiling without a cache")
            return None
        self._cache = cache
        return None

    def guarded_load(self, sig, target_context):
        """A cache entry that cannot be read is removed and its function recompiled."""
        try:
            return load_overload(self, sig, target_context)
        except Exception as exc:
            index = pathlib.Path(self._cache_file._index_path)
            try:
                index.unlink(missing_ok=True)  # the next save writes a fresh index and data file
            except OSError:
                pass
            reason = " ".join(str(exc).split()) or "damaged"
            warn("load", f"numba's cache in {index.parent} is damaged ({type(exc).__name__}: {reason}); "
                         "recompiling (python -m sphcore clean-cache clears the cache)")
            return None

    def guarded_save(self, sig, data):
        """A cache that cannot be written (disk full, read-only) keeps the compiled code in memory."""
        try:
            return save_overload(self, sig, data)
        except Exception as exc:
            reason = getattr(exc, "strerror", None) or " ".join(str(exc).split()) or type(exc).__name__
            warn("save", f"cannot write numba's cache in {self._cache_path} ({reason}); this process runs "
                         "uncached code, the next one compiles again")
            return None

    for hook in (guarded_enable_caching, guarded_load, guarded_save):
        hook._sphcore = True
    dispatcher.Dispatcher.enable_caching = guarded_enable_caching
    caching.Cache.load_overload = guarded_load
    caching.Cache.save_overload = guarded_save


def clean() -> tuple[list[str], list[str]]:
    """Remove every cache of sphcore (all source states, the temporary fallback; a file or a link
    standing where a cache folder belongs too) and any numba files left in sphcore's own
    __pycache__. Returns (what was removed, 'path: reason' of what could not be): a path is
    reported removed only once it is gone. A NUMBA_CACHE_DIR of the user's is left alone."""
    removed, failed = [], []
    strays = sorted(pathlib.Path(__file__).parent.rglob("__pycache__/*.nb[ic]"))
    for path in (base(), fallback_base(), *strays):
        if not (path.exists() or path.is_symlink()):
            continue
        try:
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            else:
                path.unlink()
        except OSError as exc:
            failed.append(f"{path}: {exc.strerror or exc}")
            continue
        removed.append(str(path))
    return removed, failed
