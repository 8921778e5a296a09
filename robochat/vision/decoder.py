"""Decoding video with PyAV (FFmpeg): the luma plane as the grey image, BGR only when asked.

OpenCV's ``VideoCapture.read`` converts every decoded frame to BGR (about a third of the time
of a 1080p H.264 frame), and the marker detector converts it back to grey. PyAV hands the
decoded YUV frame itself: its luma (Y) plane *is* the grey image, so :class:`AvCapture` gives
that, scaled to full range (video's Y runs 16-235), and converts to BGR only for whoever asks
(the annotated video). The decoder also runs on FFmpeg's threads: frame threads for a file,
slice threads for a live stream (frame threads would hold back a frame per thread).

:class:`AvCapture` has the slice of ``cv2.VideoCapture``'s interface the sources use
(``isOpened``, ``read``, ``get``, ``release``), so :class:`~robochat.vision.sources.VideoSource`
and :class:`~robochat.vision.streams.LiveSource` run on either. PyAV is the ``video`` extra
(``pip install 'robochat[video]'``); without it, or with ``decoder="opencv"``, OpenCV decodes.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from robochat.errors import SourceError
from robochat.vision.urls import SDP_OPTIONS

__all__ = ["DECODERS", "AvCapture", "Picture", "have_pyav", "stream_options", "use_pyav"]

DECODERS: tuple[str, ...] = ("auto", "pyav", "opencv")
"""What a source decodes with: ``auto`` (PyAV when installed, else OpenCV), or one of them."""

# 8-bit formats whose first plane is the luma; the "j" ones (JPEG) are full range already.
_LUMA_FORMATS = frozenset({
    "yuv420p", "yuv422p", "yuv444p", "yuv411p", "yuv440p", "nv12", "nv21", "nv16",
    "yuvj420p", "yuvj422p", "yuvj444p", "yuvj411p", "yuvj440p", "gray",
})  # fmt: skip
_FULL_RANGE = 2  # AVCOL_RANGE_JPEG
# Video range Y (16..235) to full range (0..255), as OpenCV's BGR and then grey would give it.
_ALPHA, _BETA = 255.0 / 219.0, -16.0 * 255.0 / 219.0


def have_pyav() -> bool:
    """Whether PyAV (the ``video`` extra) is installed."""
    return importlib.util.find_spec("av") is not None


def use_pyav(decoder: str) -> bool:
    """Whether ``decoder`` (one of :data:`DECODERS`) means PyAV here; a :class:`SourceError`
    for an unknown name, or ``pyav`` without PyAV installed."""
    if decoder not in DECODERS:
        raise SourceError(f"unknown decoder {decoder!r}; expected one of {', '.join(DECODERS)}")
    if decoder == "pyav" and not have_pyav():
        raise SourceError("the pyav decoder needs PyAV: pip install 'robochat[video]' (or decoder='opencv')")
    return decoder == "pyav" or (decoder == "auto" and have_pyav())


def stream_options(spec: str, sdp: bool) -> dict[str, str]:
    """FFmpeg's input options for a live stream, as OpenCV's reader sets them: an SDP file's
    protocol whitelist and buffers (:data:`~robochat.vision.urls.SDP_OPTIONS`), RTSP over TCP
    (so a lossy tether does not corrupt frames); nothing for other URLs."""
    if sdp:
        return dict(kv.split(";", 1) for kv in SDP_OPTIONS.split("|"))
    return {"rtsp_transport": "tcp"} if spec.strip().lower().startswith(("rtsp://", "rtsps://")) else {}


@dataclass(frozen=True, eq=False)
class Picture:
    """One decoded frame: ``grey`` (H, W) uint8, full range (None when the format has no luma
    plane), and ``bgr()``, the (H, W, 3) BGR image, converted when called."""

    grey: np.ndarray | None
    bgr: Callable[[], np.ndarray]


def _luma(frame: Any) -> np.ndarray | None:
    """The frame's Y plane (H, W) uint8 at full range, or None when it has none."""
    name = frame.format.name
    if name not in _LUMA_FORMATS:
        return None
    plane = frame.planes[0]
    y = np.frombuffer(plane, np.uint8).reshape(plane.height, plane.line_size)[: frame.height, : frame.width]
    if name == "gray" or name.startswith("yuvj") or frame.color_range == _FULL_RANGE:
        return np.ascontiguousarray(y)  # the decoder reuses its buffers: a copy of our own
    return cv2.convertScaleAbs(y, alpha=_ALPHA, beta=_BETA)


def _bgr(frame: Any) -> Callable[[], np.ndarray]:
    return lambda: frame.to_ndarray(format="bgr24")


class AvCapture:
    """A file, URL or SDP file read with PyAV; see the module docstring.

    ``options``: FFmpeg's options for the input (e.g. the protocol whitelist an SDP file
    needs); ``timeout``: (open, read) seconds, None for none (a file); ``live``: slice threads
    instead of frame threads. Opening decodes the first frame (as OpenCV's probe does), so a
    stream that is reachable but sends nothing decodable within the read timeout is not
    opened. Never raises: a failure leaves ``isOpened()`` False and says why in ``error``.
    """

    def __init__(
        self,
        spec: str,
        *,
        options: dict[str, str] | None = None,
        timeout: tuple[float, float] | None = None,
        live: bool = False,
    ) -> None:
        self.spec = spec
        self.error = ""
        self.bad_packets = 0  # packets the decoder refused (skipped; FFmpeg conceals what follows)
        self._container: Any = None
        self._first: Picture | None = None
        self.fps = 0.0
        self.size = (0, 0)
        self.frame_count = 0
        try:
            import av

            self._av = av
            self._container = av.open(spec, options=options or {}, timeout=timeout)
            if not self._container.streams.video:
                raise SourceError("no video stream")
            stream = self._container.streams.video[0]
            stream.thread_type = "SLICE" if live else "AUTO"
            rate = stream.average_rate or stream.guessed_rate
            self.fps = float(rate) if rate else 0.0
            self.frame_count = int(stream.frames or 0)
            self._frames = self._decode(stream)
            first = self._next()
            if first is None:
                raise SourceError(self.error or "no frame could be decoded")
            self._first = first
        except Exception as exc:  # noqa: BLE001 - FFmpeg's errors are many; each means "not opened"
            self.error = self.error or f"{type(exc).__name__}: {exc}"
            self.release()

    def _decode(self, stream: Any) -> Iterator[Any]:
        for packet in self._container.demux(stream):
            try:
                frames = packet.decode()
            except self._av.error.InvalidDataError:
                self.bad_packets += 1
                continue
            yield from frames

    def _next(self) -> Picture | None:
        try:
            frame = next(self._frames)
        except StopIteration:
            return None
        except Exception as exc:  # noqa: BLE001 - a timeout, a reset connection, a corrupt file: the end
            self.error = f"{type(exc).__name__}: {exc}"
            return None
        if self.size == (0, 0):
            self.size = (int(frame.width), int(frame.height))
        return Picture(_luma(frame), _bgr(frame))

    def isOpened(self) -> bool:  # noqa: N802 - cv2.VideoCapture's name
        return self._container is not None

    def read(self) -> tuple[bool, Picture | None]:
        """The next frame, as ``cv2.VideoCapture.read`` gives it: (False, None) at the end of
        the file, when the stream stops or on an error (then ``error`` says which)."""
        if self._container is None:
            return False, None
        if self._first is not None:
            first, self._first = self._first, None
            return True, first
        pic = self._next()
        return (pic is not None), pic

    def get(self, prop: int) -> float:
        """``CAP_PROP_FPS``, ``CAP_PROP_FRAME_WIDTH``, ``_HEIGHT`` and ``_COUNT``; else 0."""
        return float({
            cv2.CAP_PROP_FPS: self.fps,
            cv2.CAP_PROP_FRAME_WIDTH: self.size[0],
            cv2.CAP_PROP_FRAME_HEIGHT: self.size[1],
            cv2.CAP_PROP_FRAME_COUNT: self.frame_count,
        }.get(prop, 0.0))  # fmt: skip

    def release(self) -> None:
        container, self._container = self._container, None
        self._first = None
        if container is not None:
            try:
                container.close()
            except Exception:  # noqa: BLE001, S110 - closing a broken stream: nothing more to do
                pass
