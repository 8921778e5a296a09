"""The tracker: prediction, regions that grow with speed, a miss searching the whole frame at
once, and an ESTOP card outside every region found within the full-search interval."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from robochat.cli.vision import DETECTORS as CLI_DETECTORS
from robochat.errors import InputError
from robochat.vision.markers import Detections, MarkerDetector, marker_image
from robochat.vision.tracking import (
    DETECTORS,
    FULL_SEARCH_INTERVAL,
    REGION_SIDES,
    Region,
    Track,
    TrackingDetector,
    make_detector,
    region_for,
)

W, H = 1920, 1080
FPS = 30.0
# The property tests read a smaller frame with a coarse search as much smaller: the same
# stages (a coarse scale of 4, as 1080p's 3), a ninth of the pixels.
SMALL = (640, 360)
SMALL_COARSE = 160


def _frame(cards: dict[int, tuple[float, float, int]], size: tuple[int, int] = (W, H)) -> np.ndarray:
    """A grey frame (H, W) with each marker ``id: (cx, cy, side)`` on a white card (quiet zone
    of a quarter side), on a mid-grey background."""
    w, h = size
    img = np.full((h, w), 110, np.uint8)
    for marker, (cx, cy, side) in cards.items():
        q = side // 4
        full = side + 2 * q
        card = np.full((full, full), 235, np.uint8)
        card[q : q + side, q : q + side] = marker_image(marker, side)
        x0, y0 = int(round(cx)) - full // 2, int(round(cy)) - full // 2
        img[y0 : y0 + full, x0 : x0 + full] = card
    return img


def _centre(det: Detections, marker: int) -> tuple[float, float]:
    m = det.get(marker)
    assert m is not None, f"marker {marker} not found"
    return m.centre


# -- prediction and regions (pure geometry) -------------------------------------------------------
@given(
    x=st.floats(0, W), y=st.floats(0, H), vx=st.floats(-3000, 3000), vy=st.floats(-3000, 3000),
    dt=st.floats(0, 0.5),
)  # fmt: skip
def test_prediction_is_constant_velocity(x: float, y: float, vx: float, vy: float, dt: float) -> None:
    tr = Track(1, 2.0, (x, y), 40.0, (vx, vy))
    px, py = tr.predict(2.0 + dt)
    assert px == pytest.approx(x + vx * dt, abs=1e-6) and py == pytest.approx(y + vy * dt, abs=1e-6)
    assert tr.predict(1.0) == (x, y)  # never backwards in time


@given(speed=st.floats(0, 2000), faster=st.floats(200, 2000), dt=st.floats(1 / 60, 0.3), side=st.floats(12, 200))
def test_the_region_grows_with_speed_and_holds_the_predicted_card(
    speed: float, faster: float, dt: float, side: float
) -> None:
    size = (100_000, 100_000)  # no clipping
    c = (50_000.0, 50_000.0)
    slow = region_for(Track(1, 0.0, c, side, (speed, 0.0)), dt, size)
    fast = region_for(Track(1, 0.0, c, side, (speed + faster, 0.0)), dt, size)
    assert slow is not None and fast is not None
    assert fast.x1 - fast.x0 > slow.x1 - slow.x0
    # The card where it is predicted, or where it would be had it stopped, is wholly inside.
    for tr, r in ((Track(1, 0.0, c, side, (speed, 0.0)), slow),):
        for cx in (tr.predict(dt)[0], c[0]):
            assert r.x0 <= cx - side and cx + side <= r.x1
            assert r.y0 <= c[1] - side and c[1] + side <= r.y1
    assert slow.y1 - slow.y0 >= 2 * REGION_SIDES * side


def test_a_region_outside_the_frame_is_none_and_others_are_clipped() -> None:
    assert region_for(Track(1, 0.0, (-500.0, -500.0), 20.0), 0.0, (W, H)) is None
    r = region_for(Track(1, 0.0, (5.0, 5.0), 40.0), 0.0, (W, H))
    assert r is not None and r.x0 == 0 and r.y0 == 0 and r.x1 > 40


def test_a_large_card_is_read_downscaled_in_its_region() -> None:
    small = region_for(Track(1, 0.0, (900.0, 500.0), 40.0), 0.0, (W, H))
    large = region_for(Track(1, 0.0, (900.0, 500.0), 300.0), 0.0, (W, H))
    assert small is not None and small.scale == 1.0
    assert large is not None and large.scale > 4


def test_overlapping_regions_read_once() -> None:
    a, b = Region(0, 0, 10, 10), Region(5, 5, 20, 20, 2.0)
    assert a.overlaps(b) and not a.overlaps(Region(10, 0, 20, 10))
    assert a.union(b) == Region(0, 0, 20, 20, 1.0)


# -- the detector on synthetic frames ---------------------------------------------------------------
def test_small_cards_are_tracked_between_full_searches() -> None:
    det = TrackingDetector()
    cards = {3: (300.0, 300.0, 24), 4: (1500.0, 800.0, 30)}
    for i in range(12):
        got = det.detect(_frame(cards), i / FPS)
        assert got.ids == {3, 4}
    # 12 frames at 30 fps span 0.37 s: a full search at 0 and at 0.3 s, regions in between.
    assert det.full_searches == 2
    assert np.allclose(_centre(got, 3), _centre(MarkerDetector().detect(_frame(cards)), 3), atol=0.01)


def test_a_large_card_is_found_by_the_coarse_search_on_every_frame() -> None:
    det = TrackingDetector()
    det.detect(_frame({}), 0.0)  # the full search of the first frame finds nothing
    got = det.detect(_frame({7: (1200.0, 400.0, 200)}), 1 / FPS)
    assert got.ids == {7} and det.full_searches == 1
    m = got.get(7)
    assert m is not None and m.side == pytest.approx(200, rel=0.03)


def test_a_card_that_leaves_its_region_triggers_a_full_search_in_the_same_frame() -> None:
    det = TrackingDetector(candidates=0)  # the coarse search's unread squares would find it: not them
    det.detect(_frame({5: (300.0, 300.0, 16)}), 0.0)
    det.detect(_frame({5: (300.0, 300.0, 16)}), 1 / FPS)
    assert det.full_searches == 1
    # It jumps across the frame (no region can hold that; too small for the coarse search):
    # found on this very frame.
    got = det.detect(_frame({5: (1600.0, 900.0, 16)}), 2 / FPS)
    assert got.ids == {5} and det.full_searches == 2
    assert _centre(got, 5) == pytest.approx((1600.0, 900.0), abs=2.0)


def test_a_small_card_the_coarse_search_sees_but_cannot_read_is_read_in_the_same_frame() -> None:
    det = TrackingDetector()
    det.detect(_frame({}), 0.0)  # the first frame's full search: nothing
    cards: dict[int, tuple[float, float, int]] = {}
    for k, (x, y) in enumerate(((300.0, 700.0), (1500.0, 200.0), (960.0, 540.0))):
        # 40 px: 13 px in the coarse image, too small to read there; its square is read whole.
        cards[k + 10] = (x, y, 40)
        got = det.detect(_frame(cards), (k + 1) / FPS)
        assert got.ids == set(cards) and det.full_searches == 1
        assert _centre(got, k + 10) == pytest.approx((x, y), abs=1.0)


@settings(max_examples=25)
@given(vx=st.floats(-900, 900), vy=st.floats(-600, 600), ax=st.floats(-2000, 2000))
def test_a_moving_card_is_never_lost(vx: float, vy: float, ax: float) -> None:
    det = TrackingDetector(coarse_side=SMALL_COARSE)
    w, h = SMALL
    x, y, v = w / 2, h / 2, vx
    for i in range(8):
        got = det.detect(_frame({51: (x, y, 20)}, SMALL), i / FPS)
        assert got.ids == {51}
        assert _centre(got, 51) == pytest.approx((x, y), abs=1.5)
        v += ax / FPS
        x = min(max(x + v / FPS, 30.0), w - 30.0)
        y = min(max(y + vy / FPS, 30.0), h - 30.0)


@settings(max_examples=25)
@given(
    start=st.integers(0, 12), x=st.floats(30, SMALL[0] - 30), y=st.floats(30, SMALL[1] - 30),
    side=st.integers(14, 24), fps=st.sampled_from([10.0, 15.0, 25.0, 30.0, 60.0]),
)  # fmt: skip
def test_an_estop_card_outside_every_region_is_found_within_the_interval(
    start: int, x: float, y: float, side: int, fps: float
) -> None:
    det = TrackingDetector(coarse_side=SMALL_COARSE)
    tracked = {50: (60.0, 60.0, 20)}
    if math.hypot(x - 60, y - 60) < 100:
        x, y = SMALL[0] - x, SMALL[1] - y
    shown = _frame({**tracked, 34: (x, y, side)}, SMALL)
    assume(34 in MarkerDetector().detect(shown).ids)  # a full search of the frame finds it
    i = 0
    while i < start:
        assert det.detect(_frame(tracked, SMALL), i / fps).ids == {50}
        i += 1
    t_shown = i / fps
    while True:
        got = det.detect(shown, i / fps)
        if 34 in got.ids:
            break
        i += 1
        assert i / fps - t_shown <= FULL_SEARCH_INTERVAL + 1e-9, "not found within the full-search interval"
    # Seen on the first frame at or after one interval of source time, at the latest.
    assert i / fps - t_shown < FULL_SEARCH_INTERVAL + 1 / fps


def test_grey_and_colour_frames_read_the_same() -> None:
    """PyAV hands the grey image, OpenCV BGR: the tracker downscales colour before converting
    and converts only its regions, and must find the same cards at the same places."""
    by_grey, by_bgr = TrackingDetector(), TrackingDetector()
    for i in range(8):  # full searches, coarse searches, regions and unread squares
        cards = {3: (300.0 + 9 * i, 300.0, 24), 4: (1500.0, 800.0 - 5 * i, 40), 7: (1000.0, 500.0, 200)}
        grey = _frame(cards)
        a, b = by_grey.detect(grey, i / FPS), by_bgr.detect(np.dstack([grey] * 3), i / FPS)
        assert a.ids == b.ids and {3, 4} <= a.ids  # (7, at 200 px, only the coarse search reads here)
        for m in a.markers:
            other = b.get(m.id)
            assert other is not None and np.allclose(m.corners, other.corners, atol=1e-3)


def test_time_going_back_or_a_new_frame_size_starts_afresh() -> None:
    det = TrackingDetector()
    frame = _frame({2: (400.0, 400.0, 30)})
    det.detect(frame, 0.0)
    det.detect(frame, 0.05)
    assert det.full_searches == 1
    det.detect(frame, 0.01)
    assert det.full_searches == 2
    det.detect(_frame({2: (400.0, 400.0, 30)}, size=(1280, 720)), 0.02)
    assert det.full_searches == 3


def test_small_frames_are_searched_whole_on_every_frame() -> None:
    det = TrackingDetector()
    for i in range(5):
        det.detect(_frame({9: (160.0, 120.0, 30)}, size=(320, 240)), i / 15)
    assert det.full_searches == 5


def test_empty_colour_and_odd_input() -> None:
    det = TrackingDetector()
    assert not det.detect(np.zeros((0, 0), np.uint8), 0.0)
    bgr = np.dstack([_frame({1: (500.0, 500.0, 40)})] * 3)
    assert det.detect(bgr, 0.1).ids == {1}
    with pytest.raises(InputError, match="interval"):
        TrackingDetector(interval=float("nan"))
    with pytest.raises(InputError, match="64 px"):
        TrackingDetector(coarse_side=10)


def test_make_detector_and_the_cli_choices() -> None:
    assert CLI_DETECTORS == DETECTORS
    assert isinstance(make_detector(mode="tracking"), TrackingDetector)
    assert make_detector(mode="classic").mode == "classic"  # type: ignore[attr-defined]
    with pytest.raises(InputError, match="tracking"):
        make_detector(mode="nope")


@pytest.mark.slow
def test_a_720p_scene_yields_the_same_tokens_and_programs_as_the_whole_frame_search(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Above 640 px tracking engages (coarse search, regions, full searches): what the diver
    showed must read the same as with every whole frame searched (``fast``)."""
    from robochat.live.camera import watch
    from robochat.vision.render import render_video
    from robochat.vision.script import Script

    path = tmp_path / "scene.avi"
    script = Script().cards("4 DURATION MOVE_FORWARD EXECUTE")
    render_video(script, path, size=(1280, 720), fps=15.0, seed=5)
    runs = {m: watch(str(path), detector_mode=m) for m in ("fast", "tracking")}
    sig = {m: ([(e.token, e.accepted) for e in r.of("token")], [str(p) for p in r.programs]) for m, r in runs.items()}
    assert sig["tracking"] == sig["fast"] and len(sig["fast"][1]) == 1
    # A card may be read a frame sooner (a region reads it while it is still being raised).
    times = [[e.t for e in runs[m].of("token")] for m in ("fast", "tracking")]
    assert all(abs(a - b) <= 1 / 15 + 1e-9 for a, b in zip(*times, strict=True))
