"""Writers that cannot destroy a file: atomic replacement and destinations kept in their folder.

Every file the package writes (BVH takes, student copies, the student workspace, site pages,
image baselines) goes through :func:`write_bytes` / :func:`write_text`: the data goes to a
temporary file in the target's own folder, is flushed and ``fsync``-ed, and only then renamed
over the target with :func:`os.replace` (atomic on POSIX and Windows). A failure part-way (a
full disk, a killed process) leaves the old file as it was and removes the temporary file.

:func:`check_destination` is the guard of the folder writers (student copies, the site): the
destination folder must not be the source folder or inside it, and a file about to be written
must not be a link that leads out of the destination or onto a source file.

Standard library only, importable from every layer.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["write_bytes", "write_text", "check_destination", "check_target", "UnsafeDestination"]


class UnsafeDestination(ValueError):
    """A destination that would overwrite a source file or write outside its folder."""


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # e.g. Windows: folders cannot be opened
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_bytes(path, data: bytes, *, mode: int | None = None) -> Path:
    """Replace ``path`` by ``data`` atomically.

    Parameters
    ----------
    path : str or path-like
        The file to write. If it is a symbolic link, the link itself is replaced by a
        regular file (nothing is written through it).
    data : bytes
    mode : int, optional
        Permission bits of the new file; by default those of the file it replaces, or
        ``0o644`` less the umask for a new file.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OSError
        The write failed; the old file (if any) is unchanged and no temporary file is left.
    """
    path = Path(os.fspath(path))
    folder = path.parent if str(path.parent) else Path(".")
    if mode is None:
        try:
            st = os.stat(path, follow_symlinks=False)
            mode = st.st_mode & 0o777 if not path.is_symlink() else None
        except FileNotFoundError:
            mode = None
        if mode is None:
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o644 & ~umask
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    _fsync_dir(folder)
    return path


def write_text(path, text: str, *, encoding: str = "utf-8", mode: int | None = None) -> Path:
    """Replace ``path`` by ``text`` atomically (see :func:`write_bytes`)."""
    return write_bytes(path, text.encode(encoding), mode=mode)


def _same_file(a: os.stat_result, b: os.stat_result) -> bool:
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def check_destination(src, dst, *, what: str = "DEST") -> tuple[Path, Path]:
    """Refuse a destination folder equal to the source folder or inside it.

    Parameters
    ----------
    src, dst : str or path-like
        The folder read from and the folder written to (``dst`` need not exist yet).
    what : str
        The argument's name in the error message.

    Returns
    -------
    (Path, Path)
        Both folders, resolved.

    Raises
    ------
    UnsafeDestination
        ``dst`` is ``src``, inside it, or resolves (through links) to either.
    """
    s = Path(os.fspath(src)).resolve()
    d = Path(os.fspath(dst)).resolve()
    if d == s:
        raise UnsafeDestination(f"{what}: {dst} is the source folder {src}: refusing to "
                                "overwrite it")
    if d.is_relative_to(s):
        raise UnsafeDestination(f"{what}: {dst} is inside the source folder {src}: choose a folder "
                                "outside it")
    return s, d


def check_target(target, dst, src=None) -> Path:
    """Check one file about to be written into the folder ``dst``.

    The file must lie in ``dst`` (after resolving links), must not be a link that leads out of
    ``dst``, and must not be (or be a hard link of) a file in ``src``.

    Parameters
    ----------
    target : str or path-like
        The file about to be written.
    dst : str or path-like
        The destination folder.
    src : str or path-like, optional
        The source folder whose files must never be written.

    Returns
    -------
    Path
        ``target``.

    Raises
    ------
    UnsafeDestination
        Naming the file and where it leads.
    """
    target = Path(os.fspath(target))
    d = Path(os.fspath(dst)).resolve()
    real = target.resolve()
    if not real.is_relative_to(d):
        raise UnsafeDestination(f"{target} leads out of {dst} (to {real}): not written")
    if target.is_symlink():
        raise UnsafeDestination(f"{target} is a symbolic link (to {os.readlink(target)}): "
                                "not written through; remove it first")
    if src is not None and target.exists():
        st = os.stat(target)
        if st.st_nlink > 1:
            for f in Path(os.fspath(src)).rglob("*"):
                try:
                    if f.is_file() and _same_file(st, os.stat(f)):
                        raise UnsafeDestination(f"{target} is a hard link of the source file {f}: "
                                                "not written")
                except OSError:
                    continue
    return target
