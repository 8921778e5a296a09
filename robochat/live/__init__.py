"""The live layer: a dive wired together from the four parts.

    from robochat.live import watch
    result = watch("dive.mp4", journal="dive.jsonl", on_event=lambda e: print(e.describe()))

* :class:`~robochat.live.frames.Frames`: the frame loop; the vision front end's cards and
  observations, each gesture recognised once on a worker thread, into the token stream in
  source-time order (vision hands over what it saw and never calls this layer).
* :class:`TokenStream`: time-ordered cards and gestures -> composer -> robot, and the feedback
  events that come back (:mod:`.feedback`: the interpreter's program and action events, and
  the live layer's own card, gesture, token, queued, refused, e-stop and resume events).
* :func:`watch`: a whole session from a video, image folder or camera (needs OpenCV).
* :func:`replay`: a session again from its :class:`Journal` (no camera, no OpenCV).
* :func:`run_demo`: ``robochat demo``, the paper's Fig. 1 end to end (needs OpenCV).

``import robochat.live`` does not load OpenCV: :func:`watch`, :func:`run_demo` and ``FIG1``
are imported on first use.

May import: the four parts (language, interpreter, gestures, vision), :mod:`robochat.backends`
and the shared root modules; only the CLI imports the live layer.
"""

import importlib as _importlib
import typing as _typing

from robochat.live.dive import SessionResult, load_database, make_session
from robochat.live.feedback import (
    CardEvent,
    EStopEvent,
    FeedbackEvent,
    GestureEvent,
    LiveEvent,
    ProgramQueued,
    ProgramRefused,
    ResumeEvent,
    TokenEvent,
    describe,
    topic,
)
from robochat.live.journal import Journal, read_journal
from robochat.live.replay import replay
from robochat.live.stream import TokenStream

if _typing.TYPE_CHECKING:
    from robochat.live.camera import watch
    from robochat.live.demo import FIG1, run_demo

__all__ = [
    "FIG1",
    "CardEvent",
    "EStopEvent",
    "FeedbackEvent",
    "GestureEvent",
    "Journal",
    "LiveEvent",
    "ProgramQueued",
    "ProgramRefused",
    "ResumeEvent",
    "SessionResult",
    "TokenEvent",
    "TokenStream",
    "describe",
    "load_database",
    "make_session",
    "read_journal",
    "replay",
    "run_demo",
    "topic",
    "watch",
]

_CAMERA = {"watch": "robochat.live.camera", "run_demo": "robochat.live.demo", "FIG1": "robochat.live.demo"}


def __getattr__(name: str) -> _typing.Any:
    # The camera parts load OpenCV; a replay or a unit test of the stream should not pay for it.
    module = _CAMERA.get(name)
    if module is None:
        raise AttributeError(f"module 'robochat.live' has no attribute {name!r}")
    return getattr(_importlib.import_module(module), name)
