"""Live streams: URLs and pipelines reach OpenCV untouched, frames run on wall time, a dropped
stream reconnects with backoff and the gap is journaled. The stream is MJPEG over HTTP from a
server on 127.0.0.1 that the test starts and stops (OpenCV's FFmpeg backend reads it)."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import cv2
import numpy as np
import pytest

from robochat.cli import main
from robochat.errors import SourceError
from robochat.live.journal import read_journal
from robochat.vision import sources, streams
from robochat.vision.streams import Backoff, LiveSource, open_source, stream_kind

if not cv2.videoio_registry.hasBackend(cv2.CAP_FFMPEG):  # pragma: no cover
    pytest.skip("this OpenCV build has no FFmpeg backend to read network streams", allow_module_level=True)


def _jpeg(i: int) -> bytes:
    img = np.full((96, 128, 3), 10 * (i % 20), np.uint8)
    return cv2.imencode(".jpg", img)[1].tobytes()


class MjpegServer:
    """MJPEG over HTTP on 127.0.0.1, on an ephemeral port: the k-th connection gets
    ``plan[k]`` frames, ``delay`` s apart, then the connection drops; later ones get a 503."""

    def __init__(self, plan: list[int], delay: float = 0.01) -> None:
        self.plan, self.delay = list(plan), delay
        self.connections = 0
        server = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:  # noqa: N802 - the http.server API
                k = server.connections
                server.connections += 1
                if k >= len(server.plan):
                    self.send_error(503, "camera rebooting")
                    return
                self.send_response(200)
                self.send_header("Content-Type", "multipart/x-mixed-replace; boundary=frame")
                self.end_headers()
                try:
                    for i in range(server.plan[k]):
                        jpg = _jpeg(i)
                        head = b"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: %d\r\n\r\n" % len(jpg)
                        self.wfile.write(head + jpg + b"\r\n")
                        self.wfile.flush()
                        time.sleep(server.delay)
                except (BrokenPipeError, ConnectionResetError):
                    pass
                self.close_connection = True

            def log_message(self, *args: object) -> None:
                pass

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}/stream.mjpg"
        self._thread = threading.Thread(target=self.httpd.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)

    def __enter__(self) -> MjpegServer:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
        self._thread.join(10)


@pytest.fixture
def server_factory() -> Iterator[type[MjpegServer]]:
    yield MjpegServer


QUICK = Backoff(first=0.05, factor=2.0, longest=0.2, give_up=0.6)


@pytest.mark.parametrize(
    "spec",
    [
        "rtsp://192.168.2.2:8554/cam",
        "https://rov.local/stream.mjpg",
        "udpsrc port=5600 ! application/x-rtp,encoding-name=H264 ! rtph264depay ! avdec_h264 ! videoconvert ! appsink",
        "v4l2src device=/dev/video0 ! videoconvert ! appsink",
    ],
)
@pytest.mark.parametrize("decoder", ["opencv", "pyav"])
def test_urls_and_pipelines_reach_the_decoder_untouched(
    monkeypatch: pytest.MonkeyPatch, spec: str, decoder: str
) -> None:
    seen: list[tuple[object, ...]] = []

    class Refused:
        error = "refused"

        def __init__(self, *args: object, **kwargs: object) -> None:
            seen.append((*args, kwargs))

        def isOpened(self) -> bool:  # noqa: N802 - OpenCV's API
            return False

        def release(self) -> None:
            pass

    monkeypatch.setattr(streams.cv2, "VideoCapture", Refused)
    monkeypatch.setattr(streams, "AvCapture", Refused)
    with pytest.raises(SourceError) as exc:
        # One attempt: the retry is tested in test_rtp_rtsp.
        open_source(spec, backoff=Backoff(give_up=0), decoder=decoder)
    assert seen and seen[0][0] == spec  # not rtsp:/192.168... as Path would make it
    assert str(exc.value).startswith(spec + ": ")
    if "!" in spec:
        assert seen[0][1] == cv2.CAP_GSTREAMER  # a pipeline is OpenCV's, whatever the decoder
    elif decoder == "pyav":
        # RTSP over TCP, as OpenCV's reader has it: a lossy tether does not corrupt frames.
        options = {"rtsp_transport": "tcp"} if spec.startswith("rtsp") else {}
        assert seen[0][-1] == {"options": options, "timeout": (10.0, 5.0), "live": True}


def test_what_counts_as_a_stream(tmp_path: Path) -> None:
    assert stream_kind("rtsp://h/cam") == stream_kind("HTTP://h/x") == stream_kind("file:///tmp/x.avi") == "url"
    assert stream_kind("videotestsrc ! appsink") == stream_kind("v4l2src") == "gstreamer"
    assert stream_kind("dive.mp4") is None and stream_kind("C:/dives/a.mp4") is None
    odd = tmp_path / "what!.avi"  # an existing file whose name holds a "!" stays a file
    cv2.imwrite(str(tmp_path / "f.png"), np.zeros((8, 8, 3), np.uint8))
    odd.write_bytes(b"not a video")
    with pytest.raises(SourceError, match="cannot open as a video"):
        open_source(str(odd))


def test_a_file_url_is_a_video_on_its_frames_clock(tmp_path: Path) -> None:
    path = tmp_path / "v.avi"
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (64, 48))  # type: ignore[attr-defined]
    for i in range(5):
        w.write(np.full((48, 64, 3), 40 * i, np.uint8))
    w.release()
    src = open_source(path.as_uri())
    assert not src.live and src.name == path.as_uri()
    assert [f.t for f in src] == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    with pytest.raises(SourceError, match="no such video file"):
        open_source((tmp_path / "none.avi").as_uri())


def test_an_http_mjpeg_stream_is_read_on_wall_time(server_factory: type[MjpegServer]) -> None:
    with server_factory([10], delay=0.02) as srv:
        src = open_source(srv.url, backoff=Backoff(give_up=0))
        assert isinstance(src, LiveSource) and src.live
        frames = list(src)
        src.close()
    assert 8 <= len(frames) <= 10
    ts = [f.t for f in frames]
    assert ts[0] >= 0 and all(b > a for a, b in zip(ts, ts[1:], strict=False))
    assert [f.index for f in frames] == list(range(len(frames)))
    assert src.gaps == []  # give_up=0: the session simply ends with the stream


@pytest.mark.slow
def test_a_dropped_stream_reconnects_with_backoff_and_reports_the_gap(server_factory: type[MjpegServer]) -> None:
    slept: list[float] = []

    def sleep(s: float) -> None:
        slept.append(s)
        time.sleep(s)

    with server_factory([6, 5]) as srv:
        src = LiveSource(srv.url, backoff=QUICK, sleep=sleep)
        frames = list(src)
        src.close()
        connections = srv.connections
    # Two streams' worth of frames, then a gap that ended (reconnected) and one given up on.
    assert 9 <= len(frames) <= 11
    assert connections >= 3
    back, lost = src.gaps
    assert back.resumed and back.attempts == 1 and not lost.resumed and lost.attempts >= 2
    # Wall time: the gap lasts at least the backoff slept, and the next frame comes after it.
    assert back.seconds >= slept[0] - 1e-6
    after = [f for f in frames if f.t >= back.t]
    before = [f for f in frames if f.t <= back.t_start]
    assert after and before and len(after) + len(before) == len(frames)
    # Backoff: each wait doubles, up to the longest, until give_up.
    waits = slept[1:]
    assert waits[:3] == pytest.approx([0.05, 0.1, 0.2][: len(waits[:3])])
    assert lost.seconds >= QUICK.give_up - 1e-6 and lost.t == lost.t_start == frames[-1].t


@pytest.mark.slow
def test_watch_journals_the_gap_and_the_journal_still_replays(
    server_factory: type[MjpegServer], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    journal = tmp_path / "dive.jsonl"
    with server_factory([5, 4]) as srv:
        code = main(["watch", srv.url, "--journal", str(journal), "--reconnect", "0.4", "--quiet", "--no-progress"])
    assert code == 0
    records = read_journal(journal)
    gaps = [r for r in records if r["type"] == "gap"]
    assert [g["resumed"] for g in gaps] == [True, False]
    assert all(g["t"] >= g["t_start"] >= 0 and g["seconds"] >= 0 and g["source"] == srv.url for g in gaps)
    assert records[0]["source"] == srv.url and records[-1]["type"] == "end"
    ts = [r["t"] for r in records[1:]]
    assert ts == sorted(ts)
    assert main(["replay", str(journal), "--quiet"]) == 0
    capsys.readouterr()
    json.dumps(records)  # plain JSON all through


def test_reconnect_must_be_seconds(capsys: pytest.CaptureFixture[str]) -> None:
    for bad in ("-1", "nan", "soon"):
        assert main(["watch", "0", "--reconnect", bad]) == 2
        assert "--reconnect" in capsys.readouterr().err


def test_open_source_lives_in_streams_and_its_old_home_still_answers() -> None:
    import robochat.vision

    assert robochat.vision.open_source is open_source and open_source.__module__ == "robochat.vision.streams"
    with pytest.deprecated_call(match="moved"):
        assert sources.open_source is open_source
    with pytest.raises(AttributeError):
        sources.no_such_name  # noqa: B018


@pytest.mark.parametrize("decoder", ["opencv", "pyav"])
def test_udp_and_rtp_urls_reach_ffmpeg_as_a_session_description(monkeypatch: pytest.MonkeyPatch, decoder: str) -> None:
    seen: list[tuple[object, ...]] = []

    class Refused:
        error = "refused"

        def __init__(self, *args: object, **kwargs: object) -> None:
            seen.append((*args, kwargs))
            if args:
                seen.append((Path(str(args[0])).read_text(),))

        def isOpened(self) -> bool:  # noqa: N802 - OpenCV's API
            return False

        def release(self) -> None:
            pass

    monkeypatch.setattr(streams.cv2, "VideoCapture", Refused)
    monkeypatch.setattr(streams, "AvCapture", Refused)
    with pytest.raises(SourceError, match="no RTP/H.264 stream arrived on UDP port 5600") as exc:
        open_source("udp://0.0.0.0:5600", backoff=Backoff(give_up=0), decoder=decoder)
    assert str(exc.value).startswith("udp://0.0.0.0:5600: ")
    assert str(seen[0][0]).endswith(".sdp")
    if decoder == "opencv":
        assert seen[0][1] == cv2.CAP_FFMPEG
    else:  # FFmpeg reads an SDP file that names network addresses only with the protocols whitelisted
        options = seen[0][-1]["options"]  # type: ignore[index]
        assert options["protocol_whitelist"] == "file,udp,rtp"  # type: ignore[index]
    assert "m=video 5600 RTP/AVP 96" in str(seen[1][0])
    assert not Path(str(seen[0][0])).exists()  # the description is removed with the source
