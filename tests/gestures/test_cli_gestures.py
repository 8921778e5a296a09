"""`robochat gestures ...`: exit codes, JSON keys, the group other parts extend."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from robochat.cli import main
from robochat.gestures.evaluation.evaluate import SUMMARY_KEYS
from robochat.gestures.sim.simulate import generate_dataset


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("cli")
    generate_dataset(root / "train", users=1, samples_per_gesture=2, noise_per_user=0, seed=21)
    generate_dataset(root / "test", users=1, samples_per_gesture=1, noise_per_user=1, seed=22)
    db = root / "db.json"
    assert main(["gestures", "train", str(root / "train"), "--out", str(db)]) == 0
    return {"root": root, "train": root / "train", "test": root / "test", "db": db}


@pytest.mark.slow
def test_train_writes_a_loadable_database(data: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    from robochat.gestures import GestureDatabase

    db = GestureDatabase.load(data["db"])
    assert set(db.gestures) == {"triangle", "square", "hourglass", "half_arrow", "two", "five"}
    out = data["root"] / "k2.json"
    assert main(["gestures", "train", str(data["train"]), "--out", str(out), "--per-gesture", "2"]) == 0
    assert len(GestureDatabase.load(out).references) == 12
    assert "wrote" in capsys.readouterr().out


def test_recognize_json(data: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    f = data["test"] / "diver01/square/01.csv"
    assert main(["gestures", "recognize", str(f), "--db", str(data["db"]), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"gesture", "best", "error", "runner_up", "variant", "scores", "reason", "tokens"} <= set(out)
    assert set(out["scores"]) == {"triangle", "square", "hourglass", "half_arrow", "two", "five"}
    assert main(["gestures", "recognize", str(f), "--db", str(data["db"])]) == 0
    assert capsys.readouterr().out.strip()


@pytest.mark.slow
def test_eval_json_keys_and_report(data: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    args = ["gestures", "eval", "--db", str(data["db"]), str(data["test"]), "--json", "--report", str(tmp_path)]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == set(SUMMARY_KEYS)
    assert out["n"] == 6
    assert sorted(p.name for p in tmp_path.glob("*.png")) == [
        "accuracy.png", "max_correct_error.png", "runner_up.png", "threshold.png"
    ]
    assert main(["gestures", "eval", "--db", str(data["db"]), str(data["test"])]) == 0
    assert "top-1" in capsys.readouterr().out


def test_eval_without_db_uses_the_shipped_database(
    data: dict[str, Path], repo_root: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    if not (repo_root / "gestures/default_db.json").is_file():
        pytest.skip("gestures/default_db.json not shipped yet")
    capsys.readouterr()
    assert main(["gestures", "eval", str(data["test"]), "--json"]) == 0
    assert set(json.loads(capsys.readouterr().out)) == set(SUMMARY_KEYS)


def test_protocol_json(data: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    args = ["gestures", "protocol", str(data["train"]), "--templates", "1", "--trials", "1", "--json"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out) == ["1"]
    assert set(out["1"]) == set(SUMMARY_KEYS)
    assert out["1"]["n"] == 6  # one user, 6 gestures x (2 samples - 1 for training)


def test_import_commands(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "s02/fast/v01.xml"
    src.parent.mkdir(parents=True)
    src.write_text('<Gesture Name="v01" Subject="2" Speed="fast"><Point X="1" Y="2" T="5"/>'
                   '<Point X="3" Y="4" T="21"/></Gesture>', encoding="utf-8")
    assert main(["gestures", "import", "dollar-xml", str(tmp_path / "s02"), str(tmp_path / "out")]) == 0
    assert (tmp_path / "out/s02-fast/v/01.csv").is_file()
    j = tmp_path / "mid/u02/caret1.json"
    j.parent.mkdir(parents=True)
    j.write_text(json.dumps({"name": "caret", "subject": 2, "strokes": [
        {"x": 0, "y": 0, "z": 0, "t": 0}, {"x": 1, "y": 1, "z": 0, "t": 17}]}), encoding="utf-8")
    assert main(["gestures", "import", "midair-json", str(tmp_path / "mid"), str(tmp_path / "out2")]) == 0
    assert (tmp_path / "out2/u02/caret/caret1.csv").is_file()
    assert "samples" in capsys.readouterr().out


def test_exit_codes(data: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = str(tmp_path / "missing")
    db = str(data["db"])
    csv = data["test"] / "diver01/two/01.csv"
    bad = tmp_path / "bad.csv"
    bad.write_text("t,marker,x\n0,1,2\n", encoding="utf-8")
    bad_db = tmp_path / "bad.json"
    bad_db.write_text('{"schema": "nope"}', encoding="utf-8")
    bad_xml = tmp_path / "x01.xml"
    bad_xml.write_text("<Gesture", encoding="utf-8")
    assert main(["gestures", "recognize", missing + ".csv", "--db", db]) == 2
    assert main(["gestures", "recognize", str(csv), "--db", missing + ".json"]) == 2
    assert main(["gestures", "recognize", str(bad), "--db", db]) == 1
    assert main(["gestures", "recognize", str(csv), "--db", str(bad_db)]) == 1
    assert main(["gestures", "eval", "--db", db, missing]) == 2
    assert main(["gestures", "train", missing, "--out", str(tmp_path / "o.json")]) == 2
    assert main(["gestures", "protocol", missing, "--templates", "1", "--trials", "1"]) == 2
    assert main(["gestures", "import", "dollar-xml", missing, str(tmp_path / "o")]) == 2
    assert main(["gestures", "import", "dollar-xml", str(bad_xml), str(tmp_path / "o")]) == 1
    assert main(["gestures", "protocol", str(data["train"]), "--templates", "0"]) == 2  # usage
    err = capsys.readouterr().err
    assert "bad.csv" in err and "x01.xml" in err and "bad.json" in err


def test_other_parts_can_add_gesture_subcommands() -> None:
    from robochat.cli import gestures as cli_gestures

    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    cli_gestures.register(sub)
    p = cli_gestures.add_gesture_command("record", "record a gesture")
    p.add_argument("--camera", type=int, default=0)
    p.set_defaults(func=lambda args: 0)
    args = parser.parse_args(["gestures", "record", "--camera", "2"])
    assert args.camera == 2 and args.func(args) == 0
    assert cli_gestures.gesture_subparsers() is not None


def test_train_oriented_keeps_the_image_frame_and_the_identity_only(
    data: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    from robochat.gestures import GestureDatabase

    out = data["root"] / "oriented.json"
    assert main(["gestures", "train", str(data["train"]), "--out", str(out), "--oriented"]) == 0
    db = GestureDatabase.load(out)
    assert db.config.rotate is False and db.config.max_rotation == 30.0 and db.config.max_stretch == 1.0
    assert all(r.variants == ("identity",) for r in db.references)
