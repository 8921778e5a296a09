"""Every reader of a user's text file gives our errors, never a traceback."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from robochat.cli import main
from robochat.errors import DataFileError, SourceError
from robochat.gestures import GestureDatabase, read_csv
from robochat.language import load_profile
from robochat.live.journal import read_journal
from robochat.vision.deck import load_deck

READERS: list[Callable[[Path], Any]] = [read_csv, load_profile, load_deck, read_journal, GestureDatabase.load]


@pytest.mark.parametrize("reader", READERS)
def test_binary_and_missing_files(reader: Callable[[Path], Any], tmp_path: Path) -> None:
    binary = tmp_path / "photo.png"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe")
    with pytest.raises(DataFileError, match="photo.png: .* is not UTF-8 text"):
        reader(binary)
    with pytest.raises(SourceError, match="nope: no such file"):
        reader(tmp_path / "nope")


def test_cli_exit_codes_for_a_binary_program(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    binary = tmp_path / "photo.rc"
    binary.write_bytes(b"\xff\xfe\x00")
    assert main(["check", str(binary)]) == 1
    assert main(["run", str(binary)]) == 1
    assert "not UTF-8 text" in capsys.readouterr().err
