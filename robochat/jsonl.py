"""JSON lines written so that nothing is lost: one object a line, flushed as it is written.

Shared by the interpreter's trace and the vision journal.

A path is opened (created or truncated) only when the first record is written, and every
record is flushed as it is written. So:

* a crash (even ``kill -9``) loses nothing that was written: the file holds every record up to
  the last complete one, under its own name, at any moment;
* a run that wrote no record (refused before anything moved, or whose other outputs were
  refused) leaves an earlier file of that name as it was;
* a write that fails (a full disk) raises :class:`OSError` to the caller, which fails the
  program; :meth:`JsonLinesWriter.close` never raises, and keeps the error in ``error``.

Whether the path can be written is checked when the writer is made, so a folder that is not
writable is reported before anything moves.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from robochat.errors import DataFileError, SourceError

__all__ = ["JsonLinesWriter", "iter_jsonl"]


def _check_writable(p: Path, what: str) -> None:
    """Raise :class:`SourceError` now unless ``p`` can be created or overwritten."""
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SourceError(f"{p}: cannot write {what} ({exc.strerror or exc})") from exc
    if p.is_dir():
        raise SourceError(f"{p}: cannot write {what} (it is a folder)")
    if not os.access(p if p.exists() else p.parent, os.W_OK):
        raise SourceError(f"{p}: cannot write {what} (permission denied)")


class JsonLinesWriter:
    """Writes objects to a path (parent folders created; opened at the first record, see the
    module docstring) or an open text stream. ``what`` names the file in errors ("the trace")."""

    def __init__(self, target: str | Path | IO[str], *, what: str = "the file", compact: bool = False) -> None:
        self.path: Path | None = None
        self.error: OSError | None = None
        self._what = what
        self._fh: IO[str] | None = None
        if isinstance(target, str | Path):
            self.path = Path(target)
            _check_writable(self.path, what)
            self._owned = True
        else:
            self._fh = target
            self._owned = False
        self._separators = (",", ":") if compact else None
        self.count = 0
        self._closed = False

    def _open(self) -> IO[str]:
        assert self.path is not None
        if self._closed:
            raise ValueError(f"{self.path}: {self._what} is closed")
        try:
            self._fh = open(self.path, "w", encoding="utf-8")  # noqa: SIM115
        except OSError as exc:
            self.error = exc
            raise
        return self._fh

    def write(self, record: dict[str, Any]) -> None:
        """Write one object and flush it (a crash right after loses nothing before it).
        Raises :class:`OSError` (disk full) or :class:`ValueError` (closed)."""
        fh = self._fh if self._fh is not None else self._open()
        try:
            fh.write(json.dumps(record, separators=self._separators) + "\n")
            fh.flush()
        except OSError as exc:
            self.error = exc
            raise
        self.count += 1

    def close(self) -> None:
        """Close the file (never raises: a failure, say the last flush on a full disk, is kept
        in :attr:`error`)."""
        if self._closed or not self._owned:
            return
        self._closed = True
        if self._fh is None:
            return
        try:
            self._fh.close()
        except OSError as exc:
            self.error = self.error or exc

    def __enter__(self) -> JsonLinesWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def iter_jsonl(path: str | Path, what: str) -> Iterator[tuple[int, Any]]:
    """(line number, value) of each non-blank line of a JSON-lines file; a line that is not JSON
    is a :class:`DataFileError` naming it, an unreadable file a :class:`SourceError` naming ``what``."""
    p = Path(path)
    try:
        fh = p.open(encoding="utf-8")
    except OSError as exc:
        raise SourceError(f"{p}: cannot read {what} ({exc.strerror or exc})") from exc
    with fh:
        for n, line in enumerate(fh, 1):
            if not line.strip():
                continue
            try:
                yield n, json.loads(line)
            except json.JSONDecodeError as exc:
                raise DataFileError(f"not JSON: {exc.msg}", path=str(p), line=n) from None
