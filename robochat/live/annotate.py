"""The annotated video: what the front end saw and understood, drawn over each frame.

Marker outlines with their token on a dark tag (green when counted, yellow while being held,
cyan for the gesture cards), the gesture cards' trail during a capture, and, once a gesture
is recognised, the gesture named over its trail (``two → 2``) for a few seconds. Along the
top, the latest feedback (red for a rejection or an e-stop), wrapped onto a second line
rather than cut off; along the bottom, the unfinished program. Once a program runs, a map of
the robot's path sits in a corner; when the source ends before the robot has finished, the
video goes on over the last frame, dimmed, with the map large, until the last action is done.
The robot's latest signal to the diver (issue 21) is a lamp with its word under the banner,
lit for :data:`LAMP_SHOWN` seconds: green for accepted, ready, running and finished, yellow for
held and which one, red for not understood and e-stopped.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterator
from typing import NamedTuple

import cv2
import numpy as np

from robochat.interpreter.events import ActionFinished
from robochat.interpreter.signals import Signal, SignalEvent
from robochat.live.feedback import PROGRAM_NEWS, EStopEvent, FeedbackEvent, GestureEvent, TokenEvent
from robochat.vision.deck import Deck
from robochat.vision.frontend import FrameInfo

__all__ = ["Annotator"]

_GREEN, _YELLOW, _RED, _WHITE, _CYAN = (80, 220, 80), (40, 220, 240), (60, 60, 235), (255, 255, 255), (230, 200, 60)
_FONT = cv2.FONT_HERSHEY_SIMPLEX
ARROW = "→"  # drawn as an arrow: OpenCV's fonts have no glyph for it
GESTURE_SHOWN = 3.0  # seconds a recognised gesture stays named over its trail
TAIL_HOLD = 1.5  # seconds the finished path stays on screen at the end
TAIL_MAX = 30.0  # seconds of video at most for the robot's tail (a long program is sped up)
LAMP_SHOWN = 2.0  # seconds a signal's lamp stays lit
LAMP_COLOURS = {
    Signal.ACCEPTED: _GREEN, Signal.READY: _GREEN, Signal.RUNNING: _GREEN, Signal.FINISHED: _GREEN,
    Signal.HELD: _YELLOW, Signal.WHICH_ONE: _YELLOW, Signal.NOT_UNDERSTOOD: _RED, Signal.ESTOPPED: _RED,
}  # fmt: skip
LAMP_WORDS = {s: s.value.replace("_", " ").upper() for s in Signal}
LAMP_WORDS[Signal.NOT_UNDERSTOOD] = "NOT UNDERSTOOD - REDRAW"
LAMP_WORDS[Signal.WHICH_ONE] = "WHICH ONE?"


class _Step(NamedTuple):
    """An action the robot finished: from ``t_start`` to ``t``, ending at ``pose`` (x, y, depth, heading)."""

    t_start: float
    t: float
    seq: int
    name: str
    params: dict[str, float]
    pose: tuple[float, float, float, float]


def _width(text: str, scale: float, thick: int = 1) -> int:
    parts = text.split(ARROW)
    w = sum(cv2.getTextSize(p, _FONT, scale, thick)[0][0] for p in parts)
    return w + (len(parts) - 1) * _arrow_len(scale)


def _arrow_len(scale: float) -> int:
    return int(34 * scale)


def _put(img: np.ndarray, text: str, org: tuple[int, int], scale: float, colour: tuple[int, int, int],
         thick: int = 1) -> None:  # fmt: skip
    """``text`` at ``org`` (baseline), with each ``→`` drawn as an arrow."""
    x, y = org
    h = cv2.getTextSize("X", _FONT, scale, thick)[0][1]
    for i, part in enumerate(text.split(ARROW)):
        if i:
            a = _arrow_len(scale)
            cv2.arrowedLine(img, (x + a // 6, y - h // 2), (x + a - a // 6, y - h // 2), colour, thick, cv2.LINE_AA,
                            tipLength=0.35)  # fmt: skip
            x += a
        cv2.putText(img, part, (x, y), _FONT, scale, colour, thick, cv2.LINE_AA)
        x += cv2.getTextSize(part, _FONT, scale, thick)[0][0]


def _wrap(text: str, width: int, scale: float, lines: int, *, keep_tail: bool = False) -> list[str]:
    """``text`` on at most ``lines`` lines of ``width`` px; what does not fit becomes "..."
    at the end (or, ``keep_tail``, at the start: the end of an unfinished program matters)."""
    words = text.split()
    if keep_tail:
        words.reverse()

    def shown(row: list[str]) -> str:  # widths are measured in reading order (glyph pairs differ)
        return " ".join(row[::-1] if keep_tail else row)

    rows: list[list[str]] = [[]]
    for word in words:
        if rows[-1] and _width(shown([*rows[-1], word]), scale) > width:
            rows.append([])
        rows[-1].append(word)
    if len(rows) > lines:
        rows = rows[:lines]
        last = [*rows[-1], "..."]
        while len(last) > 2 and _width(shown(last), scale) > width:
            del last[-2]
        rows[-1] = last
    out = [shown(row) for row in rows]
    return out[::-1] if keep_tail else out


def _tag(img: np.ndarray, text: str, x: int, y: int, scale: float, colour: tuple[int, int, int]) -> None:
    """A label on a dark tag, readable over any card or water (``y`` is the tag's bottom)."""
    (tw, th), base = cv2.getTextSize(text, _FONT, scale, 1)
    h, w = img.shape[:2]
    x = min(max(0, x), max(0, w - tw - 6))
    y = max(th + base + 4, y)
    cv2.rectangle(img, (x, y - th - base - 4), (x + tw + 6, y), (20, 20, 20), -1)
    cv2.putText(img, text, (x + 3, y - base - 2), _FONT, scale, colour, 1, cv2.LINE_AA)


class Annotator:
    """Draws on copies of frames; feed it the feedback events as they happen."""

    def __init__(self, deck: Deck) -> None:
        self.deck = deck
        self._trail: deque[tuple[int, int]] = deque(maxlen=400)
        self._last_trail: list[tuple[int, int]] = []
        self._message = ""
        self._alert = False
        self._gesture: tuple[str, bool] | None = None  # "two → 2", recognised
        self._gesture_from: float | None = None  # frame time it was first drawn at
        self._events: list[FeedbackEvent] = []
        self._actions: list[_Step] = []
        self._running = False
        self._lamp: SignalEvent | None = None

    @property
    def lamp(self) -> SignalEvent | None:
        """The latest signal to the diver (drawn as a lamp while :data:`LAMP_SHOWN` lasts)."""
        return self._lamp

    @property
    def banner(self) -> str:
        """The feedback line along the top, as it stands (``→`` drawn as an arrow)."""
        return self._message

    # -- events -------------------------------------------------------------------------

    def on_event(self, ev: FeedbackEvent) -> None:
        self._events.append(ev)
        if isinstance(ev, SignalEvent):
            self._lamp = ev
            return
        msg = self._describe(ev)
        if isinstance(ev, GestureEvent):
            named = f"{ev.gesture} {ARROW} {' '.join(ev.tokens)}" if ev.gesture else "not a gesture"
            self._gesture, self._gesture_from = (named, bool(ev.gesture)), None
        elif isinstance(ev, ActionFinished):
            before = self._actions[-1].pose if self._actions else (0.0, 0.0, 0.0, 0.0)
            pose = tuple(float(v) for v in ev.pose) if ev.pose is not None else before
            self._actions.append(_Step(ev.t_start, ev.t, ev.seq, ev.name, dict(ev.params or {}), pose))  # type: ignore[arg-type]
        elif isinstance(ev, PROGRAM_NEWS) and ev.status == "running":
            self._running = True
        if msg is not None:
            self._message, self._alert = msg

    def _describe(self, ev: FeedbackEvent) -> tuple[str, bool] | None:
        """The banner line for an event, or None to keep the current one."""
        if isinstance(ev, TokenEvent):
            if ev.source == "gesture" and ev.accepted:
                return None  # the gesture's own line already says it ("gesture two → 2")
            return (f"{ev.token} ok" if ev.accepted else f"{ev.token} REJECTED: {ev.reason}"), not ev.accepted
        if isinstance(ev, GestureEvent):
            if ev.gesture:
                return f"gesture {ev.gesture} {ARROW} {' '.join(ev.tokens)}", False
            return f"gesture rejected: {ev.reason}", True
        if isinstance(ev, PROGRAM_NEWS):
            return f"program {ev.program} {ev.status}: {ev.text}", ev.status in ("refused", "failed", "estopped")
        if isinstance(ev, ActionFinished):
            return f"robot {self._action_text(ev.seq, ev.name, ev.params or {})} done", False
        if isinstance(ev, EStopEvent):
            return "EMERGENCY STOP", True
        return None

    @staticmethod
    def _action_text(seq: int, name: str, params: dict[str, float]) -> str:
        return f"[{seq}] {name} " + " ".join(f"{k.lower()}={v:g}" for k, v in params.items())

    # -- one frame ----------------------------------------------------------------------

    def draw(self, image: np.ndarray, info: FrameInfo) -> np.ndarray:
        out = image.copy()
        h, w = out.shape[:2]
        scale = max(0.35, w / 1100.0)
        counted = {c.marker for c in info.counted}
        for m in info.detections.markers:
            pts = m.corners.astype(np.int32).reshape(-1, 1, 2)
            if m.id in (self.deck.origin, self.deck.free):
                colour, label = _CYAN, "ORIGIN" if m.id == self.deck.origin else "FREE"
            else:
                colour, label = (_GREEN if m.id in counted else _YELLOW), self.deck.cards.get(m.id, f"id {m.id}")
            cv2.polylines(out, [pts], True, colour, 1 if w < 500 else 2, cv2.LINE_AA)
            _tag(out, label, int(m.corners[:, 0].min()), int(m.corners[:, 1].min()) - 3, scale * 0.9, colour)
        free = info.detections.get(self.deck.free)
        if info.capturing and free is not None:
            self._trail.append((int(free.centre[0]), int(free.centre[1])))
        elif not info.capturing and self._trail:
            self._last_trail = list(self._trail)
            self._trail.clear()
        if len(self._trail) > 1:
            cv2.polylines(out, [np.array(self._trail, np.int32).reshape(-1, 1, 2)], False, _CYAN, 1, cv2.LINE_AA)
        self._draw_gesture(out, info.t, scale)
        if self._running or self._actions:
            side = int(0.3 * w)
            band = self._band(scale)
            self._draw_map(out, (w - side - 6, h - 2 * band - side - 6, side, side), info.t, scale * 0.8)
        self._draw_bars(out, info.t, info.pending, scale, capturing=info.capturing)
        self._draw_lamp(out, info.t, scale)
        return out

    def _draw_lamp(self, out: np.ndarray, t: float, scale: float) -> None:
        """The latest signal: a lit lamp and its word, under the banner, for LAMP_SHOWN s."""
        lamp = self._lamp
        if lamp is None or not (lamp.t - 0.5 <= t <= lamp.t + LAMP_SHOWN):
            return
        colour, word = LAMP_COLOURS[lamp.signal], LAMP_WORDS[lamp.signal]
        band = self._band(scale)
        r = max(4, int(band * 0.45))
        cx, cy = 6 + r, 2 * band + band // 2 + r
        tw = _width(word, scale)
        cv2.rectangle(out, (0, cy - r - 4), (cx + r + 8 + tw + 8, cy + r + 4), (0, 0, 0), -1)
        cv2.circle(out, (cx, cy), r, colour, -1, cv2.LINE_AA)
        cv2.circle(out, (cx, cy), r, _WHITE, 1, cv2.LINE_AA)
        _put(out, word, (cx + r + 8, cy + int(band * 0.25)), scale, colour)

    def _band(self, scale: float) -> int:
        return int(22 * scale / 0.45)

    def _draw_gesture(self, out: np.ndarray, t: float, scale: float) -> None:
        """Name the recognised gesture over its trail, at the moment it is recognised."""
        if self._gesture is None:
            return
        if self._gesture_from is None:
            self._gesture_from = t
        if t - self._gesture_from > GESTURE_SHOWN:
            self._gesture = None
            return
        text, ok = self._gesture
        pts = np.array(self._last_trail or [(out.shape[1] // 2, out.shape[0] // 2)], np.int32)
        if len(pts) > 1:
            cv2.polylines(out, [pts.reshape(-1, 1, 2)], False, _GREEN if ok else _RED, 2, cv2.LINE_AA)
        big = scale * 1.6
        (x0, y0), (x1, y1) = pts.min(axis=0), pts.max(axis=0)
        tw = _width(text, big, 2)
        th = cv2.getTextSize("X", _FONT, big, 2)[0][1]
        x = int(min(max(4, (x0 + x1) / 2 - tw / 2), out.shape[1] - tw - 8))
        y = int(min(max(th + 3 * self._band(scale), (y0 + y1) / 2), out.shape[0] - 2 * self._band(scale)))
        cv2.rectangle(out, (x - 8, y - th - 10), (x + tw + 8, y + 10), (20, 20, 20), -1)
        cv2.rectangle(out, (x - 8, y - th - 10), (x + tw + 8, y + 10), _GREEN if ok else _RED, 2)
        _put(out, text, (x, y), big, _GREEN if ok else _RED, 2)

    def _draw_bars(self, out: np.ndarray, t: float, pending: tuple[str, ...], scale: float, *,
                   capturing: bool = False) -> None:  # fmt: skip
        h, w = out.shape[:2]
        band = self._band(scale)
        prompt = _width("> ", scale)
        lines = _wrap(" ".join(pending), w - 8 - prompt, scale, 2, keep_tail=True)
        lines = [("> " if i == 0 else "  ") + line for i, line in enumerate(lines)]
        top = h - band * len(lines)
        cv2.rectangle(out, (0, top), (w, h), (0, 0, 0), -1)
        for i, line in enumerate(lines):
            _put(out, line, (4, top + band * (i + 1) - band // 3), scale, _WHITE)
        below = 0
        if self._message:
            msg = _wrap(self._message, w - 8, scale, 2)
            below = band * len(msg)
            cv2.rectangle(out, (0, 0), (w, below), (0, 0, 0), -1)
            for i, line in enumerate(msg):
                _put(out, line, (4, band * (i + 1) - band // 3), scale, _RED if self._alert else _GREEN)
        clock = f"{t:6.2f} s" + ("  GESTURE" if capturing else "")
        _put(out, clock, (w - _width(clock, scale) - 6, below + band * 2 // 3 + 2), scale, _WHITE)

    # -- the robot ----------------------------------------------------------------------

    def _poses(self) -> list[tuple[float, tuple[float, float, float, float], float]]:
        """(t_start, pose before, t_end) per action, with its end pose next in the list."""
        out = []
        prev = (0.0, 0.0, 0.0, 0.0)
        for a in self._actions:
            out.append((a.t_start, prev, a.t))
            prev = a.pose
        return out

    def _pose_at(self, t: float) -> tuple[list[tuple[float, float]], tuple[float, float, float, float]]:
        """The path swum up to ``t`` and the pose at ``t`` (linear within an action)."""
        path: list[tuple[float, float]] = [(0.0, 0.0)]
        pose = (0.0, 0.0, 0.0, 0.0)
        for (t0, before, t1), a in zip(self._poses(), self._actions, strict=True):
            if t <= t0:
                break
            f = 1.0 if t >= t1 or t1 <= t0 else (t - t0) / (t1 - t0)
            x, y, d = (b + f * (e - b) for b, e in zip(before[:3], a.pose[:3], strict=True))
            turn = ((a.pose[3] - before[3] + 180.0) % 360.0) - 180.0  # the short way round
            pose = (x, y, d, before[3] + f * turn)
            path.append((x, y))
            if f < 1.0:
                break
        return path, pose

    def _draw_map(self, out: np.ndarray, rect: tuple[int, int, int, int], t: float, scale: float) -> None:
        """The robot's path seen from above (x right, y up), the robot a triangle."""
        x0, y0, side, _ = rect
        if y0 < 0 or side < 40:
            return
        roi = out[y0 : y0 + side, x0 : x0 + side]
        roi[:] = (roi * 0.35).astype(np.uint8)
        cv2.rectangle(out, (x0, y0), (x0 + side - 1, y0 + side - 1), (120, 120, 120), 1)
        pts = np.array([(0.0, 0.0)] + [(a.pose[0], a.pose[1]) for a in self._actions])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        span = max(float((hi - lo).max()), 1.0)
        centre = (lo + hi) / 2
        k = 0.62 * side / span
        label = int(16 * scale / 0.45)  # the caption's height: the map starts below it

        def px(x: float, y: float) -> tuple[int, int]:
            return int(x0 + side / 2 + k * (x - centre[0])), int(y0 + (side + label) / 2 - k * (y - centre[1]))

        cv2.line(out, px(centre[0] - span / 2, lo[1] - 0.12 * span), px(centre[0] - span / 2 + 1, lo[1] - 0.12 * span),
                 _WHITE, 1, cv2.LINE_AA)  # fmt: skip
        sx, sy = px(centre[0] - span / 2, lo[1] - 0.12 * span)
        cv2.putText(out, "1 m", (sx, sy - 4), _FONT, scale * 0.8, _WHITE, 1, cv2.LINE_AA)
        path, pose = self._pose_at(t)
        cv2.circle(out, px(0.0, 0.0), max(3, side // 40), _GREEN, 1, cv2.LINE_AA)
        if len(path) > 1:
            cv2.polylines(out, [np.array([px(*p) for p in path], np.int32).reshape(-1, 1, 2)], False, _CYAN, 2,
                          cv2.LINE_AA)  # fmt: skip
        hx, hy = math.cos(math.radians(pose[3])), math.sin(math.radians(pose[3]))
        cx, cy = px(pose[0], pose[1])
        r = max(5, side // 18)
        tri = np.array([(cx + r * hx, cy - r * hy), (cx - r * (hx + 0.6 * hy), cy + r * (hy - 0.6 * hx)),
                        (cx - r * (hx - 0.6 * hy), cy + r * (hy + 0.6 * hx))], np.int32)  # fmt: skip
        cv2.fillConvexPoly(out, tri, _YELLOW, cv2.LINE_AA)
        cv2.putText(out, f"robot, seen from above: depth {pose[2]:.1f} m", (x0 + 4, y0 + label), _FONT, scale,
                    _WHITE, 1, cv2.LINE_AA)  # fmt: skip

    def _tail_plan(self, t: float, fps: float) -> tuple[float, float, int]:
        """The robot's end time, the speed-up and the number of frames of :meth:`tail`."""
        end = max((a.t for a in self._actions), default=t)
        if end <= t or fps <= 0:
            return end, 1.0, 0
        speed = max(1.0, (end - t) / TAIL_MAX)  # a long program is shown sped up
        return end, speed, int(math.ceil((end - t) / speed * fps)) + int(TAIL_HOLD * fps)

    def tail_length(self, t: float, fps: float) -> int:
        """How many frames :meth:`tail` gives after a source that ended at ``t``."""
        return self._tail_plan(t, fps)[2]

    def tail(self, last: np.ndarray, t: float, fps: float) -> Iterator[np.ndarray]:
        """Frames after the source's last one (at ``t``) until the robot's last action is done:
        the last frame dimmed, the map large, the banner following the robot's events."""
        end, speed, n = self._tail_plan(t, fps)
        h, w = last.shape[:2]
        scale = max(0.35, w / 1100.0)
        band = self._band(scale)
        base = (last * 0.3).astype(np.uint8)
        side = min(w, h - 5 * band) - 20
        for i in range(1, n + 1):
            now = min(end, t + i * speed / fps)
            out = base.copy()
            doing = [a for a in self._actions if a.t_start <= now < a.t]
            shown = [e for e in self._events if e.t <= now and self._describe(e) is not None]
            if doing:  # the action under way, not the last one done
                a = doing[0]
                self._message, self._alert = f"robot {self._action_text(a.seq, a.name, a.params)}", False
            elif shown:
                self._message, self._alert = self._describe(shown[-1])  # type: ignore[misc]
            self._draw_map(out, ((w - side) // 2, 3 * band, side, side), now, scale)
            note = "the camera's video has ended; the robot swims on" + (f" (shown {speed:.0f}x)" if speed > 1 else "")
            if now >= end:
                note = "the camera's video has ended; the robot has finished"
            self._draw_bars(out, now, (), scale)
            _put(out, note, (6, h - band - band // 3), scale * 0.9, _YELLOW)
            yield out
