"""The vision commands: markers, cards, deck errors, gestures record, rendering."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import pytest

from robochat.cli import main
from robochat.gestures.observation import read_csv
from robochat.live.demo import fig1_script
from robochat.vision.deck import default_deck
from robochat.vision.markers import MarkerDetector


def test_markers_json_on_real_photographs(datasets, capsys) -> None:
    img = datasets / "marker-images" / "swat_IMG_0615.jpg"
    assert main(["markers", str(img), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [m["id"] for m in out["markers"]] == [2] and out["markers"][0]["side"] > 20
    six = datasets / "marker-images" / "ocvc_singlemarkersoriginal.jpg"
    assert main(["markers", str(six), "--dict", "DICT_6X6_250"]) == 0
    assert "id  203" in capsys.readouterr().out


def test_markers_on_a_missing_or_broken_image_exit_2(tmp_path: Path) -> None:
    (tmp_path / "x.png").write_bytes(b"not a png")
    assert main(["markers", str(tmp_path / "x.png")]) == 2
    assert main(["markers", str(tmp_path / "none.png")]) == 2


@pytest.mark.slow
def test_cards_pages_hold_every_card_readable_by_the_detector(tmp_path: Path, capsys) -> None:
    assert main(["cards", "--out", str(tmp_path / "cards.png")]) == 0
    pages = sorted(tmp_path.glob("cards-*.png"), key=lambda p: int(p.stem.split("-")[1]))
    deck = default_deck()
    found: set[int] = set()
    det = MarkerDetector()
    for p in pages:
        img = cv2.imread(str(p))
        found |= det.detect(cv2.resize(img, None, fx=0.25, fy=0.25, interpolation=cv2.INTER_AREA)).ids
    assert found == set(deck.cards) | {deck.origin, deck.free}
    assert main(["cards", "--out", str(tmp_path / "cards.pdf")]) == 0
    assert (tmp_path / "cards.pdf").read_bytes().startswith(b"%PDF")


def test_bad_deck_exits_1_naming_file_and_line(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('[gesture]\norigin = 1\nfree = 2\n\n[cards]\n3 = "4"\n4 = "WIGGLE"\n')
    assert main(["cards", "--deck", str(bad), "--out", str(tmp_path / "c.pdf")]) == 1
    err = capsys.readouterr().err
    assert f"{bad}:7" in err and "WIGGLE" in err


def test_gestures_record_writes_one_csv_per_gesture(scenes, tmp_path: Path, capsys) -> None:
    scene = scenes.get("fig1", fig1_script())
    assert main(["gestures", "record", str(scene.path), "--label", "two", "--out", str(tmp_path / "me")]) == 0
    files = sorted((tmp_path / "me" / "two").glob("*.csv"))
    assert len(files) == 1
    obs = read_csv(files[0])
    deck = default_deck()
    assert obs.markers == [deck.origin, deck.free] and obs.duration > 1.0


def test_render_refuses_an_unknown_video_type(tmp_path: Path) -> None:
    from robochat.errors import InputError
    from robochat.vision.render import Script, render_video

    with pytest.raises(InputError, match=".mkv"):
        render_video(Script().cards("4"), tmp_path / "x.mkv")
