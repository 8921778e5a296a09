"""Frame sources: a video file, a folder of images, a camera or a stream, each with its own clock.

Every frame carries its source time ``t`` (s): for a video or an image folder the frame index
divided by the frame rate (so a run is the same on any machine, however fast it is
processed), for a camera or a network stream (:mod:`robochat.vision.streams`) the wall time
since it opened, for a recorded ROS 2 bag (:mod:`robochat.vision.rosbag`) the recording's
stamps. Everything downstream runs on this clock. A missing or unreadable source is a
:class:`SourceError` (exit code 2). :func:`robochat.vision.open_source` picks the source for a spec.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from urllib.parse import unquote, urlparse

import cv2
import numpy as np

from robochat.errors import SourceError
from robochat.vision.decoder import AvCapture, Picture, use_pyav

__all__ = ["IMAGE_SUFFIXES", "FolderSource", "Frame", "Source", "VideoSource", "quiet_opencv", "read_image"]


def quiet_opencv() -> None:
    """Our SourceError says what went wrong; OpenCV's own warnings, and FFmpeg's lines about a
    refused connection, would only repeat it (``robochat -v``, debug logging, keeps FFmpeg's)."""
    try:
        cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)
    except AttributeError:  # pragma: no cover - builds without the logging module
        pass
    if not logging.getLogger("robochat").isEnabledFor(logging.DEBUG):
        os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")  # AV_LOG_QUIET, read when FFmpeg starts


IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")


class Frame:
    """One frame at source time ``t`` (s): ``image`` (H, W, 3) BGR uint8 and ``grey`` (H, W)
    uint8. A decoder that hands the grey image itself (PyAV's luma plane,
    :mod:`robochat.vision.decoder`) gives ``bgr``, called the first time ``image`` is read;
    otherwise ``grey`` is converted from ``image`` the first time it is read. ``pixels`` is
    what the marker detector reads: the grey image when the decoder gave it, else the BGR one
    (the detector converts only what it reads)."""

    __slots__ = ("_bgr", "_grey", "_image", "index", "t")

    def __init__(
        self,
        index: int,
        t: float,
        image: np.ndarray | None = None,
        *,
        grey: np.ndarray | None = None,
        bgr: Callable[[], np.ndarray] | None = None,
    ) -> None:
        if image is None and bgr is None:
            raise ValueError("a Frame needs its image, or a way to convert to it (bgr)")
        self.index, self.t = index, t
        self._image, self._grey, self._bgr = image, grey, bgr

    @classmethod
    def of(cls, index: int, t: float, decoded: np.ndarray | Picture) -> Frame:
        """A frame from what a capture's ``read`` gave: OpenCV's BGR image, or PyAV's picture."""
        if isinstance(decoded, Picture):
            return cls(index, t, grey=decoded.grey, bgr=decoded.bgr)
        return cls(index, t, decoded)

    @property
    def image(self) -> np.ndarray:
        if self._image is None:
            assert self._bgr is not None
            self._image, self._bgr = self._bgr(), None
        return self._image

    @property
    def grey(self) -> np.ndarray:
        if self._grey is None:
            img = self.image
            self._grey = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) if img.ndim == 3 else img
        return self._grey

    @property
    def pixels(self) -> np.ndarray:
        return self._grey if self._grey is not None else self.image

    def __repr__(self) -> str:
        return f"Frame(index={self.index}, t={self.t:.4f})"


class Source:
    """An iterable of :class:`Frame`. ``fps`` is the nominal rate, ``live`` is True for cameras."""

    name: str = "source"
    fps: float = 30.0
    live: bool = False
    size: tuple[int, int] = (0, 0)
    frame_count: int | None = None  # None when unknown (cameras)

    def __iter__(self) -> Iterator[Frame]:  # pragma: no cover - interface
        raise NotImplementedError

    def close(self) -> None:
        """Release the device or file."""

    @property
    def frame_interval(self) -> float:
        return 1.0 / self.fps if self.fps > 0 else 0.0


class VideoSource(Source):
    """A video file, or a ``file://`` URL, on its frames' clock. ``decoder`` (one of
    :data:`~robochat.vision.decoder.DECODERS`): PyAV when installed (``auto``), falling back
    to OpenCV for a file PyAV cannot open; ``decoded_by`` says which one reads it."""

    def __init__(self, path: Path | str, fps: float | None = None, *, decoder: str = "auto") -> None:
        self.name = str(path)
        local = Path(unquote(urlparse(path).path)) if isinstance(path, str) else path
        if not local.is_file():
            raise SourceError(f"{path}: no such video file")
        self._cap: cv2.VideoCapture | AvCapture = cv2.VideoCapture()
        if use_pyav(decoder):
            self._cap = AvCapture(str(local))
            if not self._cap.isOpened() and decoder == "pyav":
                raise SourceError(f"{path}: cannot open as a video with PyAV ({self._cap.error})")
        self.decoded_by = "pyav" if self._cap.isOpened() else "opencv"
        if not self._cap.isOpened():
            self._cap = cv2.VideoCapture(str(path))
        if not self._cap.isOpened():
            raise SourceError(f"{path}: cannot open as a video (corrupt, or not a format OpenCV reads)")
        ok, first = self._cap.read()
        if not ok or first is None:
            self._cap.release()
            raise SourceError(f"{path}: no frame can be decoded (corrupt or empty video)")
        self._first: Frame | None = Frame.of(0, 0.0, first)
        native = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.fps = float(fps) if fps else (native if 0 < native < 1000 else 30.0)
        self.size = (int(self._first.pixels.shape[1]), int(self._first.pixels.shape[0]))
        count = int(self._cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        self.frame_count = count if count > 0 else None

    def __iter__(self) -> Iterator[Frame]:
        index = 0
        if self._first is not None:
            yield self._first
            self._first = None
            index = 1
        while True:
            ok, image = self._cap.read()
            if not ok or image is None:
                return
            yield Frame.of(index, index / self.fps, image)
            index += 1

    def close(self) -> None:
        self._cap.release()


def read_image(path: str | Path) -> np.ndarray:
    """An image file as BGR uint8; a :class:`SourceError` when it cannot be decoded, including
    a header that claims more pixels than OpenCV will allocate (it raises ``cv2.error``)."""
    try:
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    except cv2.error as exc:
        why = "its header claims too many pixels" if "PIXELS" in str(exc) else "the decoder failed"
        raise SourceError(f"{path}: cannot read as an image ({why})") from None
    if image is None:
        raise SourceError(f"{path}: cannot read as an image (corrupt or unsupported)")
    return image


class FolderSource(Source):
    def __init__(self, path: Path, fps: float | None = None) -> None:
        self.name = str(path)
        self.fps = float(fps) if fps else 15.0
        self._files = sorted(p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not self._files:
            raise SourceError(f"{path}: no images ({', '.join(IMAGE_SUFFIXES)}) in this folder")
        self.frame_count = len(self._files)
        first = self._read(self._files[0])
        self.size = (int(first.shape[1]), int(first.shape[0]))

    @staticmethod
    def _read(p: Path) -> np.ndarray:
        return read_image(p)

    def __iter__(self) -> Iterator[Frame]:
        for index, p in enumerate(self._files):
            yield Frame(index, index / self.fps, self._read(p))


def __getattr__(name: str) -> object:
    """``robochat.vision.sources.open_source`` moved to :mod:`robochat.vision.streams` (it opens
    live streams too, and this module is the one they build on); the old name still works. It is
    looked up by name on first use, not imported: the streams build on this module, and no
    arrow points back (tests/test_import_graph.py)."""
    if name == "open_source":
        import importlib
        import warnings

        warnings.warn(
            "robochat.vision.sources.open_source moved: import it from robochat.vision (or robochat.vision.streams)",
            DeprecationWarning,
            stacklevel=2,
        )
        return importlib.import_module("robochat.vision.streams").open_source
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
