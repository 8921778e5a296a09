"""The token stream and the frame loop's time-ordered merge, on synthetic inputs."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from robochat.gestures.observation import Observation
from robochat.gestures.recognizer import Recognition
from robochat.interpreter import ActionFinished, ProgramFinished, ProgramStarted, RecordingBackend, Session
from robochat.language import parse_program
from robochat.live.feedback import topic
from robochat.live.frames import Frames, RecognitionWorker
from robochat.live.stream import TokenStream
from robochat.vision.deck import default_deck
from robochat.vision.frontend import FrontEnd
from robochat.vision.markers import Detections, Marker

OBS = Observation(points=np.zeros((0, 4)))


def feed(stream: TokenStream, text: str, t0: float = 0.0, dt: float = 1.0) -> float:
    t = t0
    for w in text.split():
        stream.card(t, w)
        t += dt
    return t


def test_estop_cuts_a_program_that_began_at_10_at_exactly_12() -> None:
    session = Session()
    stream = TokenStream(session)
    feed(stream, "9 DURATION MOVE_FORWARD", t0=7.0)
    stream.card(10.0, "EXECUTE")
    for k in range(1, 20):
        stream.advance(10.0 + k * 0.0937)  # whatever the frame times are
    stream.card(12.0, "ESTOP")
    stream.finish(30.0)
    result = session.last_result
    assert result is not None and result.status == "estopped"
    assert result.t_start == 10.0 and result.t_end == 12.0
    assert session.pose.x == pytest.approx(0.5 * 2.0)
    assert [e.status for e in stream.of("program")] == ["running", "estopped"]
    # Latched: nothing runs until RESUME.
    feed(stream, "HOVER EXECUTE", t0=13.0)
    assert [e.status for e in stream.of("program")][-1] == "refused"
    stream.card(16.0, "RESUME")
    feed(stream, "HOVER EXECUTE", t0=17.0)
    stream.finish(30.0)
    assert session.last_result.status == "finished"


def test_estop_and_resume_never_enter_the_program() -> None:
    stream = TokenStream(Session())
    feed(stream, "4 REPEAT ESTOP RESUME TURN_LEFT END EXECUTE")
    stream.finish(20.0)
    assert stream.programs == [parse_program("4 REPEAT TURN_LEFT END EXECUTE")]


def test_a_gesture_is_all_or_nothing() -> None:
    stream = TokenStream(Session())
    feed(stream, "3 DURATION")
    # "9 0 ANGLE TURN_LEFT" fits; then a gesture whose second token cannot follow a number.
    stream.gesture(5.0, 4.0, OBS, Recognition("half_arrow"), ("9", "0", "ANGLE", "TURN_LEFT"))
    before = stream.composer.pending
    stream.gesture(7.0, 6.0, OBS, Recognition("bogus"), ("5", "DURATION", "END"))
    assert stream.composer.pending == before
    rejected = [e for e in stream.events if e.kind == "token" and not e.accepted]
    assert len(rejected) == 1 and "END" in rejected[0].token and rejected[0].reason
    # Tokens the robot could not take leave a hole (issue 21): EXECUTE waits until it is resolved.
    assert stream.hole is not None and stream.hole.after == before
    stream.gesture(8.0, 7.5, OBS, Recognition(None, reason="no match"), ())  # not a gesture: ignored
    assert stream.composer.pending == before
    feed(stream, "EXECUTE", t0=9.0)
    assert stream.programs == [] and stream.held == ("EXECUTE",)
    feed(stream, "DELETE", t0=10.0)  # takes back the held EXECUTE (the last card shown)
    assert stream.programs == [] and stream.held == ()
    feed(stream, "DELETE EXECUTE", t0=11.0)  # leaves the gesture out, then runs
    assert stream.programs == [parse_program("3 DURATION 9 0 ANGLE TURN_LEFT EXECUTE")]


def test_a_program_shown_while_another_runs_waits_its_turn() -> None:
    session = Session(RecordingBackend())
    stream = TokenStream(session)
    feed(stream, "5 DURATION HOVER EXECUTE HOVER EXECUTE", t0=0.0, dt=0.5)
    stream.finish(3.0)
    runs = stream.of("program")
    assert [e.status for e in runs] == ["running", "queued", "finished", "running", "finished"]
    assert runs[3].t == pytest.approx(1.5 + 5.0)  # the second starts when the first ended


def test_backend_feedback_method_receives_the_events() -> None:
    class Robot(RecordingBackend):
        def __init__(self) -> None:
            super().__init__()
            self.told: list[str] = []

        def feedback(self, event) -> None:
            self.told.append(topic(event))

    robot = Robot()
    stream = TokenStream(Session(robot))
    feed(stream, "HOVER EXECUTE FOO")
    stream.finish(10.0)
    assert {"card", "token", "program", "action"} <= set(robot.told)
    # One vocabulary: what happened to the program is told by the interpreter's own events.
    assert [type(e) for e in stream.of("program")] == [ProgramStarted, ProgramFinished]
    assert [type(e) for e in stream.of("action")] == [ActionFinished]


def _det(t: float, *ids: int) -> Detections:
    c = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float)
    return Detections(t, tuple(Marker(i, c + i, (5.0 + i, 5.0), 10.0, t) for i in ids))


def test_cards_and_a_slow_gesture_are_merged_in_source_time_order() -> None:
    deck = default_deck()
    o, f = deck.origin, deck.free
    four, repeat = deck.marker_for("4"), deck.marker_for("REPEAT")

    release = threading.Event()
    recognised: list[str] = []

    def slow(obs: Observation) -> Recognition:
        release.wait(30)  # busy until the frame loop is over: far slower than the frames arrive
        recognised.append("two")
        return Recognition("two")

    stream = TokenStream(Session())
    front = Frames(FrontEnd(deck, frame_interval=1 / 15), stream, slow)
    frames = [_det(i / 15, four) for i in range(8)] + [_det((8 + i) / 15) for i in range(6)]
    frames += [_det((14 + i) / 15, o, f) for i in range(15)]  # a gesture, 1 s
    # REPEAT is raised 0.2 s after the gesture cards go down: counted before the capture closes.
    frames += [_det((29 + i) / 15) for i in range(3)] + [_det((32 + i) / 15, repeat) for i in range(12)]
    for d in frames:
        front.detections(d)
    assert recognised == []  # the frame loop went on while the recognizer was busy: it never waited
    release.set()
    front.close()
    tokens = [e.token for e in stream.events if e.kind == "token"]
    assert tokens == ["4", "2", "REPEAT"]
    times = [e.t for e in stream.events if e.kind in ("card", "gesture")]
    assert times == sorted(times)


def test_a_real_time_backend_runs_on_its_own_thread_and_the_estop_card_stops_it() -> None:
    from robochat.interpreter import SimRobot

    robot = SimRobot(realtime=True, time_scale=50.0)  # a 10 s action takes 0.2 s of wall time
    stream = TokenStream(Session(robot))
    feed(stream, "1 0 DURATION HOVER EXECUTE")
    assert [e.status for e in stream.of("program")] == ["running"]
    stream.card(5.0, "ESTOP")  # at once, from this thread
    assert robot.halted
    stream.finish(6.0)
    assert stream.session.last_result.status == "estopped"
    feed(stream, "RESUME 1 DURATION HOVER EXECUTE", t0=7.0)
    stream.finish(20.0)
    assert stream.session.last_result.status == "finished"


@pytest.mark.parametrize("threaded", [True, False])
def test_a_recognizer_crash_is_a_rejected_gesture_not_the_end_of_the_dive(threaded: bool) -> None:
    deck = default_deck()

    def broken(obs: Observation) -> Recognition:
        raise RuntimeError("boom")

    stream = TokenStream(Session())
    front = Frames(FrontEnd(deck, frame_interval=1 / 15), stream, broken, threaded=threaded)
    for i in range(15):
        front.detections(_det(i / 15, deck.origin, deck.free))
    front.close()
    (g,) = [e for e in stream.events if e.kind == "gesture"]
    assert g.gesture is None and "the recognizer failed: boom" in g.reason
    assert g.to_json()["recognition"]["gesture"] is None


def test_recognition_runs_off_the_calling_thread_in_submission_order() -> None:
    threads = []
    release = threading.Event()

    def slow(obs):
        threads.append(threading.current_thread().name)
        release.wait(30)
        return float(obs.points[0, 0])

    from robochat.gestures.observation import Observation

    with RecognitionWorker(slow) as w:
        futs = [w.submit(Observation(points=np.array([[k, 0, 0, 0]], float))) for k in range(3)]
        assert not any(f.done() for f in futs)  # submit returned while the recognizer is busy: no wait
        release.set()
        assert [f.result() for f in futs] == [0.0, 1.0, 2.0]
    assert all(n.startswith("robochat-recognize") for n in threads)
