"""The files treeik reads and the places it writes, checked the same way by every command:
inputs must be regular files (a FIFO, a device or a folder is refused without blocking on it)
read with a counted bound; outputs must be creatable in an existing, writable folder, must not
replace a device, FIFO or folder, and must not be one of the run's own inputs. Also the two
helpers every message to a terminal goes through (long tokens cut, control characters shown
as escapes)."""

from __future__ import annotations

import errno
import math
import os
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from treeik._core import DocumentError, TreeikError

#: Longest token repeated whole in a message (the Rust core uses the same).
MESSAGE_TOKEN_CHARS = 40

_CHUNK = 1 << 20

#: Most bytes read from a sweep specification.
MAX_SPEC_BYTES = 4 * 1024 * 1024

#: Most bytes read from a results folder's ``runs.jsonl``.
MAX_RUNS_BYTES = 1024 * 1024 * 1024

#: Most bytes read from one run's history CSV.
MAX_HISTORY_BYTES = 512 * 1024 * 1024


class OutputError(TreeikError):
    """An output location that cannot or must not be written (``FILE: why``)."""


def cut(text: object, limit: int = MESSAGE_TOKEN_CHARS) -> str:
    """``text`` as a message quotes it: at most ``limit`` characters, then ``…``."""
    s = str(text)
    return s if len(s) <= limit else s[:limit] + "…"


def for_terminal(text: str) -> str:
    """``text`` with terminal control characters (ANSI escapes, carriage returns, C1 codes) shown as
    ``\\x1b``-style escapes, so a name read from a file cannot repaint or retitle the terminal.
    Line ends and tabs are kept."""
    if text.isprintable():
        return text
    out = []
    for ch in text:
        o = ord(ch)
        if ch in "\n\t" or (ch.isprintable() and not 0x80 <= o < 0xA0):
            out.append(ch)
        elif o < 0x100:
            out.append(f"\\x{o:02x}")
        else:
            out.append(f"\\u{o:04x}" if o < 0x10000 else f"\\U{o:08x}")
    return "".join(out)


def _kind(mode: int) -> str | None:
    """What a file that is not a regular file is, in words (``None`` for a regular file)."""
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISDIR(mode):
        return "is a directory, not a file"
    if stat.S_ISFIFO(mode):
        return "is a FIFO (named pipe), not a regular file"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "is a device, not a regular file"
    if stat.S_ISSOCK(mode):
        return "is a socket, not a regular file"
    return "is not a regular file"


class InputError(DocumentError):
    """An input file that cannot be read: ``str()`` is ``FILE: reason``; ``file`` and ``reason`` apart."""

    def __init__(self, file: str, reason: str) -> None:
        super().__init__(f"{file}: {reason}")
        self.file = file
        self.reason = reason


def _name(path: str | os.PathLike[str]) -> str:
    return os.fspath(path) if not isinstance(path, bytes) else os.fsdecode(path)


class ReadCancelled(Exception):
    """:func:`read_input` stopped because its cancel token fired."""


def read_input(path: str | os.PathLike[str], limit: int, *, what: str = "file", cancel: Any = None) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them; with ``cancel`` (a
    ``CancelToken``), :class:`ReadCancelled` once it has fired (looked at between 1 MiB chunks).

    Refuses (``InputError``, a ``DocumentError``) a missing or unreadable file, a folder, a FIFO,
    a device or a socket, without blocking: the file is opened non-blocking and checked with
    ``fstat`` before anything is read. The read stops one byte past ``limit`` whatever size the
    file claims (``st_size`` is 0 for ``/dev/zero`` and may grow while reading).
    """
    name = _name(path)
    fd = _open_regular(name, limit, what)
    try:
        chunks: list[bytes] = []
        total = 0
        while total <= limit:
            if cancel is not None and cancel.cancelled:
                raise ReadCancelled(name)
            chunk = os.read(fd, min(_CHUNK, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        if total > limit:
            raise InputError(name, f"{what} is larger than the limit of {limit} bytes")
        return b"".join(chunks)
    except OSError as e:
        raise InputError(name, str(e.strerror or e)) from None
    finally:
        os.close(fd)


class InputLines:
    """An open input file (see :func:`open_input`), read line by line with a bound per line and in all."""

    def __init__(self, name: str, fd: int, limit: int, what: str) -> None:
        self.name, self.limit, self.what = name, limit, what
        self._file = os.fdopen(fd, "rb", buffering=_CHUNK)

    def rows(self, line_limit: int) -> Iterator[bytes | None]:
        """Each line (without its line end), or ``None`` for a line longer than ``line_limit``
        bytes (the reading stops there); ``InputError`` once the file passes its limit."""
        total = 0
        while True:
            try:
                line = self._file.readline(line_limit + 2)
            except OSError as e:
                raise InputError(self.name, str(e.strerror or e)) from None
            if not line:
                return
            total += len(line)
            if total > self.limit:
                raise InputError(self.name, f"{self.what} is larger than the limit of {self.limit} bytes")
            body = line[:-1] if line.endswith(b"\n") else line
            if len(body) > line_limit:
                yield None
                return
            yield body

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> InputLines:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_input(path: str | os.PathLike[str], limit: int, *, what: str = "file") -> InputLines:
    """The regular file ``path`` opened for reading line by line (:class:`InputLines`), with the
    checks of :func:`read_input` (no FIFO, device or folder; a size over ``limit`` refused)."""
    name = _name(path)
    fd = _open_regular(name, limit, what)
    try:
        return InputLines(name, fd, limit, what)
    except BaseException:
        os.close(fd)
        raise


def _open_regular(name: str, limit: int, what: str) -> int:
    """The descriptor of ``name`` opened for reading, without blocking; refused (``InputError``) when
    it cannot be opened, is not a regular file (checked with ``fstat``) or claims more than ``limit``
    bytes."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(name, flags)
    except OSError as e:
        raise InputError(name, str(e.strerror or e)) from None
    except ValueError as e:  # an embedded NUL
        raise InputError(cut(repr(name)), f"not a file name ({e})") from None
    try:
        st = os.fstat(fd)
        kind = _kind(st.st_mode)
        if kind is not None:
            raise InputError(name, kind)
        if st.st_size > limit:
            raise InputError(name, f"{what} is {st.st_size} bytes, larger than the limit of {limit} bytes")
    except OSError as e:
        os.close(fd)
        raise InputError(name, str(e.strerror or e)) from None
    except BaseException:
        os.close(fd)
        raise
    return fd


def check_input(path: str | os.PathLike[str]) -> None:
    """Refuse (``InputError``) ``path`` now unless it is an existing regular file (nothing is opened)."""
    name = _name(path)
    try:
        st = os.stat(name)
    except OSError as e:
        raise InputError(name, str(e.strerror or e)) from None
    except ValueError as e:
        raise InputError(cut(repr(name)), f"not a file name ({e})") from None
    kind = _kind(st.st_mode)
    if kind is not None:
        raise InputError(name, kind)


def _same_file(a: os.stat_result, b: os.stat_result) -> bool:
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def check_output(
    path: str | os.PathLike[str], *, inputs: Iterable[str | os.PathLike[str] | None] = (), probe: bool = True
) -> None:
    """Refuse now, before any work, an output ``path`` that ``write_atomic`` could not or must not write.

    Refused (``OutputError("PATH: why")``): a path whose folder does not exist or is not a folder; a
    folder where no file can be created (checked by creating and removing a temporary file there when
    ``probe``); an existing directory, FIFO, device or socket (renaming over it would replace the node
    with a regular file); the same file as one of ``inputs`` (the scenario being solved, say).
    """
    name = os.fspath(path)
    if not name:
        raise OutputError("an output file name is empty")
    target = Path(name)
    try:
        st: os.stat_result | None = os.stat(name)
    except FileNotFoundError:
        st = None
    except OSError as e:
        if e.errno == errno.ENOTDIR:
            raise OutputError(f"{name}: cannot write: a part of the path is not a folder") from None
        raise OutputError(f"{name}: cannot write: {e.strerror or e}") from None
    except ValueError as e:
        raise OutputError(f"{cut(repr(name))}: not a file name ({e})") from None
    if st is not None:
        kind = _kind(st.st_mode)
        if kind is not None:
            raise OutputError(f"{name}: {kind}; refusing to replace it (name a regular file)")
        for given in inputs:
            if given is None:
                continue
            try:
                same = _same_file(st, os.stat(given))
            except (OSError, ValueError):
                continue
            if same:
                raise OutputError(f"{name}: is the input file {os.fspath(given)}; refusing to overwrite it (choose another name)")
    folder = target.parent if str(target.parent) else Path(".")
    try:
        fst = os.stat(folder)
    except FileNotFoundError:
        raise OutputError(f"{name}: cannot write: folder {folder} does not exist") from None
    except OSError as e:
        raise OutputError(f"{name}: cannot write: folder {folder}: {e.strerror or e}") from None
    if not stat.S_ISDIR(fst.st_mode):
        raise OutputError(f"{name}: cannot write: {folder} is not a folder")
    if probe:
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
        except OSError as e:
            raise OutputError(f"{name}: cannot write: {e.strerror or e}") from None
        os.close(fd)
        os.unlink(tmp)


def check_outputs(
    outputs: Iterable[str | os.PathLike[str] | None], *, inputs: Iterable[str | os.PathLike[str] | None] = ()
) -> None:
    """``check_output`` for every output given (``None`` skipped), and no two outputs naming one file."""
    given = [o for o in outputs if o is not None]
    ins = list(inputs)
    seen: dict[str, str] = {}
    for o in given:
        check_output(o, inputs=ins)
        key = os.path.realpath(o)
        if key in seen:
            raise OutputError(f"{os.fspath(o)}: named for two outputs (also as {seen[key]}); choose two files")
        seen[key] = os.fspath(o)


def markdown_output(out: str | os.PathLike[str] | None, prefix: str, name: str = "performance.md") -> Path:
    """Where a benchmark writes its Markdown: ``name`` inside the folder ``out`` (made if it is new; its
    parent must exist), ``out`` itself when it names a ``.md`` file (the older spelling), else ``name``
    in a new folder ``PREFIX-DATE-TIME/`` here (never a tracked file unless named)."""
    import time

    if out is not None and os.fspath(out).lower().endswith(".md"):
        return Path(out)
    if out is None:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        folder, n = Path(f"{prefix}-{stamp}"), 1
        while folder.exists():
            n += 1
            folder = Path(f"{prefix}-{stamp}-{n}")
    else:
        folder = Path(out)
    if not folder.is_dir():
        parent = folder.absolute().parent
        if not parent.is_dir():
            raise OutputError(f"{os.fspath(folder)}: cannot make this folder: {parent} does not exist")
        try:
            folder.mkdir()
        except OSError as e:
            raise OutputError(f"{os.fspath(folder)}: cannot make this folder: {e.strerror or e}") from None
    return folder / name


#: Longest JSON integer literal read as an ``int``; longer ones are read as floats.
JSON_INT_DIGITS = 20


def json_int(token: str) -> int | float:
    """``parse_int`` for ``json.loads``: a short integer as ``int``, a longer one as ``float`` (a 401-digit
    number becomes ``inf``, refused as not finite where a field is checked). Python's own conversion would
    raise ``ValueError`` past 4,300 digits and give ints no float can hold."""
    return int(token) if len(token) <= JSON_INT_DIGITS else float(token)


def finite_json(value: Any) -> Any:
    """``value`` with every NaN or infinite float replaced by ``None`` (JSON has no such numbers)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_json(v) for v in value]
    return value
