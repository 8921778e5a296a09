"""PyAV decoding (robochat.vision.decoder): real H.264 and MJPG files read by PyAV and by
OpenCV give the same frames; PyAV's luma plane is the grey image OpenCV's BGR would give; a
file PyAV cannot read falls back to OpenCV; watch gives the same tokens either way."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from robochat.errors import SourceError
from robochat.vision import decoder as decoding
from robochat.vision.sources import Frame, VideoSource
from robochat.vision.streams import open_source
from robochat.vision.video import write_video

av = pytest.importorskip("av", reason="PyAV (the video and test extras) is the decoder under test")

SIZE = (160, 120)


def _frames(n: int, size: tuple[int, int] = SIZE) -> list[np.ndarray]:
    """Moving shapes on a gradient, in colour (inside the gamut: a saturated colour's BGR is
    clipped, and its grey then departs from the luma): something for the codecs to get right."""
    w, h = size
    out = []
    for i in range(n):
        img = np.zeros((h, w, 3), np.uint8)
        img[:] = np.linspace(30, 220, w, dtype=np.uint8)[None, :, None]
        cv2.rectangle(img, (10 + 3 * i, 20), (60 + 3 * i, 70), (60, 80, 200), -1)
        cv2.circle(img, (110, 30 + 2 * i), 15, (225, 225, 225), -1)
        out.append(img)
    return out


def _write_h264(frames: list[np.ndarray], path: Path, fps: int = 15) -> Path:
    with av.open(str(path), "w") as out:
        stream = out.add_stream("libx264", rate=fps)
        stream.width, stream.height = frames[0].shape[1], frames[0].shape[0]
        stream.pix_fmt = "yuv420p"
        stream.options = {"preset": "veryfast", "crf": "18", "g": str(fps)}
        for img in frames:
            for packet in stream.encode(av.VideoFrame.from_ndarray(img, format="bgr24")):
                out.mux(packet)
        for packet in stream.encode():
            out.mux(packet)
    return path


def _read(path: Path, decoder: str) -> tuple[VideoSource, list[Frame]]:
    src = VideoSource(path, decoder=decoder)
    try:
        return src, list(src)
    finally:
        src.close()


@pytest.fixture(scope="module")
def h264(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _write_h264(_frames(20), tmp_path_factory.mktemp("decoder") / "clip.mp4")


def test_pyav_and_opencv_read_the_same_frames_of_an_h264_file(h264: Path) -> None:
    pv, by_av = _read(h264, "pyav")
    cv, by_cv = _read(h264, "opencv")
    assert pv.decoded_by == "pyav" and cv.decoded_by == "opencv"
    assert len(by_av) == len(by_cv) == 20 and pv.frame_count == cv.frame_count == 20
    assert pv.fps == cv.fps == 15.0 and pv.size == cv.size == SIZE
    assert [f.t for f in by_av] == [f.t for f in by_cv] == [i / 15.0 for i in range(20)]
    for a, b in zip(by_av, by_cv, strict=True):
        # The detector reads PyAV's luma plane: what OpenCV's BGR, converted to grey, gives (to
        # rounding: a level or two, an offset that adaptive thresholds do not see; more only on
        # a few pixels of colour edges, where BGR is clipped).
        assert a.pixels.ndim == 2 and b.pixels.ndim == 3
        diff = np.abs(a.pixels.astype(int) - cv2.cvtColor(b.image, cv2.COLOR_BGR2GRAY))
        assert np.percentile(diff, 99) <= 3 and diff.max() <= 16 and diff.mean() <= 2.0
        assert a.image.shape == b.image.shape and np.abs(a.image.astype(int) - b.image).mean() < 2.0


def test_the_bgr_image_is_converted_only_when_it_is_read(h264: Path) -> None:
    calls = []
    src = VideoSource(h264, decoder="pyav")
    first = next(iter(src))
    src.close()
    frame = Frame(first.index, first.t, grey=first.grey, bgr=lambda: calls.append(1) or first.image)
    assert frame.pixels is first.grey and calls == []  # the detector's read costs no conversion
    assert frame.image.shape == (*SIZE[::-1], 3) and frame.image is frame.image and calls == [1]
    with pytest.raises(ValueError, match="needs its image"):
        Frame(0, 0.0)


def test_mjpg_is_full_range_and_read_alike(tmp_path: Path) -> None:
    path = tmp_path / "clip.avi"
    write_video(_frames(10), path, 15.0)
    _, by_av = _read(path, "pyav")
    _, by_cv = _read(path, "opencv")
    assert len(by_av) == len(by_cv) == 10
    for a, b in zip(by_av, by_cv, strict=True):
        diff = np.abs(a.grey.astype(int) - cv2.cvtColor(b.image, cv2.COLOR_BGR2GRAY))
        assert np.percentile(diff, 99) <= 3 and diff.max() <= 16


def test_a_corrupt_file_falls_back_to_opencv_and_then_fails_plainly(tmp_path: Path) -> None:
    bad = tmp_path / "broken.mp4"
    bad.write_bytes(b"\x00\x00\x00\x18ftypmp42" + bytes(range(256)) * 20)
    with pytest.raises(SourceError, match=r"broken\.mp4: cannot open as a video with PyAV"):
        VideoSource(bad, decoder="pyav")
    with pytest.raises(SourceError, match=r"broken\.mp4: (cannot open as a video|no frame can be decoded)"):
        open_source(str(bad))  # auto: PyAV refuses it, OpenCV is tried, and it says so plainly
    with pytest.raises(SourceError, match="unknown decoder 'ffmpeg'; expected one of auto, pyav, opencv"):
        open_source(str(bad), decoder="ffmpeg")


def test_without_pyav_opencv_decodes(h264: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(decoding, "have_pyav", lambda: False)
    src = VideoSource(h264)
    assert src.decoded_by == "opencv" and next(iter(src)).pixels.ndim == 3
    src.close()
    with pytest.raises(SourceError, match=r"pip install 'robochat\[video\]'"):
        VideoSource(h264, decoder="pyav")


def test_a_truncated_file_ends_where_the_data_ends(h264: Path, tmp_path: Path) -> None:
    cut = tmp_path / "cut.mp4"
    data = h264.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])  # the moov atom may be lost: then it does not open
    try:
        src = VideoSource(cut, decoder="pyav")
    except SourceError as exc:
        assert str(exc).startswith(str(cut))
        return
    frames = list(src)
    src.close()
    assert 1 <= len(frames) <= 20


@pytest.mark.slow
def test_watch_of_an_h264_scene_yields_the_same_with_either_decoder(tmp_path: Path) -> None:
    from robochat.live.camera import watch
    from robochat.vision.render import SceneRenderer
    from robochat.vision.script import Script

    scene = SceneRenderer(Script().cards("4 DURATION MOVE_FORWARD EXECUTE"), size=(320, 240), fps=15.0, seed=3)
    path = _write_h264(list(scene), tmp_path / "scene.mp4")
    runs = {d: watch(open_source(str(path), decoder=d)) for d in ("pyav", "opencv")}
    a, b = runs["pyav"], runs["opencv"]
    tokens = [[(e.token, e.t, e.accepted) for e in r.of("token")] for r in (a, b)]
    assert tokens[0] == tokens[1] and [str(p) for p in a.programs] == [str(p) for p in b.programs]
    assert len(a.programs) == 1 and "MOVE_FORWARD" in str(a.programs[0]) and a.pose.x > 0.2
