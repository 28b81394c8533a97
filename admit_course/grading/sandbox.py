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
import secrets
import shutil
import stat
import subprocess
import sys
import sysconfig
import time
from dataclasses import asdict, dataclass
from pathlib import Path

__all__ = ["SandboxError", "CgroupError", "Limits", "Bwrap", "Unsandboxed", "Cgroups",
           "bwrap_path", "preflight", "cgroup_base", "cgroups_delegated"]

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


class CgroupError(SandboxError):
    """No cgroup v2 with the memory, pids and cpu controllers can be made for the sandboxes."""


NO_CGROUP_HINT = ("run the grader in a delegated cgroup (e.g. `systemd-run --scope -p "
                  "Delegate=yes ...`), or pass --no-cgroup to grade with per-process limits only")
CONTROLLERS = ("memory", "pids", "cpu")


def cgroup_base() -> Path | None:
    """This process's own cgroup v2 folder (``/proc/self/cgroup``'s ``0::`` line under the
    cgroup2 mount), or ``None`` where there is no cgroup v2 hierarchy."""
    mount = None
    try:
        with open("/proc/self/mountinfo") as fh:
            for line in fh:
                left, _, right = line.partition(" - ")
                if right.split(" ", 1)[0] == "cgroup2":
                    mount = left.split(" ")[4]
                    break
        with open("/proc/self/cgroup") as fh:
            own = next((ln.strip()[3:] for ln in fh if ln.startswith("0::")), None)
    except OSError:
        return None
    if mount is None or own is None:
        return None
    return Path(mount) / own.lstrip("/")


def _write(path: Path, text: str) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_CLOEXEC, 0o600)
    try:
        os.write(fd, text.encode())
    finally:
        os.close(fd)


class Cgroups:
    """One cgroup v2 per sandbox under a parent made for the grading run.

    ``base`` (default: this process's own cgroup, :func:`cgroup_base`) must offer the
    ``memory``, ``pids`` and ``cpu`` controllers and let the grader enable them for a child:
    otherwise :class:`CgroupError` (one line). Each sandbox's group gets ``memory.max``
    (swap off, the whole group killed on OOM), ``pids.max`` and ``cpu.max`` from
    :class:`Limits`: the limits hold for the submission's processes together, not per process.
    """

    def __init__(self, limits: "Limits", base: Path | None = None):
        self.limits = limits
        base = cgroup_base() if base is None else Path(base)
        if base is None:
            raise CgroupError(f"no cgroup v2 hierarchy is mounted: {NO_CGROUP_HINT}")
        try:
            have = set((base / "cgroup.controllers").read_text().split())
        except OSError as exc:
            raise CgroupError(f"cannot read {base}/cgroup.controllers ({exc.strerror}): "
                              f"{NO_CGROUP_HINT}") from None
        missing = [c for c in CONTROLLERS if c not in have]
        if missing:
            raise CgroupError(f"cgroup v2 at {base} does not offer the {', '.join(missing)} "
                              f"controller(s) (not delegated, or bound to cgroup v1): "
                              f"{NO_CGROUP_HINT}")
        self.parent = base / f"admit-grade-{secrets.token_hex(8)}"
        try:
            _write(base / "cgroup.subtree_control", " ".join("+" + c for c in CONTROLLERS))
            os.mkdir(self.parent, 0o700)
            _write(self.parent / "cgroup.subtree_control", " ".join("+" + c for c in CONTROLLERS))
        except OSError as exc:
            self.close()
            raise CgroupError(f"cannot make a cgroup with {', '.join(CONTROLLERS)} under {base} "
                              f"({exc.strerror}): {NO_CGROUP_HINT}") from None

    def new(self) -> Path:
        """A fresh group for one sandbox, its limits written."""
        group = self.parent / f"s-{secrets.token_hex(8)}"
        os.mkdir(group, 0o700)
        lim = self.limits
        period = 100_000
        settings = {"memory.max": str(lim.memory_mb << 20), "memory.swap.max": "0",
                    "memory.oom.group": "1", "pids.max": str(lim.processes),
                    "cpu.max": f"{max(1000, int(lim.cpus * period))} {period}"}
        for name, value in settings.items():
            if name in ("memory.swap.max", "memory.oom.group") and not (group / name).exists():
                continue    # a kernel without swap accounting / group OOM
            _write(group / name, value)
        return group

    def remove(self, group: Path) -> None:
        """Kill what is left in ``group`` and remove it."""
        if (group / "cgroup.kill").exists():
            try:
                _write(group / "cgroup.kill", "1")
            except OSError:
                pass
        for _ in range(50):
            try:
                os.rmdir(group)
                return
            except FileNotFoundError:
                return
            except OSError:
                time.sleep(0.02)

    def close(self) -> None:
        try:
            os.rmdir(self.parent)
        except OSError:
            pass


def cgroups_delegated(base: Path | None = None) -> bool:
    """Whether :class:`Cgroups` can be used here (a probe: the parent group is removed)."""
    try:
        Cgroups(Limits(), base).close()
        return True
    except CgroupError:
        return False


#: the launcher each sandbox starts through: it moves itself into the sandbox's cgroup (before
#: bubblewrap forks anything), drops to the sandbox's user, then becomes bubblewrap
LAUNCH = """import os, sys
procs, uid, gid = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
if procs:
    fd = os.open(procs, os.O_WRONLY)
    os.write(fd, str(os.getpid()).encode())
    os.close(fd)
if uid >= 0:
    os.setgroups([])
    os.setgid(gid)
    os.setuid(uid)
os.execv(sys.argv[4], sys.argv[4:])
"""


def _memfd(name: str, data: bytes) -> int:
    fd = os.memfd_create(name, 0)    # not close-on-exec: bubblewrap reads it
    os.write(fd, data)
    os.lseek(fd, 0, os.SEEK_SET)
    return fd


@dataclass(frozen=True)
class Limits:
    memory_mb: int = 2048     # address space (RLIMIT_AS)
    processes: int = 64       # processes and threads (RLIMIT_NPROC)
    file_mb: int = 16         # largest file written (RLIMIT_FSIZE)
    cpu_s: int = 600          # CPU seconds (RLIMIT_CPU); the grader's wall clock is tighter
    open_files: int = 256     # RLIMIT_NOFILE
    tmpfs_mb: int = 64        # size of the private /tmp
    shm_mb: int = 16          # size of the private /dev/shm
    cpus: float = 1.0         # CPU share of the sandbox's cgroup (cpu.max); memory_mb and
                              # processes also bound its cgroup (memory.max, pids.max)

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

    def close(self) -> None:
        """Nothing to free at the end of a grading run."""


def _json(limits: Limits) -> str:
    import json

    return json.dumps(limits.rlimits())


class Bwrap:
    """Workers in bubblewrap (module docstring). Raises :class:`SandboxError` if unusable."""

    sandboxed = True

    def __init__(self, course: Path, work: Path, limits: Limits = Limits(), check: bool = True,
                 cgroup: bool = True, cgroup_base: Path | None = None):
        self.bwrap = bwrap_path()
        if self.bwrap is None:
            raise SandboxError("bubblewrap (bwrap) is not installed: the grader cannot sandbox "
                               "submissions (install it, or pass --no-sandbox to grade without one)")
        self.course, self.work, self.limits = Path(course), Path(work), limits
        self.user = NOBODY if os.geteuid() == 0 else None
        self.binds: list[tuple[str, str]] = []
        self.masks: list[str] = []
        from .seccomp import UnsupportedArchitecture, program

        try:
            self.seccomp = program()
        except UnsupportedArchitecture as exc:
            raise SandboxError(f"{exc}: the sandbox's system call filter cannot be built") from None
        self._python_mounts()
        self.cgroups = Cgroups(limits, cgroup_base) if cgroup else None
        self.groups: dict[int, Path] = {}
        try:
            if check:
                self.check()
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        if self.cgroups is not None:
            for group in list(self.groups.values()):
                self.cgroups.remove(group)
            self.groups.clear()
            self.cgroups.close()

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
        """bwrap's namespaces (user namespaces disabled inside), the private /tmp, then the
        read-only system and Python mounts. The tmpfs comes first so that an interpreter living
        under the host's /tmp (as CI's does) is bound on top of it, not hidden by it."""
        cmd = ["--unshare-all", "--unshare-user", "--disable-userns", "--die-with-parent",
               "--new-session", "--size", str(self.limits.tmpfs_mb << 20), "--tmpfs", "/tmp"]
        for src, dst in self.binds:
            cmd += ["--ro-bind", src, dst]
        for m in self.masks:
            cmd += ["--ro-bind", "/dev/null", m]
        return cmd

    def _tail(self) -> list[str]:
        """/proc, a read-only /dev with a small /dev/shm, a read-only root."""
        return ["--proc", "/proc", "--dev", "/dev", "--remount-ro", "/dev",
                "--size", str(self.limits.shm_mb << 20), "--tmpfs", "/dev/shm",
                "--remount-ro", "/", "--chdir", "/tmp"]

    def command(self, tmp: Path | None = None) -> list[str]:
        """bwrap's arguments (after ``bwrap``), the seccomp filter's descriptor excepted."""
        cmd = self._mounts()
        cmd += ["--ro-bind", str(self.course), "/course"] + self._tail()
        worker = "/course/admit_course/grading/_worker.py"
        cmd += ["--", self.python(), "-I", "-B", worker, "/course", "/tmp", _json(self.limits)]
        return cmd

    def _popen(self, args: list[str], **kw) -> subprocess.Popen:
        """bwrap with ``args`` passed on a descriptor (``--args``: nothing of the grader's paths
        in the process list), the seccomp filter on another, started through :data:`LAUNCH`
        in a fresh cgroup when there are cgroups."""
        k = args.index("--")        # the options on the descriptor; the command (paths inside
        options, command = args[:k], args[k:]    # the sandbox only) on the command line
        seccomp = _memfd("seccomp", self.seccomp)
        argfd = _memfd("bwrap-args", b"".join(a.encode() + b"\0"
                                              for a in ["--seccomp", str(seccomp)] + options))
        group = self.cgroups.new() if self.cgroups is not None else None
        uid = self.user if self.user is not None else -1
        launch = [sys.executable, "-I", "-S", "-c", LAUNCH,
                  str(group / "cgroup.procs") if group is not None else "", str(uid), str(uid),
                  self.bwrap, "--args", str(argfd), *command]
        try:
            proc = subprocess.Popen(launch, cwd="/", env=_env("/tmp"), start_new_session=True,
                                    pass_fds=(seccomp, argfd), **kw)
        except BaseException:
            if group is not None:
                self.cgroups.remove(group)
            raise
        finally:
            os.close(seccomp)
            os.close(argfd)
        if group is not None:
            self.groups[proc.pid] = group
        return proc

    def spawn(self, tmp: Path | None = None) -> subprocess.Popen:
        """A worker in a fresh sandbox (``tmp`` unused: its folder is the sandbox's /tmp)."""
        return self._popen(self.command(), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE)

    def release(self, proc: subprocess.Popen) -> None:
        """The sandbox's cgroup, emptied and removed, once its worker has ended."""
        group = self.groups.pop(proc.pid, None)
        if group is not None:
            self.cgroups.remove(group)

    def check(self) -> None:
        """Start one sandbox that only imports numpy; SandboxError (one line) if it cannot."""
        cmd = self._mounts() + self._tail()
        cmd += ["--", self.python(), "-I", "-c", "import numpy; print('sandbox ok')"]
        try:
            proc = self._popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            try:
                out, err = proc.communicate(timeout=60)
            finally:
                self.release(proc)
        except (OSError, subprocess.SubprocessError) as exc:
            raise SandboxError(f"bubblewrap is installed but cannot start: {exc}") from None
        if proc.returncode != 0 or "sandbox ok" not in out:
            why = _first_line(err)
            hint = "are user namespaces enabled?" if "namespace" in why.lower() or \
                "permission" in why.lower() else "see the message"
            raise SandboxError(f"bubblewrap is installed but cannot create the sandbox ({why}); {hint}")


def preflight(limits: Limits = Limits(), cgroup: bool = True) -> None:
    """SandboxError (one line) unless bubblewrap is installed and can create a sandbox (in its
    own cgroup, unless ``cgroup`` is false)."""
    import tempfile

    try:
        work = Path(tempfile.mkdtemp(prefix="admit_sandbox_check_"))
    except OSError as exc:
        raise SandboxError(f"cannot make a temporary folder in {tempfile.gettempdir()} "
                           f"({exc.strerror}): set TMPDIR to a writable folder") from None
    try:
        Bwrap(work / "course", work, limits, cgroup=cgroup).close()
    finally:
        shutil.rmtree(work, ignore_errors=True)
