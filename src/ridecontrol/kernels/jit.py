"""The one compile decorator of ridecontrol: numba's ``njit`` with a disk cache that cannot go stale.

numba keys a cached function on the source of the function's own file. A compiled function
inlines its callees, so an edit to a callee in another file (``elements/bouc_wen.py``, called by
every car) left the caller's cache valid and the old physics running. Every function compiled
through :func:`njit` is keyed instead on the SHA-256 of every Python source of the package (its
version is in ``__init__.py``): any change to ridecontrol, an upgrade included, recompiles everything once.

A user's own model, element or kernel compiled with this :func:`njit` outside the package keys
on its own file and on the package (its callees are ridecontrol's, or its own).

:func:`plain` gives a compiled function's code run by the interpreter: a one-off evaluation (a
linearisation at rest) then neither compiles nor loads compiled code, which costs about a second.
"""

from __future__ import annotations

import functools
import hashlib
import os
import pathlib
import pickle
import types

import numba
from numba.core import caching, config
from numba.core.dispatcher import Dispatcher

__all__ = ["njit", "plain", "plain_namespace", "package_stamp", "PackageSourceLocator"]

_PACKAGE = pathlib.Path(__file__).resolve().parent.parent


@functools.lru_cache(maxsize=None)
def package_stamp() -> str:
    """SHA-256 over the path and content of every ``.py`` file of ridecontrol (its version among them)."""
    digest = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        digest.update(str(path.relative_to(_PACKAGE)).encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
    return digest.hexdigest()


@functools.lru_cache(maxsize=None)
def _file_hash(path: str) -> str:
    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()


class PackageSourceLocator(caching._CacheLocator):
    """numba cache locator whose freshness stamp covers the whole package, not one file.

    The index of a cached function records the stamp; a different stamp makes numba discard
    the index and compile again. The cache lives where numba would put it: ``NUMBA_CACHE_DIR``
    when set, else the ``__pycache__`` beside the source, else the user-wide cache folder.
    """

    def __init__(self, py_func, py_file, cache_path):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = cache_path

    def get_cache_path(self):
        return self._cache_path

    def get_source_stamp(self):
        return package_stamp(), _file_hash(self._py_file)

    def get_disambiguator(self):
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file):
        if not os.path.exists(py_file):
            return None
        subpath = cls.get_suitable_cache_subpath(py_file)
        candidates = [os.path.join(config.CACHE_DIR, subpath)] if config.CACHE_DIR else []
        candidates.append(os.path.join(os.path.dirname(py_file), "__pycache__"))
        candidates.append(os.path.join(caching.AppDirs(appname="numba", appauthor=False).user_cache_dir, subpath))
        for path in candidates:
            self = cls(py_func, py_file, path)
            try:
                self.ensure_cache_path()
            except OSError:  # not writable: the next place
                continue
            return self
        return None


class _PackageFunctionCache(caching.FunctionCache):
    """numba's function cache with :class:`PackageSourceLocator` as its only locator.

    A kernel compiled for a model's sizes is a closure (a factory's inner function) over those
    sizes and over the compiled kernels it calls. numba keys a closure's cache entry on its cells
    pickled, and a pickled dispatcher carries a random id: every process would miss. Here a
    compiled function in a cell counts by its name, code, options and cells (:func:`_cell_key`);
    a cell that cannot be keyed so falls back to numba's own key."""

    class _impl_class(caching.CompileResultCacheImpl):
        _locator_classes = [PackageSourceLocator]

    def _index_key(self, sig, codegen):
        cells = self._py_func.__closure__
        try:
            cvarbytes = b"" if cells is None else pickle.dumps(tuple(_cell_key(c.cell_contents) for c in cells),
                                                              protocol=4)
        except (pickle.PicklingError, TypeError, AttributeError, RecursionError):
            return super()._index_key(sig, codegen)  # numba's own key: at worst a cache miss, never an error
        digest = lambda data: hashlib.sha256(data).hexdigest()  # noqa: E731
        return sig, codegen.magic_tuple(), (digest(self._py_func.__code__.co_code), digest(cvarbytes))


def _cell_key(value):
    """What identifies a closure's cell in its cache key: a compiled function by its qualified name,
    its code, its compile options, its file's hash where that is outside the package (whose sources
    the locator's stamp covers) and its own cells; anything else by its value."""
    if isinstance(value, Dispatcher):
        func = value.py_func
        code = func.__code__
        path = code.co_filename
        outside = os.path.exists(path) and not pathlib.Path(path).resolve().is_relative_to(_PACKAGE)
        return ("compiled", func.__module__, func.__qualname__, _code_key(code), _file_hash(path) if outside else "",
                tuple(sorted((k, repr(v)) for k, v in value.targetoptions.items())),
                tuple(_cell_key(c.cell_contents) for c in func.__closure__ or ()))
    return value


def _code_key(code):
    """A code object's bytecode and constants, nested code objects (comprehensions) by their own key
    rather than by their repr, which holds a memory address."""
    consts = tuple(_code_key(c) if isinstance(c, types.CodeType) else repr(c) for c in code.co_consts)
    return hashlib.sha256(code.co_code).hexdigest(), consts


def _enable_package_cache(dispatcher):
    dispatcher._cache = _PackageFunctionCache(dispatcher.py_func)
    return dispatcher


def njit(*args, **options):
    """``numba.njit`` with ``cache=True`` keyed on the package's sources (see the module docstring).

    Takes what ``numba.njit`` takes; ``cache`` is always on. With explicit signatures numba
    compiles at decoration, before a cache could be attached, so the signatures are compiled
    here after the cache is in place.
    """
    options.pop("cache", None)
    signatures = None
    if args and not callable(args[0]):
        signatures, args = args[0], args[1:]

    def decorate(func):
        dispatcher = _enable_package_cache(numba.njit(**options)(func))
        if signatures is not None:
            for signature in signatures if isinstance(signatures, list) else [signatures]:
                dispatcher.compile(signature)
            dispatcher.disable_compile()
        return dispatcher

    if args:
        return decorate(args[0])
    return decorate


@functools.lru_cache(maxsize=None)
def plain(function):
    """The plain-Python twin of a numba dispatcher (any other callable is returned as it is): its
    Python code, run by the interpreter, with every compiled function it calls replaced by its twin.

    Nothing is compiled or loaded. The arithmetic is the same IEEE arithmetic (no ``fastmath``),
    so the twin agrees with the compiled function to rounding; it is hundreds of times slower per
    call, for one-off evaluations only.
    """
    if not isinstance(function, Dispatcher):
        return function
    func = function.py_func
    return types.FunctionType(func.__code__, _plain_globals(func.__globals__), func.__name__,
                              func.__defaults__, func.__closure__)


_PLAIN_GLOBALS: dict[int, dict] = {}


def _plain_globals(namespace: dict) -> dict:
    """A copy of a module's globals with its dispatchers replaced by their twins; one per module (the
    copy is registered before it is filled, so that functions calling each other share it)."""
    twin = _PLAIN_GLOBALS.get(id(namespace))
    if twin is None:
        twin = plain_namespace(_PLAIN_GLOBALS.setdefault(id(namespace), dict(namespace)))
    return twin


def plain_namespace(namespace: dict) -> dict:
    """``namespace`` with its dispatchers replaced by their twins (:func:`plain`), in place."""
    for name, value in list(namespace.items()):
        if isinstance(value, Dispatcher):
            namespace[name] = plain(value)
    return namespace
