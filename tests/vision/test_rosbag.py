"""Recorded dives: ROS 2 bags (sqlite3 and MCAP) written here with rosbags, read back as sources."""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from robochat.cli import main
from robochat.errors import SourceError
from robochat.vision.render import SceneRenderer
from robochat.vision.script import Script
from robochat.vision.streams import open_source

pytest.importorskip("rosbags", reason="the rosbag extra (in the test extra) reads ROS 2 bags")

from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

TS = get_typestore(Stores.ROS2_HUMBLE)
Image = TS.types["sensor_msgs/msg/Image"]
Compressed = TS.types["sensor_msgs/msg/CompressedImage"]
Header = TS.types["std_msgs/msg/Header"]
Time = TS.types["builtin_interfaces/msg/Time"]
String = TS.types["std_msgs/msg/String"]
T0 = 1_700_000_000_000_000_000  # ns: a recording made some day


def _header(ns: int) -> object:
    return Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="camera")


def _raw(image: np.ndarray, encoding: str, ns: int, pad: int = 0) -> bytes:
    h, w = image.shape[:2]
    rows = image.reshape(h, -1)
    if pad:
        rows = np.hstack([rows, np.zeros((h, pad), np.uint8)])
    msg = Image(header=_header(ns), height=h, width=w, encoding=encoding, is_bigendian=0, step=rows.shape[1],
                data=rows.reshape(-1))  # fmt: skip
    return TS.serialize_cdr(msg, Image.__msgtype__)


def _jpeg(image: np.ndarray, ns: int) -> bytes:
    data = np.frombuffer(cv2.imencode(".jpg", image)[1].tobytes(), np.uint8)
    return TS.serialize_cdr(Compressed(header=_header(ns), format="jpeg", data=data), Compressed.__msgtype__)


def _frame(i: int) -> np.ndarray:
    img = np.zeros((48, 64, 3), np.uint8)
    img[:, :, 0] = 10 * i  # blue
    img[:, :, 2] = 200  # red
    return img


def write_bag(path: Path, storage: StoragePlugin = StoragePlugin.SQLITE3, n: int = 5) -> Path:
    with Writer(path, version=9, storage_plugin=storage) as w:
        bgr = w.add_connection("/cam/bgr", Image.__msgtype__, typestore=TS)
        rgb = w.add_connection("/cam/rgb", Image.__msgtype__, typestore=TS)
        mono = w.add_connection("/cam/mono", Image.__msgtype__, typestore=TS)
        comp = w.add_connection("/cam/compressed", Compressed.__msgtype__, typestore=TS)
        text = w.add_connection("/diver/notes", String.__msgtype__, typestore=TS)
        for i in range(n):
            ns = T0 + i * 100_000_000  # 10 frames/s
            img = _frame(i)
            w.write(bgr, ns, _raw(img, "bgr8", ns, pad=4))  # rows padded: step > width * 3
            w.write(rgb, ns, _raw(img[:, :, ::-1].copy(), "rgb8", ns))
            w.write(mono, ns, _raw(img[:, :, 2].copy(), "mono8", ns))
            w.write(comp, ns, _jpeg(img, ns))
            w.write(text, ns, TS.serialize_cdr(String(data=f"note {i}"), String.__msgtype__))
    return path


@pytest.mark.parametrize("storage", [StoragePlugin.SQLITE3, StoragePlugin.MCAP])
def test_image_topics_of_a_bag_are_frames_on_the_recordings_clock(tmp_path: Path, storage: StoragePlugin) -> None:
    bag = write_bag(tmp_path / "dive", storage)
    for topic in ("/cam/bgr", "/cam/rgb", "/cam/compressed"):
        src = open_source(bag, topic=topic)
        frames = list(src)
        src.close()
        assert not src.live and src.size == (64, 48) and src.frame_count == 5
        assert [f.t for f in frames] == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
        assert src.fps == pytest.approx(10.0)
        for i, f in enumerate(frames):
            assert f.image.shape == (48, 64, 3) and f.image.dtype == np.uint8
            assert np.abs(f.image.astype(int) - _frame(i).astype(int)).max() <= 8, topic  # BGR, not RGB
    src = open_source(bag, topic="/cam/mono")
    grey = next(iter(src)).image
    src.close()
    assert grey.shape == (48, 64, 3) and int(grey[0, 0, 0]) == int(grey[0, 0, 2]) == 200


def test_a_bags_storage_file_is_a_bag_too(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "dive", StoragePlugin.MCAP, n=2)
    (mcap,) = bag.glob("*.mcap")
    src = open_source(str(mcap), topic="/cam/bgr")
    assert len(list(src)) == 2
    src.close()


def test_what_is_wrong_with_a_bag_or_a_topic_is_said(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "dive", n=1)
    offer = "its image topics: /cam/bgr (sensor_msgs/msg/Image), /cam/compressed (sensor_msgs/msg/CompressedImage)"
    with pytest.raises(SourceError, match="choose the camera's topic with --topic") as exc:
        open_source(bag)
    assert offer in str(exc.value) and str(exc.value).startswith(f"{bag}: ")
    with pytest.raises(SourceError, match="no topic '/cam/depth' in this bag") as exc:
        open_source(bag, topic="/cam/depth")
    assert offer in str(exc.value)
    with pytest.raises(SourceError, match=r"'/diver/notes' is std_msgs/msg/String, not an image \(expected"):
        open_source(bag, topic="/diver/notes")
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "metadata.yaml").write_text("rosbag2_bagfile_information: [not, a, bag\n")
    with pytest.raises(SourceError, match="cannot read as a ROS 2 bag"):
        open_source(broken, topic="/cam/bgr")
    with pytest.raises(SourceError, match="no such ROS 2 bag"):
        open_source(tmp_path / "none", topic="/cam/bgr")
    with pytest.raises(SourceError, match="--topic is for a recorded ROS 2 bag"):
        open_source("0", topic="/cam/bgr")


def test_a_frame_that_cannot_be_decoded_is_skipped_and_counted(tmp_path: Path) -> None:
    with Writer(tmp_path / "b", version=9) as w:
        c = w.add_connection("/cam", Image.__msgtype__, typestore=TS)
        w.write(c, T0, _raw(_frame(0), "bgr8", T0))
        odd = Image(header=_header(T0 + 1), height=48, width=64, encoding="32FC1", is_bigendian=0, step=256,
                    data=np.zeros(48 * 256, np.uint8))  # fmt: skip
        w.write(c, T0 + 10**8, TS.serialize_cdr(odd, Image.__msgtype__))
        short = Image(header=_header(T0 + 2), height=48, width=64, encoding="bgr8", is_bigendian=0, step=192,
                      data=np.zeros(10, np.uint8))  # fmt: skip
        w.write(c, T0 + 2 * 10**8, TS.serialize_cdr(short, Image.__msgtype__))
        w.write(c, T0 + 3 * 10**8, _raw(_frame(3), "bgr8", T0))
    src = open_source(tmp_path / "b", topic="/cam")
    frames = list(src)
    src.close()
    assert [f.t for f in frames] == pytest.approx([0.0, 0.3]) and src.skipped == 2


def test_without_the_extra_the_error_says_what_to_install(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    bag = write_bag(tmp_path / "dive", n=1)
    for name in [m for m in sys.modules if m == "rosbags" or m.startswith("rosbags.")]:
        monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.setitem(sys.modules, "rosbags", None)
    with pytest.raises(SourceError, match=r"needs the rosbag extra: pip install 'robochat\[rosbag\]'"):
        open_source(bag, topic="/cam/bgr")


def test_watch_runs_a_program_shown_in_a_recorded_dive(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    fps = 15.0
    scene = SceneRenderer(Script().cards("MOVE_FORWARD EXECUTE"), size=(320, 240), fps=fps, seed=1)
    with Writer(tmp_path / "dive", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/bluerov2/camera/compressed", Compressed.__msgtype__, typestore=TS)
        for i, image in enumerate(scene):
            ns = T0 + round(i * 1e9 / fps)
            w.write(c, ns, _jpeg(image, ns))
    code = main(["watch", str(tmp_path / "dive"), "--topic", "/bluerov2/camera/compressed", "--no-progress"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "program 1 RUNNING" in out and "1 program(s)" in out
    assert main(["watch", str(tmp_path / "dive"), "--no-progress"]) == 2
    assert "--topic" in capsys.readouterr().err
