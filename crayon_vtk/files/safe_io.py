"""Files from outside read bounded, files we write replaced atomically.

:func:`read_regular` opens without blocking (a FIFO would hang ``open``), refuses anything that
is not a regular file and reads at most a limit (``stat`` sizes lie for ``/dev/zero`` and
``/proc``). :func:`atomic_write` writes a unique temporary file beside the target and renames
it into place, so a reader sees the old file or the new one, never a part.
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path

from ..errors import CrayonError

_CHUNK = 1 << 20


def _refuse(error: type[CrayonError], path, why: str) -> CrayonError:
    return error(f"{path}: {why}")


def open_regular(path, max_bytes: int, error: type[CrayonError] = CrayonError) -> int:
    """An open read-only descriptor of ``path``, checked to be a small enough regular file.

    The file must be a regular file of at most ``max_bytes`` bytes; the caller closes the
    descriptor.

    Parameters
    ----------
    path : str or os.PathLike
        The file to read.
    max_bytes : int
        The largest size accepted.
    error : type of CrayonError
        The error to raise, named for the caller's kind of file.

    Returns
    -------
    int
        The descriptor (``os.open``'s).

    Raises
    ------
    error
        Missing or unreadable paths, FIFOs, devices, directories, sockets, oversized files.
    """
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise _refuse(error, path, f"cannot read ({exc.strerror})") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise _refuse(error, path, "not a regular file (a FIFO, device or directory)")
        if info.st_size > max_bytes:
            raise _refuse(error, path, f"{info.st_size} bytes exceed the limit of {max_bytes}")
    except BaseException:
        os.close(fd)
        raise
    return fd


def read_regular(path, max_bytes: int, error: type[CrayonError] = CrayonError) -> bytes:
    """The bytes of the regular file ``path``, refused past ``max_bytes``.

    At most ``max_bytes + 1`` bytes are read whatever ``stat`` said (a file that grows while
    it is read is refused, not read without end).

    Parameters
    ----------
    path : str or os.PathLike
        The file to read.
    max_bytes : int
        The largest size accepted.
    error : type of CrayonError
        The error to raise, named for the caller's kind of file.

    Returns
    -------
    bytes
        The file's content.

    Raises
    ------
    error
        As :func:`open_regular`, and for a file that grew past ``max_bytes`` while read.

    Examples
    --------
    >>> import tempfile, os
    >>> from crayon_vtk.files.safe_io import read_regular
    >>> path = os.path.join(tempfile.mkdtemp(), "a.txt")
    >>> _ = open(path, "w").write("hello")
    >>> read_regular(path, 10)
    b'hello'
    """
    fd = open_regular(path, max_bytes, error)
    chunks, total = [], 0
    try:
        while total <= max_bytes:
            chunk = os.read(fd, min(_CHUNK, max_bytes + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
    except OSError as exc:
        raise _refuse(error, path, f"cannot read ({exc.strerror})") from None
    finally:
        os.close(fd)
    if total > max_bytes:
        raise _refuse(error, path, f"more than {max_bytes} bytes (the limit)")
    return b"".join(chunks)


def _umask() -> int:
    """The process umask, read without changing it (``os.umask`` would, for every thread)."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fsync_folder(folder: str) -> None:
    """Make the rename durable; a file system that cannot sync folders is left as it is."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write(path, data: bytes) -> Path:
    """Replace ``path`` by ``data`` atomically (a temporary file renamed over it).

    A unique temporary file in the same folder is written, flushed and synced, then renamed
    over the target, and the folder synced.

    An existing file keeps its mode (a 0600 file stays 0600); a new file gets ``0666`` less
    the umask. A symlink is followed: its target is replaced and the link stays a link. The
    temporary file is removed on any failure (``OSError`` from the system is raised as is).

    Parameters
    ----------
    path : str or os.PathLike
        The file to replace or create.
    data : bytes
        Its new content.

    Returns
    -------
    pathlib.Path
        ``path`` as given.
    """
    target = os.path.realpath(path)
    folder, name = os.path.split(target)
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        mode = 0o666 & ~_umask()
    fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=folder or ".")
    try:
        with os.fdopen(fd, "wb") as out:
            out.write(data)
            out.flush()
            os.fchmod(out.fileno(), mode)
            os.fsync(out.fileno())
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    _fsync_folder(folder or ".")
    return Path(path)
