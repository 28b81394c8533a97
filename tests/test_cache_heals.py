"""The cache heals all of itself: Python's bytecode of a generated module can never go stale, and
numba's cache folder is configured whichever module a library user imports first."""
import importlib.util
import os
import struct
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _env(**kw):
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "ADMIT_COURSE_NUMBA_CACHE_DIR")}
    env.update(kw)
    return env


def _damage_bytecode(src: Path, damage: str) -> Path:
    """A .pyc beside ``src`` whose header is valid for it (magic, mtime, size) and whose body is
    truncated or garbage: what Python's own loader would read and fail on."""
    st = src.stat()
    header = importlib.util.MAGIC_NUMBER + struct.pack("<III", 0, int(st.st_mtime) & 0xFFFFFFFF,
                                                       st.st_size & 0xFFFFFFFF)
    pyc = Path(importlib.util.cache_from_source(str(src)))
    pyc.parent.mkdir(exist_ok=True)
    pyc.write_bytes(header + (b"\xe3\x00" if damage == "truncated" else b"\x00garbage" * 50))
    return pyc


@pytest.mark.parametrize("damage", ["truncated", "garbage"])
def test_damaged_bytecode_beside_a_generated_module_is_never_read(tmp_path, damage):
    """Before: a truncated __pycache__/*.pyc of the generated dynamics module gave 'EOFError:
    marshal data too short' in every later run, a garbage one 'bad marshal data' (the checksum
    covered the generated .py and numba's files, not Python's bytecode beside them)."""
    from admit_course.cache import import_source

    src = tmp_path / "dyn_probe.py"
    src.write_text("VALUE = 42\n")
    name = f"admit_course_probe_{damage}"
    _damage_bytecode(src, damage)
    spec = importlib.util.spec_from_file_location(name + "_plain", src)      # Python's own loader fails...
    with pytest.raises((EOFError, ValueError)):
        spec.loader.exec_module(importlib.util.module_from_spec(spec))
    try:
        assert import_source(name, src).VALUE == 42                          # ...the cache's reads the source
    finally:
        sys.modules.pop(name, None)
    pyc = Path(importlib.util.cache_from_source(str(src)))
    assert pyc.read_bytes().endswith(b"\xe3\x00" if damage == "truncated" else b"garbage")   # not rewritten either


def test_the_generated_dynamics_module_is_imported_from_its_source(baxter, monkeypatch):
    import admit_course.robot.dynamics_symbolic as ds

    calls = []
    real = ds.import_source
    monkeypatch.setattr(ds, "import_source", lambda name, path: calls.append(path) or real(name, path))
    name = f"admit_course_dyn_{ds.model_key(baxter.model)}"
    saved = sys.modules.pop(name, None)
    try:
        ds.compile_dynamics(baxter.model)          # the session's cached file
        assert len(calls) == 1 and Path(calls[0]).name.startswith("dyn_")
        _damage_bytecode(Path(calls[0]), "truncated")
        sys.modules.pop(name, None)
        ds.compile_dynamics(baxter.model)          # a later run beside damaged bytecode
        assert len(calls) == 2
    finally:
        if saved is not None:
            sys.modules[name] = saved
        pyc = Path(importlib.util.cache_from_source(str(calls[0]))) if calls else None
        if pyc is not None and pyc.exists():
            pyc.unlink()


_PACKAGE_FIRST = """
import os, sys
import admit_course                                    # the package alone: numba not imported
print("NUMBA_IMPORTED", "numba" in sys.modules)
print("ENV", os.environ["NUMBA_CACHE_DIR"])
import numba                                            # the user's own numba, after the package
from numba.core import caching
print("CONFIG", numba.config.CACHE_DIR)
print("GUARD", getattr(caching.IndexDataCacheFile, "_admit_course_guard", False))
"""


def test_numba_cache_is_configured_by_the_package_import_whatever_comes_next(tmp_path):
    cache = tmp_path / "cache"
    r = subprocess.run([sys.executable, "-c", _PACKAGE_FIRST], capture_output=True, text=True, cwd=tmp_path,
                       env=_env(ADMIT_COURSE_CACHE=str(cache)), timeout=300)
    assert r.returncode == 0, r.stderr
    out = dict(ln.split(" ", 1) for ln in r.stdout.splitlines())
    assert out == {"NUMBA_IMPORTED": "False", "ENV": str(cache / "numba"), "CONFIG": str(cache / "numba"),
                   "GUARD": "True"}
