"""The package's one cache folder, and numba's cache of its compiled kernels.

Generated modules (:mod:`admit_course.robot.dynamics_symbolic`) and numba's compiled code are
kept under :func:`cache_dir`: ``$ADMIT_COURSE_CACHE``, else ``$XDG_CACHE_HOME/admit_course``,
else ``~/.cache/admit_course``; where that cannot be written, in one temporary folder per
process, removed at exit (:func:`writable_cache_dir`, one line on stderr says so).

Numba fixes where a kernel is cached when the kernel is *decorated* (``@njit(cache=True)``, at
import of its module), so :func:`configure_numba_cache` must run before: importing the package
(``admit_course/__init__.py``) imports this module, which runs it, whichever module a library
user imports first (a command, a notebook, a script importing one kernel module, or numba itself
after the package). It sets ``NUMBA_CACHE_DIR`` without importing numba; when numba is imported
(before or after), its cache files are guarded: every file numba writes there is checksummed,
and a corrupt file is discarded with a one-line warning and compiled again. The package's kernels
are cached by the content of their module and of the package modules it imports
(:func:`_locate_package_kernels`), not by the folder the package is in: a second clone and the
student release's copy read the kernels the first compiled, and a changed callee recompiles its
callers.

The generated modules are imported from their checksummed source alone
(:func:`import_source`): Python's bytecode is never written beside them, so no ``.pyc`` can go
stale, be truncated or hold garbage.
"""
from __future__ import annotations

import hashlib
import os
import sys
import tempfile
from pathlib import Path

__all__ = ["cache_dir", "writable_cache_dir", "configure_numba_cache", "import_source"]


def cache_dir() -> Path:
    """Where generated modules (and numba's compiled code) are kept: ``$ADMIT_COURSE_CACHE``,
    else ``$XDG_CACHE_HOME/admit_course``, else ``~/.cache/admit_course``.

    The folder actually used is :func:`writable_cache_dir` (this one if it can be written, else a
    temporary folder removed when the process exits)."""
    env = os.environ.get("ADMIT_COURSE_CACHE")
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "admit_course"


def _warn(msg: str) -> None:
    """A one-line warning on stderr (the cache heals itself; the run goes on)."""
    print(f"admit_course: warning: {msg}", file=sys.stderr, flush=True)


def _can_write(directory: Path) -> str | None:
    """``None`` if files can be created in ``directory`` (made if needed), else the reason."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=directory).close()
    except OSError as exc:
        return exc.strerror or type(exc).__name__
    return None


_TEMP_DIR: Path | None = None
_WRITABLE: dict[str, Path] = {}


def _temp_dir() -> Path:
    """This process's one fallback folder for compiled code, removed when the process exits."""
    global _TEMP_DIR
    if _TEMP_DIR is None or not _TEMP_DIR.is_dir():
        import atexit
        import shutil

        _TEMP_DIR = Path(tempfile.mkdtemp(prefix="admit_course_"))
        atexit.register(shutil.rmtree, _TEMP_DIR, ignore_errors=True)
    return _TEMP_DIR


def writable_cache_dir(directory: Path | None = None) -> Path:
    """``directory`` (default :func:`cache_dir`) if files can be created there, else this process's
    temporary folder (one line on stderr says so, once per folder; the temporary folder is removed
    at exit, so everything is compiled again by the next process)."""
    directory = cache_dir() if directory is None else Path(directory)
    key = str(directory)
    if key not in _WRITABLE:
        why = _can_write(directory)
        if why is None:
            _WRITABLE[key] = directory
        else:
            _WRITABLE[key] = _temp_dir()
            _warn(f"cache folder {directory} cannot be written ({why}); compiled code goes to the temporary "
                  f"folder {_WRITABLE[key]} (removed at exit; set ADMIT_COURSE_CACHE to a writable folder)")
    return _WRITABLE[key]


# ----------------------------------------------------------------------------- numba's own cache
#: the ``NUMBA_CACHE_DIR`` this package chose (``None``: not configured, or chosen by the user)
_NUMBA_DIR: Path | None = None
#: set beside ``NUMBA_CACHE_DIR`` when this package chose it (child processes then keep it as ours)
_OWNED_ENV = "ADMIT_COURSE_NUMBA_CACHE_DIR"


def configure_numba_cache() -> Path | None:
    """Point numba's cache of compiled kernels (every ``@njit(cache=True)`` of the package and of
    the generated modules) at ``writable_cache_dir() / "numba"`` and make it self-healing.

    Numba caches next to each source file (``__pycache__``), else under the home folder; in a
    read-only install with an unwritable home it has nowhere to write and the package cannot even
    be imported, and ``$ADMIT_COURSE_CACHE`` never reaches it. This sets ``NUMBA_CACHE_DIR`` (and
    numba's ``config.CACHE_DIR`` if numba is already imported), unless the user set
    ``NUMBA_CACHE_DIR`` themselves. It must run before numba compiles: a kernel decorated earlier
    keeps the location it was given. Importing this module calls it (the kernel modules import
    it before they decorate anything); calling it again is harmless.

    Every cache file numba writes under that folder gets a SHA-256 of its content and of the
    function it belongs to (``<file>.sha256``); a file that is truncated, garbage or altered (one
    flipped digit) is discarded with a one-line warning and the kernel compiled again, instead of
    a traceback (or wrong machine code) in every later run. Returns the folder, or ``None`` if the
    user's ``NUMBA_CACHE_DIR`` is kept (then only unreadable files are discarded, without checksums).
    """
    global _NUMBA_DIR
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user and user != os.environ.get(_OWNED_ENV):
        _NUMBA_DIR = None          # the user's choice: kept
    else:
        # ours (a value inherited from a parent process that set both variables is recomputed:
        # this process's $ADMIT_COURSE_CACHE decides)
        d = writable_cache_dir() / "numba"
        if _can_write(d) is not None:
            d = _temp_dir() / "numba"
            d.mkdir(parents=True, exist_ok=True)
        _NUMBA_DIR = d
        os.environ["NUMBA_CACHE_DIR"] = os.environ[_OWNED_ENV] = str(d)
    if "numba.core.caching" in sys.modules:
        _numba_ready()
    else:   # numba reads NUMBA_CACHE_DIR when it is imported; the guard goes in as soon as it is
        _after_import("numba.core.caching", _numba_ready)
    return _NUMBA_DIR


def _numba_ready() -> None:
    """Numba is imported: its cache folder set (if it was imported before this package), the
    package's kernels located by their source (:func:`_locate_package_kernels`) and its cache files
    guarded."""
    import numba.core.config

    if _NUMBA_DIR is not None:
        numba.core.config.CACHE_DIR = str(_NUMBA_DIR)
        _locate_package_kernels()
    _guard_numba_cache()


class _AfterImport:
    """A finder on ``sys.meta_path`` that runs ``hook`` once module ``name`` has been executed
    (the first time anything imports it), so that importing this package does not import numba."""

    def __init__(self, name: str, hook):
        self.name, self.hook = name, hook

    def find_spec(self, fullname, path=None, target=None):
        if fullname != self.name:
            return None
        import importlib.util

        try:
            sys.meta_path.remove(self)     # once: numba's own imports below go the usual way
        except ValueError:
            pass
        spec = importlib.util.find_spec(fullname)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        run, hook = spec.loader.exec_module, self.hook

        def exec_module(module):
            run(module)
            hook()

        spec.loader.exec_module = exec_module
        return spec


def _after_import(name: str, hook) -> None:
    if not any(isinstance(f, _AfterImport) and f.name == name for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterImport(name, hook))


# ----------------------------------------------------------------------------- where a kernel is cached
#: this copy of the package (an instructor's tree, a clone, a student release): its modules' names
#: are file paths relative to the folder above it
_PACKAGE_ROOT = Path(__file__).resolve().parent


def _module_file(name: str) -> Path | None:
    """The source file of the package's module ``name`` (``admit_course.x.y``) in this copy of the
    package, or ``None`` if ``name`` is not one of its modules."""
    parts = name.split(".")
    if parts[0] != _PACKAGE_ROOT.name:
        return None
    base = _PACKAGE_ROOT.parent.joinpath(*parts)
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


#: per source file (path, size, mtime): the package's modules its top level imports
_IMPORTS: dict[tuple, frozenset] = {}


def _imported_modules(path: Path, name: str) -> frozenset:
    """The package's modules that the top level of the source at ``path`` (module ``name``)
    imports: ``import admit_course.a``; ``from admit_course.a import b`` (``b`` counted too, in
    case it is a module); relative imports; inside top-level ``if``, ``try`` and ``with`` blocks
    too. That is what fills the module's namespace, from which numba takes a kernel's globals and
    callees; an import inside a function fills no global a kernel reads, and is not followed.
    Read from the module's compiled top-level code (Python's own bytecode cache, else compiled
    here; the ``IMPORT_NAME`` instructions of the module body, not of the functions in it)."""
    import dis
    import importlib.machinery

    st = path.stat()
    memo = (str(path), st.st_size, st.st_mtime_ns)
    if memo in _IMPORTS:
        return _IMPORTS[memo]
    code = importlib.machinery.SourceFileLoader(name, str(path)).get_code(name)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    ins = list(dis.get_instructions(code))
    for i, x in enumerate(ins):
        if x.opname != "IMPORT_NAME":
            continue
        # IMPORT_NAME takes (level, fromlist) from the two constants loaded before it
        level = ins[i - 2].argval if i >= 2 and ins[i - 2].opname == "LOAD_CONST" else 0
        names = ins[i - 1].argval if i >= 1 and ins[i - 1].opname == "LOAD_CONST" else None
        module = x.argval
        if level:
            base = package.split(".")[: len(package.split(".")) - (level - 1)]
            module = ".".join(base + ([module] if module else []))
        found.add(module)
        if isinstance(names, tuple):
            found.update(f"{module}.{n}" for n in names if n != "*")
    result = _IMPORTS[memo] = frozenset(m for m in found if m.split(".")[0] == _PACKAGE_ROOT.name)
    return result


_KERNEL_KEYS: dict[str, str] = {}


def _kernel_key(path: Path) -> str:
    """SHA-256 over the source of the package's module at ``path`` and of every module of the
    package its top level imports, transitively (each name and content, in name order;
    :func:`_imported_modules`). Numba's own key of a
    cached kernel is its file alone: a kernel compiled with a callee from another module inlined
    would be read back after that callee changed. Computed once per module per process."""
    key = str(path)
    if key not in _KERNEL_KEYS:
        rel = path.relative_to(_PACKAGE_ROOT.parent).with_suffix("")
        name = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        sources: dict[str, bytes] = {}
        todo = [(name, path)]
        while todo:
            mod, file = todo.pop()
            if mod in sources:
                continue
            sources[mod] = file.read_bytes()
            for dep in _imported_modules(file, mod):
                dep_file = _module_file(dep)
                if dep_file is not None and dep not in sources:
                    todo.append((dep, dep_file))
        h = hashlib.sha256()
        for mod in sorted(sources):
            h.update(f"{mod}\0{len(sources[mod])}\0".encode() + sources[mod])
        _KERNEL_KEYS[key] = h.hexdigest()
    return _KERNEL_KEYS[key]


def _locate_package_kernels() -> None:
    """Put a locator first in numba's list (``numba.core.caching.CacheImpl._locator_classes``,
    numba 0.68) that caches each kernel of this package under
    ``NUMBA_CACHE_DIR/admit_course/<module>-<key>``, the key being :func:`_kernel_key`. Numba's own
    locator names the folder after the source file's absolute path: every clone of the course, and
    the student release's copy of the package, compiled every kernel again, and a kernel that
    inlined a callee of another module was read back after that callee changed. With the key, a
    kernel is compiled once for each content of its module and of the modules it imports, wherever
    they are; a changed callee gives its callers a new folder. Kernels outside the package (the
    generated modules, a user's own) keep numba's locators. Done once; skipped if numba's
    internals differ from what it expects, or if the user chose numba's locators
    (``NUMBA_CACHE_LOCATOR_CLASSES``)."""
    try:
        from numba.core import caching, config
    except ImportError:  # pragma: no cover
        return
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    base = getattr(caching, "UserProvidedCacheLocator", None)
    classes = getattr(impl, "_locator_classes", None)
    if base is None or not isinstance(classes, list) or getattr(config, "CACHE_LOCATOR_CLASSES", None):
        return
    if any(getattr(c, "_admit_course_locator", False) for c in classes):
        return

    class PackageKernelLocator(base):
        """A kernel of this package, cached by the content of its module and of what it imports."""

        _admit_course_locator = True

        def __init__(self, py_func, py_file):
            super().__init__(py_func, py_file)
            path = Path(py_file).resolve()
            rel = path.relative_to(_PACKAGE_ROOT.parent).with_suffix("")
            self._cache_path = os.path.join(config.CACHE_DIR, _PACKAGE_ROOT.name,
                                            f"{'.'.join(rel.parts)}-{_kernel_key(path)[:32]}")

        @classmethod
        def from_function(cls, py_func, py_file):
            if not config.CACHE_DIR or _NUMBA_DIR is None:
                return None
            try:
                path = Path(py_file).resolve()
            except (OSError, RuntimeError):
                return None
            if not path.is_relative_to(_PACKAGE_ROOT) or path.suffix != ".py" or not path.is_file():
                return None
            try:
                return super().from_function(py_func, py_file)
            except (OSError, SyntaxError, UnicodeDecodeError):
                return None     # an unreadable or unparsable module: numba's own locators

    classes.insert(0, PackageKernelLocator)


# ----------------------------------------------------------------------------- generated modules
def import_source(name: str, path) -> "object":
    """Import the generated module at ``path`` as ``name`` from its source alone: no bytecode is
    read or written (``__pycache__/*.pyc`` beside a cached module could be truncated or garbage
    with a valid header, ``EOFError: marshal data too short`` in every later run, and its checksum
    would not cover it). The source's own checksum is its caller's to check. The module is put in
    ``sys.modules``."""
    import importlib.machinery
    import importlib.util

    class SourceOnly(importlib.machinery.SourceFileLoader):
        def get_code(self, fullname):
            return compile(self.get_data(self.path), self.path, "exec", dont_inherit=True)

        def set_data(self, *args, **kwargs):   # never writes bytecode
            return None

    path = str(path)
    loader = SourceOnly(name, path)
    spec = importlib.util.spec_from_file_location(name, path, loader=loader)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        loader.exec_module(module)
    except BaseException:
        sys.modules.pop(name, None)
        raise
    return module


def _owned(cache_file) -> bool:
    return _NUMBA_DIR is not None and Path(cache_file._cache_path).is_relative_to(_NUMBA_DIR)


def _numba_digest(cache_file, content: bytes) -> str:
    # content and key: the function's entry (module.qualname-line.pyXY) and numba's version
    head = f"{cache_file._index_name}\0{cache_file._version}\0".encode()
    return hashlib.sha256(head + content).hexdigest()


class _CorruptCache(Exception):
    pass


def _guard_numba_cache() -> None:
    """Wrap numba's cache file reader/writer (``numba.core.caching.IndexDataCacheFile``, numba
    0.68): under :data:`_NUMBA_DIR` each file numba writes gets a ``<file>.sha256`` beside it,
    checked when the file is read; an unreadable or mismatching file anywhere is discarded and
    the kernel compiled again (see :func:`configure_numba_cache`). The cache files themselves stay
    numba's own format, so a process that never imports this module (a worker started by a
    child process, which inherits ``NUMBA_CACHE_DIR``) reads and writes them as usual; a file it
    rewrites without a checksum is read unverified. Done once; skipped if numba's internals
    differ from what it expects."""
    import pickle

    try:
        from numba.core import caching
    except ImportError:  # pragma: no cover
        return
    cls = getattr(caching, "IndexDataCacheFile", None)
    if cls is None or getattr(cls, "_admit_course_guard", False) or not all(
            hasattr(cls, a) for a in ("_load_index", "_load_data", "_save_index", "_save_data", "_data_path")):
        return
    orig_save_index, orig_save_data = cls._save_index, cls._save_data

    def discard(path: str, why: str) -> None:
        _warn(f"numba cache file {path} is corrupt ({why}): discarded, compiling again")
        for p in (path, path + ".sha256"):
            try:
                os.unlink(p)
            except OSError:
                pass

    def seal(self, path: str) -> None:
        """Write ``path``'s checksum beside it (atomically), for a file under our folder."""
        if not _owned(self):
            return
        try:
            with open(path, "rb") as f:
                digest = _numba_digest(self, f.read())
            fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), suffix=".tmp")
            with os.fdopen(fd, "w") as f:
                f.write(digest + "\n")
            os.replace(tmp, path + ".sha256")
        except OSError:
            pass

    def verify(self, path: str, data: bytes) -> None:
        if not _owned(self):
            return
        try:
            with open(path + ".sha256") as f:
                want = f.read().strip()
        except FileNotFoundError:
            return     # written by a process without the guard: read unverified
        except (OSError, UnicodeDecodeError):
            want = ""
        if want != _numba_digest(self, data):
            raise _CorruptCache("SHA-256 mismatch: truncated, garbage or altered")

    def _save_index(self, overloads):
        orig_save_index(self, overloads)
        seal(self, self._index_path)

    def _save_data(self, name, data):
        orig_save_data(self, name, data)
        seal(self, self._data_path(name))

    def _load_index(self):
        try:
            with open(self._index_path, "rb") as f:
                raw = f.read()
        except FileNotFoundError:
            return {}
        except OSError as exc:
            discard(self._index_path, exc.strerror or type(exc).__name__)
            return {}
        try:
            verify(self, self._index_path, raw)
            import io

            f = io.BytesIO(raw)
            version = pickle.load(f)
            if version != self._version:
                return {}
            stamp, overloads = pickle.loads(f.read())
        except Exception as exc:  # noqa: BLE001 - an unreadable index is rebuilt
            discard(self._index_path, str(exc) if isinstance(exc, _CorruptCache) else f"{type(exc).__name__}: {exc}")
            return {}
        if stamp != self._source_stamp:
            return {}
        return overloads

    def _load_data(self, name):
        path = self._data_path(name)
        with open(path, "rb") as f:   # OSError: numba's load() treats the entry as absent
            data = f.read()
        try:
            verify(self, path, data)
            return pickle.loads(data)
        except Exception as exc:  # noqa: BLE001
            discard(path, str(exc) if isinstance(exc, _CorruptCache) else f"{type(exc).__name__}: {exc}")
            raise OSError(f"corrupt numba cache file {path}") from None

    cls._save_index, cls._save_data, cls._load_index, cls._load_data = _save_index, _save_data, _load_index, _load_data
    cls._admit_course_guard = True


configure_numba_cache()
