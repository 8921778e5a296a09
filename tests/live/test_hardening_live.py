"""Live sessions and their files under hostile input (issue 13 items 2, 3, 5, 7, 8)."""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest

from robochat.cli import main
from robochat.errors import DataFileError
from robochat.gestures.observation import read_csv
from robochat.live.journal import read_journal
from robochat.vision.deck import parse_deck


def _journal(path: Path, words: list[str], *, estop_at: float | None = None) -> Path:
    recs: list[dict] = [{"type": "session", "version": 1}]
    t = 0.0
    for w in words:
        t += 0.5
        recs.append({"type": "card", "t": t, "token": w, "marker": 0, "since": t - 0.3})
    if estop_at is not None:
        recs.append({"type": "card", "t": t + estop_at, "token": "ESTOP", "marker": 1, "since": t + estop_at})
        t += estop_at
    recs.append({"type": "end", "t": t + 30.0, "frames": 10})
    path.write_text("".join(json.dumps(r) + "\n" for r in recs))
    return path


def test_replay_of_an_estopped_program_exits_1(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    j = _journal(tmp_path / "j.jsonl", "5 DURATION HOVER HOVER EXECUTE".split(), estop_at=2.0)
    assert main(["replay", str(j), "--quiet"]) == 1  # 0 before
    assert "e-stopped" in capsys.readouterr().err


def test_replay_of_a_finished_program_exits_0(tmp_path: Path) -> None:
    j = _journal(tmp_path / "j.jsonl", "HOVER EXECUTE".split())
    assert main(["replay", str(j), "--quiet"]) == 0


@pytest.mark.slow
def test_replay_of_a_huge_program_stopped_ends_at_once(tmp_path: Path) -> None:
    words = ("1 0 0 REPEAT " * 5 + "RESET " + "END " * 5 + "5 DURATION MOVE_FORWARD MOVE_FORWARD EXECUTE").split()
    j = _journal(tmp_path / "j.jsonl", words, estop_at=1.0)
    # a hang guard, not a speed: before the fix the replay never ended (10**10 RESETs replayed)
    cmd = [sys.executable, "-m", "robochat", "replay", str(j), "--quiet"]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env)
    assert out.returncode == 1 and "e-stopped" in out.stderr


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_a_journal_or_trace_on_a_full_disk_is_an_error_not_a_traceback(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    j = _journal(tmp_path / "j.jsonl", "HOVER EXECUTE".split())
    assert main(["replay", str(j), "--journal", "/dev/full", "--quiet"]) == 2
    assert main(["replay", str(j), "--trace", "/dev/full", "--quiet"]) == 1  # the program failed
    err = capsys.readouterr().err
    assert "No space left" in err and "Traceback" not in err


# -- journal fields -------------------------------------------------------------------------
BAD_RECORDS = [
    {"type": "card", "t": "1", "token": "STOP"},
    {"type": "card", "t": float("nan"), "token": "STOP"},
    {"type": "card", "t": -1, "token": "STOP"},
    {"type": "card", "t": True, "token": "STOP"},
    {"type": "card", "t": 1, "token": 5},
    {"type": "card", "t": 1, "token": "STOP", "marker": "7"},
    {"type": "card", "t": 1, "token": "STOP", "marker": 10**400},
    {"type": "card", "t": 1, "token": "STOP", "since": [1]},
    {"type": "card", "t": 1},
    {"type": "gesture", "t": 1, "observation": "points"},
    {"type": "gesture", "t": 1, "observation": {"points": [[0, 1, 2]]}},
    {"type": "gesture", "t": 1, "observation": {"points": [[0, 1.5, 2, 3]]}},
    {"type": "gesture", "t": 1, "observation": {"points": [[0, 1, "x", 3]]}},
    {"type": "gesture", "t": 1, "observation": {"points": [], "side": {"a": 3}}},
    {"type": "gesture", "t": 1, "observation": {"points": [], "side": {"1": "big"}}},
    {"type": "gesture", "t": 1, "observation": {"points": [[0, 1, 1e300, 3]]}},
    {"type": "gesture", "t": 1, "observation": {"points": [[1e15, 1, 2, 3]]}},
    {"type": "gesture", "t": 1, "observation": {"points": [], "side": {"1": 1e300}}},
    {"type": "gesture", "t": 1, "t_start": "0", "observation": {"points": []}},
    {"type": "gesture", "t": 1},
    {"type": "end", "t": 1, "frames": "10"},
    {"type": "end", "t": 1, "frames": -1},
    {"type": "token", "t": 1, "accepted": "yes"},
    {"type": "action", "t": 1, "params": {"speed": "fast"}},
]


@pytest.mark.parametrize("record", BAD_RECORDS, ids=[str(i) for i in range(len(BAD_RECORDS))])
def test_a_journal_field_of_the_wrong_type_is_a_data_file_error_at_its_line(
    tmp_path: Path,
    record: dict,
    capsys,  # type: ignore[no-untyped-def]
) -> None:
    j = tmp_path / "j.jsonl"
    j.write_text(json.dumps({"type": "session", "version": 1}) + "\n" + json.dumps(record) + "\n")
    with pytest.raises(DataFileError) as info:
        read_journal(j)
    assert info.value.line == 2
    assert main(["replay", str(j)]) == 1
    err = capsys.readouterr().err
    assert f"{j}:2:" in err and "Traceback" not in err


@pytest.mark.parametrize("header", [{"version": "1"}, {"version": 1, "fps": "30"}, {"version": 1, "hold": -1}])
def test_a_bad_session_header_is_refused(tmp_path: Path, header: dict) -> None:
    j = tmp_path / "j.jsonl"
    j.write_text(json.dumps({"type": "session", **header}) + "\n")
    with pytest.raises(DataFileError):
        read_journal(j)


# -- videos, images -------------------------------------------------------------------------
def _video(path: Path, frames: int = 40) -> Path:
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 15, (160, 120))  # type: ignore[attr-defined]
    for i in range(frames):
        w.write(np.full((120, 160, 3), (i * 5) % 255, np.uint8))
    w.release()
    return path


def test_a_truncated_video_gives_a_warning_and_exit_1(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    full = _video(tmp_path / "full.avi")
    assert main(["watch", str(full), "--quiet"]) == 0
    cut = tmp_path / "cut.avi"
    data = full.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    assert main(["watch", str(cut), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "warning" in err and "promises 40 frames" in err


def test_watch_refuses_an_output_that_names_its_video(tmp_path: Path) -> None:
    video = _video(tmp_path / "v.avi")
    before = video.read_bytes()
    assert main(["watch", str(video), "--journal", str(video)]) == 2
    assert main(["watch", str(video), "--trace", str(tmp_path / "." / "v.avi")]) == 2
    os.link(video, tmp_path / "hard.avi")
    assert main(["watch", str(video), "--annotate", str(tmp_path / "hard.avi")]) == 2
    assert (
        main(["watch", str(video), "--trace", str(tmp_path / "t.jsonl"), "--journal", str(tmp_path / "t.jsonl")]) == 2
    )
    assert video.read_bytes() == before


def test_run_and_replay_refuse_outputs_that_name_an_input_or_each_other(tmp_path: Path) -> None:
    prog = tmp_path / "p.rc"
    prog.write_text("HOVER\n")
    assert main(["run", str(prog), "--trace", str(prog)]) == 2
    assert main(["run", str(prog), "--plot", str(prog)]) == 2
    assert main(["run", str(prog), "--trace", str(tmp_path / "x"), "--plot", str(tmp_path / "x")]) == 2
    assert prog.read_text() == "HOVER\n"
    j = _journal(tmp_path / "j.jsonl", ["HOVER", "EXECUTE"])
    before = j.read_text()
    assert main(["replay", str(j), "--journal", str(j)]) == 2
    assert main(["replay", str(j), "--trace", str(j)]) == 2
    assert j.read_text() == before


def _png_claiming(width: int, height: int) -> bytes:
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 8)) + chunk(b"IEND", b"")


@pytest.mark.slow
def test_an_image_claiming_ten_billion_pixels_is_a_source_error(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    folder = tmp_path / "frames"
    folder.mkdir()
    (folder / "huge.png").write_bytes(_png_claiming(100_000, 100_000))
    assert main(["markers", str(folder / "huge.png")]) == 2
    assert main(["watch", str(folder)]) == 2
    err = capsys.readouterr().err
    assert "too many pixels" in err and "Traceback" not in err and "cv2.error" not in err


# -- CSV and deck ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("row", "says"),
    [(f"0.0,{m},1.0,2.0", "at most 9 digits") for m in ("9" * 400, "9" * 5000, "²", "١")]
    + [(r, "at most 1e+06 pixels") for r in ("0,1,1e300,2", "0,1,1,-1e7", "1e15,1,1,2")],
)
def test_an_observation_csv_row_it_cannot_use_is_a_data_file_error_saying_what_a_row_holds(
    tmp_path: Path, row: str, says: str
) -> None:
    # A monstrous marker id; or finite but absurd values, which would overflow the matching's
    # squared distances (x, y) or lose the timestamps' precision (t).
    f = tmp_path / "o.csv"
    f.write_text(f"t,marker,x,y\n0,1,1,2\n{row}\n")
    with pytest.raises(DataFileError) as info:
        read_csv(f)
    assert info.value.line == 3 and says in str(info.value)


@pytest.mark.parametrize("key", ['"²"', '"' + "1" * 5000 + '"', '"٣"'])
def test_deck_keys_that_are_not_ascii_ids_are_data_file_errors(key: str) -> None:
    text = f'[deck]\nname = "d"\n[gesture]\norigin = 1\nfree = 2\n[cards]\n{key} = "STOP"\n'
    with pytest.raises(DataFileError):
        parse_deck(text)
