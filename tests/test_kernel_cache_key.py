"""Where numba caches the package's kernels: by the content of the kernel's module and of the
package modules it imports, not by the folder the package sits in. Two copies of the package
(two clones, the student release) share their compiled kernels; a changed callee in another
module gives its callers a fresh compile instead of the old machine code."""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

CALLEE = '''
from numba import njit
import admit_course.cache  # noqa: F401

@njit(cache=True)
def scale(x):
    return {factor} * x
'''

CALLER = '''
from numba import njit
from admit_course._probe_callee import scale

@njit(cache=True)
def twice_scaled(x):
    return 2.0 * scale(x)
'''

PROBE = """
import json, numpy as np
from admit_course.estimation import _fast_low_pass as lp
from admit_course._probe_caller import twice_scaled
y = lp._low_pass_step(np.zeros(3), 0.5, np.ones(3))
v = twice_scaled(1.5)
print(json.dumps({"low_pass": y.tolist(), "caller": v,
                  "hits": {f.__name__: sum(f.stats.cache_hits.values()) for f in (lp._low_pass_step, twice_scaled)},
                  "folder": lp._low_pass_step._cache._cache_path}))
"""


def _copy(tmp_path: Path, name: str, factor: float) -> Path:
    """A copy of the package in its own folder, with a kernel that calls a kernel of another module."""
    root = tmp_path / name
    shutil.copytree(REPO / "admit_course", root / "admit_course", ignore=shutil.ignore_patterns("__pycache__"))
    (root / "admit_course" / "_probe_callee.py").write_text(CALLEE.format(factor=factor))
    (root / "admit_course" / "_probe_caller.py").write_text(CALLER)
    return root


def _run(root: Path, cache: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "ADMIT_COURSE_NUMBA_CACHE_DIR")}
    env.update(ADMIT_COURSE_CACHE=str(cache), PYTHONPATH=str(root))
    r = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, cwd=root, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.splitlines()[-1])


def test_two_copies_of_the_package_share_their_kernels_and_a_changed_callee_recompiles_its_caller(tmp_path):
    """Before (numba's locator, a folder per absolute path, a key of the kernel's own file): the
    second copy compiled both kernels again (hits 0), and after the callee changed from 3 x to
    5 x the caller still returned 2 * 3 * 1.5 = 9.0 from its cache."""
    cache = tmp_path / "cache"
    first, second = _copy(tmp_path, "clone_a", 3.0), _copy(tmp_path, "clone_b", 3.0)
    a = _run(first, cache)
    assert a["low_pass"] == [0.5, 0.5, 0.5] and a["caller"] == 9.0
    assert a["hits"] == {"_low_pass_step": 0, "twice_scaled": 0}          # compiled
    assert Path(a["folder"]).is_relative_to(cache / "numba" / "admit_course")
    b = _run(second, cache)
    assert b["caller"] == 9.0 and b["hits"] == {"_low_pass_step": 1, "twice_scaled": 1}   # read back
    assert b["folder"] == a["folder"]
    (second / "admit_course" / "_probe_callee.py").write_text(CALLEE.format(factor=5.0))
    c = _run(second, cache)
    assert c["caller"] == 15.0                                            # the callee's new code
    assert c["hits"] == {"_low_pass_step": 1, "twice_scaled": 0}          # the caller compiled again
    assert _run(first, cache)["hits"] == {"_low_pass_step": 1, "twice_scaled": 1}   # the first copy's kept


def test_the_kernel_key_follows_the_package_imports_of_the_module_body_and_nothing_else(tmp_path):
    """The modules a kernel's key covers: its own, and the package's modules its top level imports
    (absolute, relative, inside a top-level ``try``), transitively; not an import inside a
    function (it fills no global a kernel can read), not numpy or numba."""
    from admit_course import cache

    root = cache._PACKAGE_ROOT
    chain = root / "loop" / "_fast_chain.py"
    found = cache._imported_modules(chain, "admit_course.loop._fast_chain")
    assert "admit_course.estimation._fast_observer" in found and all(m.startswith("admit_course") for m in found)
    assert "admit_course.control.adaptive" not in found      # imported inside plan(), for Python's side
    probe = tmp_path / "_probe_imports.py"        # read as the module admit_course.loop._probe_imports
    probe.write_text("import numpy\nfrom . import _fast_chain\nfrom ..control import rbfnn as r\n"
                     "try:\n    from admit_course.checks import FLOAT64\nexcept ImportError:\n    pass\n"
                     "def f():\n    import admit_course.atomic\n")
    got = cache._imported_modules(probe, "admit_course.loop._probe_imports")
    assert {"admit_course.loop._fast_chain", "admit_course.control.rbfnn", "admit_course.checks"} <= got
    assert "admit_course.atomic" not in got and not any(m.startswith("numpy") for m in got)
    key = cache._kernel_key(chain)
    assert len(key) == 64 and key == cache._kernel_key(chain)
    assert cache._kernel_key(root / "estimation" / "_fast_low_pass.py") != key
