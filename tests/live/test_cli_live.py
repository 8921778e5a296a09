"""The live commands: replay (with another database) and demo."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from robochat.cli import main
from robochat.interpreter import read_trace
from robochat.live.camera import watch
from robochat.live.demo import fig1_script, run_demo


@pytest.mark.slow
def test_replay_cli_with_another_database(scenes, shipped_database, tmp_path: Path, capsys) -> None:
    scene = scenes.get("fig1", fig1_script())
    watch(scene.path, database=shipped_database, journal=tmp_path / "j.jsonl")
    db = tmp_path / "db.json"
    shipped_database.save(db)
    assert main(["replay", str(tmp_path / "j.jsonl"), "--db", str(db), "--trace", str(tmp_path / "t.jsonl")]) == 0
    assert "gesture two" in capsys.readouterr().out
    assert len(read_trace(tmp_path / "t.jsonl")) == 8  # the actions; the signals are between them
    assert {r["signal"] for r in read_trace(tmp_path / "t.jsonl", signals=True) if "signal" in r} >= {
        "accepted", "ready", "running", "finished"}  # fmt: skip
    bad = '{"type": "session", "version": 1}\n{"type": "card", "t": 1, "token": "STOP"}\nnot json\n{}\n'
    (tmp_path / "bad.jsonl").write_text(bad)
    assert main(["replay", str(tmp_path / "bad.jsonl"), "--db", str(db)]) == 1
    assert "bad.jsonl:3" in capsys.readouterr().err


@pytest.mark.slow
def test_demo_yields_fig1_and_writes_its_folder(shipped_database, tmp_path: Path) -> None:
    seen: dict[str, tuple[int, int | None]] = {}
    res = run_demo(tmp_path / "demo", size=(320, 240), database=shipped_database,
                   progress=lambda stage, i, n: seen.__setitem__(stage, (i, n)))  # fmt: skip
    assert res.ok
    # Every slow stage shows, the robot's tail of the annotated video and the plot included:
    # no silent minute after the last frame.
    assert list(seen) == ["rendering", "watching", "robot", "plotting"]
    assert all(i == n for i, n in seen.values())
    for name in ("scene.avi", "annotated.avi", "journal.jsonl", "trace.jsonl", "path.png"):
        assert (tmp_path / "demo" / name).stat().st_size > 0
    assert np.asarray(cv2.imread(str(tmp_path / "demo" / "path.png"))).size > 0
