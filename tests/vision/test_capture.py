"""Gesture capture (IV-G): both cards start it, fewer than two for longer than the timeout end it."""

from __future__ import annotations

import numpy as np

from robochat.vision.capture import GestureCapture
from robochat.vision.markers import Detections, Marker

FPS = 15.0


def frame(t: float, **cards: tuple[float, float]) -> Detections:
    ids = {"origin": 50, "free": 51}
    ms = []
    for name, (x, y) in cards.items():
        c = np.array([[x - 10, y - 10], [x + 10, y - 10], [x + 10, y + 10], [x - 10, y + 10]], float)
        ms.append(Marker(ids[name], c, (x, y), 20.0 + ids[name] - 50, t))
    return Detections(t, tuple(sorted(ms, key=lambda m: m.id)))


def test_capture_runs_from_both_cards_to_the_timeout() -> None:
    cap = GestureCapture(50, 51, timeout=0.5)
    got = []
    for i in range(60):
        t = i / FPS
        if i < 5:
            det = frame(t, free=(100, 100))  # the free card alone does not start a capture
        elif i < 30:
            det = frame(t, origin=(10, 10), free=(100 + i, 100))
        elif i < 33:
            det = frame(t, origin=(10, 10))  # a drop-out shorter than the timeout
        elif i < 40:
            det = frame(t, origin=(10, 10), free=(100 + i, 120))
        else:
            det = frame(t, origin=(10, 10))
        out = cap.update(det)
        if out is not None:
            got.append((i, out))
    assert len(got) == 1
    i, g = got[0]
    assert g.t_start == 5 / FPS and g.t_end == 39 / FPS
    assert 39 / FPS + 0.5 < i / FPS <= 39 / FPS + 0.5 + 1 / FPS  # closed by the timeout
    obs = g.observation
    assert obs.markers == [50, 51] and obs.points[:, 0].max() == g.t_end
    assert obs.side == {50: 20.0, 51: 21.0}
    assert not cap.active


def test_source_end_closes_an_open_capture_and_abort_drops_it() -> None:
    cap = GestureCapture(50, 51)
    for i in range(5):
        cap.update(frame(i / FPS, origin=(0, 0), free=(5, i)))
    g = cap.finish()
    assert g is not None and g.frames == 5 and cap.finish() is None
    cap.update(frame(1.0, origin=(0, 0), free=(5, 5)))
    cap.abort()
    assert cap.finish() is None
