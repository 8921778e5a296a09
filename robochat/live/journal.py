"""The session journal: every event as one JSON line, flushed as it happens.

The first record describes the session (``{"type": "session", "version": 1, ...}``); then
come, in source-time order, the inputs (``card``: a counted card; ``gesture``: a captured
gesture with its full observation) and what they caused (``token``, ``hole``, ``held``,
``which``, ``signal``, ``program``, ``action``, ``estop``, ``resume``); the last is
``{"type": "end", "t": ...}`` when the source ended.
Each line is flushed on its own, so a crash loses nothing before it.

:func:`replay` re-runs a session from its inputs alone: cards as they were counted, gestures
re-recognised from their stored observations (with another gesture database, say).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

from robochat.errors import DataFileError, SourceError
from robochat.fileio import finite_number, read_text
from robochat.gestures.observation import MAX_COORDINATE, in_range
from robochat.jsonl import JsonLinesWriter
from robochat.live.feedback import FeedbackEvent, observation_from_json, to_json

__all__ = ["JOURNAL_VERSION", "Journal", "JournalInput", "iter_inputs", "read_journal"]

JOURNAL_VERSION = 1
#: The latest time a journal may hold (source s, 115 days): 1e308 is finite, but no dive.
MAX_TIME = 1e7
#: The records replay re-runs from: their times must never go back (an ``end`` may come early:
#: replay ends at the latest time it saw).
_INPUTS = ("card", "gesture")

Check = Callable[[Any], bool]


def _time(v: Any) -> bool:
    return finite_number(v) and 0 <= v <= MAX_TIME


def _count(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and 0 <= v < 2**53


def _marker(v: Any) -> bool:  # -1: no marker
    return isinstance(v, int) and not isinstance(v, bool) and -1 <= v < 2**31


def _text(v: Any) -> bool:
    return isinstance(v, str)


def _words(v: Any) -> bool:
    return isinstance(v, list) and all(isinstance(w, str) for w in v)


def _maybe(check: Check) -> Check:
    return lambda v: v is None or check(v)


def _numbers(v: Any) -> bool:
    return isinstance(v, dict) and all(isinstance(k, str) and finite_number(x) for k, x in v.items())


def _observation(v: Any) -> bool:
    """``{"points": [[t, marker, x, y], ...], "side": {"<marker>": px}}``, all finite, times and
    positions in range as in a CSV (:func:`robochat.gestures.observation.in_range`)."""
    if not isinstance(v, dict):
        return False
    points, side = v.get("points", []), v.get("side", {})
    if not isinstance(points, list) or not isinstance(side, dict):
        return False
    for row in points:
        if not (isinstance(row, list) and len(row) == 4 and all(finite_number(x) for x in row)):
            return False
        if not (float(row[1]).is_integer() and _marker(int(row[1]))):
            return False
        if not in_range(float(row[0]), float(row[2]), float(row[3])):
            return False
    return all(
        isinstance(k, str) and k.isascii() and k.lstrip("-").isdigit() and len(k) <= 10 and finite_number(x)
        and 0 < x <= MAX_COORDINATE
        for k, x in side.items()
    )  # fmt: skip


#: The fields each record type may have, and what each must be (unknown fields are kept: a
#: newer RoboChat may add some). Every field is checked when read, so a replay never meets a
#: wrong type halfway through a dive.
_FIELDS: dict[str, dict[str, Check]] = {
    "session": {
        "version": _count, "source": _maybe(_text), "fps": _maybe(lambda v: finite_number(v) and v > 0),
        "deck": _maybe(_text), "dictionary": _maybe(_text), "database": _maybe(_text), "hold": _maybe(_time),
        "release": _maybe(_time), "timeout": _maybe(_time), "replay_of": _maybe(_text),
    },
    "card": {"token": _text, "marker": _marker, "since": _time},
    "gesture": {
        "t_start": _time, "gesture": _maybe(_text), "tokens": _words, "reason": _text,
        "recognition": lambda v: isinstance(v, dict), "observation": _maybe(_observation), "verdict": _text,
    },
    "hole": {
        "status": _text, "after": _words, "gesture": _maybe(_text), "candidates": _words, "held": _words,
        "reason": _text,
    },
    "held": {"token": _text, "held": _words, "reason": _text},
    "signal": {"signal": _text, "detail": _text},
    "end": {"frames": _count},
    "token": {
        "token": _text, "source": _text, "accepted": lambda v: isinstance(v, bool), "reason": _text,
        "expected": _words, "pending": _words,
    },
    "program": {"status": _text, "program": _count, "text": _text, "message": _text},
    "action": {
        "seq": _count, "action": _text, "params": _numbers, "t_start": _time, "pose": _numbers,
        "cut": lambda v: isinstance(v, bool),
    },
    "estop": {"reason": _text},
    "resume": {"released": lambda v: isinstance(v, bool)},
    "gap": {"t_start": _time, "seconds": _time, "attempts": _count, "resumed": lambda v: isinstance(v, bool)},
}  # fmt: skip
#: Fields an input record cannot do without (replay re-runs from them).
_REQUIRED = {"card": ("token",), "gesture": ("observation",)}


def _problem(rec: dict[str, Any]) -> str | None:
    kind = rec["type"]
    if kind != "session" and not _time(rec.get("t")):
        return (f'a {kind[:20]!r} record needs a number "t" in 0..{MAX_TIME:g} (seconds), '
                f'got {str(rec.get("t"))[:40]}')  # fmt: skip
    for name in _REQUIRED.get(kind, ()):
        if rec.get(name) is None:
            return f'a {kind!r} record needs "{name}"'
    for name, check in _FIELDS.get(kind, {}).items():
        if name in rec and not check(rec[name]):
            return f'field "{name}" of a {kind!r} record is wrong: {str(rec[name])[:60]}'
    return None


class Journal(JsonLinesWriter):
    """Appends records to a JSON-lines file (created/truncated) or a text stream."""

    def __init__(self, target: str | Path | IO[str]) -> None:
        super().__init__(target, what="the journal", compact=True)

    def write(self, record: dict[str, Any]) -> None:
        """Write one record; a failed write (a full disk) is the project's I/O error naming the
        journal, so ``watch`` and ``replay`` report it (exit 2) instead of a traceback."""
        try:
            super().write(record)
        except OSError as exc:
            where = self.path or "the journal"
            raise SourceError(f"{where}: cannot write the journal ({exc.strerror or exc})") from exc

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
    last_input: float | None = None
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
        problem = _problem(rec)
        if problem:
            raise DataFileError(problem, path=str(p), line=number)
        if rec["type"] in _INPUTS:
            # A time that goes back would replay an input after what came later (an ESTOP card
            # applied after the program it stopped): refused at its line, as the CSV reader does.
            t = float(rec["t"])
            if last_input is not None and t < last_input:
                raise DataFileError(f"a {rec['type']!r} record at t={t:g} s goes back in time (the input before "
                                    f"it was at t={last_input:g} s): journal inputs must be in time order",
                                    path=str(p), line=number)  # fmt: skip
            last_input = t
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
