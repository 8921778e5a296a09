"""Source specs: which kind of stream a spec names; RTP/H.264 over UDP's address and description.

BlueOS streams the camera as RTP/H.264 to the topside's UDP port 5600. RTP carries no
description of itself (payload type 96 is "dynamic": it means what a session description says),
so RoboChat writes one (SDP, RFC 4566) for the port and has the FFmpeg inside OpenCV's wheel
read it; :class:`robochat.vision.streams.LiveSource` does the reading.
"""

from __future__ import annotations

import contextlib
import ipaddress
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from urllib.parse import urlparse

from robochat.errors import SourceError

__all__ = [
    "BLUEROV2", "BLUEROV2_PORT", "GST_ELEMENTS", "RTP_SCHEMES", "SDP_OPTIONS", "URL_SCHEMES", "RtpAddress",
    "ffmpeg_options", "parse_rtp", "rtp_sdp", "stream_kind",
]  # fmt: skip

BLUEROV2 = "bluerov2"  # the shorthand: BlueOS's default camera stream, udp://0.0.0.0:5600
BLUEROV2_PORT = 5600
URL_SCHEMES = ("rtsp", "rtsps", "rtmp", "rtp", "http", "https", "udp", "tcp", "srt", "file")
# udp:// and rtp:// are read as RTP/H.264 through a generated SDP (what BlueOS and most ROV
# cameras send); FFmpeg alone cannot know what a dynamic payload type 96 holds.
RTP_SCHEMES = ("udp", "rtp")
# Source elements a GStreamer pipeline for a camera or a stream usually starts with.
GST_ELEMENTS = (
    "v4l2src", "udpsrc", "rtspsrc", "tcpclientsrc", "souphttpsrc", "filesrc", "videotestsrc", "appsrc",
    "libcamerasrc", "nvarguscamerasrc", "shmsrc", "uridecodebin", "urisourcebin", "playbin", "ksvideosrc",
    "avfvideosrc", "autovideosrc",
)  # fmt: skip
_URL = re.compile(r"^([A-Za-z][A-Za-z0-9+.-]*)://")
# FFmpeg reads an SDP file only when its protocols are whitelisted (a file that names network
# addresses); OpenCV passes these options through OPENCV_FFMPEG_CAPTURE_OPTIONS ("k;v|k;v").
SDP_OPTIONS = "protocol_whitelist;file,udp,rtp|buffer_size;4194304|reorder_queue_size;64"


def stream_kind(spec: str) -> str | None:
    """``"rtp"`` for ``udp://``/``rtp://`` URLs and ``bluerov2`` (RTP/H.264 over UDP), ``"url"``
    for another URL of :data:`URL_SCHEMES`, ``"gstreamer"`` for a pipeline (it contains ``!``
    or starts with a source element of :data:`GST_ELEMENTS`), else None (a path)."""
    text = spec.strip()
    if text.lower() == BLUEROV2:
        return "rtp"
    m = _URL.match(text)
    if m and m.group(1).lower() in URL_SCHEMES:
        return "rtp" if m.group(1).lower() in RTP_SCHEMES else "url"
    if "!" in text or text.split(" ", 1)[0] in GST_ELEMENTS:
        return "gstreamer"
    return None


@dataclass(frozen=True)
class RtpAddress:
    """Where RTP/H.264 arrives: UDP ``port`` on ``address`` (``0.0.0.0``: every interface; a
    multicast group is joined)."""

    address: str = "0.0.0.0"
    port: int = BLUEROV2_PORT


def parse_rtp(spec: str) -> RtpAddress:
    """``udp://[ADDRESS][:PORT]``, ``rtp://[ADDRESS][:PORT]`` or ``bluerov2`` (port 5600 when
    none is given); a :class:`SourceError` naming what was expected otherwise."""
    text = spec.strip()
    if text.lower() == BLUEROV2:
        return RtpAddress()
    expected = "expected udp://[ADDRESS]:PORT with an IPv4 address, e.g. udp://:5600 or rtp://0.0.0.0:5600"
    url = urlparse(text)
    if url.path not in ("", "/") or url.query or url.fragment or url.username:
        raise SourceError(f"{spec}: {expected} (nothing after the port; for another RTP stream give an SDP file)")
    host = url.netloc.rsplit(":", 1)[0] if ":" in url.netloc else url.netloc
    try:
        port = url.port if url.port is not None else BLUEROV2_PORT
        address = str(ipaddress.IPv4Address(host or "0.0.0.0"))
    except ValueError as exc:
        raise SourceError(f"{spec}: {expected} ({exc})") from None
    if port <= 0:
        raise SourceError(f"{spec}: {expected} (port {port} out of 1-65535)")
    return RtpAddress(address, port)


def rtp_sdp(addr: RtpAddress) -> str:
    """The session description FFmpeg needs to read RTP/H.264 (payload type 96, packetization
    mode 1, 90 kHz clock: GStreamer's ``rtph264pay`` defaults) arriving at ``addr``."""
    return "\r\n".join((
        "v=0", f"o=- 0 0 IN IP4 {addr.address}", "s=RoboChat RTP/H.264", f"c=IN IP4 {addr.address}", "t=0 0",
        f"m=video {addr.port} RTP/AVP 96", "a=rtpmap:96 H264/90000", "a=fmtp:96 packetization-mode=1", "",
    ))  # fmt: skip


@contextlib.contextmanager
def ffmpeg_options(options: str) -> Iterator[None]:
    """OpenCV's FFmpeg options for one open (the user's own, if any, are kept and win)."""
    key = "OPENCV_FFMPEG_CAPTURE_OPTIONS"
    old = os.environ.get(key)
    os.environ[key] = options + (f"|{old}" if old else "")
    try:
        yield
    finally:
        if old is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = old
