"""The sandbox a submission's code runs in: bubblewrap, one per worker process.

:class:`Bwrap` starts each worker as ``bwrap --unshare-all --die-with-parent --new-session``:
its own user, PID, network, IPC, UTS and cgroup namespaces, a new ``/proc``, a minimal ``/dev``,
and a read-only root that holds only

- the system's ``/usr`` (``/bin``, ``/lib``, ``/lib64`` where they exist) and the Python
  installation the grader runs on (its virtual environment included, with every ``.pth`` file
  that points into the instructor's tree — an editable install — masked by an empty file);
- ``/course``: the grader's copy of the package (the student release's, built once per grading
  run, with the package's own implementations of the exercises stubbed, :mod:`.release`);
- ``/tmp``: a private tmpfs of :attr:`Limits.tmpfs_mb`, the working directory and ``HOME``;
  the worker writes the submission's modules there, received on its stdin, and receives
  each case's inputs only when that case is asked for.

Nothing else: not the instructor's tree, the hidden tests, the other submissions, the grades,
the grader's working folder, the host's processes. The worker lowers its resource limits
(:class:`Limits`: address space, processes, file size, CPU time, open files, no core dumps)
before any of the submission's code runs. When the grader runs as root, the sandbox runs as
``nobody`` (so the process limit applies: root is exempt from it); a Python installation that
user cannot read (under ``/root``) is made readable by hard links (a copy across file systems)
into the grading run's folder, once.

At a deadline the grader kills the sandbox's process group; with ``--die-with-parent`` and the
PID namespace, nothing the submission started outlives it.

:class:`Unsandboxed` (``grade --no-sandbox``) runs the same worker without bubblewrap: limits,
a private working folder and the grader's copy of the package, but no namespaces.
"""
from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
import sysconfig
from dataclasses import asdict, dataclass
from pathlib import Path

__all__ = ["SandboxError", "Limits", "Bwrap", "Unsandboxed", "bwrap_path", "preflight"]

NOBODY = 65534
#: where a virtual environment is bound inside the sandbox: never at its own path, which may
#: lie inside the instructor's tree (a ``.venv`` in the clone) and would show that tree's path
VENV = "/venv"


def _system_site_packages(prefix: Path) -> bool:
    """Whether the venv at ``prefix`` reads its base's site-packages (``pyvenv.cfg``)."""
    try:
        text = (prefix / "pyvenv.cfg").read_text()
    except OSError:
        return False
    for line in text.splitlines():
        key, _, value = line.partition("=")
        if key.strip() == "include-system-site-packages":
            return value.strip().lower() == "true"
    return False


class SandboxError(RuntimeError):
    """The sandbox cannot be used (the message is one line)."""


@dataclass(frozen=True)
class Limits:
    memory_mb: int = 2048     # address space (RLIMIT_AS)
    processes: int = 64       # processes and threads (RLIMIT_NPROC)
    file_mb: int = 16         # largest file written (RLIMIT_FSIZE)
    cpu_s: int = 600          # CPU seconds (RLIMIT_CPU); the grader's wall clock is tighter
    open_files: int = 256     # RLIMIT_NOFILE
    tmpfs_mb: int = 64        # size of the private /tmp

    def rlimits(self) -> dict:
        return {"as": self.memory_mb << 20, "nproc": self.processes, "fsize": self.file_mb << 20,
                "cpu": self.cpu_s, "nofile": self.open_files, "core": 0}


def bwrap_path() -> str | None:
    return shutil.which("bwrap")


def _env(home: str) -> dict:
    return {"PATH": "/usr/bin:/bin", "HOME": home, "LANG": "C.UTF-8", "PYTHONHASHSEED": "0",
            "PYTHONDONTWRITEBYTECODE": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
            "MKL_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1", "MPLBACKEND": "Agg",
            "MPLCONFIGDIR": f"{home}/.mpl", "NUMBA_CACHE_DIR": f"{home}/.numba"}


def _readable_by_others(path: Path) -> bool:
    """Every ancestor of ``path`` searchable and ``path`` itself readable by any user."""
    p = path.resolve()
    for q in [p, *p.parents]:
        try:
            mode = os.stat(q).st_mode
        except OSError:
            return False
        if not mode & stat.S_IXOTH:
            return False
    return bool(os.stat(p).st_mode & stat.S_IROTH)


def _link_tree(src: Path, dst: Path, skip: tuple[str, ...] = ()) -> None:
    """Hard-link (copy where links fail) ``src`` into ``dst``, readable by every user."""
    def link(s, d):
        try:
            os.link(s, d)
        except OSError:
            shutil.copy2(s, d)

    def ignore(dirpath, names):
        return {n for n in names if n in skip}

    shutil.copytree(src, dst, symlinks=True, copy_function=link, ignore=ignore)
    for dirpath, dirnames, filenames in os.walk(dst):
        os.chmod(dirpath, 0o755)


def _first_line(text: str) -> str:
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    return lines[-1][:200] if lines else "no message"


class Unsandboxed:
    """The worker without bubblewrap (``--no-sandbox``): limits and a private folder only."""

    sandboxed = False

    def __init__(self, course: Path, work: Path, limits: Limits = Limits()):
        self.course, self.work, self.limits = Path(course), Path(work), limits

    def command(self, tmp: Path) -> list[str]:
        worker = self.course / "admit_course" / "grading" / "_worker.py"
        return [sys.executable, "-I", "-B", str(worker), str(self.course), str(tmp),
                _json(self.limits)]

    def spawn(self, tmp: Path) -> subprocess.Popen:
        """A worker whose private folder is ``tmp`` (made by the grader, mode 0700)."""
        return subprocess.Popen(self.command(tmp), cwd=tmp,
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, env=_env(str(tmp)), start_new_session=True)

    def release(self, proc: subprocess.Popen) -> None:
        """Nothing to free once a worker has ended."""


def _json(limits: Limits) -> str:
    import json

    return json.dumps(limits.rlimits())


class Bwrap:
    """Workers in bubblewrap (module docstring). Raises :class:`SandboxError` if unusable."""

    sandboxed = True

    def __init__(self, course: Path, work: Path, limits: Limits = Limits(), check: bool = True):
        self.bwrap = bwrap_path()
        if self.bwrap is None:
            raise SandboxError("bubblewrap (bwrap) is not installed: the grader cannot sandbox "
                               "submissions (install it, or pass --no-sandbox to grade without one)")
        self.course, self.work, self.limits = Path(course), Path(work), limits
        self.user = NOBODY if os.geteuid() == 0 else None
        self.binds: list[tuple[str, str]] = []
        self.masks: list[str] = []
        self._python_mounts()
        if check:
            self.check()

    # ------------------------------------------------------------------ the mounts
    def _python_mounts(self) -> None:
        base = Path(sys.base_prefix).resolve()
        prefix = Path(sys.prefix).resolve()
        for sysdir in ("/usr", "/bin", "/lib", "/lib64", "/lib32", "/libx32", "/sbin"):
            if os.path.exists(sysdir):
                self.binds.append((os.path.realpath(sysdir), sysdir))
        venv = prefix != base
        self.prefix = VENV if venv else str(base)
        system_site = venv and _system_site_packages(prefix)
        runtime = self.work / "runtime"
        for src, dst in ([(base, str(base)), (prefix, VENV)] if venv else [(base, str(base))]):
            if str(src) == "/usr" or str(src).startswith("/usr/"):
                continue   # already visible
            if self.user is not None and not _readable_by_others(src):
                # a venv reads its base's site-packages only if made with --system-site-packages
                skip = ("site-packages", "test") if (src == base and venv and not system_site) \
                    else ("test",)
                copy = runtime / str(src).strip("/").replace("/", "_")
                if not copy.exists():
                    runtime.mkdir(parents=True, exist_ok=True)
                    os.chmod(self.work, 0o711)
                    os.chmod(runtime, 0o755)
                    _link_tree(src, copy, skip=skip)
                self.binds.append((str(copy), dst))
            else:
                self.binds.append((str(src), dst))
        # .pth files that reach into the instructor's tree (an editable install) are masked
        roots = {str(Path(__file__).resolve().parents[2])}
        for site in {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}:
            sp = Path(site).resolve()
            if not sp.is_dir():
                continue
            inside = lambda f: (VENV + str(f)[len(str(prefix)):]) if venv and \
                str(f).startswith(str(prefix) + os.sep) else str(f)
            for pth in sp.glob("*.pth"):
                try:
                    text = pth.read_text(errors="replace")
                except OSError:
                    continue
                if "__editable__" in pth.name or "__editable__" in text or any(r in text for r in roots):
                    self.masks.append(inside(pth))
            for finder in sp.glob("__editable__*finder*.py"):
                self.masks.append(inside(finder))

    def python(self) -> str:
        """The interpreter's path inside the sandbox (a venv's under :data:`VENV`)."""
        exe = Path(sys.executable)
        prefix = Path(sys.prefix)
        try:
            return str(Path(self.prefix) / exe.relative_to(prefix))
        except ValueError:
            return sys.executable

    def _mounts(self) -> list[str]:
        """bwrap's namespaces, the private /tmp, then the read-only system and Python mounts. The
        tmpfs comes first so that an interpreter or a virtual environment living under the host's
        /tmp (as CI's does) is bound on top of it, not hidden by it."""
        cmd = [self.bwrap, "--unshare-all", "--die-with-parent", "--new-session",
               "--size", str(self.limits.tmpfs_mb << 20), "--tmpfs", "/tmp"]
        for src, dst in self.binds:
            cmd += ["--ro-bind", src, dst]
        for m in self.masks:
            cmd += ["--ro-bind", "/dev/null", m]
        return cmd

    def command(self, tmp: Path | None = None) -> list[str]:
        cmd = self._mounts()
        cmd += ["--ro-bind", str(self.course), "/course",
                "--proc", "/proc", "--dev", "/dev",
                "--remount-ro", "/", "--chdir", "/tmp"]
        worker = "/course/admit_course/grading/_worker.py"
        cmd += ["--", self.python(), "-I", "-B", worker, "/course", "/tmp", _json(self.limits)]
        return cmd

    def spawn(self, tmp: Path | None = None) -> subprocess.Popen:
        """A worker in a fresh sandbox (``tmp`` unused: its folder is the sandbox's /tmp)."""
        kw = {}
        if self.user is not None:
            kw = dict(user=self.user, group=self.user, extra_groups=[])
        return subprocess.Popen(self.command(), cwd="/",
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, env=_env("/tmp"), start_new_session=True,
                                **kw)

    def release(self, proc: subprocess.Popen) -> None:
        """Nothing to free once a worker has ended."""

    def check(self) -> None:
        """Start one sandbox that only imports numpy; SandboxError (one line) if it cannot."""
        cmd = self._mounts()
        cmd += ["--proc", "/proc", "--dev", "/dev", "--remount-ro", "/",
                "--chdir", "/tmp", "--", self.python(), "-I", "-c", "import numpy; print('sandbox ok')"]
        kw = dict(user=self.user, group=self.user, extra_groups=[]) if self.user is not None else {}
        try:
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=60, env=_env("/tmp"),
                               cwd="/", **kw)
        except (OSError, subprocess.SubprocessError) as exc:
            raise SandboxError(f"bubblewrap is installed but cannot start: {exc}") from None
        if r.returncode != 0 or "sandbox ok" not in r.stdout:
            raise SandboxError("bubblewrap is installed but cannot create the sandbox "
                               f"({_first_line(r.stderr)}); are user namespaces enabled?")


def preflight(limits: Limits = Limits()) -> None:
    """SandboxError (one line) unless bubblewrap is installed and can create a sandbox."""
    import tempfile

    work = Path(tempfile.mkdtemp(prefix="admit_sandbox_check_"))
    try:
        Bwrap(work / "course", work, limits)
    finally:
        shutil.rmtree(work, ignore_errors=True)
