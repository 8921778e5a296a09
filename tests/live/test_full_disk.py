"""Output files (issue 13 items 5, 8): a journal on a full disk is the project's I/O error (exit 2,
no traceback); an output may not name an image of a folder source."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from robochat.cli import main

pytestmark = pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")


def test_watch_with_its_journal_on_a_full_disk_is_an_io_error(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    frames = tmp_path / "frames"
    frames.mkdir()
    cv2.imwrite(str(frames / "0001.png"), np.full((120, 160), 255, np.uint8))
    assert main(["watch", str(frames), "--journal", "/dev/full", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "/dev/full: cannot write the journal" in err and "Traceback" not in err


def test_replay_with_its_journal_on_a_full_disk_is_an_io_error(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    j = tmp_path / "j.jsonl"
    recs = [{"type": "session", "version": 1}, {"type": "card", "t": 0.5, "token": "HOVER", "marker": 0, "since": 0.2}]
    j.write_text("".join(json.dumps(r) + "\n" for r in recs))
    assert main(["replay", str(j), "--journal", "/dev/full", "--quiet"]) == 2
    assert "/dev/full: cannot write the journal" in capsys.readouterr().err


@pytest.mark.parametrize("option", ["--journal", "--trace"])
def test_an_output_may_not_name_an_image_of_the_source_folder(tmp_path: Path, option: str, capsys) -> None:  # type: ignore[no-untyped-def]
    # issue 13 item 8 for a folder source: its images are inputs, like a video file
    frames = tmp_path / "frames"
    frames.mkdir()
    cv2.imwrite(str(frames / "0001.png"), np.full((120, 160), 255, np.uint8))
    before = (frames / "0001.png").read_bytes()
    assert main(["watch", str(frames), option, str(frames / "0001.png"), "--quiet"]) == 2
    assert "is also an image of the source" in capsys.readouterr().err
    assert (frames / "0001.png").read_bytes() == before
