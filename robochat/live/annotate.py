"""The annotated video: what the front end saw and understood, drawn over each frame.

Marker outlines with their token (green when counted, yellow while being held), the gesture
cards' trail during a capture, the unfinished program along the bottom, and the latest
feedback line along the top (red for a rejection or an e-stop).
"""

from __future__ import annotations

from collections import deque

import cv2
import numpy as np

from robochat.live.feedback import PROGRAM_NEWS, EStopEvent, FeedbackEvent, GestureEvent, TokenEvent
from robochat.vision.deck import Deck
from robochat.vision.frontend import FrameInfo

__all__ = ["Annotator"]

_GREEN, _YELLOW, _RED, _WHITE, _CYAN = (80, 220, 80), (40, 220, 240), (60, 60, 235), (255, 255, 255), (230, 200, 60)


class Annotator:
    """Draws on copies of frames; feed it the feedback events as they happen."""

    def __init__(self, deck: Deck) -> None:
        self.deck = deck
        self._trail: deque[tuple[int, int]] = deque(maxlen=400)
        self._message = ""
        self._alert = False
        self._held_since = 0.0

    def on_event(self, ev: FeedbackEvent) -> None:
        if isinstance(ev, TokenEvent):
            self._message = f"{ev.token} " + ("ok" if ev.accepted else f"REJECTED: {ev.reason}")
            self._alert = not ev.accepted
        elif isinstance(ev, GestureEvent):
            self._message = (
                f"gesture {ev.gesture} -> {' '.join(ev.tokens)}" if ev.gesture else f"gesture rejected: {ev.reason}"
            )
            self._alert = not ev.gesture
        elif isinstance(ev, PROGRAM_NEWS):
            self._message = f"program {ev.status}: {ev.text}"
            self._alert = ev.status in ("refused", "failed", "estopped")
        elif isinstance(ev, EStopEvent):
            self._message, self._alert = "EMERGENCY STOP", True

    def draw(self, image: np.ndarray, info: FrameInfo) -> np.ndarray:
        out = image.copy()
        h, w = out.shape[:2]
        scale = max(0.35, w / 1100.0)
        counted = {c.marker for c in info.counted}
        for m in info.detections.markers:
            pts = m.corners.astype(np.int32).reshape(-1, 1, 2)
            if m.id in (self.deck.origin, self.deck.free):
                colour, label = _CYAN, "origin" if m.id == self.deck.origin else "free"
            else:
                colour, label = (_GREEN if m.id in counted else _YELLOW), self.deck.cards.get(m.id, f"id {m.id}")
            cv2.polylines(out, [pts], True, colour, 1 if w < 500 else 2, cv2.LINE_AA)
            x, y = int(m.corners[:, 0].min()), int(m.corners[:, 1].min()) - 3
            cv2.putText(out, label, (x, max(10, y)), cv2.FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv2.LINE_AA)
        free = info.detections.get(self.deck.free)
        if info.capturing and free is not None:
            self._trail.append((int(free.centre[0]), int(free.centre[1])))
        elif not info.capturing:
            self._trail.clear()
        if len(self._trail) > 1:
            cv2.polylines(out, [np.array(self._trail, np.int32).reshape(-1, 1, 2)], False, _CYAN, 1, cv2.LINE_AA)
        band = int(22 * scale / 0.45)
        cv2.rectangle(out, (0, h - band), (w, h), (0, 0, 0), -1)
        text = "> " + " ".join(info.pending)
        cv2.putText(out, text[-int(w / (9 * scale / 0.45)) :], (4, h - band // 3), cv2.FONT_HERSHEY_SIMPLEX,
                    scale, _WHITE, 1, cv2.LINE_AA)  # fmt: skip
        if self._message:
            cv2.rectangle(out, (0, 0), (w, band), (0, 0, 0), -1)
            cv2.putText(out, self._message[: int(w / (8 * scale / 0.45))], (4, band - band // 3),
                        cv2.FONT_HERSHEY_SIMPLEX, scale, _RED if self._alert else _GREEN, 1, cv2.LINE_AA)  # fmt: skip
        cv2.putText(out, f"{info.t:6.2f} s" + ("  GESTURE" if info.capturing else ""), (w - int(150 * scale / 0.45),
                    band + band * 2 // 3), cv2.FONT_HERSHEY_SIMPLEX, scale, _WHITE, 1, cv2.LINE_AA)  # fmt: skip
        return out
