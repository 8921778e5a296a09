"""Read a user's text file with the project's errors: one place for what can go wrong.

A file that cannot be opened is a :class:`SourceError` (exit 2); a file that is not UTF-8 text
(an image passed as a program, say) is a :class:`DataFileError` naming it (exit 1).
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path
from typing import Any, TypeGuard

from robochat.errors import DataFileError, SourceError

__all__ = ["finite_number", "read_text", "write_text_atomic"]


def read_text(path: str | Path, what: str = "the file") -> str:
    """The text of ``path``; ``what`` names the file in the error ("the deck", "profile")."""
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SourceError(f"{p}: no such file") from None
    except OSError as exc:
        raise SourceError(f"{p}: cannot read {what} ({exc.strerror or exc})") from exc
    except UnicodeDecodeError as exc:
        raise DataFileError(f"{what} is not UTF-8 text (byte {exc.start})", path=str(p)) from None


def write_text_atomic(path: str | Path, text: str) -> None:
    """Replace ``path`` with ``text`` all at once: readers see the old file or the new one,
    never half of it, and a failure leaves the old file as it was. The file keeps its mode."""
    p = Path(path)
    try:
        mode = p.stat().st_mode & 0o7777
    except FileNotFoundError:
        mode = 0o644
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    except OSError as exc:
        raise SourceError(f"{p}: cannot write ({exc.strerror or exc})") from exc
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, p)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise SourceError(f"{p}: cannot write ({exc.strerror or exc})") from exc


def finite_number(value: Any) -> TypeGuard[int | float]:
    """Whether a value read from a file is a finite JSON/TOML number: a NaN or infinity would
    switch a later comparison off, and a boolean is an ``int`` to Python but not a number to
    the person who wrote the file."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
