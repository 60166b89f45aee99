"""Atomic file writes: a temporary file in the same folder, then a rename, so an
interrupted write never leaves a half-written file and never loses the old one.
The file gets the mode an ordinary write would give it: an existing file keeps its
mode, a new one gets 0666 less the umask."""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO


def _umask() -> int:
    """The process's umask, read without changing it where the system allows (Linux)."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)  # elsewhere: the classic read-by-setting, restored at once
    os.umask(mask)
    return mask


def write_atomic(path: str | os.PathLike[str], data: str | bytes) -> None:
    """Write ``data`` to ``path`` atomically (same-folder temp file, fsync, rename).

    Refuses (``OSError``) to replace anything but a regular file: renaming over a
    device node, a FIFO or a folder would replace it with a regular file.
    """
    write_atomic_with(path, lambda f: f.write(data.encode("utf-8") if isinstance(data, str) else data))


def write_atomic_with(path: str | os.PathLike[str], fill: Callable[[BinaryIO], object]) -> None:
    """As :func:`write_atomic`, the data written by ``fill(file)`` (a binary file) as it goes, so a
    large output need not be held in memory; if ``fill`` raises, nothing replaces ``path``."""
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    try:
        old: os.stat_result | None = os.stat(target)
    except (FileNotFoundError, NotADirectoryError):
        old = None
    if old is not None and not stat.S_ISREG(old.st_mode):
        raise OSError(0, "not a regular file (a device, FIFO or folder); refusing to replace it", str(target))
    mode = stat.S_IMODE(old.st_mode) if old is not None else 0o666 & ~_umask()
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    except OSError as e:  # name the file asked for, not the temporary one
        raise OSError(e.errno, e.strerror, str(target)) from None
    try:
        try:
            if hasattr(os, "fchmod"):
                os.fchmod(fd, mode)  # mkstemp makes 0600 whatever the umask
        except BaseException:
            os.close(fd)
            raise
        with os.fdopen(fd, "wb") as f:
            fill(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


class AtomicStream:
    """A file written line by line and put in place atomically: the lines go to a temporary file in
    the target's folder as they come (nothing is kept in memory), and ``commit()`` renames it over
    ``path`` (the mode as ``write_atomic`` gives it); ``discard()`` removes it, leaving ``path`` as
    it was. ``lines`` counts the lines written so far."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        folder = self.path.parent if str(self.path.parent) else Path(".")
        try:
            old: os.stat_result | None = os.stat(self.path)
        except (FileNotFoundError, NotADirectoryError):
            old = None
        if old is not None and not stat.S_ISREG(old.st_mode):
            raise OSError(0, "not a regular file (a device, FIFO or folder); refusing to replace it", str(self.path))
        self._mode = stat.S_IMODE(old.st_mode) if old is not None else 0o666 & ~_umask()
        try:
            fd, self._tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp", dir=folder)
        except OSError as e:
            raise OSError(e.errno, e.strerror, str(self.path)) from None
        self._file = os.fdopen(fd, "w", encoding="utf-8")
        self.lines = 0

    def write_line(self, line: str) -> None:
        """Append one line (``line`` ends with a newline)."""
        self._file.write(line)
        self.lines += 1

    def commit(self) -> None:
        """Flush, sync and rename the lines written over ``path``."""
        try:
            if hasattr(os, "fchmod"):
                os.fchmod(self._file.fileno(), self._mode)
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            os.replace(self._tmp, self.path)
        except BaseException:
            self.discard()
            raise

    def discard(self) -> None:
        """Remove the temporary file; ``path`` is left as it was."""
        if not self._file.closed:
            self._file.close()
        try:
            os.unlink(self._tmp)
        except FileNotFoundError:
            pass
