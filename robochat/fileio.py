"""Read and write a user's files with the project's errors: one place for what can go wrong.

Reading: only a regular file is read (a FIFO would block, a symlink to ``/dev/zero`` never
end), at most :data:`MAX_READ` bytes; a file that cannot be opened is a :class:`SourceError`
(exit 2); a file that is not UTF-8 text (an image passed as a program, say) is a
:class:`DataFileError` naming it (exit 1). :func:`strict_float` reads a number as written in
a data file (no ``_``, no ``inf``, ASCII only).

Writing: :func:`atomic_write` (and :func:`write_text_atomic`) writes a temp file in the same
folder and renames it over the target: readers see the old file or the new one, never half
of it; a full disk or a Ctrl-C leaves the old file as it was. A folder, a missing parent or a
device that refuses the bytes is a :class:`SourceError` naming the file, never a traceback.
"""

from __future__ import annotations

import math
import os
import re
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any, TypeGuard

from robochat.errors import DataFileError, SourceError

__all__ = ["MAX_READ", "atomic_write", "finite_number", "read_text", "strict_float", "write_text_atomic"]

#: The largest file read as text (bytes): a program, a profile, a journal, a database.
MAX_READ = 256 * 1024 * 1024
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")  # ASCII: \d takes "١"


def read_text(path: str | Path, what: str = "the file", *, limit: int = MAX_READ) -> str:
    """The text of ``path``; ``what`` names the file in the error ("the deck", "profile")."""
    p = Path(path)
    try:
        info = p.stat()  # follows a symlink: what would be read; never blocks, even on a FIFO
        if stat.S_ISDIR(info.st_mode):
            raise SourceError(f"{p}: is a folder, not {what}")
        if not stat.S_ISREG(info.st_mode):
            raise SourceError(f"{p}: not a regular file (a device, FIFO or socket); {what} must be a file")
        if info.st_size > limit:
            raise DataFileError(f"{what} is {info.st_size} bytes, more than the limit of {limit} bytes", path=str(p))
        with p.open("rb") as f:
            data = f.read(limit + 1)
        if len(data) > limit:  # it grew while we read it
            raise DataFileError(f"{what} is more than the limit of {limit} bytes", path=str(p))
        return data.decode("utf-8").replace("\r\n", "\n").replace("\r", "\n")
    except FileNotFoundError:
        raise SourceError(f"{p}: no such file") from None
    except OSError as exc:
        raise SourceError(f"{p}: cannot read {what} ({exc.strerror or exc})") from exc
    except UnicodeDecodeError as exc:
        raise DataFileError(f"{what} is not UTF-8 text (byte {exc.start})", path=str(p)) from None


def strict_float(text: str) -> float:
    """A decimal number as a data file writes it (``-1.5``, ``2e-3``); a ValueError for
    anything else Python's ``float`` would take (``0_033333``, ``inf``, ``nan``, ``١``)."""
    s = text.strip()
    if not _NUMBER.fullmatch(s):
        raise ValueError(f"not a number: {text[:40]!r}")
    return float(s)


def _opened(fd: int, binary: bool) -> IO[Any]:
    return os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", encoding="utf-8", newline="")


@contextmanager
def atomic_write(path: str | Path, *, binary: bool = False) -> Iterator[IO[Any]]:
    """``with atomic_write(p) as f: f.write(...)``: ``p`` is replaced when the block ends
    without an error (and kept as it was otherwise); the file keeps its mode. A target that
    exists but is not a regular file (``/dev/null``, ``/dev/full``) is written in place."""
    p = Path(path)

    def cannot(exc: OSError) -> SourceError:
        return SourceError(f"{p}: cannot write ({exc.strerror or exc})")

    try:
        info: os.stat_result | None = p.stat()
    except FileNotFoundError:
        info = None
    except OSError as exc:
        raise cannot(exc) from exc
    if info is not None and stat.S_ISDIR(info.st_mode):
        raise SourceError(f"{p}: is a folder; name a file to write")
    if info is None and not p.parent.is_dir():
        raise SourceError(f"{p}: cannot write: the folder {p.parent} does not exist")
    if info is not None and not stat.S_ISREG(info.st_mode):  # a device: nothing to rename over
        try:
            with _opened(os.open(p, os.O_WRONLY | os.O_TRUNC), binary) as f:
                yield f
        except OSError as exc:
            raise cannot(exc) from exc
        return
    mode = (info.st_mode & 0o7777) if info is not None else 0o644
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    except OSError as exc:
        raise cannot(exc) from exc
    try:
        with _opened(fd, binary) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, p)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise cannot(exc) from exc
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | Path, text: str) -> None:
    """Replace ``path`` with ``text`` all at once (see :func:`atomic_write`)."""
    with atomic_write(path) as f:
        f.write(text)


def finite_number(value: Any) -> TypeGuard[int | float]:
    """Whether a value read from a file is a finite JSON/TOML number: a NaN or infinity would
    switch a later comparison off, and a boolean is an ``int`` to Python but not a number to
    the person who wrote the file."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
