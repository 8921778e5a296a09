"""The annotated video shows what the front end did: the gesture named when recognised, the
whole status line, readable card tags, and the robot until it has finished."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from robochat.interpreter import read_trace
from robochat.live.annotate import ARROW, Annotator, _width, _wrap
from robochat.live.camera import watch
from robochat.live.demo import fig1_script
from robochat.live.feedback import GestureEvent, TokenEvent
from robochat.vision.deck import default_deck
from robochat.vision.frontend import FrameInfo
from robochat.vision.markers import Detections, Marker

SCALE = 0.45


def test_the_banner_names_the_gesture_and_keeps_it_over_its_own_token() -> None:
    ann = Annotator(default_deck())
    ann.on_event(TokenEvent(t=5.0, token="ANGLE"))
    ann.on_event(GestureEvent(t=10.1, t_start=6.0, gesture="two", tokens=("2",)))
    ann.on_event(TokenEvent(t=10.1, token="2", source="gesture"))
    assert ann.banner == f"gesture two {ARROW} 2"
    # A card shown next replaces it; a gesture token that was refused says so.
    ann.on_event(TokenEvent(t=11.0, token="DURATION"))
    assert ann.banner == "DURATION ok"
    ann.on_event(GestureEvent(t=14.0, t_start=12.0, gesture="triangle", tokens=("9", "0", "ANGLE")))
    ann.on_event(TokenEvent(t=14.0, token="ANGLE", source="gesture", accepted=False, reason="ANGLE twice"))
    assert ann.banner == "ANGLE REJECTED: ANGLE twice"


words = st.lists(st.sampled_from(["4", "REPEAT", "MOVE_FORWARD", "TURN_LEFT", "9", "0", "ANGLE", "END"]), max_size=40)


@pytest.mark.slow
@given(words, st.integers(120, 640), st.booleans())
@example(["4", "4", "4", "4", "4", "REPEAT", "ANGLE"], 148, True)  # "4 4" and "4 4" reversed differ by 1 px
def test_wrapped_lines_fit_and_lose_nothing_that_fits(ws: list[str], width: int, tail: bool) -> None:
    text = " ".join(["program", "running:", *ws])
    lines = _wrap(text, width, SCALE, 2, keep_tail=tail)
    assert 1 <= len(lines) <= 2
    for line in lines:
        assert _width(line, SCALE) <= width or " " not in line.replace("... ", "").replace(" ...", "")
    got = " ".join(lines).split()
    if "..." not in got:
        assert got == text.split()  # nothing cut off
    elif tail:
        assert got[0] == "..." and text.split()[-len(got) + 1 :] == got[1:]
    else:
        assert got[-1] == "..." and text.split()[: len(got) - 1] == got[:-1]


def test_the_fig1_status_line_is_shown_whole_at_640_px() -> None:
    text = "program 1 running: 4 REPEAT 9 0 ANGLE 2 DURATION TURN_LEFT MOVE_FORWARD END EXECUTE"
    lines = _wrap(text, 640 - 8, 640 / 1100, 2)
    assert " ".join(lines) == text


def test_card_tags_sit_on_a_dark_ground_over_a_white_card() -> None:
    deck = default_deck()
    img = np.full((240, 320, 3), 246, np.uint8)  # a white card filling the view
    c = np.array([[100.0, 100.0], [160.0, 100.0], [160.0, 160.0], [100.0, 160.0]])
    m = Marker(id=deck.origin, corners=c, centre=(130.0, 130.0), side=60.0, t=1.0)
    out = Annotator(deck).draw(img, FrameInfo(t=1.0, detections=Detections(t=1.0, markers=(m,)), capturing=False))
    above = out[80:97, 100:150].astype(int)  # the tag, just above the marker's top-left corner
    assert above.mean() < 120  # a dark ground, not the white card
    text = above[(above[..., 0] > 150) & (above[..., 2] < 120)]  # cyan letters (BGR)
    assert len(text) > 10


@pytest.mark.slow
def test_the_annotated_video_goes_on_until_the_robot_has_finished(scenes, shipped_database, tmp_path: Path) -> None:
    scene = scenes.get("fig1", fig1_script())
    res = watch(scene.path, database=shipped_database, annotate=tmp_path / "a.avi", trace=tmp_path / "t.jsonl")
    trace = read_trace(tmp_path / "t.jsonl")
    end = float(trace[-1]["t_end"])
    assert end > res.duration + 5  # the square takes 16 s; the scene ends soon after EXECUTE
    cap = cv2.VideoCapture(str(tmp_path / "a.avi"))
    frames = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    fps = cap.get(cv2.CAP_PROP_FPS)
    cap.release()
    assert frames > res.frames
    assert frames / fps >= end


def test_a_signal_lights_the_lamp_with_its_word_then_goes_out() -> None:
    from robochat.interpreter import Signal, SignalEvent
    from robochat.live.annotate import LAMP_COLOURS, LAMP_SHOWN, LAMP_WORDS

    ann = Annotator(default_deck())
    img = np.full((480, 640, 3), 90, np.uint8)
    info = FrameInfo(t=3.0, detections=Detections(t=3.0, markers=()), capturing=False)
    before = ann.draw(img, info)
    ann.on_event(SignalEvent(t=3.0, signal=Signal.NOT_UNDERSTOOD, detail="draw it again"))
    assert ann.lamp is not None and ann.banner == ""  # the lamp, not the banner, shows signals
    lit = ann.draw(img, info)
    red = np.all(lit == np.array(LAMP_COLOURS[Signal.NOT_UNDERSTOOD], np.uint8), axis=-1)
    assert red.sum() > 50 and not np.all(before == np.array(LAMP_COLOURS[Signal.NOT_UNDERSTOOD]), axis=-1).any()
    assert "REDRAW" in LAMP_WORDS[Signal.NOT_UNDERSTOOD] and set(LAMP_COLOURS) == set(Signal)
    later = FrameInfo(t=3.0 + LAMP_SHOWN + 0.5, detections=Detections(t=6.0, markers=()), capturing=False)
    assert (
        np.array_equal(ann.draw(img, later), ann.draw(img, later))
        and not np.all(ann.draw(img, later) == np.array(LAMP_COLOURS[Signal.NOT_UNDERSTOOD], np.uint8), axis=-1).any()
    )
