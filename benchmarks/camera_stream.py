"""A BlueROV2's camera on loopback: frames read from RTP/H.264 at 1080p30, and resume after an outage.

Run: ``python benchmarks/camera_stream.py [--seconds 60] [--outage 10] [--trials 2] [--write]``.
A 1920x1080, 30 frames/s H.264 clip (libx264 through PyAV, an IDR every second, as a camera
streams) is sent as RTP over UDP to 127.0.0.1 the way BlueOS sends it
(:mod:`robochat.vision.loopback`), and read through ``open_source("udp://127.0.0.1:PORT")``:
OpenCV's own FFmpeg, a generated SDP, the source's reader thread. Each frame carries its
number as a barcode, so a frame lost (or decoded damaged, against the frame sent) is counted,
not guessed. The peer, in the same run: the same stream read without the reader thread by a
consumer that takes 40 ms a frame (slower than the stream; what it costs: frames wait in the
network buffers, ever later), beside the reader thread with that consumer. Then the outage: the
camera stops for ``--outage`` s and comes back (at an IDR), over RTP and over RTSP; the resume
time is from its return to the first frame read.
Targets: >= 99 % of frames read over 60 s; resumed <= 5 s after a 10 s outage.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import threading
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from _machine import machine  # noqa: E402
from _report import add_write_option, invocation, markdown_table, sig, write_section  # noqa: E402

from robochat.vision import loopback  # noqa: E402
from robochat.vision.streams import Backoff, LiveSource  # noqa: E402

SIZE = (1920, 1080)
FPS = 30.0
CLIP = 60  # frames in the clip, looped (two seconds, two IDRs)
BITS = 8  # the frame number's barcode: 8 blocks of 96 px along the top (numbers 0..255)
BLOCK = 96
SMALL = (192, 108)


def frame_with_number(i: int, size: tuple[int, int]) -> np.ndarray:
    img = loopback.test_pattern(i, size)
    img[: BLOCK + 16, : BITS * BLOCK + 16] = 0
    for b in range(BITS):
        if (i >> b) & 1:
            img[8 : 8 + BLOCK, 8 + b * BLOCK : 8 + (b + 1) * BLOCK] = 255
    return img


def number_of(image: np.ndarray) -> int:
    y = 8 + BLOCK // 2
    return sum(1 << b for b in range(BITS) if image[y, 8 + b * BLOCK + BLOCK // 2].mean() > 128)


class Tally:
    """Frames read: damaged (against the frame sent, by its number) or intact; and, from the
    intact ones, how far behind the stream each reached the consumer."""

    def __init__(self, clip: loopback.H264Clip, sender: loopback.RtpSender) -> None:
        self.small = [cv2.resize(f, SMALL, interpolation=cv2.INTER_AREA).astype(np.int16) for f in clip.frames]
        self.sender = sender
        self.seen = self.damaged = 0
        self.last = 0
        self.at = 0  # the last intact frame's place in the stream (frames sent before it)
        self.behind: list[int] = []  # frames sent after it, when it was read: the latency in frames

    def start(self, image: np.ndarray) -> None:
        """The first frame read: where it is in the stream (the backlog then is under a clip)."""
        self.last = number_of(image) % CLIP
        sent = self.sender.sent
        self.at = sent - 1 - ((sent - 1 - self.last) % CLIP)

    def add(self, image: np.ndarray) -> None:
        self.seen += 1
        n = number_of(image) % CLIP
        diff = np.abs(cv2.resize(image, SMALL, interpolation=cv2.INTER_AREA).astype(np.int16) - self.small[n]).mean()
        if diff > 6.0:  # damaged (its number may be misread too): not used for the position
            self.damaged += 1
            return
        self.at += (n - self.last - 1) % CLIP + 1
        self.last = n
        self.behind.append(self.sender.sent - 1 - self.at)


def read_for(clip: loopback.H264Clip, seconds: float, *, threaded: bool, work: float) -> dict[str, float]:
    port = loopback.free_port(pair=True)
    with loopback.RtpSender(clip, port) as sender:
        sender.start()
        src = LiveSource(f"udp://127.0.0.1:{port}", backoff=Backoff(give_up=0), threaded=threaded)
        tally = Tally(clip, sender)
        t0 = None
        warm = time.monotonic() + 1.0  # the backlog of the open drained first
        try:
            for frame in src:
                if t0 is None:
                    if time.monotonic() >= warm:
                        t0, sent0 = time.monotonic(), sender.sent
                        tally.start(frame.image)
                    continue
                tally.add(frame.image)
                if work:
                    time.sleep(work)
                if time.monotonic() - t0 >= seconds:
                    break
        finally:
            sent = sender.sent - sent0 if t0 is not None else 0
            src.close()
    intact = tally.seen - tally.damaged
    late = statistics.median(tally.behind) / FPS * 1000 if tally.behind else float("nan")
    worst = max(tally.behind) / FPS * 1000 if tally.behind else float("nan")
    return {"sent": sent, "read": tally.seen, "intact": intact, "lost": max(sent - tally.seen, 0),
            "damaged": tally.damaged, "dropped": src.dropped, "late": late, "worst": worst}  # fmt: skip


def resume_after(clip: loopback.H264Clip, outage: float, kind: str) -> float:
    """Seconds from the camera's return to the first frame read after an ``outage``."""
    back: list[float] = []
    if kind == "rtp":
        port = loopback.free_port(pair=True)
        camera: loopback.RtpSender | loopback.RtspServer = loopback.RtpSender(clip, port).start()
        url = f"udp://127.0.0.1:{port}"
    else:
        camera = loopback.RtspServer(clip).start()
        url = camera.url

    def outage_then_back() -> None:
        camera.pause() if isinstance(camera, loopback.RtpSender) else camera.stop()
        time.sleep(outage)
        back.append(time.monotonic())
        camera.resume() if isinstance(camera, loopback.RtpSender) else camera.start()

    src = LiveSource(url, backoff=Backoff(give_up=outage + 30))
    timer: threading.Thread | None = None
    try:
        for k, _frame in enumerate(src):
            if k == 30:
                timer = threading.Thread(target=outage_then_back, daemon=True)
                timer.start()
            if back and time.monotonic() > back[0]:  # nothing was sent in the outage: a frame from after it
                return time.monotonic() - back[0]
            if k > 30 and timer is not None and not timer.is_alive() and time.monotonic() - back[0] > 30:
                break
    finally:
        src.close()
        camera.close() if isinstance(camera, loopback.RtpSender) else camera.stop()
    return float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="how long frames are counted (default 60)")
    ap.add_argument("--peer-seconds", type=float, default=20.0, help="how long the peer rows count (default 20)")
    ap.add_argument("--outage", type=float, default=10.0, help="the camera's outage, s (default 10)")
    ap.add_argument("--trials", type=int, default=2, help="outages per transport (default 2)")
    add_write_option(ap)
    args = ap.parse_args()
    where = machine(f"OpenCV {cv2.__version__} (its FFmpeg)")
    print(where, flush=True)
    t = time.perf_counter()
    clip = loopback.encode_clip(CLIP, SIZE, fps=FPS, gop=30, source=frame_with_number, keep_frames=True)
    print(f"encoded {CLIP} frames of {SIZE[0]}x{SIZE[1]} in {time.perf_counter() - t:.1f} s, "
          f"{sum(map(len, clip.units)) * 8 * FPS / CLIP / 1e6:.1f} Mbit/s", flush=True)  # fmt: skip
    runs = [
        ("reader thread (shipped)", "keeps up (counts)", read_for(clip, args.seconds, threaded=True, work=0.0)),
        ("no reader thread (peer)", "40 ms a frame", read_for(clip, args.peer_seconds, threaded=False, work=0.04)),
        ("reader thread (shipped)", "40 ms a frame", read_for(clip, args.peer_seconds, threaded=True, work=0.04)),
    ]
    rows = []
    for reader, consumer, r in runs:
        share = f"{100 * r['intact'] / max(r['sent'], 1):.1f} %"
        counts = [int(r[k]) for k in ("sent", "read", "intact", "lost", "damaged", "dropped")]
        rows.append([reader, consumer, *counts, share, f"{sig(r['late'], 2)} / {sig(r['worst'], 2)}"])
        print(rows[-1], flush=True)
    table = markdown_table(["reader", "consumer", "frames sent", "read", "intact", "missing", "damaged",
                            "dropped (queue)", "intact / sent", "behind, median / max ms"], rows)  # fmt: skip
    resumes = []
    for kind in ("rtp", "rtsp"):
        xs = [resume_after(clip, args.outage, kind) for _ in range(args.trials)]
        print(kind, xs, flush=True)
        resumes.append([kind.upper(), f"{args.outage:g} s", len(xs), sig(statistics.median(xs)), sig(max(xs))])
    table2 = markdown_table(["transport", "outage", "trials", "resumed after, median s", "max s"], resumes)
    print(table)
    print(table2)
    if args.write:
        body = (
            f"RTP/H.264 over UDP at {SIZE[0]}x{SIZE[1]}, {FPS:g} frames/s, on loopback, read by "
            "`open_source(\"udp://127.0.0.1:PORT\")` (OpenCV's own FFmpeg, a generated SDP). Each frame's number "
            "is drawn in it: *frames sent* are those sent while frames were counted, *missing* those never read "
            "(lost in the network, or let go by the reader thread because the consumer was behind: *dropped*), "
            "*damaged* frames read that differ from the frame of their number (packet loss); *behind* is how much "
            "later than it was sent a frame reached the consumer (in frames of the stream, shown as ms). The "
            "machine's load is in its line: frames are lost when the decoder cannot get the CPU. "
            f"The first row runs {args.seconds:g} s, the peer rows {args.peer_seconds:g} s, each after 1 s that "
            "drains what queued while the stream opened. "
            "Target: >= 99 % of frames intact over 60 s.\n\n" + table + "\n\n"
            f"Resume after an outage: the camera stops for {args.outage:g} s and comes back; seconds from its "
            "return to the first frame read again (RTSP served by `robochat.vision.loopback.RtspServer`, TCP "
            "interleaved). Target: <= 5 s.\n\n" + table2
        )
        path = write_section("camera_stream", "Camera stream (RTP/RTSP, 1080p30)", command=invocation(),
                             machine=where, body=body)  # fmt: skip
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
