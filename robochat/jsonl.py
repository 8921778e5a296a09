"""JSON lines written so that nothing is lost: one object a line, flushed as it is written.

Shared by the interpreter's trace and the vision journal.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import IO, Any

from robochat.errors import SourceError

__all__ = ["JsonLinesWriter"]


class JsonLinesWriter:
    """Appends objects to a path (parent folders created, file truncated) or an open text stream.

    ``what`` names the file in errors ("the trace", "the journal").
    """

    def __init__(self, target: str | Path | IO[str], *, what: str = "the file", compact: bool = False) -> None:
        if isinstance(target, str | Path):
            try:
                Path(target).parent.mkdir(parents=True, exist_ok=True)
                self._fh: IO[str] = open(target, "w", encoding="utf-8")  # noqa: SIM115
            except OSError as exc:
                raise SourceError(f"{target}: cannot write {what} ({exc.strerror or exc})") from exc
            self._owned = True
        else:
            self._fh = target
            self._owned = False
        self._separators = (",", ":") if compact else None
        self.count = 0

    def write(self, record: dict[str, Any]) -> None:
        """Write one object and flush it (a crash right after loses nothing before it)."""
        self._fh.write(json.dumps(record, separators=self._separators) + "\n")
        self._fh.flush()
        self.count += 1

    def close(self) -> None:
        if self._owned:
            self._fh.close()

    def __enter__(self) -> JsonLinesWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
