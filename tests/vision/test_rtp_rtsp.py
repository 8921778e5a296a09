"""A BlueROV2's camera on loopback: real H.264 (encoded by PyAV's libx264), sent as RTP over UDP
the way BlueOS sends it, and served over RTSP, read through PyAV (the default when installed) and
through the FFmpeg inside OpenCV's wheel. Every stream is on 127.0.0.1, started and stopped by
the test; every wait is bounded."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import cv2
import numpy as np
import pytest

from robochat.cli import main
from robochat.errors import SourceError
from robochat.vision.streams import Backoff, LiveSource, open_source, parse_rtp, rtp_sdp, stream_kind

av = pytest.importorskip("av", reason="PyAV (the test extra) encodes the H.264 test streams")
if not cv2.videoio_registry.hasBackend(cv2.CAP_FFMPEG):  # pragma: no cover
    pytest.skip("this OpenCV build has no FFmpeg backend to read network streams", allow_module_level=True)

from robochat.vision import loopback  # noqa: E402 - needs av

SIZE = (160, 128)


@pytest.fixture(scope="module")
def clip() -> loopback.H264Clip:
    return loopback.encode_clip(30, SIZE, fps=30.0, gop=15, keep_frames=True)


def _looks_like_the_clip(image: np.ndarray, clip: loopback.H264Clip) -> bool:
    """Decoded right: close to one of the frames encoded (lossy, so not equal)."""
    best = min(float(np.abs(image.astype(np.int16) - f.astype(np.int16)).mean()) for f in clip.frames)
    return best < 12.0


def _take(src: LiveSource, n: int, limit: float = 20.0) -> Iterator[object]:
    """At most ``n`` frames, within ``limit`` s of wall time."""
    end = time.monotonic() + limit
    for k, frame in enumerate(src):
        yield frame
        if k + 1 >= n or time.monotonic() > end:
            return


def test_the_urls_a_bluerov2_owner_types() -> None:
    assert stream_kind("udp://:5600") == stream_kind("rtp://0.0.0.0:5600") == stream_kind("BlueROV2") == "rtp"
    assert parse_rtp("bluerov2") == parse_rtp("udp://:5600") == parse_rtp("udp://0.0.0.0") == parse_rtp("rtp://:5600")
    assert parse_rtp("udp://239.1.2.3:5602").address == "239.1.2.3"
    text = rtp_sdp(parse_rtp("udp://:5601"))
    assert "m=video 5601 RTP/AVP 96" in text and "a=rtpmap:96 H264/90000" in text and "c=IN IP4 0.0.0.0" in text
    for bad, why in (
        ("udp://rov.local:5600", "IPv4"),
        ("udp://:70000", "udp://"),
        ("udp://:5600/cam", "nothing after the port"),
        ("rtp://:0", "port 0"),
    ):
        with pytest.raises(SourceError, match=why) as exc:
            open_source(bad)
        assert str(exc.value).startswith(bad + ": ")


def _grey_of(frame: object) -> np.ndarray:
    return cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY)  # type: ignore[attr-defined]


@pytest.mark.slow
@pytest.mark.parametrize("decoder", ["pyav", "opencv"])
def test_rtp_h264_over_udp_is_read_like_blueos_sends_it(clip: loopback.H264Clip, decoder: str) -> None:
    port = loopback.free_port(pair=True)
    with loopback.RtpSender(clip, port) as sender:
        sender.start()
        src = open_source(f"rtp://127.0.0.1:{port}", backoff=Backoff(give_up=0), decoder=decoder)
        assert isinstance(src, LiveSource) and src.live and src.size == SIZE and src.decoded_by == decoder
        try:
            frames = list(_take(src, 20))
        finally:
            src.close()
    assert len(frames) == 20
    assert all(f.image.shape == (SIZE[1], SIZE[0], 3) for f in frames)  # type: ignore[attr-defined]
    assert _looks_like_the_clip(frames[-1].image, clip)  # type: ignore[attr-defined]
    ts = [f.t for f in frames]  # type: ignore[attr-defined]
    assert ts == sorted(ts)
    # PyAV hands the luma plane as the detector's grey image: what OpenCV's BGR, then grey, gives.
    pixels = frames[-1].pixels  # type: ignore[attr-defined]
    assert pixels.ndim == (2 if decoder == "pyav" else 3)
    grey = frames[-1].grey  # type: ignore[attr-defined]
    assert grey.shape == (SIZE[1], SIZE[0]) and np.percentile(np.abs(grey.astype(int) - _grey_of(frames[-1])), 99) <= 3


@pytest.mark.slow
def test_rtp_waits_for_a_camera_that_is_not_sending_yet_and_resumes_after_an_outage(
    clip: loopback.H264Clip,
) -> None:
    port = loopback.free_port(pair=True)
    gaps = []
    with loopback.RtpSender(clip, port) as sender:
        threading.Timer(0.8, sender.start).start()  # the camera starts after RoboChat
        src = LiveSource(
            f"udp://:{port}", backoff=Backoff(first=0.1, longest=0.3, give_up=15), on_gap=gaps.append,
            open_timeout=2, read_timeout=0.5,
        )  # fmt: skip
        try:
            seen = []
            for frame in _take(src, 10_000, limit=25):
                seen.append(frame)
                if len(seen) == 10:
                    sender.pause()
                    threading.Timer(2.0, sender.resume).start()  # an outage, well beyond the read timeout
                if gaps and len(seen) >= 10 + 5 and seen[-1].t > gaps[0].t:  # type: ignore[attr-defined]
                    break
        finally:
            src.close()
    assert gaps and gaps[0].resumed and gaps[0].seconds >= 1.0
    after = [f for f in seen if f.t >= gaps[0].t]  # type: ignore[attr-defined]
    assert after and _looks_like_the_clip(after[-1].image, clip)  # type: ignore[attr-defined]


@pytest.mark.slow
def test_rtsp_not_up_yet_is_retried_from_the_first_attempt(clip: loopback.H264Clip) -> None:
    server = loopback.RtspServer(clip)
    threading.Timer(1.0, server.start).start()  # the camera boots after RoboChat started
    try:
        t0 = time.monotonic()
        src = open_source(server.url, backoff=Backoff(first=0.2, longest=0.4, give_up=20))
        waited = time.monotonic() - t0
        try:
            frames = list(_take(src, 10))
        finally:
            src.close()
    finally:
        time.sleep(0.05)
        server.stop()
    assert waited >= 0.9 and server.sessions >= 1
    assert len(frames) == 10 and _looks_like_the_clip(frames[-1].image, clip)  # type: ignore[attr-defined]


def test_rtsp_that_never_comes_up_gives_up_when_told(clip: loopback.H264Clip) -> None:
    server = loopback.RtspServer(clip)  # never started: connections are refused
    t0 = time.monotonic()
    with pytest.raises(SourceError, match=r"cannot open the stream .*kept trying for \d+ s, \d+ attempts") as exc:
        open_source(server.url, backoff=Backoff(first=0.1, longest=0.2, give_up=0.8))
    assert time.monotonic() - t0 < 8 and str(exc.value).startswith(server.url)
    with pytest.raises(SourceError, match="cannot open the stream") as exc:
        open_source(server.url, backoff=Backoff(give_up=0))  # --reconnect 0: one attempt
    assert "kept trying" not in str(exc.value)


@pytest.mark.slow
@pytest.mark.parametrize("decoder", ["pyav", "opencv"])
def test_rtsp_resumes_after_the_camera_restarts(clip: loopback.H264Clip, decoder: str) -> None:
    with loopback.RtspServer(clip) as server:
        src = LiveSource(
            server.url, backoff=Backoff(first=0.1, longest=0.3, give_up=15), read_timeout=2, decoder=decoder
        )
        assert src.decoded_by == decoder
        seen = []
        try:
            for frame in _take(src, 10_000, limit=25):
                seen.append(frame)
                if len(seen) == 8:
                    server.stop()
                    threading.Timer(1.0, server.start).start()
                if src.gaps and len(seen) >= 13:
                    break
        finally:
            src.close()
    assert src.gaps and src.gaps[0].resumed and server.sessions >= 2
    assert src.gaps[0].seconds >= 1.0
    assert _looks_like_the_clip(seen[-1].image, clip)  # type: ignore[attr-defined]


def test_watch_reads_an_rtsp_camera(clip: loopback.H264Clip, capsys: pytest.CaptureFixture[str]) -> None:
    with loopback.RtspServer(clip, frames=30) as server:
        code = main(["watch", server.url, "--reconnect", "0", "--quiet", "--no-progress"])
    out = capsys.readouterr().out
    assert code == 0
    n = int(out.split(" frames", 1)[0].split()[-1])
    assert 1 <= n <= 30, out  # a slow start (the gesture kernels) may drop the oldest of them


@pytest.mark.slow
def test_cards_shown_to_the_rovs_camera_over_rtp_run_a_program() -> None:
    from robochat.live.camera import watch
    from robochat.vision.render import SceneRenderer
    from robochat.vision.script import Script

    fps = 15.0
    # Opening the stream takes the first second in a burst (wall time): the cards come after it,
    # held long enough that a loaded machine's uneven delivery cannot shorten them below 0.3 s.
    script = Script().pause(2.0).cards("MOVE_FORWARD EXECUTE", hold=1.5)
    scene = list(SceneRenderer(script, size=(320, 240), fps=fps, seed=4))
    clip = loopback.encode_clip(len(scene), (320, 240), fps=fps, gop=15, source=lambda i, _size: scene[i])
    port = loopback.free_port(pair=True)
    with loopback.RtpSender(clip, port) as sender:
        threading.Timer(0.5, sender.start, kwargs={"frames": len(scene)}).start()
        src = LiveSource(f"udp://127.0.0.1:{port}", backoff=Backoff(give_up=0), open_timeout=10, read_timeout=1.0)
        res = watch(src)  # the stream ends 1 s after the camera stops sending
    assert len(res.programs) == 1 and res.frames >= len(scene) // 2
    assert res.pose.x > 0.2  # MOVE_FORWARD ran on the simulated robot
