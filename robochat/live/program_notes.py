"""What happened to a program before the session started it (queued, refused, read back,
confirmed, cancelled): the live layer's program notes, told and journalled like the
interpreter's own program events (``type`` ``program``). Re-exported by :mod:`.feedback`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from robochat.live.live_event import LiveEvent

__all__ = [
    "ProgramAwaiting",
    "ProgramCancelled",
    "ProgramConfirmed",
    "ProgramQueued",
    "ProgramRefused",
    "program_line",
    "program_record",
]


def program_line(t: float, status: str, program: int, text: str, message: str) -> str:
    msg = f": {message}" if message else ""
    num = f" {program}" if program else ""
    return f"{t:8.2f} s  program{num} {status.upper()}{msg}  [{text}]"


def program_record(t: float, status: str, program: int, text: str, message: str) -> dict[str, Any]:
    return {"type": "program", "t": float(t), "status": status, "program": program, "text": text, "message": message}


@dataclass(frozen=True)
class _ProgramNote(LiveEvent):
    """What happened to a program before the session started it (so it has no number yet)."""

    text: str = ""
    message: str = ""
    program: int = 0
    kind: ClassVar[str] = "program"
    status: ClassVar[str] = ""

    def describe(self) -> str:
        return program_line(self.t, self.status, self.program, self.text, self.message)

    def to_json(self) -> dict[str, Any]:
        return program_record(self.t, self.status, self.program, self.text, self.message)


@dataclass(frozen=True)
class ProgramQueued(_ProgramNote):
    """A program shown while another runs: it waits its turn (an e-stop drops it)."""

    message: str = "waits for the running program"
    status: ClassVar[str] = "queued"


@dataclass(frozen=True)
class ProgramRefused(_ProgramNote):
    """The session refused a program before anything moved (the envelope, the e-stop latch)."""

    status: ClassVar[str] = "refused"


@dataclass(frozen=True)
class ProgramAwaiting(_ProgramNote):
    """Read back (``--confirm``): the program waits for EXECUTE again or OK; ``message`` has its
    summary (actions, duration)."""

    status: ClassVar[str] = "awaiting"


@dataclass(frozen=True)
class ProgramConfirmed(_ProgramNote):
    """The diver confirmed the program read back: it runs (or waits its turn)."""

    status: ClassVar[str] = "confirmed"


@dataclass(frozen=True)
class ProgramCancelled(_ProgramNote):
    """The program read back was not run: CLEAR, the e-stop, a newer program or the time ran out."""

    status: ClassVar[str] = "cancelled"
