"""The execution trace: JSON lines, one object per executed action, flushed per line so
nothing is lost if the process dies. Exactly these keys::

    {"seq": 1, "action": "TURN_LEFT", "params": {"angle": 90.0, "duration": 2.0},
     "t_start": 0.0, "t_end": 2.0, "pose": {"x": 0.0, "y": 0.0, "depth": 0.0, "heading": 90.0}}

Metres, degrees, seconds; ``params`` holds exactly the parameters the action reads
(lower-case); ``pose`` is the pose after the action (for an action cut by the e-stop, where it
was cut). The action an e-stop cut short also has ``"aborted": true`` and ``"ran"``, the
seconds it ran (``t_end - t_start``). ``seq`` counts the actions of the session from 1, so a file with several programs
stays one sequence.

Between the actions, a live session writes the robot's signals to the diver (issue 21), records
without ``seq``: ``{"signal": "accepted", "t": 3.0, "detail": "HOVER"}`` (source time); a
reader of actions skips records without ``"action"``.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from robochat.errors import DataFileError
from robochat.interpreter.model import Command, Pose
from robochat.jsonl import JsonLinesWriter, iter_jsonl

__all__ = ["ABORTED_KEYS", "TRACE_KEYS", "TraceWriter", "read_trace", "trace_record"]

TRACE_KEYS = ("seq", "action", "params", "t_start", "t_end", "pose")
#: Keys only the record of an action cut short by the e-stop has.
ABORTED_KEYS = ("aborted", "ran")
#: Where the pose came from, for backends that say (the MAVLink backend: ``measured`` or
#: ``dead-reckoned``, docs/mavlink.md); absent for the simulator.
SOURCE_KEYS = ("pose_source",)


def trace_record(
    seq: int,
    command: Command,
    t_start: float,
    t_end: float,
    pose: Pose,
    *,
    aborted: bool = False,
    pose_source: str | None = None,
) -> dict[str, Any]:
    """The trace object of one executed action (``aborted``: the e-stop cut it short)."""
    rec: dict[str, Any] = {
        "seq": seq,
        "action": command.name,
        "params": {k: float(v) for k, v in command.params.items()},
        "t_start": float(t_start),
        "t_end": float(t_end),
        "pose": {"x": float(pose[0]), "y": float(pose[1]), "depth": float(pose[2]), "heading": float(pose[3])},
    }
    if aborted:
        rec["aborted"] = True
        rec["ran"] = float(t_end) - float(t_start)
    if pose_source is not None:
        rec["pose_source"] = pose_source
    return rec


class TraceWriter:
    """Writes trace records to a path (created/truncated) or an open text stream; with
    ``keep=True`` (or no target) it also keeps them in :attr:`records`, e.g. for a plot."""

    def __init__(self, target: str | Path | IO[str] | None = None, *, keep: bool = False) -> None:
        self.records: list[dict[str, Any]] = []
        self._keep = keep or target is None
        self._out = JsonLinesWriter(target, what="the trace") if target is not None else None
        self.count = 0

    def write(
        self,
        seq: int,
        command: Command,
        t_start: float,
        t_end: float,
        pose: Pose,
        *,
        aborted: bool = False,
        pose_source: str | None = None,
    ) -> None:
        rec = trace_record(seq, command, t_start, t_end, pose, aborted=aborted, pose_source=pose_source)
        if self._out is not None:
            self._out.write(rec)
        if self._keep:
            self.records.append(rec)
        self.count += 1

    def note(self, record: dict[str, Any]) -> None:
        """A record that is not an action (a signal to the diver: ``{"signal": ..., "t": ...}``):
        written to the file between the actions, not kept in :attr:`records` nor counted."""
        if self._out is not None:
            self._out.write(record)

    def close(self) -> None:
        if self._out is not None:
            self._out.close()

    def __enter__(self) -> TraceWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


#: The keys of a signal record (module docstring).
SIGNAL_KEYS = ("type", "t", "signal", "detail")


def read_trace(path: str | Path, *, signals: bool = False) -> list[dict[str, Any]]:
    """Read a trace file back: its actions, and with ``signals`` its signal records too, in
    file order; a malformed line is reported with its line number."""
    return list(iter_trace(path, signals=signals))


def iter_trace(path: str | Path, *, signals: bool = False) -> Iterator[dict[str, Any]]:
    allowed = set(TRACE_KEYS + ABORTED_KEYS + SOURCE_KEYS)
    for n, rec in iter_jsonl(path, "the trace"):
        if isinstance(rec, dict) and "signal" in rec:
            ok = set(rec) == set(SIGNAL_KEYS) and isinstance(rec["signal"], str) and isinstance(rec["detail"], str)
            if not ok or not isinstance(rec["t"], int | float) or isinstance(rec["t"], bool):
                raise DataFileError(f"expected a signal with keys {', '.join(SIGNAL_KEYS)}", path=str(path), line=n)
            if signals:
                yield rec
            continue
        if not isinstance(rec, dict) or not set(TRACE_KEYS) <= set(rec) <= allowed:
            raise DataFileError(f"expected an object with keys {', '.join(TRACE_KEYS)}", path=str(path), line=n)
        yield rec
