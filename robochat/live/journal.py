"""The session journal: every event as one JSON line, flushed as it happens.

The first record describes the session (``{"type": "session", "version": 1, ...}``); then
come, in source-time order, the inputs (``card``: a counted card; ``gesture``: a captured
gesture with its full observation) and what they caused (``token``, ``program``, ``action``,
``estop``, ``resume``); the last is ``{"type": "end", "t": ...}`` when the source ended.
Each line is flushed on its own, so a crash loses nothing before it.

:func:`replay` re-runs a session from its inputs alone: cards as they were counted, gestures
re-recognised from their stored observations (with another gesture database, say).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

from robochat.errors import DataFileError
from robochat.fileio import read_text
from robochat.jsonl import JsonLinesWriter
from robochat.live.feedback import FeedbackEvent, observation_from_json, to_json

__all__ = ["JOURNAL_VERSION", "Journal", "JournalInput", "iter_inputs", "read_journal"]

JOURNAL_VERSION = 1


class Journal(JsonLinesWriter):
    """Appends records to a JSON-lines file (created/truncated) or a text stream."""

    def __init__(self, target: str | Path | IO[str]) -> None:
        super().__init__(target, what="the journal", compact=True)

    def header(self, **info: Any) -> None:
        self.write({"type": "session", "version": JOURNAL_VERSION, **info})

    def event(self, event: FeedbackEvent) -> None:
        self.write(to_json(event))

    def __enter__(self) -> Journal:
        return self


def read_journal(path: str | Path) -> list[dict[str, Any]]:
    """Every record; :class:`DataFileError` names the line of a bad one."""
    p = Path(path)
    text = read_text(p, "the journal")
    out: list[dict[str, Any]] = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            if number == len(text.splitlines()) and not text.endswith("\n"):
                break  # the last line of a session that died mid-write: keep what came before
            raise DataFileError(f"not JSON ({exc.msg})", path=str(p), line=number) from None
        if not isinstance(rec, dict) or not isinstance(rec.get("type"), str):
            raise DataFileError('expected an object with a "type"', path=str(p), line=number)
        if rec["type"] != "session" and not isinstance(rec.get("t"), int | float):
            raise DataFileError(f'a {rec["type"]!r} record needs a numeric "t"', path=str(p), line=number)
        out.append(rec)
    if not out or out[0].get("type") != "session":
        raise DataFileError(
            'not a RoboChat journal: the first record must be {"type": "session", ...}', path=str(p), line=1
        )
    if out[0].get("version") != JOURNAL_VERSION:
        raise DataFileError(
            f"journal version {out[0].get('version')!r}; this RoboChat reads version {JOURNAL_VERSION}",
            path=str(p),
            line=1,
        )
    return out


class JournalInput:
    """One input of a journal: a ``card``, a ``gesture`` (observation decoded) or the ``end``."""

    def __init__(self, record: dict[str, Any]) -> None:
        self.record = record
        self.type: str = record["type"]
        self.t: float = float(record["t"])
        obs = record.get("observation")
        self.observation = observation_from_json(obs) if self.type == "gesture" and obs else None


def iter_inputs(
    records: list[dict[str, Any]], *, on_skip: Callable[[dict[str, Any]], None] | None = None
) -> Iterator[JournalInput]:
    """The inputs of a journal, in the order they were processed (source-time order)."""
    for rec in records:
        if rec["type"] in ("card", "gesture", "end"):
            yield JournalInput(rec)
        elif on_skip is not None:
            on_skip(rec)
