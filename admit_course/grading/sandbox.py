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
``nobody`` (never as root, inside or out); a Python installation that user cannot reach (under
``/root``) is shown to it by the launcher, in a mount namespace of its own made before it drops
to ``nobody``: a small tmpfs over the closed folder (``/root``, or the installation's own
folder where that is the closed one, as ``mktemp -d`` makes it) holding that installation
alone, bound in (a closed folder's entries one by one, as they are); nothing on the host's
mounts changes, nothing is copied.

Each sandbox runs in a cgroup of its own (:func:`open_cgroups`: cgroup v2 where it offers the
memory, pids and cpu controllers, else their cgroup v1 hierarchies), so memory, processes and
CPU are bounded for all of a submission's processes together; the launcher joins it before it
starts bubblewrap. Without any usable cgroup the grader refuses to start unless told
``--no-cgroup``.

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
from dataclasses import dataclass
from pathlib import Path

__all__ = ["SandboxError", "CgroupError", "Limits", "Bwrap", "Unsandboxed", "Cgroups",
           "CgroupsV1", "Group", "open_cgroups", "bwrap_path", "preflight", "cgroup_base",
           "cgroup_v1_bases", "cgroups_delegated", "limited_python"]

NOBODY = 65534
#: where a virtual environment is bound inside the sandbox: never at its own path, which may
#: lie inside the instructor's tree (a ``.venv`` in the clone) and would show that tree's path
VENV = "/venv"


class SandboxError(RuntimeError):
    """The sandbox cannot be used (the message is one line)."""


class CgroupError(SandboxError):
    """No cgroup (v2, or v1 hierarchies) with the memory, pids and cpu controllers can be made
    for the sandboxes."""


NO_CGROUP_HINT = ("run the grader in a delegated cgroup (e.g. `systemd-run --scope -p "
                  "Delegate=yes ...`), or pass --no-cgroup to grade with per-process limits only")
CONTROLLERS = ("memory", "pids", "cpu")
#: cpu.max / cfs period, microseconds
CPU_PERIOD_US = 100_000


def _mountinfo() -> list[tuple[str, str, str, str]]:
    """``(root, mount point, file system type, super options)`` of every mount."""
    out = []
    try:
        with open("/proc/self/mountinfo") as fh:
            for line in fh:
                left, _, right = line.partition(" - ")
                f, r = left.split(" "), right.split(" ")
                if len(f) >= 5 and len(r) >= 3:
                    out.append((f[3], f[4], r[0], r[2].strip()))
    except OSError:
        pass
    return out


def _own_cgroups() -> dict[str, str]:
    """``/proc/self/cgroup`` as ``{controller: path}`` (``""`` for the cgroup v2 line)."""
    own = {}
    try:
        with open("/proc/self/cgroup") as fh:
            for line in fh:
                _, names, path = line.rstrip("\n").split(":", 2)
                for name in names.split(",") if names else [""]:
                    own[name] = path
    except (OSError, ValueError):
        pass
    return own


def _inside(mount_root: str, mount_point: str, path: str) -> Path | None:
    """The folder of cgroup ``path`` under a hierarchy mounted at ``mount_point`` whose root is
    ``mount_root`` (a container sees its hierarchy from its own group down), or ``None``."""
    rel = os.path.relpath(path, mount_root) if mount_root != "/" else path.lstrip("/")
    if rel.startswith(".."):
        return None
    return Path(mount_point) / ("" if rel == "." else rel)


def cgroup_base() -> Path | None:
    """This process's own cgroup v2 folder (``/proc/self/cgroup``'s ``0::`` line under the
    cgroup2 mount), or ``None`` where there is no cgroup v2 hierarchy."""
    own = _own_cgroups().get("")
    mount = next((m for m in _mountinfo() if m[2] == "cgroup2"), None)
    if mount is None or own is None:
        return None
    return _inside(mount[0], mount[1], own)


def cgroup_v1_bases() -> dict[str, Path]:
    """This process's own folder in each cgroup v1 hierarchy, ``{controller: folder}``, for
    the controllers of :data:`CONTROLLERS` and ``cpuacct`` (CPU time), where mounted."""
    own = _own_cgroups()
    bases = {}
    for root, point, fstype, opts in _mountinfo():
        if fstype != "cgroup":
            continue
        for name in opts.split(","):
            if name in (*CONTROLLERS, "cpuacct") and name in own and name not in bases:
                folder = _inside(root, point, own[name])
                if folder is not None:
                    bases[name] = folder
    return bases


def _write(path: Path, text: str) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_CLOEXEC, 0o600)
    try:
        os.write(fd, text.encode())
    finally:
        os.close(fd)


def _read_keys(path: Path) -> dict[str, int]:
    """A flat-keyed cgroup file (``key value`` lines) as numbers; ``{}`` if unreadable."""
    out = {}
    try:
        for line in path.read_text().splitlines():
            key, _, value = line.partition(" ")
            try:
                out[key] = int(value.strip())
            except ValueError:
                pass
    except OSError:
        pass
    return out


def _read_int(path: Path) -> int | None:
    try:
        return int(path.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return None


@dataclass(frozen=True)
class Group:
    """One sandbox's cgroup: one folder (cgroup v2) or one per hierarchy (v1)."""

    dirs: tuple[Path, ...]

    def procs(self) -> list[Path]:
        """The files the launcher writes its process id into, one per hierarchy."""
        return [d / "cgroup.procs" for d in self.dirs]


def _empty_and_remove(dirs, kill_file: Path | None = None) -> None:
    """Kill what is left in the groups ``dirs`` (``cgroup.kill`` where there is one, else each
    process listed in ``cgroup.procs``) and remove them, deepest first."""
    if kill_file is not None and kill_file.exists():
        try:
            _write(kill_file, "1")
        except OSError:
            pass
    for d in dirs:
        for _ in range(100):
            try:
                os.rmdir(d)
                break
            except FileNotFoundError:
                break
            except OSError:
                try:
                    pids = [int(x) for x in (d / "cgroup.procs").read_text().split()]
                except (OSError, ValueError):
                    pids = []
                for pid in pids:
                    try:
                        os.kill(pid, 9)
                    except OSError:
                        pass
                time.sleep(0.02)


class Cgroups:
    """One cgroup v2 per sandbox under a parent made for the grading run.

    ``base`` (default: this process's own cgroup, :func:`cgroup_base`) must offer the
    ``memory``, ``pids`` and ``cpu`` controllers and let the grader enable them for a child:
    otherwise :class:`CgroupError` (one line). Each sandbox's group gets ``memory.max``
    (swap off, the whole group killed on OOM), ``pids.max`` and ``cpu.max`` from
    :class:`Limits`: the limits hold for the submission's processes together, not per process.
    """

    version = 2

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

    @property
    def parents(self) -> tuple[Path, ...]:
        return (self.parent,)

    def new(self) -> Group:
        """A fresh group for one sandbox, its limits written."""
        group = self.parent / f"s-{secrets.token_hex(8)}"
        os.mkdir(group, 0o700)
        lim = self.limits
        settings = {"memory.max": str(lim.memory_mb << 20), "memory.swap.max": "0",
                    "memory.oom.group": "1", "pids.max": str(lim.processes),
                    "cpu.max": f"{lim.cpu_quota_us()} {CPU_PERIOD_US}"}
        for name, value in settings.items():
            if name in ("memory.swap.max", "memory.oom.group") and not (group / name).exists():
                continue    # a kernel without swap accounting / group OOM
            _write(group / name, value)
        return Group((group,))

    def usage(self, group: Group) -> dict:
        """What the group's processes used and were refused (:func:`_usage` keys)."""
        d = group.dirs[0]
        cpu, mem = _read_keys(d / "cpu.stat"), _read_keys(d / "memory.events")
        return _usage(cpu_ns=cpu["usage_usec"] * 1000 if "usage_usec" in cpu else None,
                      throttled=cpu.get("nr_throttled"), memory_peak=_read_int(d / "memory.peak"),
                      oom_kills=mem.get("oom_kill"),
                      forks_refused=_read_keys(d / "pids.events").get("max"))

    def remove(self, group: Group) -> None:
        """Kill what is left in ``group`` and remove it."""
        _empty_and_remove(group.dirs, group.dirs[0] / "cgroup.kill")

    def close(self) -> None:
        try:
            os.rmdir(self.parent)
        except OSError:
            pass


class CgroupsV1:
    """One cgroup per sandbox in each cgroup v1 hierarchy (``memory``, ``pids``, ``cpu``; and
    ``cpuacct`` for the CPU time, where mounted), under a parent made for the grading run in
    this process's own group of each.

    The hybrid set-up of many hosts: cgroup v2 mounted without these controllers, each of them
    on a v1 hierarchy of its own (as Judge0's isolate uses). Each sandbox's groups get
    ``memory.limit_in_bytes`` (and ``memory.memsw.limit_in_bytes`` the same, so swap adds
    nothing, where swap is accounted; ``memory.swappiness`` 0), ``pids.max`` and
    ``cpu.cfs_quota_us`` / ``cpu.cfs_period_us`` from :class:`Limits`. v1 has no
    ``cgroup.kill``: what is left is killed process by process before a group is removed.
    ``bases`` (default :func:`cgroup_v1_bases`) maps controller to folder; ``probe`` makes
    and removes one group first, so that a hierarchy that refuses the limits is a
    :class:`CgroupError` before any sandbox starts.
    """

    version = 1

    def __init__(self, limits: "Limits", bases: dict[str, Path] | None = None,
                 probe: bool = True):
        self.limits = limits
        bases = cgroup_v1_bases() if bases is None else {k: Path(v) for k, v in bases.items()}
        missing = [c for c in CONTROLLERS if c not in bases]
        if missing:
            raise CgroupError(f"no cgroup v1 hierarchy of the {', '.join(missing)} "
                              f"controller(s): {NO_CGROUP_HINT}")
        # hierarchies mounted together (cpu,cpuacct) are one folder: one group there
        self.hier: dict[Path, list[str]] = {}
        for name, folder in bases.items():
            self.hier.setdefault(folder, []).append(name)
        self.parent_of: dict[Path, Path] = {}
        name = f"admit-grade-{secrets.token_hex(8)}"
        try:
            for folder in self.hier:
                parent = folder / name
                os.mkdir(parent, 0o700)
                self.parent_of[folder] = parent
            if probe:                   # the limit files exist and take values
                self.remove(self.new())
        except OSError as exc:
            self.close()
            raise CgroupError(f"cannot make cgroup v1 groups with {', '.join(CONTROLLERS)} "
                              f"under {', '.join(map(str, self.hier))} ({exc.strerror}): "
                              f"{NO_CGROUP_HINT}") from None

    @property
    def parents(self) -> tuple[Path, ...]:
        return tuple(self.parent_of.values())

    def _dir(self, group: Group, controller: str) -> Path | None:
        for folder, d in zip(self.hier, group.dirs):
            if controller in self.hier[folder]:
                return d
        return None

    def new(self) -> Group:
        """Fresh groups for one sandbox (one per hierarchy), their limits written."""
        leaf = f"s-{secrets.token_hex(8)}"
        dirs = []
        try:
            for parent in self.parent_of.values():
                os.mkdir(parent / leaf, 0o700)
                dirs.append(parent / leaf)
            group = Group(tuple(dirs))
            lim = self.limits
            mem, pids, cpu = (self._dir(group, c) for c in CONTROLLERS)
            _write(mem / "memory.limit_in_bytes", str(lim.memory_mb << 20))
            if (mem / "memory.memsw.limit_in_bytes").exists():    # swap accounted
                _write(mem / "memory.memsw.limit_in_bytes", str(lim.memory_mb << 20))
            if (mem / "memory.swappiness").exists():
                _write(mem / "memory.swappiness", "0")
            _write(pids / "pids.max", str(lim.processes))
            _write(cpu / "cpu.cfs_period_us", str(CPU_PERIOD_US))
            _write(cpu / "cpu.cfs_quota_us", str(lim.cpu_quota_us()))
        except BaseException:
            _empty_and_remove(dirs)
            raise
        return group

    def usage(self, group: Group) -> dict:
        """What the group's processes used and were refused (:func:`_usage` keys)."""
        mem, pids, cpu = (self._dir(group, c) for c in CONTROLLERS)
        acct = self._dir(group, "cpuacct")
        return _usage(cpu_ns=_read_int(acct / "cpuacct.usage") if acct is not None else None,
                      throttled=_read_keys(cpu / "cpu.stat").get("nr_throttled"),
                      memory_peak=_read_int(mem / "memory.max_usage_in_bytes"),
                      oom_kills=_read_keys(mem / "memory.oom_control").get("oom_kill"),
                      forks_refused=_read_keys(pids / "pids.events").get("max"))

    def remove(self, group: Group) -> None:
        """Kill what is left in ``group``'s folders and remove them."""
        _empty_and_remove(group.dirs)

    def close(self) -> None:
        for parent in self.parent_of.values():
            try:
                os.rmdir(parent)
            except OSError:
                pass


def _usage(*, cpu_ns, throttled, memory_peak, oom_kills, forks_refused) -> dict:
    """One sandbox's use, ``None`` where the kernel does not tell: ``cpu_s`` (CPU seconds of
    all its processes), ``throttled`` (CFS periods it hit its CPU quota), ``memory_peak_mb``,
    ``oom_kills`` (processes killed at the memory limit), ``forks_refused`` (at the process
    limit)."""
    return {"cpu_s": None if cpu_ns is None else cpu_ns / 1e9, "throttled": throttled,
            "memory_peak_mb": None if memory_peak is None else memory_peak / 2 ** 20,
            "oom_kills": oom_kills, "forks_refused": forks_refused}


def open_cgroups(limits: "Limits", base: Path | None = None):
    """The cgroups the sandboxes run in: cgroup v2 (:class:`Cgroups`) where it offers the
    controllers, else the cgroup v1 hierarchies (:class:`CgroupsV1`); a ``base`` picks v2 at
    that folder only. :class:`CgroupError` (one line, both reasons) where neither can be used."""
    try:
        return Cgroups(limits, base)
    except CgroupError as v2:
        if base is not None:
            raise
        try:
            return CgroupsV1(limits)
        except CgroupError as v1:
            why2 = str(v2).split(": " + NO_CGROUP_HINT)[0]
            why1 = str(v1).split(": " + NO_CGROUP_HINT)[0]
            raise CgroupError(f"{why2}; {why1}: {NO_CGROUP_HINT}") from None


def cgroups_delegated(base: Path | None = None) -> bool:
    """Whether :func:`open_cgroups` can be used here (a probe: the groups are removed)."""
    try:
        open_cgroups(Limits(), base).close()
        return True
    except CgroupError:
        return False


#: the launcher each sandbox starts through: it moves itself into the sandbox's cgroup (before
#: bubblewrap forks anything), drops to the sandbox's user, then becomes bubblewrap
LAUNCH = """import os, sys
n = int(sys.argv[1])
procs, argv = sys.argv[2:2 + n], sys.argv[2 + n:]
m = int(argv[0])
hidden, argv = [argv[1 + 2 * i:3 + 2 * i] for i in range(m)], argv[1 + 2 * m:]
(uid, gid), cmd = map(int, argv[:2]), argv[2:]
for path in procs:
    fd = os.open(path, os.O_WRONLY)
    os.write(fd, str(os.getpid()).encode())
    os.close(fd)
if hidden:
    import ctypes
    libc = ctypes.CDLL(None, use_errno=True)
    def check(r, what):
        if r != 0:
            raise OSError(ctypes.get_errno(), what)
    check(libc.unshare(0x00020000), "unshare(CLONE_NEWNS)")
    check(libc.mount(b"none", b"/", None, 0x4000 | 0x40000, None), "mount --make-rprivate /")
    def bind(fd_path, dst):
        check(libc.mount(fd_path.encode(), dst.encode(), None, 0x1000 | 0x4000, None), "bind " + dst)
    def reveal(fd, dst):
        # an open folder is bound whole; a closed one (others may not list or enter it, as
        # `mktemp -d` makes it) becomes an open folder of the tmpfs with each of its entries bound
        # in as it is (links copied as links, a closed entry stays closed)
        here = "/proc/self/fd/%d" % fd
        os.makedirs(dst, 0o755, exist_ok=True)
        if os.fstat(fd).st_mode & 0o005 == 0o005:
            return bind(here, dst)
        for name in sorted(os.listdir(here)):
            entry, inner = here + "/" + name, dst + "/" + name
            if os.path.islink(entry):
                os.symlink(os.readlink(entry), inner)
                continue
            if os.path.isdir(entry):
                os.mkdir(inner, 0o755)
            else:
                os.close(os.open(inner, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644))
            bind(entry, inner)
    fds = [os.open(src, os.O_PATH | os.O_DIRECTORY) for top, src in hidden]
    for top in dict.fromkeys(top for top, src in hidden):
        os.makedirs(top, exist_ok=True)
        check(libc.mount(b"tmpfs", top.encode(), b"tmpfs", 0x2 | 0x4 | 0x8,
                         b"mode=0755,size=1m"), "mount tmpfs " + top)
    os.umask(0o022)
    for (top, src), fd in zip(hidden, fds):
        reveal(fd, src)
        os.close(fd)
if uid >= 0:
    os.setgroups([])
    os.setgid(gid)
    os.setuid(uid)
os.execv(cmd[0], cmd)
"""


def limited_python(memory: int, cpu_s: int, module: str, function: str) -> list[str]:
    """The command of a grader's helper process (not a sandbox: the grader's own code on data
    it does not trust) that lowers its address space to ``memory`` bytes and its CPU time to
    ``cpu_s`` seconds, then runs ``module.function()`` of this package."""
    root = str(Path(__file__).resolve().parents[2])
    code = ("import resource, sys; "
            f"resource.setrlimit(resource.RLIMIT_AS, ({int(memory)}, {int(memory)})); "
            f"resource.setrlimit(resource.RLIMIT_CPU, ({int(cpu_s)}, {int(cpu_s)})); "
            f"sys.path.insert(0, {root!r}); "
            f"from {module} import {function}; {function}()")
    return [sys.executable, "-I", "-c", code]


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

    def rlimits(self, cgroup: bool = False) -> dict:
        """The per-process limits the worker sets on itself. With a cgroup (``pids.max``) there
        is no process limit per user: every sandbox runs as the same user, so one
        submission's processes would count against another's."""
        out = {"as": self.memory_mb << 20, "nproc": self.processes, "fsize": self.file_mb << 20,
               "cpu": self.cpu_s, "nofile": self.open_files, "core": 0}
        if cgroup:
            del out["nproc"]
        return out

    def cpu_quota_us(self) -> int:
        """CPU microseconds the sandbox's cgroup may use per :data:`CPU_PERIOD_US`."""
        return max(1000, int(self.cpus * CPU_PERIOD_US))


def bwrap_path() -> str | None:
    return shutil.which("bwrap")


def _env(home: str) -> dict:
    return {"PATH": "/usr/bin:/bin", "HOME": home, "LANG": "C.UTF-8", "PYTHONHASHSEED": "0",
            "PYTHONDONTWRITEBYTECODE": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
            "MKL_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1", "MPLBACKEND": "Agg",
            "MPLCONFIGDIR": f"{home}/.mpl", "NUMBA_CACHE_DIR": f"{home}/.numba"}


def _closed_ancestor(path: Path) -> Path | None:
    """The highest folder on ``path``'s way (``path`` included) that other users cannot
    search, or ``None`` where every one of them can (and ``path`` can be read)."""
    p = path.resolve()
    for q in [*reversed(p.parents), p]:
        mode = os.stat(q).st_mode
        if not mode & stat.S_IXOTH or (q == p and not mode & stat.S_IROTH):
            return q
    return None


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
        """Nothing to free once a worker has ended (and no cgroup that counted its use)."""

    def close(self) -> None:
        """Nothing to free at the end of a grading run."""


def _json(limits: Limits, cgroup: bool = False) -> str:
    import json

    return json.dumps(limits.rlimits(cgroup))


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
        #: ``(closed ancestor, folder)``: a folder the sandbox's user cannot reach (a Python
        #: installation under ``/root``), shown to it by the launcher (:data:`LAUNCH`)
        self.hidden: list[tuple[str, str]] = []
        from .seccomp import UnsupportedArchitecture, program

        try:
            self.seccomp = program()
        except UnsupportedArchitecture as exc:
            raise SandboxError(f"{exc}: the sandbox's system call filter cannot be built") from None
        self._python_mounts()
        self.cgroups = open_cgroups(limits, cgroup_base) if cgroup else None
        self.groups: dict[int, Group] = {}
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
        for src, dst in ([(base, str(base)), (prefix, VENV)] if venv else [(base, str(base))]):
            if str(src) == "/usr" or str(src).startswith("/usr/"):
                continue   # already visible
            top = _closed_ancestor(src) if self.user is not None else None
            if top is not None:      # revealed to the sandbox's user by the launcher
                self.hidden.append((str(top), str(src)))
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
        cmd += ["--", self.python(), "-I", "-B", worker, "/course", "/tmp",
                _json(self.limits, self.cgroups is not None)]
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
        procs = [str(p) for p in group.procs()] if group is not None else []
        hidden = [x for pair in self.hidden for x in pair]
        launch = [sys.executable, "-I", "-S", "-c", LAUNCH, str(len(procs)), *procs,
                  str(len(self.hidden)), *hidden, str(uid), str(uid),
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

    def release(self, proc: subprocess.Popen) -> dict | None:
        """The sandbox's cgroup, emptied and removed, once its worker has ended; what it used
        (:func:`_usage`), or ``None`` without a cgroup."""
        group = self.groups.pop(proc.pid, None)
        if group is None:
            return None
        try:
            return self.cgroups.usage(group)
        finally:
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
