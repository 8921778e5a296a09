"""Replaying a session from its journal.

:func:`replay` re-runs a journal's inputs through the same :class:`~.stream.TokenStream` a live
session uses: its cards as they were counted, its gestures re-recognised from their stored
observations, possibly with another gesture database. It needs no camera.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from robochat.errors import DataFileError
from robochat.gestures import GestureDatabase, Recognizer, Vocabulary, default_vocabulary
from robochat.interpreter.telemetry import TelemetryWriter
from robochat.language import Profile
from robochat.live.choice import GrammarChoice
from robochat.live.dive import SessionResult, load_database, make_session
from robochat.live.feedback import FeedbackEvent
from robochat.live.journal import Journal, iter_inputs, read_journal
from robochat.live.stream import TokenStream
from robochat.live.telemetry import TelemetryRecorder

__all__ = ["replay"]


def replay(
    path: str | Path,
    *,
    database: str | Path | GestureDatabase | None = None,
    vocabulary: Vocabulary | None = None,
    backend: str | Any | None = None,
    profile: Profile | None = None,
    trace: str | Path | None = None,
    journal: str | Path | None = None,
    telemetry: str | Path | None = None,
    on_event: Callable[[FeedbackEvent], None] | None = None,
    grammar: bool | None = None,
    confirm: float | bool | None = None,
    motion: bool | None = None,
) -> SessionResult:
    """Re-run a journal: its cards as counted, its gestures re-recognised (see the module docstring).

    ``grammar``: grammar-aware choice (:mod:`.choice`); None does as the session did (its
    journal header's ``grammar``; journals written before it did not use it). ``confirm``:
    seconds a program read back waits for EXECUTE or OK (:class:`~.stream.TokenStream`); None
    does as the session did (its header's ``confirm``), False: never. ``motion``: motion
    answers; None does as the session did (its header's ``motion_answers``)."""
    records = read_journal(path)
    head = records[0]
    db = load_database(database)
    vocab = vocabulary or default_vocabulary()
    use_grammar = bool(head.get("grammar", False)) if grammar is None else bool(grammar)
    chooser = GrammarChoice(db, vocab) if use_grammar else None
    recognize = chooser.recognize if chooser is not None else Recognizer(db).recognize
    session = make_session(backend, profile=profile, trace=trace)
    head_confirm = head.get("confirm")
    wait = (head_confirm if isinstance(head_confirm, int | float) else None) if confirm is None else confirm
    if wait is None and confirm is None and "confirm" not in head:  # journals from before it: the profile's
        wait = session.profile.confirm
    moving = bool(head.get("motion_answers", False)) if motion is None else bool(motion)
    stream = TokenStream(
        session, chooser=chooser, vocabulary=vocab, pace=True,
        confirm=None if wait is None or wait is False else float(wait), motion=moving,
    )  # a real-time robot gets the diver's timing  # fmt: skip
    jr = Journal(journal) if journal else None
    tele = TelemetryWriter(telemetry) if telemetry else None
    if tele is not None:
        TelemetryRecorder(stream, tele)
    if on_event is not None:
        stream.subscribe(on_event)
    if jr is not None:
        skip = ("type", "version", "grammar", "replay_of", "confirm", "motion_answers")
        info = {k: v for k, v in head.items() if k not in skip}
        jr.header(**info, grammar=use_grammar, replay_of=str(path), confirm=stream.confirm, motion_answers=moving)
        stream.subscribe(jr.event, first=True)
    started = time.perf_counter()
    t_end = 0.0
    frames = 0
    try:
        for item in iter_inputs(records):
            rec = item.record
            t_end = max(t_end, item.t)
            if item.type == "card":
                token = rec.get("token")
                if not isinstance(token, str):
                    raise DataFileError(f"a card record at t={item.t} has no token", path=str(path))
                stream.card(item.t, token, int(rec.get("marker", -1)), float(rec.get("since", item.t)))
            elif item.type == "gesture":
                if item.observation is None:
                    raise DataFileError(f"the gesture at t={item.t} has no observation", path=str(path))
                stream.gesture(item.t, float(rec.get("t_start", item.t)), item.observation, recognize(item.observation))
            else:  # end
                frames = int(rec.get("frames", 0))
                if jr is not None:
                    jr.write({"type": "end", "t": item.t, "frames": frames})
        stream.finish(t_end)
    except KeyboardInterrupt as exc:
        # Ctrl-C, SIGTERM or SIGHUP (the CLI raises it): the operator's e-stop, as in watch, at
        # the source time reached now (t_end may lie ahead: a paced stream would wait for it).
        stream.estop(stream.t, f"interrupted ({exc or 'Ctrl-C'})")
        raise
    finally:
        session.close()
        if jr is not None:
            jr.close()
        if tele is not None:
            tele.close()
    return SessionResult(
        frames=frames, duration=t_end, programs=tuple(stream.programs), events=tuple(stream.events),
        pose=session.pose, elapsed=time.perf_counter() - started, session=session,
    )  # fmt: skip
