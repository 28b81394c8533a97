"""The sandbox's seccomp filter: the system calls a grading worker never needs, refused.

A classic BPF program (the kernel's ``struct sock_filter``, 8 bytes an instruction) as
bubblewrap loads it with ``--seccomp FD``, in the spirit of Flatpak's and Docker's default
profiles: the worker's Python runs numpy and sympy; it never mounts, traces, loads modules,
creates namespaces, uses keyrings, BPF, perf events, ``userfaultfd`` or io_uring, opens a
netlink or raw packet socket, or pushes characters into a terminal (``TIOCSTI``). Those calls
fail with ``EPERM`` (``clone3`` with ``ENOSYS``, so that the C library falls back to
``clone``, whose namespace flags are checked); a foreign architecture or the x32 ABI is
refused outright. Everything else is allowed: the bwrap namespaces, the read-only mounts, the
limits and the cgroup do the rest.

:func:`program` builds the filter for the running architecture (x86-64 only; elsewhere it
raises :class:`UnsupportedArchitecture`).
"""
from __future__ import annotations

import errno
import platform
import struct

__all__ = ["program", "DENIED", "UnsupportedArchitecture"]

# BPF opcodes (linux/filter.h, linux/bpf_common.h)
_LD_W_ABS = 0x20
_JEQ_K = 0x15
_JGE_K = 0x35
_JSET_K = 0x45
_RET_K = 0x06

_RET_ALLOW = 0x7FFF0000
_RET_ERRNO = 0x00050000
_RET_KILL_PROCESS = 0x80000000
_AUDIT_ARCH_X86_64 = 0xC000003E
_X32_BIT = 0x40000000

# seccomp_data: nr (u32) at 0, arch (u32) at 4, args (u64 each, low word first) from 16
_NR, _ARCH = 0, 4


def _arg(i: int) -> int:
    return 16 + 8 * i


#: x86-64 system calls refused with EPERM
DENIED = {
    "ptrace": 101, "syslog": 103, "uselib": 134, "vhangup": 153, "modify_ldt": 154,
    "pivot_root": 155, "_sysctl": 156, "adjtimex": 159, "chroot": 161, "acct": 163,
    "settimeofday": 164, "mount": 165, "umount2": 166, "swapon": 167, "swapoff": 168,
    "reboot": 169, "sethostname": 170, "setdomainname": 171, "iopl": 172, "ioperm": 173,
    "create_module": 174, "init_module": 175, "delete_module": 176, "get_kernel_syms": 177,
    "query_module": 178, "quotactl": 179, "nfsservctl": 180, "lookup_dcookie": 212,
    "clock_settime": 227, "kexec_load": 246, "add_key": 248, "request_key": 249, "keyctl": 250,
    "unshare": 272, "perf_event_open": 298, "fanotify_init": 300, "name_to_handle_at": 303,
    "open_by_handle_at": 304, "clock_adjtime": 305, "setns": 308, "process_vm_readv": 310,
    "process_vm_writev": 311, "kcmp": 312, "finit_module": 313, "kexec_file_load": 320,
    "bpf": 321, "userfaultfd": 323, "io_uring_setup": 425, "io_uring_enter": 426,
    "io_uring_register": 427, "open_tree": 428, "move_mount": 429, "fsopen": 430,
    "fsconfig": 431, "fsmount": 432, "fspick": 433, "mount_setattr": 442,
}
_CLONE, _CLONE3, _SOCKET, _IOCTL = 56, 435, 41, 16
#: clone flags creating namespaces: CLONE_NEWNS, NEWCGROUP, NEWUTS, NEWIPC, NEWUSER, NEWPID, NEWNET
_CLONE_NS = 0x00020000 | 0x02000000 | 0x04000000 | 0x08000000 | 0x10000000 | 0x20000000 | 0x40000000
#: socket families allowed: AF_UNIX, AF_INET, AF_INET6
_FAMILIES = (1, 2, 10)
#: terminal ioctls refused: TIOCSTI (push input), TIOCLINUX
_IOCTLS = (0x5412, 0x541C)


class UnsupportedArchitecture(RuntimeError):
    """No system call table for this machine's architecture."""


class _Asm:
    """A tiny assembler: jumps name labels, resolved to BPF's forward offsets."""

    def __init__(self):
        self.code: list[tuple[int, object, object, int]] = []
        self.labels: dict[str, int] = {}

    def op(self, code: int, k: int, jt: object = 0, jf: object = 0) -> None:
        self.code.append((code, jt, jf, k))

    def label(self, name: str) -> None:
        self.labels[name] = len(self.code)

    def assemble(self) -> bytes:
        out = bytearray()
        for i, (code, jt, jf, k) in enumerate(self.code):
            offs = []
            for j in (jt, jf):
                if isinstance(j, str):
                    j = self.labels[j] - i - 1
                if not 0 <= j <= 255:
                    raise ValueError(f"seccomp program: a jump of {j} instructions")
                offs.append(j)
            out += struct.pack("<HBBI", code, offs[0], offs[1], k)
        return bytes(out)


def program() -> bytes:
    """The filter (module docstring) as bytes for ``bwrap --seccomp FD``."""
    if platform.machine() not in ("x86_64", "AMD64"):
        raise UnsupportedArchitecture(f"no seccomp table for {platform.machine()}")
    a = _Asm()
    a.op(_LD_W_ABS, _ARCH)
    a.op(_JEQ_K, _AUDIT_ARCH_X86_64, "nr", "kill")
    a.label("nr")
    a.op(_LD_W_ABS, _NR)
    a.op(_JGE_K, _X32_BIT, "kill", 0)
    for nr in sorted(DENIED.values()):
        a.op(_JEQ_K, nr, "eperm", 0)
    a.op(_JEQ_K, _CLONE3, "enosys", 0)
    a.op(_JEQ_K, _CLONE, "clone", 0)
    a.op(_JEQ_K, _SOCKET, "socket", 0)
    a.op(_JEQ_K, _IOCTL, "ioctl", "allow")
    a.label("clone")
    a.op(_LD_W_ABS, _arg(0))
    a.op(_JSET_K, _CLONE_NS, "eperm", "allow")
    a.label("socket")
    a.op(_LD_W_ABS, _arg(0))
    for fam in _FAMILIES:
        a.op(_JEQ_K, fam, "allow", 0)
    a.op(_RET_K, _RET_ERRNO | errno.EAFNOSUPPORT)
    a.label("ioctl")
    a.op(_LD_W_ABS, _arg(1))
    for req in _IOCTLS:
        a.op(_JEQ_K, req, "eperm", 0)
    a.label("allow")
    a.op(_RET_K, _RET_ALLOW)
    a.label("eperm")
    a.op(_RET_K, _RET_ERRNO | errno.EPERM)
    a.label("enosys")
    a.op(_RET_K, _RET_ERRNO | errno.ENOSYS)
    a.label("kill")
    a.op(_RET_K, _RET_KILL_PROCESS)
    return a.assemble()
