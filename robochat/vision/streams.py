"""Live sources: a camera index, a network stream (RTSP, HTTP, UDP ...) or a GStreamer pipeline.

A BlueROV2 and most ROV cameras stream RTSP, or H.264 over UDP through GStreamer. The spec is
handed to OpenCV exactly as given (never through :class:`~pathlib.Path`, which would turn
``rtsp://`` into ``rtsp:/``). Frames carry no time of their own, so a live source stamps each
with the wall time (monotonic) since it opened: the source's clock stays honest, gaps included.

A live stream drops: the tether is jostled, the camera reboots. When a read fails, the source
reconnects with exponential backoff (:class:`Backoff`) for up to ``give_up`` seconds, and
reports each gap (:class:`StreamGap`: when it was lost, when it came back, how many attempts)
to ``on_gap`` (the journal records it) and the ``robochat`` logger. While the stream is down
no frame arrives, so nothing the camera would show is counted; when it returns, its frames
carry the wall time again, the gap shows as a jump, and a gesture that was being drawn ends.
"""

from __future__ import annotations

import logging
import re
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import cv2

from robochat.errors import SourceError
from robochat.vision.sources import Frame, Source

__all__ = ["GST_ELEMENTS", "URL_SCHEMES", "Backoff", "LiveSource", "StreamGap", "stream_kind"]

_log = logging.getLogger(__name__)

URL_SCHEMES = ("rtsp", "rtsps", "rtmp", "rtp", "http", "https", "udp", "tcp", "srt", "file")
# Source elements a GStreamer pipeline for a camera or a stream usually starts with.
GST_ELEMENTS = (
    "v4l2src", "udpsrc", "rtspsrc", "tcpclientsrc", "souphttpsrc", "filesrc", "videotestsrc", "appsrc",
    "libcamerasrc", "nvarguscamerasrc", "shmsrc", "uridecodebin", "urisourcebin", "playbin", "ksvideosrc",
    "avfvideosrc", "autovideosrc",
)  # fmt: skip
_URL = re.compile(r"^([A-Za-z][A-Za-z0-9+.-]*)://")
# Bounds on OpenCV's FFmpeg backend: without them, opening an unreachable RTSP camera can
# hang for minutes, and a stalled stream blocks read() for ever.
OPEN_TIMEOUT_MS = 10_000
READ_TIMEOUT_MS = 5_000


def stream_kind(spec: str) -> str | None:
    """``"url"`` for a URL of :data:`URL_SCHEMES`, ``"gstreamer"`` for a pipeline (it contains
    ``!`` or starts with a source element of :data:`GST_ELEMENTS`), else None (a path)."""
    text = spec.strip()
    m = _URL.match(text)
    if m and m.group(1).lower() in URL_SCHEMES:
        return "url"
    if "!" in text or text.split(" ", 1)[0] in GST_ELEMENTS:
        return "gstreamer"
    return None


@dataclass(frozen=True)
class Backoff:
    """Reconnection delays: ``first`` s, times ``factor`` after each failure, at most
    ``longest`` s, for up to ``give_up`` s after the stream was lost (0: never reconnect)."""

    first: float = 0.5
    factor: float = 2.0
    longest: float = 8.0
    give_up: float = 60.0

    def delays(self) -> Iterator[float]:
        d = self.first
        while True:
            yield d
            d = min(d * self.factor, self.longest)


@dataclass(frozen=True)
class StreamGap:
    """A live stream delivered nothing after its frame at ``t_start`` for ``seconds``: it came
    back (``resumed``) at ``t``, after ``attempts`` reconnections; or it was given up, and then
    ``t`` is ``t_start`` (nothing happens on the source's clock after its last frame). Source
    seconds throughout."""

    t: float
    t_start: float
    seconds: float
    attempts: int
    resumed: bool
    source: str
    reason: str = ""

    def describe(self) -> str:
        if self.resumed:
            return (
                f"{self.source}: no frames after {self.t_start:.2f} s; back at {self.t:.2f} s "
                f"({self.seconds:.1f} s, {self.attempts} reconnection(s))"
            )
        return (
            f"{self.source}: no frames after {self.t_start:.2f} s; gave up after {self.seconds:.1f} s "
            f"and {self.attempts} reconnection attempt(s)"
        )

    def to_json(self) -> dict[str, Any]:
        """The journal record (``type`` ``gap``; replay skips it: a gap is not an input)."""
        return {
            "type": "gap", "t": self.t, "t_start": self.t_start, "seconds": self.seconds,
            "attempts": self.attempts, "resumed": self.resumed, "source": self.source, "reason": self.reason,
        }  # fmt: skip


def _open(target: int | str, kind: str | None) -> cv2.VideoCapture:
    if kind == "gstreamer":
        return cv2.VideoCapture(target, cv2.CAP_GSTREAMER)
    if kind == "url":
        params = [cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, OPEN_TIMEOUT_MS, cv2.CAP_PROP_READ_TIMEOUT_MSEC, READ_TIMEOUT_MS]
        return cv2.VideoCapture(target, cv2.CAP_ANY, params)
    return cv2.VideoCapture(target)


def _why_not(target: int | str, kind: str | None) -> str:
    if kind == "gstreamer" and not cv2.videoio_registry.hasBackend(cv2.CAP_GSTREAMER):
        return "this OpenCV build has no GStreamer support (see cv2.getBuildInformation(); build OpenCV with it)"
    if kind == "url":
        return "cannot open the stream (unreachable, refused, or a format OpenCV's FFmpeg cannot read)"
    if kind == "gstreamer":
        return "GStreamer cannot run this pipeline (end it with `! appsink`; try it with gst-launch-1.0)"
    return "cannot open (no such device, or it is busy)"


class LiveSource(Source):
    """A camera index, stream URL or GStreamer pipeline, on wall time; see the module docstring.

    ``clock`` and ``sleep`` are injectable so that the reconnection can be tested.
    """

    live = True

    def __init__(
        self,
        target: int | str,
        *,
        backoff: Backoff | None = None,
        on_gap: Callable[[StreamGap], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.target = target
        self.backoff = backoff or Backoff()
        self._listeners: list[Callable[[StreamGap], None]] = [on_gap] if on_gap is not None else []
        self.clock, self.sleep = clock, sleep
        self.kind = stream_kind(target) if isinstance(target, str) else None
        self.name = f"camera {target}" if isinstance(target, int) else str(target)
        self.gaps: list[StreamGap] = []
        self._cap = _open(target, self.kind)
        if not self._cap.isOpened():
            self._cap.release()
            raise SourceError(f"{self.name}: {_why_not(target, self.kind)}")
        native = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.fps = native if 0 < native < 1000 else 30.0
        self.size = (int(self._cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(self._cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
        self.frame_count = None

    def __iter__(self) -> Iterator[Frame]:
        t0 = self.clock()
        index = 0
        last = 0.0
        while True:
            ok, image = self._cap.read()
            if ok and image is not None:
                last = self.clock() - t0
                yield Frame(index, last, image)
                index += 1
                continue
            if index == 0 and not self.gaps:
                raise SourceError(f"{self.name}: opened, but delivers no frames")
            if self.backoff.give_up <= 0 or not self._reconnect(last, t0):
                return

    def _reconnect(self, last: float, t0: float) -> bool:
        """Reopen with backoff after the frame at ``last``; report the gap; False when given up."""
        _log.warning("%s: no frames after %.2f s; reconnecting", self.name, last)
        self._cap.release()
        attempts = 0
        reason = f"no frame (the stream ended, or sent nothing for {READ_TIMEOUT_MS / 1000:g} s)"
        for delay in self.backoff.delays():
            if self.clock() - t0 - last >= self.backoff.give_up:
                break
            self.sleep(delay)
            attempts += 1
            cap = _open(self.target, self.kind)
            if cap.isOpened():
                self._cap = cap
                now = self.clock() - t0
                self._report(StreamGap(now, last, now - last, attempts, True, self.name, reason))
                return True
            cap.release()
        waited = self.clock() - t0 - last
        self._report(StreamGap(last, last, waited, attempts, False, self.name, reason))
        return False

    def subscribe(self, listener: Callable[[StreamGap], None]) -> None:
        """Call ``listener`` with each gap, as it ends (the journal, the CLI)."""
        self._listeners.append(listener)

    def _report(self, gap: StreamGap) -> None:
        self.gaps.append(gap)
        (_log.warning if gap.resumed else _log.error)("%s", gap.describe())
        for listener in self._listeners:
            listener(gap)

    def close(self) -> None:
        self._cap.release()
