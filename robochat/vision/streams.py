"""Live sources: a camera index, a network stream (RTP over UDP, RTSP, HTTP ...), a GStreamer
pipeline; and :func:`open_source`, which picks the source for a spec.

A BlueROV2 sends its camera as RTP/H.264 over UDP to the topside's port 5600 (BlueOS's
default), or serves RTSP. For ``udp://:5600``, ``rtp://0.0.0.0:5600`` or ``bluerov2`` the
source writes a session description (:mod:`.urls`) that the FFmpeg inside OpenCV's wheel
reads: no GStreamer needed; any other RTP payload is read from an SDP file given as the
source. Other URLs go to OpenCV exactly as given (never through :class:`~pathlib.Path`).

Frames carry no time of their own, so a live source stamps each with the wall time
(monotonic) since it started reading: the source's clock stays honest, gaps included. A
reader thread takes frames from the stream as they come, so the network buffers never
overflow however slow the consumer is; when the consumer falls behind by more than
``LiveSource.queue`` frames, the oldest waiting frame is dropped (counted in ``dropped``):
what the diver shows now matters more than what they showed a second ago.

A live stream drops: the tether is jostled, the camera reboots, the stream is not up yet
when the dive starts. When the first open or a read fails, the source retries with
exponential backoff (:class:`Backoff`) for up to ``give_up`` seconds, and reports each gap
(:class:`StreamGap`: when it was lost, when it came back, how many attempts) to ``on_gap``
(the journal records it) and the ``robochat`` logger. While the stream is down no frame
arrives, so nothing the camera would show is counted; when it returns, its frames carry the
wall time again, the gap shows as a jump, and a gesture that was being drawn ends.
"""

from __future__ import annotations

import collections
import logging
import shutil
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import cv2

from robochat.errors import SourceError
from robochat.vision.decoder import AvCapture, stream_options, use_pyav
from robochat.vision.gaps import Backoff, StreamGap
from robochat.vision.sources import FolderSource, Frame, Source, VideoSource, quiet_opencv
from robochat.vision.urls import (
    BLUEROV2_PORT,
    GST_ELEMENTS,
    SDP_OPTIONS,
    URL_SCHEMES,
    RtpAddress,
    ffmpeg_options,
    parse_rtp,
    rtp_sdp,
    stream_kind,
)  # fmt: skip

__all__ = [
    "BLUEROV2_PORT", "GST_ELEMENTS", "URL_SCHEMES", "Backoff", "LiveSource", "RtpAddress", "StreamGap",
    "open_source", "parse_rtp", "rtp_sdp", "stream_kind",
]  # fmt: skip

_log = logging.getLogger(__name__)

# Bounds on OpenCV's FFmpeg backend: without them, opening an unreachable RTSP camera can
# hang for minutes, and a stalled stream blocks read() for ever.
OPEN_TIMEOUT_MS = 10_000
READ_TIMEOUT_MS = 5_000
_OPEN_LOCK = threading.Lock()  # FFmpeg's options travel in the environment (.rtp): one open at a time


_END = object()  # the reader thread's last item
NETWORK_KINDS = ("url", "rtp", "sdp")  # worth retrying: a stream not up yet may come up


class LiveSource(Source):
    """A camera index, stream URL, RTP port, SDP file or GStreamer pipeline, on wall time; see
    the module docstring. ``kind`` is :func:`stream_kind`'s (``"sdp"`` for an SDP file; None
    for a camera index). Opening blocks until the stream is reached or ``backoff.give_up``
    seconds have passed (a network stream only; a camera or pipeline is tried once).

    ``open_timeout`` and ``read_timeout`` (s) bound one attempt to open and one read (a read
    that gets nothing for that long counts as a drop). ``clock`` and ``sleep`` are injectable
    so that the reconnection can be tested;
    ``threaded=False`` reads in the consumer's thread (no frame is ever dropped, and a slow
    consumer lets the network buffers overflow instead). ``decoder``: see :mod:`.decoder`.
    """

    live = True
    queue = 8  # frames waiting for the consumer before the oldest is dropped (~0.3 s at 30 fps)

    def __init__(
        self,
        target: int | str,
        *,
        kind: str | None = None,
        backoff: Backoff | None = None,
        on_gap: Callable[[StreamGap], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], object] | None = None,
        threaded: bool = True,
        open_timeout: float = OPEN_TIMEOUT_MS / 1000,
        read_timeout: float = READ_TIMEOUT_MS / 1000,
        decoder: str = "auto",
    ) -> None:
        self.target = target
        self.open_timeout, self.read_timeout = open_timeout, read_timeout
        self.backoff = backoff or Backoff()
        self._listeners: list[Callable[[StreamGap], None]] = [on_gap] if on_gap is not None else []
        self._stop = threading.Event()
        self.clock, self.sleep = clock, sleep or self._stop.wait
        self.kind = kind if kind is not None else (stream_kind(target) if isinstance(target, str) else None)
        self.name = f"camera {target}" if isinstance(target, int) else str(target)
        self.decoded_by = "pyav" if self.kind in NETWORK_KINDS and use_pyav(decoder) else "opencv"
        self.gaps: list[StreamGap] = []
        self.dropped = 0  # frames dropped because the consumer fell behind
        self.threaded = threaded
        self._items: collections.deque[object] = collections.deque()
        self._ready = threading.Condition()
        self._reader: threading.Thread | None = None
        self._released = threading.Lock()
        self._tmp: Path | None = None
        self._spec: int | str = self._capture_spec()
        try:
            self._cap: cv2.VideoCapture | AvCapture = self._first_open()
        except BaseException:
            self._remove_tmp()
            raise
        native = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.fps = native if 0 < native < 1000 else 30.0
        self.size = (int(self._cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(self._cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
        self.frame_count = None

    # -- opening ---------------------------------------------------------------------------
    def _capture_spec(self) -> int | str:
        """What OpenCV opens: the target itself, or for RTP a session description written here."""
        if self.kind != "rtp":
            return self.target
        addr = parse_rtp(str(self.target))
        self._tmp = Path(tempfile.mkdtemp(prefix="robochat-rtp-"))
        path = self._tmp / f"udp-{addr.port}.sdp"
        path.write_text(rtp_sdp(addr), encoding="ascii")
        return str(path)

    def _open(self) -> cv2.VideoCapture | AvCapture:
        if self.decoded_by == "pyav":
            opts = stream_options(str(self._spec), sdp=self.kind != "url")
            return AvCapture(str(self._spec), options=opts, timeout=(self.open_timeout, self.read_timeout), live=True)
        if self.kind == "gstreamer":
            return cv2.VideoCapture(self._spec, cv2.CAP_GSTREAMER)
        if self.kind in NETWORK_KINDS:
            params = [
                cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, round(self.open_timeout * 1000),
                cv2.CAP_PROP_READ_TIMEOUT_MSEC, round(self.read_timeout * 1000),
            ]  # fmt: skip
            with _OPEN_LOCK:
                if self.kind == "url":
                    cap = cv2.VideoCapture(self._spec, cv2.CAP_ANY, params)
                else:
                    with ffmpeg_options(SDP_OPTIONS):
                        cap = cv2.VideoCapture(self._spec, cv2.CAP_FFMPEG, params)
            if cap.isOpened() and cap.get(cv2.CAP_PROP_FRAME_WIDTH) <= 0:
                # The open timeout cut FFmpeg's probe short (no keyframe yet): not a stream yet.
                cap.release()
                return cv2.VideoCapture()
            return cap
        return cv2.VideoCapture(self._spec)

    def _first_open(self) -> cv2.VideoCapture | AvCapture:
        """Open; a network stream that is not up yet is retried with the backoff."""
        start = self.clock()
        cap = self._open()
        attempts = 1
        if cap.isOpened():
            return cap
        cap.release()
        retry = self.kind in NETWORK_KINDS and self.backoff.give_up > 0
        if retry:
            _log.warning("%s: %s; retrying for up to %g s", self.name, self._why_not(), self.backoff.give_up)
            for delay in self.backoff.delays():
                if self.clock() - start + delay >= self.backoff.give_up:
                    break
                self.sleep(delay)
                attempts += 1
                cap = self._open()
                if cap.isOpened():
                    _log.warning("%s: reached after %.1f s (%d attempts)", self.name, self.clock() - start, attempts)
                    return cap
                cap.release()
        tried = f" (kept trying for {self.clock() - start:.0f} s, {attempts} attempts)" if retry else ""
        raise SourceError(f"{self.name}: {self._why_not()}{tried}")

    def _why_not(self) -> str:
        if self.kind == "gstreamer" and not cv2.videoio_registry.hasBackend(cv2.CAP_GSTREAMER):
            return (
                "this OpenCV build has no GStreamer support (see cv2.getBuildInformation()); for a BlueROV2's "
                "camera use udp://:5600 (RTP/H.264 over UDP) or an rtsp:// URL instead"
            )
        if self.kind == "url":
            return "cannot open the stream (unreachable, refused, or a format OpenCV's FFmpeg cannot read)"
        if self.kind == "rtp":
            addr = parse_rtp(str(self.target))
            return (
                f"no RTP/H.264 stream arrived on UDP port {addr.port} within {self.open_timeout:g} s "
                "(is the camera streaming to this computer's address and port?)"
            )
        if self.kind == "sdp":
            return "cannot open the stream this SDP file describes (no packets, or a payload FFmpeg cannot read)"
        if self.kind == "gstreamer":
            return "GStreamer cannot run this pipeline (end it with `! appsink`; try it with gst-launch-1.0)"
        return "cannot open (no such device, or it is busy)"

    # -- reading ---------------------------------------------------------------------------
    def __iter__(self) -> Iterator[Frame]:
        if self.threaded:
            self._reader = threading.Thread(target=self._read_all, daemon=True, name=f"reader {self.name}")
            self._reader.start()
            items: Iterator[object] = self._queued()
        else:
            items = self._frames()
        for item in items:
            if isinstance(item, Frame):
                yield item
            elif isinstance(item, StreamGap):
                self._report(item)
            elif isinstance(item, SourceError):
                raise item

    def _frames(self) -> Iterator[Frame | StreamGap]:
        """Frames as they are read, and a gap after each drop (in the reader thread)."""
        t0 = self.clock()
        index = 0
        last = 0.0
        gaps = 0
        while not self._stop.is_set():
            ok, image = self._cap.read()
            if ok and image is not None:
                last = self.clock() - t0
                yield Frame.of(index, last, image)
                index += 1
                continue
            if self._stop.is_set():
                return
            if self.backoff.give_up <= 0:
                if index == 0 and not gaps:
                    raise SourceError(f"{self.name}: opened, but delivers no frames")
                return
            gap = self._reconnect(last, t0)
            gaps += 1
            yield gap
            if not gap.resumed:
                return

    def _read_all(self) -> None:
        try:
            for item in self._frames():
                self._put(item)
        except SourceError as exc:
            self._put(exc)
        except Exception as exc:  # pragma: no cover - OpenCV failing inside read()
            self._put(SourceError(f"{self.name}: reading failed ({type(exc).__name__}: {exc})"))
        finally:
            self._put(_END)
            self._release()

    def _put(self, item: object) -> None:
        with self._ready:
            if isinstance(item, Frame) and sum(isinstance(i, Frame) for i in self._items) >= self.queue:
                oldest = next(i for i in self._items if isinstance(i, Frame))
                self._items.remove(oldest)
                self.dropped += 1
                if self.dropped in (1, 10, 100) or self.dropped % 1000 == 0:
                    _log.warning("%s: %d frame(s) dropped so far (processing is slower than the stream)",
                                 self.name, self.dropped)  # fmt: skip
            self._items.append(item)
            self._ready.notify()

    def _queued(self) -> Iterator[object]:
        while True:
            with self._ready:
                while not self._items:
                    self._ready.wait(0.5)
                item = self._items.popleft()
            if item is _END:
                return
            yield item

    def _reconnect(self, last: float, t0: float) -> StreamGap:
        """Reopen with backoff after the frame at ``last``: the gap, resumed or given up."""
        _log.warning("%s: no frames after %.2f s; reconnecting", self.name, last)
        self._cap.release()
        attempts = 0
        reason = f"no frame (the stream ended, or sent nothing for {self.read_timeout:g} s)"
        for delay in self.backoff.delays():
            if self._stop.is_set() or self.clock() - t0 - last >= self.backoff.give_up:
                break
            self.sleep(delay)
            attempts += 1
            cap = self._open()
            if cap.isOpened():
                self._cap = cap
                now = self.clock() - t0
                return StreamGap(now, last, now - last, attempts, True, self.name, reason)
            cap.release()
        self._cap = cv2.VideoCapture()
        waited = self.clock() - t0 - last
        return StreamGap(last, last, waited, attempts, False, self.name, reason)

    def subscribe(self, listener: Callable[[StreamGap], None]) -> None:
        """Call ``listener`` with each gap, as it ends (the journal, the CLI), in the thread
        that iterates over the source."""
        self._listeners.append(listener)

    def _report(self, gap: StreamGap) -> None:
        self.gaps.append(gap)
        (_log.warning if gap.resumed else _log.error)("%s", gap.describe())
        for listener in self._listeners:
            listener(gap)

    def _release(self) -> None:
        if self._released.acquire(blocking=False):
            self._cap.release()
            self._remove_tmp()

    def _remove_tmp(self) -> None:
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)

    def close(self) -> None:
        """Stop reading and release the stream. A read blocked on a stalled stream returns
        within the read timeout (5 s); close waits 1 s for it and leaves the rest to the
        reader thread, which releases the stream itself."""
        if self.dropped and not self._stop.is_set():
            _log.warning("%s: %d frame(s) dropped in all (processing was slower than the stream)", self.name,
                         self.dropped)  # fmt: skip
        self._stop.set()
        reader = self._reader
        if reader is not None and reader.is_alive():
            reader.join(1.0)
            if reader.is_alive():
                return
        self._release()


def _is_bag(path: Path) -> bool:
    return (path.is_dir() and (path / "metadata.yaml").is_file()) or (
        path.is_file() and path.suffix.lower() in (".db3", ".mcap")
    )


def open_source(
    spec: str | Path | int,
    *,
    fps: float | None = None,
    backoff: Backoff | None = None,
    on_gap: Callable[[StreamGap], None] | None = None,
    topic: str | None = None,
    decoder: str = "auto",
) -> Source:
    """The source a spec names:

    * a video file (``file://`` URL too) or a folder of images (at ``fps``, default 15), on
      their frames' clock;
    * a recorded ROS 2 bag (a folder with ``metadata.yaml``, a ``.db3`` or ``.mcap`` file) and
      its image ``topic`` (:mod:`robochat.vision.rosbag`, the ``rosbag`` extra), on its stamps;
    * live, on wall time: a camera index; RTP/H.264 over UDP (``udp://:5600``,
      ``rtp://0.0.0.0:5600``, ``bluerov2``: BlueOS's default); an SDP file; another stream
      URL (``rtsp://``, ``http(s)://`` ..., given to OpenCV untouched); a GStreamer pipeline.
      Live ones reconnect with ``backoff`` when they drop (and wait for a network stream that
      is not up yet), reporting each gap to ``on_gap``. ``decoder``: see :mod:`.decoder`.
    """
    quiet_opencv()
    if isinstance(spec, int) or (isinstance(spec, str) and spec.strip().isdigit()):
        if topic is not None:
            raise SourceError(f"{spec}: --topic is for a recorded ROS 2 bag, and this is a camera index")
        return LiveSource(int(spec), backoff=backoff, on_gap=on_gap)
    if isinstance(spec, str) and not Path(spec).exists():
        kind = stream_kind(spec)
        if kind == "url" and spec.strip().lower().startswith("file://"):
            return VideoSource(spec.strip(), fps, decoder=decoder)
        if kind is not None:
            if topic is not None:
                raise SourceError(f"{spec}: --topic is for a recorded ROS 2 bag, and this is a live stream")
            return LiveSource(spec.strip(), kind=kind, backoff=backoff, on_gap=on_gap, decoder=decoder)
    path = Path(spec)
    if _is_bag(path) or topic is not None:
        from robochat.vision.rosbag import BagSource

        return BagSource(path, topic, fps=fps)
    if path.is_dir():
        return FolderSource(path, fps)
    if not path.exists():
        raise SourceError(
            f"{path}: no such file or folder (expected a video, an image folder, a ROS 2 bag, a camera index, "
            "a stream URL such as udp://:5600 or rtsp://host:8554/cam, or a GStreamer pipeline)"
        )
    if path.suffix.lower() == ".sdp":
        return LiveSource(str(path), kind="sdp", backoff=backoff, on_gap=on_gap, decoder=decoder)
    return VideoSource(path, fps, decoder=decoder)
