"""What :func:`~.watch.watch` and :func:`~.replay.replay` share: the session they set up and
the result they return."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from robochat.backends import load_backend
from robochat.gestures import GestureDatabase, default_database
from robochat.interpreter import Pose, ProgramEmergencyStopped, ProgramFailed, Session, SimRobot
from robochat.language import Profile, Program, default_profile
from robochat.live.feedback import FeedbackEvent, topic

__all__ = ["SessionResult", "load_database", "make_session"]


@dataclass(frozen=True, eq=False)
class SessionResult:
    """How a watched (or replayed) session went. Times are source seconds."""

    frames: int
    duration: float
    programs: tuple[Program, ...]
    events: tuple[FeedbackEvent, ...]
    pose: Pose
    elapsed: float
    session: Session
    #: The frames a video's header promised (None: unknown, a live stream); fewer ``frames``
    #: means the file is truncated or damaged.
    expected_frames: int | None = None

    @property
    def truncated(self) -> bool:
        return self.expected_frames is not None and self.frames < self.expected_frames

    def failures(self) -> list[FeedbackEvent]:
        """The programs that failed or were e-stopped (their ProgramFailed and
        ProgramEmergencyStopped events)."""
        return [e for e in self.events if isinstance(e, ProgramFailed | ProgramEmergencyStopped)]

    def of(self, kind: str) -> list[FeedbackEvent]:
        """The events of one journal ``type`` (card, gesture, token, program, action, estop, resume)."""
        return [e for e in self.events if topic(e) == kind]


def load_database(db: str | Path | GestureDatabase | None) -> GestureDatabase:
    """A gesture database from a path, or the shipped default."""
    if isinstance(db, GestureDatabase):
        return db
    if db is None:
        return default_database()
    return GestureDatabase.load(db)


def make_session(
    backend: str | Any | None = None, *, profile: Profile | None = None, trace: str | Path | None = None
) -> Session:
    """A robot session; ``backend`` is ``"sim"`` (default), ``module:Class`` or an object."""
    if backend is None or backend == "sim":
        robot: Any = SimRobot()
    elif isinstance(backend, str):
        robot = load_backend(backend)
    else:
        robot = backend
    return Session(robot, profile=profile or default_profile(), trace=trace)
