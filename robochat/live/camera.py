"""The camera side of a dive: frames -> front end -> token stream -> robot.

:func:`watch` opens a source, runs every frame through the frame loop (:class:`~.frames.Frames`:
the vision front end, the recogniser, the token stream) and the robot (on the source's clock),
and writes the optional annotated video, trace and journal. With :mod:`.annotate` and
:mod:`.demo`, the only live modules that load OpenCV.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2

from robochat.errors import SourceError
from robochat.gestures import GestureDatabase, Recognizer, Vocabulary, default_vocabulary
from robochat.gestures.matching import jit
from robochat.interpreter.telemetry import TelemetryWriter
from robochat.language import Profile, default_profile
from robochat.live.annotate import Annotator
from robochat.live.choice import GrammarChoice
from robochat.live.dive import SessionResult, load_database, make_session
from robochat.live.feedback import FeedbackEvent
from robochat.live.frames import Frames
from robochat.live.journal import Journal
from robochat.live.stream import TokenStream
from robochat.live.telemetry import TelemetryRecorder
from robochat.vision.deck import Deck, default_deck, load_deck
from robochat.vision.frontend import FrontEnd
from robochat.vision.sources import Source
from robochat.vision.streams import Backoff, LiveSource, open_source
from robochat.vision.tracking import make_detector

__all__ = ["Progress", "watch"]

Progress = Callable[[int, int | None, float], None]


def watch(
    source: str | Path | int | Source,
    *,
    deck: Deck | str | Path | None = None,
    database: str | Path | GestureDatabase | None = None,
    vocabulary: Vocabulary | None = None,
    backend: str | Any | None = None,
    profile: Profile | None = None,
    annotate: str | Path | None = None,
    trace: str | Path | None = None,
    journal: str | Path | None = None,
    telemetry: str | Path | None = None,
    on_event: Callable[[FeedbackEvent], None] | None = None,
    progress: Progress | None = None,
    fps: float | None = None,
    hold: float = 0.3,
    release: float = 0.25,
    timeout: float = 0.5,
    detector_mode: str = "tracking",
    threaded: bool = True,
    reconnect: float | None = None,
    on_tail: Callable[[int, int], None] | None = None,
    grammar: bool = True,
    topic: str | None = None,
    confirm: float | None = None,
    motion: bool = False,
) -> SessionResult:
    """Run a source through the whole pipeline; see the module docstring. ``reconnect``: how
    long (s) a dropped live stream is retried (default 60, 0: the session ends with it).
    ``on_tail(i, n)``: progress of the annotated video's frames after the source ended.
    ``topic``: the image topic of a recorded ROS 2 bag. ``motion``: motion answers (a heave bob
    for ACCEPTED, a yaw wiggle for NOT UNDERSTOOD) while the robot is idle (docs/dialogue.md)."""
    prof = profile or default_profile()
    backoff = Backoff(give_up=reconnect) if reconnect is not None else None
    src = source if isinstance(source, Source) else open_source(source, fps=fps, backoff=backoff, topic=topic)
    jit.kernel()  # start compiling the gesture kernels now: the first gesture is seconds away
    dk = deck if isinstance(deck, Deck) else (load_deck(deck, profile=prof) if deck else default_deck())
    db = load_database(database)
    vocab = vocabulary or default_vocabulary()
    session = make_session(backend, profile=prof, trace=trace)
    # Grammar-aware choice (.choice): the composer's state decides between close candidates.
    chooser = GrammarChoice(db, vocab) if grammar else None
    # A file is paced in real time for a real-time robot: the cards reach it when the diver showed them.
    confirm = prof.confirm if confirm is None else confirm  # the profile's read-back unless told
    stream = TokenStream(session, chooser=chooser, vocabulary=vocab, pace=not src.live, confirm=confirm, motion=motion)
    jr = Journal(journal) if journal else None
    tele = TelemetryWriter(telemetry) if telemetry else None
    if tele is not None:
        TelemetryRecorder(stream, tele)
    annotator = Annotator(dk) if annotate else None
    writer: cv2.VideoWriter | None = None
    if on_event is not None:
        stream.subscribe(on_event)
    if jr is not None:
        jr.header(
            source=src.name, fps=src.fps, deck=dk.path, dictionary=dk.dictionary,
            database=str(database) if database is not None and not isinstance(database, GestureDatabase) else None,
            hold=hold, release=release, timeout=timeout, grammar=grammar, confirm=confirm, motion_answers=motion,
        )  # fmt: skip
        stream.subscribe(jr.event, first=True)
        if isinstance(src, LiveSource):
            src.subscribe(lambda gap: jr.write(gap.to_json()))  # type: ignore[union-attr]
    if annotator is not None:
        stream.subscribe(annotator.on_event)
    recognize = chooser.recognize if chooser is not None else Recognizer(db).recognize
    front = FrontEnd(
        dk, detector=make_detector(dk.dictionary, detector_mode),
        frame_interval=src.frame_interval, hold=hold, release=release, timeout=timeout,
    )  # fmt: skip
    frames_in = Frames(front, stream, recognize, threaded=threaded)
    total = getattr(src, "frame_count", None)
    started = time.perf_counter()
    frames = 0
    last = None
    try:
        for frame in src:
            info = frames_in.frame(frame.pixels, frame.t)
            frames += 1
            if annotator is not None and annotate is not None:
                if writer is None:
                    writer = _video_writer(Path(annotate), src.fps, frame.image.shape[1], frame.image.shape[0])
                writer.write(annotator.draw(frame.image, info))
                last = frame.image
            if progress is not None:
                progress(frames, total, frame.t)
        frames_in.drain()
        if jr is not None:
            jr.write({"type": "end", "t": float(front.t), "frames": frames})
        stream.finish(front.t)
        if annotator is not None and writer is not None and last is not None:
            n = annotator.tail_length(front.t, src.fps)
            for i, image in enumerate(annotator.tail(last, front.t, src.fps), start=1):  # until the robot is done
                writer.write(image)
                if on_tail is not None:
                    on_tail(i, n)
    except KeyboardInterrupt as exc:
        # Ctrl-C (or SIGTERM, SIGHUP: the CLI raises it) is an operator's e-stop: stop the robot
        # at once, keep the journal, then quit.
        stream.estop(front.t, f"interrupted ({exc or 'Ctrl-C'})")
        raise
    finally:
        src.close()
        if writer is not None:
            writer.release()
        session.close()
        if jr is not None:
            jr.close()
        if tele is not None:
            tele.close()
    return SessionResult(
        frames=frames, duration=front.t, programs=tuple(stream.programs), events=tuple(stream.events),
        pose=session.pose, elapsed=time.perf_counter() - started, session=session,
        expected_frames=None if src.live else total,
    )  # fmt: skip


def _video_writer(path: Path, fps: float, w: int, h: int) -> cv2.VideoWriter:
    fourcc = {".avi": "MJPG", ".mp4": "mp4v"}.get(path.suffix.lower())
    if fourcc is None:
        raise SourceError(f"{path}: the annotated video must be .avi (MJPG) or .mp4 (mp4v)")
    path.parent.mkdir(parents=True, exist_ok=True)
    code = cv2.VideoWriter_fourcc(*fourcc)  # type: ignore[attr-defined]
    writer = cv2.VideoWriter(str(path), code, fps, (w, h))
    if not writer.isOpened():
        raise SourceError(f"{path}: cannot write a {fourcc} video here")
    return writer
