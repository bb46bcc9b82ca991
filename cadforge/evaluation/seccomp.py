"""A seccomp-BPF filter for the process that executes untrusted prediction code.

This is a second OS layer under bubblewrap (and the only process-count defence when the
sandbox runs as root, where ``RLIMIT_NPROC`` is not enforced). Once installed in a process
(and inherited by anything it could start) the filter makes these system calls fail:

* ``execve``/``execveat`` (no programs: ``os.system``, ``ctypes`` ``system()``, ``subprocess``);
* ``fork``/``vfork`` and ``clone`` without ``CLONE_THREAD`` (no new processes: fork bombs);
  ``clone`` with ``CLONE_THREAD`` answers ``EAGAIN`` unless ``threads=True`` (a program of the
  dialect needs no thread, and the cap must hold where ``RLIMIT_NPROC`` does not, as root);
  ``clone3`` answers ``ENOSYS`` so the C library falls back to ``clone``;
* ``socket``/``socketpair`` (no network, not even a local one);
* ``ptrace``, ``process_vm_readv/writev`` (no access to other processes' memory);
* ``kill``/``tgkill`` aimed at any process other than the caller (and ``tkill``,
  ``rt_(tg)sigqueueinfo``, ``pidfd_send_signal``): it cannot kill the evaluator;
* ``fcntl`` ``F_SETOWN``/``F_SETOWN_EX``/``F_SETSIG`` and ``ioctl`` ``FIOSETOWN``/``SIOCSPGRP``/
  ``TIOCSPGRP``/``TIOCSTI``: no signal (``SIGKILL`` included) by way of ``O_ASYNC`` I/O to a process
  it names;
* ``prlimit64``, ``setpriority`` and the ``sched_set*`` calls aimed at another process (its
  supervisor's limits or scheduling), and ``pidfd_open``/``pidfd_getfd``, ``kcmp``,
  ``process_madvise``/``process_mrelease``, ``migrate_pages``/``move_pages``, ``ioprio_set``;
* ``setsid``/``setpgid`` and ``prctl(PR_SET_PDEATHSIG)``: it stays in its supervisor's process
  group and dies with it, so a group kill always reaches it;
* namespace, mount, module, key-ring, BPF, perf, userfaultfd and io_uring calls.

A denied call fails with ``EPERM`` (the caller sees ``PermissionError``); a system call of
another architecture ABI (x32 on x86-64) fails the same way. The filter is installed with
``PR_SET_NO_NEW_PRIVS``, so it needs no privilege. Supported on x86-64 and AArch64.
"""

from __future__ import annotations

import ctypes
import errno
import os
import platform
import struct

__all__ = ["available", "install_filter"]

_PR_SET_NO_NEW_PRIVS, _PR_SET_SECCOMP, _SECCOMP_MODE_FILTER, _PR_SET_PDEATHSIG = 38, 22, 2, 1
_LD_W_ABS, _JEQ_K, _JGE_K, _JSET_K, _RET_K = 0x20, 0x15, 0x35, 0x45, 0x06
_RET_ALLOW, _RET_ERRNO = 0x7FFF0000, 0x00050000
_CLONE_THREAD = 0x00010000
_OFF_NR, _OFF_ARCH, _OFF_ARG0, _OFF_ARG1 = 0, 4, 16, 24  # struct seccomp_data; low words (little endian)

# name: (x86-64 number, aarch64 number or None where the call does not exist)
_SYSCALLS = {
    "execve": (59, 221), "execveat": (322, 281), "fork": (57, None), "vfork": (58, None),
    "clone": (56, 220), "clone3": (435, 435), "socket": (41, 198), "socketpair": (53, 199),
    "ptrace": (101, 117), "process_vm_readv": (310, 270), "process_vm_writev": (311, 271),
    "kill": (62, 129), "tgkill": (234, 131), "tkill": (200, 130), "rt_sigqueueinfo": (129, 138),
    "rt_tgsigqueueinfo": (297, 240), "pidfd_send_signal": (424, 424), "mount": (165, 40),
    "umount2": (166, 39), "unshare": (272, 97), "setns": (308, 268), "pivot_root": (155, 41),
    "chroot": (161, 51), "bpf": (321, 280), "perf_event_open": (298, 241), "userfaultfd": (323, 282),
    "keyctl": (250, 219), "add_key": (248, 217), "request_key": (249, 218), "personality": (135, 92),
    "kexec_load": (246, 104), "init_module": (175, 105), "finit_module": (313, 273),
    "io_uring_setup": (425, 425), "open_tree": (428, 428), "move_mount": (429, 429),
    "fsopen": (430, 430), "mount_setattr": (442, 442), "setpgid": (109, 154), "setsid": (112, 157),
    "prctl": (157, 167), "fcntl": (72, 25), "ioctl": (16, 29), "prlimit64": (302, 261),
    "setpriority": (141, 140), "sched_setaffinity": (203, 122), "sched_setscheduler": (144, 119),
    "sched_setparam": (142, 118), "sched_setattr": (314, 274), "ioprio_set": (251, 30), "pidfd_open": (434, 434),
    "pidfd_getfd": (438, 438), "kcmp": (312, 272), "process_madvise": (440, 440), "process_mrelease": (448, 448),
    "migrate_pages": (256, 238), "move_pages": (279, 239),
}
_F_SETOWN, _F_SETSIG, _F_SETOWN_EX = 8, 10, 15
_FIOSETOWN, _SIOCSPGRP, _TIOCSPGRP, _TIOCSTI = 0x8901, 0x8902, 0x5410, 0x5412
_SELF_ARG0 = ("prlimit64", "sched_setaffinity", "sched_setscheduler", "sched_setparam", "sched_setattr")
"""Calls whose first argument is a pid: allowed for 0 (the caller) and the caller's own pid only."""
_DENIED = ("execve", "execveat", "fork", "vfork", "socket", "socketpair", "ptrace", "process_vm_readv",
           "process_vm_writev", "tkill", "rt_sigqueueinfo", "rt_tgsigqueueinfo", "pidfd_send_signal",
           "mount", "umount2", "unshare", "setns", "pivot_root", "chroot", "bpf", "perf_event_open",
           "userfaultfd", "keyctl", "add_key", "request_key", "personality", "kexec_load", "init_module",
           "finit_module", "io_uring_setup", "open_tree", "move_mount", "fsopen", "mount_setattr", "setpgid",
           "setsid", "ioprio_set", "pidfd_open", "pidfd_getfd", "kcmp", "process_madvise", "process_mrelease",
           "migrate_pages", "move_pages")
_ARCHES = {"x86_64": (0xC000003E, 0), "amd64": (0xC000003E, 0), "aarch64": (0xC00000B7, 1),
           "arm64": (0xC00000B7, 1)}


def _arch() -> tuple[int, int] | None:
    return _ARCHES.get(platform.machine().lower())


def available() -> bool:
    """True where a filter can be installed (Linux on x86-64 or AArch64)."""
    return os.name == "posix" and platform.system() == "Linux" and _arch() is not None


class _Asm:
    """A tiny classic-BPF assembler with forward jumps to labels."""

    def __init__(self) -> None:
        self.code: list[tuple[int, int | str, int | str, int]] = []
        self.labels: dict[str, int] = {}

    def op(self, code: int, k: int, jt: int | str = 0, jf: int | str = 0) -> None:
        self.code.append((code, jt, jf, k & 0xFFFFFFFF))

    def label(self, name: str) -> None:
        self.labels[name] = len(self.code)

    def assemble(self) -> bytes:
        out = bytearray()
        for i, (code, jt, jf, k) in enumerate(self.code):
            offsets = []
            for target in (jt, jf):
                if isinstance(target, str):
                    delta = self.labels[target] - i - 1
                    if not 0 <= delta <= 255:
                        raise ValueError("BPF jump out of range")
                    offsets.append(delta)
                else:
                    offsets.append(int(target))
            out += struct.pack("=HBBI", code, offsets[0], offsets[1], k)
        return bytes(out)


def build_program(pid: int, threads: bool = False) -> bytes:
    """The filter's BPF bytes for a process whose pid (as its namespace sees it) is ``pid``;
    ``threads`` allows it to start threads."""
    arch = _arch()
    if arch is None:
        raise OSError(errno.ENOSYS, f"seccomp filter not available on {platform.machine()}")
    audit_arch, column = arch
    nr: dict[str, int] = {}
    for name, numbers in _SYSCALLS.items():
        number = numbers[column]
        if number is not None:
            nr[name] = number
    a = _Asm()
    a.op(_LD_W_ABS, _OFF_ARCH)
    a.op(_JEQ_K, audit_arch, 0, "deny")
    a.op(_LD_W_ABS, _OFF_NR)
    if column == 0:
        a.op(_JGE_K, 0x40000000, "deny", 0)  # the x32 ABI
    for name in _DENIED:
        if name in nr:
            a.op(_JEQ_K, nr[name], "deny", 0)
    a.op(_JEQ_K, nr["clone3"], "enosys", 0)
    a.op(_JEQ_K, nr["clone"], "clone", 0)
    a.op(_JEQ_K, nr["kill"], "self0", 0)  # kill(pid)/tgkill(tgid): only this process
    a.op(_JEQ_K, nr["tgkill"], "self0", 0)
    a.op(_JEQ_K, nr["prctl"], "prctl", 0)
    a.op(_JEQ_K, nr["fcntl"], "fcntl", 0)
    a.op(_JEQ_K, nr["ioctl"], "ioctl", 0)
    a.op(_JEQ_K, nr["setpriority"], "setpriority", 0)
    for name in _SELF_ARG0:
        a.op(_JEQ_K, nr[name], "self_or_zero", 0)
    a.op(_RET_K, _RET_ALLOW)
    a.label("clone")
    a.op(_LD_W_ABS, _OFF_ARG0)
    a.op(_JSET_K, _CLONE_THREAD, "allow" if threads else "eagain", "deny")
    a.label("self_or_zero")
    a.op(_LD_W_ABS, _OFF_ARG0)
    a.op(_JEQ_K, 0, "allow", "self")
    a.label("self0")
    a.op(_LD_W_ABS, _OFF_ARG0)
    a.label("self")  # the accumulator holds a pid
    a.op(_JEQ_K, pid, "allow", "deny")
    a.label("setpriority")  # setpriority(which, who): PRIO_PROCESS of itself only
    a.op(_LD_W_ABS, _OFF_ARG0)
    a.op(_JEQ_K, 0, 0, "deny")
    a.op(_LD_W_ABS, _OFF_ARG1)
    a.op(_JEQ_K, 0, "allow", 0)
    a.op(_JEQ_K, pid, "allow", "deny")
    a.label("prctl")
    a.op(_LD_W_ABS, _OFF_ARG0)
    a.op(_JEQ_K, _PR_SET_PDEATHSIG, "deny", "allow")
    a.label("fcntl")
    a.op(_LD_W_ABS, _OFF_ARG1)
    for cmd in (_F_SETOWN, _F_SETSIG, _F_SETOWN_EX):
        a.op(_JEQ_K, cmd, "deny", 0)
    a.op(_RET_K, _RET_ALLOW)
    a.label("ioctl")
    a.op(_LD_W_ABS, _OFF_ARG1)
    for cmd in (_FIOSETOWN, _SIOCSPGRP, _TIOCSPGRP, _TIOCSTI):
        a.op(_JEQ_K, cmd, "deny", 0)
    a.op(_RET_K, _RET_ALLOW)
    a.label("eagain")
    a.op(_RET_K, _RET_ERRNO | errno.EAGAIN)
    a.label("enosys")
    a.op(_RET_K, _RET_ERRNO | errno.ENOSYS)
    a.label("deny")
    a.op(_RET_K, _RET_ERRNO | errno.EPERM)
    a.label("allow")
    a.op(_RET_K, _RET_ALLOW)
    return a.assemble()


class _SockFprog(ctypes.Structure):
    _fields_ = [("len", ctypes.c_ushort), ("filter", ctypes.c_void_p)]


def install_filter(threads: bool = False) -> None:
    """Install the filter in the calling process (irreversible; inherited by its threads).

    Raises:
        OSError: the kernel refused the filter or the platform is not supported.
    """
    program = build_program(os.getpid(), threads)
    libc = ctypes.CDLL(None, use_errno=True)
    prctl = libc.prctl
    prctl.argtypes = [ctypes.c_int, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong]
    buf = ctypes.create_string_buffer(program, len(program))
    prog = _SockFprog(len(program) // 8, ctypes.cast(buf, ctypes.c_void_p))
    if prctl(_PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0:
        err = ctypes.get_errno()
        raise OSError(err, f"PR_SET_NO_NEW_PRIVS failed: {os.strerror(err)}")
    if prctl(_PR_SET_SECCOMP, _SECCOMP_MODE_FILTER, ctypes.addressof(prog), 0, 0) != 0:
        err = ctypes.get_errno()
        raise OSError(err, f"PR_SET_SECCOMP failed: {os.strerror(err)}")
