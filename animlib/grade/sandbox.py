"""The fences around a student's code: resource limits, no writing outside its folder.

Every process that runs a student's code -- the notebook's kernel (:mod:`animlib.grade._kernel`)
and each checker process (:mod:`animlib.grade._checker`) -- calls :func:`confine` on itself
first thing, before any of the student's code exists in it:

- ``RLIMIT_AS`` (address space) of ``memory_mb`` MiB: a list that grows forever or a
  ``np.ones(10**11)`` raises ``MemoryError`` in the student's code instead of taking the
  machine's memory; ``RLIMIT_FSIZE`` (largest file the process may write, a runaway file is
  stopped by ``SIGXFSZ``) and ``RLIMIT_CORE = 0`` (no core dumps);
- **Landlock** (Linux ≥ 5.13, an unprivileged kernel sandbox; ``landlock_*`` system calls made
  through :mod:`ctypes`): from then on the process and its children may create, write, rename,
  truncate or delete files only beneath the given folders (its temporary copy) and write only
  ``/dev/null`` elsewhere. Reading is not restricted (the kernel needs Python, the library,
  fonts). Where the kernel's Landlock is new enough it also refuses every TCP ``bind`` and
  ``connect`` (ABI ≥ 4, Linux 6.7; the grader talks to the kernel over Unix sockets) and
  signals to processes outside the sandbox (ABI ≥ 6, Linux 6.12: the notebook cannot kill
  the grader). Landlock binds even ``root``: it is enforced by the kernel, after the usual
  file permissions, and cannot be lifted by the confined process.

"As far as the OS allows" (issue 17 §2) means: where Landlock is missing (an older or a
non-Linux kernel, or a kernel built without it; :func:`landlock_abi` is 0) nothing stops a
notebook from writing where its user may write -- the grader then still runs it in a
temporary copy with ``HOME`` and ``TMPDIR`` there and never shows it the submission's path,
but a notebook that searches the disk for other files can reach them. Run the grader as a
user that may not write the submissions then (or in a container). The memory limit is
``RLIMIT_AS``: it counts reserved address space, so it must leave room for the libraries'
reservations (≥ 1 GiB; the default 3 GiB does). Nothing the grader does needs the network;
below ABI 4 a notebook may still use it, below ABI 6 it may signal (kill) the grader, which
then fails loudly rather than grading wrongly. Reading is open: a notebook can read what its
user can read (other students' submissions included), so keep the grader's user from reading
more than it must. The number of processes is not limited (``RLIMIT_NPROC`` does not bind
``root``): a fork bomb is not stopped; the processes a notebook starts are killed with the
kernel's process group when the unit ends (one that leaves the group with ``setsid`` stays,
confined as its parent was).
"""
from __future__ import annotations

import ctypes
import os
import sys
from pathlib import Path

__all__ = ["confine", "landlock_abi", "child_env", "MIN_MEMORY_MB"]

#: the smallest memory limit that lets Python, numpy, matplotlib and VTK start, MiB
MIN_MEMORY_MB = 1024
#: largest file a confined process may write, bytes
MAX_FILE_BYTES = 256 * 2**20

# Landlock ABI (linux/landlock.h)
_SYS = {"x86_64": (444, 445, 446), "aarch64": (444, 445, 446)}
_CREATE_RULESET_VERSION = 1
_RULE_PATH_BENEATH = 1
_WRITE_FILE = 1 << 1
_REMOVE_DIR, _REMOVE_FILE = 1 << 4, 1 << 5
_MAKE = sum(1 << b for b in range(6, 13))        # char, dir, reg, sock, fifo, block, sym
_REFER = 1 << 13                                  # ABI 2: rename/link across folders
_TRUNCATE = 1 << 14                               # ABI 3
_PR_SET_NO_NEW_PRIVS = 38


_NET_TCP = (1 << 0) | (1 << 1)                    # ABI 4: bind, connect
_SCOPE = (1 << 0) | (1 << 1)                      # ABI 6: abstract unix sockets, signals


class _RulesetAttr(ctypes.Structure):
    _fields_ = [("handled_access_fs", ctypes.c_uint64), ("handled_access_net", ctypes.c_uint64),
                ("scoped", ctypes.c_uint64)]


class _PathBeneath(ctypes.Structure):
    _pack_ = 1
    _fields_ = [("allowed_access", ctypes.c_uint64), ("parent_fd", ctypes.c_int32)]


def _syscalls():
    import platform

    nums = _SYS.get(platform.machine())
    if not sys.platform.startswith("linux") or nums is None:
        return None, None
    return ctypes.CDLL(None, use_errno=True), nums


def landlock_abi() -> int:
    """The Landlock ABI version of the running Linux kernel.

    Returns
    -------
    int
        The ABI version (1: file-system rules, 4: TCP, 6: signals and abstract sockets);
        0 when the kernel (or the platform) has no Landlock.
    """
    libc, nums = _syscalls()
    if libc is None:
        return 0
    v = libc.syscall(nums[0], None, ctypes.c_size_t(0), ctypes.c_uint32(_CREATE_RULESET_VERSION))
    return max(int(v), 0)


def _landlock(writable: list[Path]) -> int:
    """Allow writing only beneath ``writable`` (and to /dev/null); return the ABI used, 0 when
    Landlock is unavailable."""
    abi = landlock_abi()
    if abi < 1:
        return 0
    libc, (create, add_rule, restrict) = _syscalls()
    handled = _WRITE_FILE | _REMOVE_DIR | _REMOVE_FILE | _MAKE
    if abi >= 2:
        handled |= _REFER
    if abi >= 3:
        handled |= _TRUNCATE
    attr = _RulesetAttr(handled, _NET_TCP if abi >= 4 else 0, _SCOPE if abi >= 6 else 0)
    size = 24 if abi >= 6 else 16 if abi >= 4 else 8   # the struct as this ABI knows it
    fd = libc.syscall(create, ctypes.byref(attr), ctypes.c_size_t(size), ctypes.c_uint32(0))
    if fd < 0:
        raise OSError(ctypes.get_errno(), "landlock_create_ruleset failed")
    try:
        rules = [(Path(p), handled) for p in writable] + [
            (Path("/dev/null"), _WRITE_FILE | (_TRUNCATE if abi >= 3 else 0))]
        for path, access in rules:
            pfd = os.open(path, os.O_PATH | os.O_CLOEXEC)
            try:
                rule = _PathBeneath(access, pfd)
                if libc.syscall(add_rule, ctypes.c_int(fd), ctypes.c_int(_RULE_PATH_BENEATH),
                                ctypes.byref(rule), ctypes.c_uint32(0)) != 0:
                    raise OSError(ctypes.get_errno(), f"landlock_add_rule failed for {path}")
            finally:
                os.close(pfd)
        if libc.prctl(_PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_SET_NO_NEW_PRIVS) failed")
        if libc.syscall(restrict, ctypes.c_int(fd), ctypes.c_uint32(0)) != 0:
            raise OSError(ctypes.get_errno(), "landlock_restrict_self failed")
    finally:
        os.close(fd)
    return abi


def confine(memory_mb: int, writable: list[str | os.PathLike]) -> int:
    """Limit the calling process (and its future children) before it runs a student's code.

    Parameters
    ----------
    memory_mb : int
        Address-space limit, MiB (``RLIMIT_AS``; at least :data:`MIN_MEMORY_MB`).
    writable : list of path
        The only folders the process may write beneath (they must exist).

    Returns
    -------
    int
        The Landlock ABI in force (0: none, writing is limited by file permissions only).
    """
    import resource

    if int(memory_mb) < MIN_MEMORY_MB:
        raise ValueError(f"memory_mb: {memory_mb} MiB is below the {MIN_MEMORY_MB} MiB that "
                         "Python with numpy, matplotlib and VTK needs to start")
    limit = int(memory_mb) * 2**20
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    resource.setrlimit(resource.RLIMIT_FSIZE, (MAX_FILE_BYTES, MAX_FILE_BYTES))
    return _landlock([Path(p) for p in writable])


def child_env(home: Path, *, extra: dict | None = None) -> dict:
    """The environment of a confined process whose private folder is ``home``.

    Only what Python needs is taken from the grader's environment (``PATH``, locale,
    ``PYTHONPATH``), so no token or password the grader's shell holds reaches a notebook;
    ``HOME``, ``TMPDIR`` and the caches point inside ``home``; VTK renders off-screen and
    pyvista draws pictures (:func:`animlib.viz._headless.configure`); one thread for the
    numerical libraries (the grader runs several units at once).

    Parameters
    ----------
    home : Path
        The confined process's private folder (created if missing).
    extra : dict, optional
        Variables added last (they win).

    Returns
    -------
    dict
        The environment, ``str`` to ``str``.
    """
    from ..viz._headless import configure

    env = {k: v for k, v in os.environ.items()
           if k in ("PATH", "LANG", "LC_ALL", "LC_CTYPE", "PYTHONPATH", "VIRTUAL_ENV",
                    "LD_LIBRARY_PATH")}
    home = Path(home)
    tmp = home / "tmp"
    for d in (tmp, home / ".cache", home / ".matplotlib", home / ".ipython", home / "vtk-wasm"):
        d.mkdir(parents=True, exist_ok=True)
    env.update({
        "HOME": str(home), "TMPDIR": str(tmp), "TMP": str(tmp), "TEMP": str(tmp),
        "XDG_CACHE_HOME": str(home / ".cache"), "XDG_CONFIG_HOME": str(home / ".config"),
        "MPLCONFIGDIR": str(home / ".matplotlib"), "IPYTHONDIR": str(home / ".ipython"),
        "JUPYTER_RUNTIME_DIR": str(home / "runtime"), "PYTHONDONTWRITEBYTECODE": "1",
        "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
        "PYTHONHASHSEED": "0", "PYTHONUNBUFFERED": "1",
    })
    env.update(extra or {})
    _copy_font_cache(home / ".matplotlib")
    return dict(configure(env, off_screen=True, wasm_dir=str(home / "vtk-wasm")))


def _copy_font_cache(dest: Path) -> None:
    """Give the new matplotlib config folder the grader's font list, so that each kernel does
    not scan the system fonts again (seconds); nothing happens when there is none."""
    for base in (os.environ.get("MPLCONFIGDIR"), Path.home() / ".cache" / "matplotlib",
                 Path.home() / ".matplotlib"):
        if not base:
            continue
        try:
            found = list(Path(base).glob("fontlist-v*.json"))
            for f in found:
                (dest / f.name).write_bytes(f.read_bytes())
        except OSError:
            continue
        if found:
            return
