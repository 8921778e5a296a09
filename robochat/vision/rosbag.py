"""Recorded dives: a ROS 2 bag's image topic as a source, on the recording's clock.

Underwater recordings are often ROS 2 bags (rosbag2: a folder with ``metadata.yaml`` and a
sqlite3 ``.db3`` or an ``.mcap`` file). :class:`BagSource` reads one topic of type
``sensor_msgs/msg/Image`` (raw pixels: ``bgr8``, ``rgb8``, ``mono8``, ``mono16``, ``bgra8``,
``rgba8``, ``8UC1``, ``8UC3``, ``yuv422``/``uyvy``, ``yuv422_yuy2``/``yuyv``, the 8-bit Bayer
patterns) or ``sensor_msgs/msg/CompressedImage`` (JPEG, PNG) through the pure-Python
``rosbags`` package (the ``rosbag`` extra: ``pip install 'robochat[rosbag]'``). Each frame's
time ``t`` is when the bag recorded the message, in seconds since the topic's first message,
so a run is the same on any machine, like a video's. A frame that cannot be decoded is
skipped with a warning (counted in ``skipped``); a bag that cannot be read, a topic that is
not in it or not an image is a :class:`SourceError` naming the bag, the topic and what was
expected.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from robochat.errors import SourceError
from robochat.vision.sources import Frame, Source

__all__ = ["COMPRESSED", "IMAGE", "IMAGE_TYPES", "BagSource", "decode_image"]

_log = logging.getLogger(__name__)

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
IMAGE_TYPES = (IMAGE, COMPRESSED)
_CONVERT = {
    "rgb8": (3, cv2.COLOR_RGB2BGR), "bgr8": (3, None), "8UC3": (3, None),
    "rgba8": (4, cv2.COLOR_RGBA2BGR), "bgra8": (4, cv2.COLOR_BGRA2BGR),
    "mono8": (1, cv2.COLOR_GRAY2BGR), "8UC1": (1, cv2.COLOR_GRAY2BGR),
    "yuv422": (2, cv2.COLOR_YUV2BGR_UYVY), "uyvy": (2, cv2.COLOR_YUV2BGR_UYVY),
    "yuv422_yuy2": (2, cv2.COLOR_YUV2BGR_YUY2), "yuyv": (2, cv2.COLOR_YUV2BGR_YUY2),
    "bayer_rggb8": (1, cv2.COLOR_BayerRG2BGR), "bayer_bggr8": (1, cv2.COLOR_BayerBG2BGR),
    "bayer_gbrg8": (1, cv2.COLOR_BayerGB2BGR), "bayer_grbg8": (1, cv2.COLOR_BayerGR2BGR),
}  # fmt: skip
MAX_PIXELS = 8192 * 8192  # a header claiming more is refused, not allocated


def decode_image(msg: Any, msgtype: str) -> np.ndarray:
    """A deserialized Image or CompressedImage as BGR uint8 (h, w, 3); ValueError saying why not."""
    if msgtype == COMPRESSED:
        data = np.asarray(msg.data, dtype=np.uint8)
        image = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
        if image is None:
            raise ValueError(f"cannot decode the compressed image (format {msg.format!r}; expected JPEG or PNG)")
        return image
    h, w, enc = int(msg.height), int(msg.width), str(msg.encoding)
    if h <= 0 or w <= 0 or h * w > MAX_PIXELS:
        raise ValueError(f"{w}x{h} pixels (expected 1 to {MAX_PIXELS} pixels)")
    data = np.asarray(msg.data, dtype=np.uint8)
    if enc in ("mono16", "16UC1"):
        if data.size < h * int(msg.step) or int(msg.step) < 2 * w:
            raise ValueError(f"{data.size} bytes for a {w}x{h} {enc} image with step {msg.step}")
        rows = data[: h * int(msg.step)].reshape(h, int(msg.step))[:, : 2 * w]
        wide = rows.copy().view(">u2" if msg.is_bigendian else "<u2")
        return cv2.cvtColor((wide >> 8).astype(np.uint8), cv2.COLOR_GRAY2BGR)
    if enc not in _CONVERT:
        known = ", ".join([*_CONVERT, "mono16"])
        raise ValueError(f"encoding {enc!r} is not one RoboChat reads (expected one of {known})")
    channels, code = _CONVERT[enc]
    step = int(msg.step)
    if step < w * channels or data.size < h * step:
        raise ValueError(f"{data.size} bytes for a {w}x{h} {enc} image with step {step}")
    pixels = data[: h * step].reshape(h, step)[:, : w * channels].reshape(h, w, channels)
    if code is None:
        return np.ascontiguousarray(pixels)
    return cv2.cvtColor(pixels if channels > 1 else pixels[..., 0], code)


class BagSource(Source):
    """One image topic of a ROS 2 bag; see the module docstring. ``fps`` is the nominal rate
    (for the annotated video; default: the topic's mean rate); times come from the bag."""

    def __init__(self, path: str | Path, topic: str | None, *, fps: float | None = None) -> None:
        self.path = Path(path)
        self.topic = topic
        self.skipped = 0
        try:
            from rosbags.highlevel import AnyReader
            from rosbags.typesys import Stores, get_typestore
        except ImportError:
            raise SourceError(
                f"{path}: reading a ROS 2 bag needs the rosbag extra: pip install 'robochat[rosbag]' "
                "(or pip install rosbags)"
            ) from None
        if not self.path.exists():
            raise SourceError(f"{path}: no such ROS 2 bag (expected a bag folder with metadata.yaml, or a .mcap file)")
        try:
            self._reader = AnyReader([self.path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
            self._reader.open()
        except Exception as exc:  # rosbags raises its own error types, and OSError, on a broken bag
            raise SourceError(f"{path}: cannot read as a ROS 2 bag ({exc})") from None
        images = sorted(f"{c.topic} ({c.msgtype})" for c in self._reader.connections if c.msgtype in IMAGE_TYPES)
        offer = f"its image topics: {', '.join(images)}" if images else "it has no Image or CompressedImage topic"
        if topic is None:
            self.close()
            raise SourceError(f"{path}: a ROS 2 bag: choose the camera's topic with --topic ({offer})")
        conns = [c for c in self._reader.connections if c.topic == topic]
        if not conns:
            self.close()
            raise SourceError(f"{path}: no topic {topic!r} in this bag ({offer})")
        if conns[0].msgtype not in IMAGE_TYPES:
            self.close()
            raise SourceError(
                f"{path}: topic {topic!r} is {conns[0].msgtype}, not an image "
                f"(expected {IMAGE} or {COMPRESSED}; {offer})"
            )
        self._conns = conns
        self.name = f"{path} {topic}"
        self.frame_count = sum(int(c.msgcount) for c in conns) or None
        first = next(self._decoded(), None)
        if first is None:
            self.close()
            raise SourceError(f"{path}: topic {topic!r} holds no image that can be decoded")
        self.size = (int(first.image.shape[1]), int(first.image.shape[0]))
        span = self._span()
        n = self.frame_count or 1
        self.fps = float(fps) if fps else ((n - 1) / span if n > 1 and span > 0 else 30.0)

    def _span(self) -> float:
        stamps = [t for _, t, _ in self._reader.messages(connections=self._conns)]
        return (max(stamps) - min(stamps)) / 1e9 if stamps else 0.0

    def _decoded(self) -> Iterator[Frame]:
        t0: int | None = None
        index = 0
        try:
            for k, (conn, stamp, raw) in enumerate(self._reader.messages(connections=self._conns)):
                t0 = stamp if t0 is None else t0
                t = (stamp - t0) / 1e9
                try:
                    image = decode_image(self._reader.deserialize(raw, conn.msgtype), conn.msgtype)
                except Exception as exc:  # a message that does not deserialize or decode: skipped, said
                    self.skipped += 1
                    _log.warning("%s: message %d at %.2f s skipped: %s", self.name, k, t, exc)
                    continue
                yield Frame(index, t, image)
                index += 1
        except Exception as exc:  # the bag's storage itself failed part way (a truncated file)
            raise SourceError(f"{self.name}: the bag cannot be read past frame {index} ({exc})") from None

    def __iter__(self) -> Iterator[Frame]:
        return self._decoded()

    def close(self) -> None:
        reader = getattr(self, "_reader", None)
        if reader is not None:
            reader.close()
            self._reader = None  # type: ignore[assignment]
