"""H.264 clips and RTP over UDP on loopback: a camera that streams the way BlueOS does.

Frames are encoded to H.264 with PyAV (its wheel bundles FFmpeg with libx264) and packetized
into RTP here (RFC 6184: single NAL units and FU-A fragments), paced in real time, to
127.0.0.1 only. Needs PyAV (``pip install av``; in the ``test`` extra).
"""

from __future__ import annotations

import base64
import contextlib
import random
import re
import socket
import struct
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

__all__ = [
    "H264Clip", "Pacer", "RtpSender", "encode_clip", "free_port", "rtp_packets", "sdp", "split_nal_units",
    "test_pattern",
]  # fmt: skip

LOOPBACK = "127.0.0.1"
PAYLOAD_TYPE = 96  # dynamic payload type, as GStreamer's rtph264pay (BlueOS) uses
CLOCK = 90_000  # RTP clock of video (RFC 6184)
MTU = 1400  # payload bytes per RTP packet, below an Ethernet frame with headers
_START = re.compile(b"\x00\x00\x01")


@dataclass(frozen=True)
class H264Clip:
    """Encoded access units (Annex B bytes, one per frame) at ``fps``; the first is an IDR
    with SPS and PPS in front, and so is every ``gop``-th, so the clip loops cleanly."""

    units: tuple[bytes, ...]
    fps: float
    size: tuple[int, int]
    gop: int
    frames: tuple[np.ndarray, ...] = ()  # the BGR frames encoded (kept when asked)

    def nal_units(self, index: int) -> list[bytes]:
        return split_nal_units(self.units[index % len(self.units)])


def test_pattern(index: int, size: tuple[int, int]) -> np.ndarray:
    """A frame that changes every frame (a moving bar over a gradient): BGR uint8 (h, w, 3)."""
    w, h = size
    x = np.linspace(0, 255, w, dtype=np.float32)
    img = np.empty((h, w, 3), np.uint8)
    img[:] = x[None, :, None].astype(np.uint8)
    img[..., 1] = np.uint8((index * 7) % 256)
    bar = (index * 16) % max(w - 32, 1)
    img[:, bar : bar + 32] = 255
    return img


def encode_clip(
    frames: int = 60,
    size: tuple[int, int] = (320, 240),
    fps: float = 30.0,
    gop: int = 30,
    *,
    source: Callable[[int, tuple[int, int]], np.ndarray] = test_pattern,
    keep_frames: bool = False,
) -> H264Clip:
    """Encode ``frames`` frames of ``source(i, size)`` to H.264 (libx264, baseline-like:
    zero latency, no B-frames, an IDR every ``gop`` frames with SPS/PPS repeated)."""
    try:
        import av
    except ImportError as exc:  # pragma: no cover - the test extra has it
        raise ImportError("robochat.vision.loopback needs PyAV: pip install av", name="av") from exc
    w, h = size
    codec = av.CodecContext.create("libx264", "w")
    codec.width, codec.height = w, h
    codec.pix_fmt = "yuv420p"
    rate = Fraction(fps).limit_denominator(1001)
    codec.time_base, codec.framerate = 1 / rate, rate
    codec.gop_size = gop
    codec.options = {
        "preset": "ultrafast", "tune": "zerolatency", "profile": "baseline",
        "x264-params": f"keyint={gop}:min-keyint={gop}:scenecut=0:repeat-headers=1:bframes=0",
    }  # fmt: skip
    units: list[bytes] = []
    kept: list[np.ndarray] = []
    for i in range(frames):
        image = source(i, size)
        if keep_frames:
            kept.append(image)
        vf = av.VideoFrame.from_ndarray(image, format="bgr24").reformat(format="yuv420p")
        vf.pts = i
        for pkt in codec.encode(vf):
            units.append(bytes(pkt))
    for pkt in codec.encode(None):
        units.append(bytes(pkt))
    return H264Clip(tuple(units), float(fps), (w, h), gop, tuple(kept))


def split_nal_units(unit: bytes) -> list[bytes]:
    """The NAL units of an Annex B access unit, start codes removed."""
    starts = [m.end() for m in _START.finditer(unit)]
    out = []
    for k, s in enumerate(starts):
        end = starts[k + 1] - 3 if k + 1 < len(starts) else len(unit)
        nal = unit[s:end].rstrip(b"\x00") if k + 1 < len(starts) else unit[s:end]
        if nal:
            out.append(nal)
    return out


def rtp_packets(nals: Sequence[bytes], seq: int, timestamp: int, ssrc: int, mtu: int = MTU) -> list[bytes]:
    """RTP packets for one access unit (RFC 6184 packetization mode 1: a NAL unit per packet,
    or FU-A fragments of one larger than ``mtu``); the marker bit on the last. ``seq`` is
    the first sequence number (16 bit, wraps)."""
    payloads: list[bytes] = []
    for nal in nals:
        if len(nal) <= mtu:
            payloads.append(nal)
            continue
        indicator = (nal[0] & 0xE0) | 28
        kind = nal[0] & 0x1F
        body = nal[1:]
        chunks = [body[i : i + mtu - 2] for i in range(0, len(body), mtu - 2)]
        for k, chunk in enumerate(chunks):
            fu = kind | (0x80 if k == 0 else 0) | (0x40 if k == len(chunks) - 1 else 0)
            payloads.append(bytes((indicator, fu)) + chunk)
    out = []
    for k, payload in enumerate(payloads):
        marker = 0x80 if k == len(payloads) - 1 else 0
        head = struct.pack("!BBHII", 0x80, marker | PAYLOAD_TYPE, (seq + k) & 0xFFFF, timestamp & 0xFFFFFFFF, ssrc)
        out.append(head + payload)
    return out


def sdp(port: int, clip: H264Clip | None = None, *, control: str | None = None, address: str = LOOPBACK) -> str:
    """The session description of the stream: H.264 as payload type 96 on ``port`` (0 for RTSP)."""
    fmtp = "packetization-mode=1"
    if clip is not None:
        params = [n for n in clip.nal_units(0) if n[0] & 0x1F in (7, 8)]
        if params:
            fmtp += "; sprop-parameter-sets=" + ",".join(base64.b64encode(n).decode() for n in params)
    lines = [
        "v=0", f"o=- 0 0 IN IP4 {address}", "s=RoboChat loopback", f"c=IN IP4 {address}", "t=0 0",
        f"m=video {port} RTP/AVP {PAYLOAD_TYPE}", f"a=rtpmap:{PAYLOAD_TYPE} H264/{CLOCK}",
        f"a=fmtp:{PAYLOAD_TYPE} {fmtp}",
    ]  # fmt: skip
    if control is not None:
        lines.append(f"a=control:{control}")
    return "\r\n".join(lines) + "\r\n"


def free_port(kind: int = socket.SOCK_DGRAM, pair: bool = False) -> int:
    """A port on 127.0.0.1 that is free now (and, with ``pair``, the next one too: RTP's RTCP)."""
    for _ in range(50):
        with socket.socket(socket.AF_INET, kind) as s:
            s.bind((LOOPBACK, 0))
            port = int(s.getsockname()[1])
        if pair and (port % 2 or port >= 65535):
            continue
        if not pair:
            return port
        try:
            with socket.socket(socket.AF_INET, kind) as s:
                s.bind((LOOPBACK, port + 1))
            return port
        except OSError:
            continue
    raise OSError("no free port pair on 127.0.0.1")


class Pacer:
    """Sends a clip's frames in real time, looping it, through ``send(packets)``."""

    def __init__(self, clip: H264Clip, send: Callable[[list[bytes]], None]) -> None:
        self.clip, self.send = clip, send
        self.seq = random.randrange(1 << 16)
        self.ssrc = random.randrange(1, 1 << 32)
        self.sent = 0  # frames sent
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self, frames: int | None = None) -> None:
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, args=(frames,), daemon=True, name="rtp-pacer")
        self._thread.start()

    def _run(self, frames: int | None) -> None:
        t0 = time.monotonic()
        start = self.sent
        n = 0
        while not self._stop.is_set() and (frames is None or n < frames):
            i = start + n
            ts = int(i * CLOCK / self.clip.fps)
            packets = rtp_packets(self.clip.nal_units(i), self.seq, ts, self.ssrc)
            self.seq = (self.seq + len(packets)) & 0xFFFF
            try:
                self.send(packets)
            except OSError:
                return
            n += 1
            self.sent = start + n
            wait = t0 + n / self.clip.fps - time.monotonic()
            if wait > 0:
                self._stop.wait(wait)

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5)
            self._thread = None

    def wait(self, timeout: float) -> None:
        if self._thread is not None:
            self._thread.join(timeout)


class RtpSender:
    """RTP/H.264 over UDP to ``127.0.0.1:port``, paced at the clip's frame rate, looping it
    (restart at an IDR); ``pause()``/``resume()`` play an outage. A context manager."""

    def __init__(self, clip: H264Clip, port: int) -> None:
        self.clip, self.port = clip, port
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._pacer = Pacer(clip, self._send)

    def _send(self, packets: list[bytes]) -> None:
        for p in packets:
            with contextlib.suppress(ConnectionRefusedError):  # nobody listening yet: UDP does not care
                self._sock.sendto(p, (LOOPBACK, self.port))

    @property
    def sent(self) -> int:
        """Frames sent so far."""
        return self._pacer.sent

    def start(self, frames: int | None = None) -> RtpSender:
        """Start sending (``frames`` of them, or until stopped); returns self."""
        self._pacer.start(frames)
        return self

    def pause(self) -> None:
        self._pacer.stop()

    def resume(self) -> None:
        """Go on from the next IDR frame, as a camera that restarts does."""
        gop = self.clip.gop
        self._pacer.sent = -(-self._pacer.sent // gop) * gop
        self._pacer.start()

    def wait(self, timeout: float) -> None:
        """Wait (at most ``timeout`` s) for a bounded ``start(frames)`` to finish."""
        self._pacer.wait(timeout)

    def close(self) -> None:
        self._pacer.stop()
        self._sock.close()

    def __enter__(self) -> RtpSender:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
