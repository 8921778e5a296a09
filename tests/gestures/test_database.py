"""Database JSON: round trip, schema version, clear errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from robochat.errors import DataFileError
from robochat.gestures import GESTURES, GestureDatabase, Recognizer
from robochat.gestures.database import SCHEMA
from robochat.gestures.training import train_database

from ._helpers import gesture_observation, move


@pytest.fixture(scope="module")
def db() -> GestureDatabase:
    data = {g: [gesture_observation(g), move(gesture_observation(g, duration=3.0), angle_deg=20)] for g in GESTURES}
    return train_database(data)


def test_round_trip_keeps_references_decisions_and_results(db: GestureDatabase, tmp_path: Path) -> None:
    path = tmp_path / "db.json"
    db.save(path)
    raw = json.loads(path.read_text())
    assert raw["schema"] == SCHEMA == "robochat.gestures/1"
    back = GestureDatabase.load(path)
    assert back.gestures == db.gestures
    assert back.threshold == pytest.approx(db.threshold, rel=1e-5)
    assert back.thresholds == pytest.approx(db.thresholds)
    assert back.max_ratio == db.max_ratio
    assert back.handed == db.handed
    assert [d.to_json() for d in back.decisions] == [d.to_json() for d in db.decisions]
    for a, b in zip(back.references, db.references, strict=True):
        assert a.gesture == b.gesture and a.variants == b.variants and a.source == b.source
        np.testing.assert_allclose(a.points, b.points, atol=1e-5)
    obs = move(gesture_observation("five"), angle_deg=33)
    a, b = Recognizer(back).recognize(obs), Recognizer(db).recognize(obs)
    assert (a.gesture, a.best, a.variant, a.runner_up) == (b.gesture, b.best, b.variant, b.runner_up)
    assert a.error == pytest.approx(b.error, rel=1e-3, abs=1e-7)


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (lambda d: d.update(schema="robochat.gestures/0"), "schema"),
        (lambda d: d.pop("schema"), "schema"),
        (lambda d: d.update(references=[]), "references"),
        (lambda d: d["references"][0].update(points=[[0, 0, 0]]), "points"),
        (lambda d: d["references"][0].update(variants=["sideways"]), "variants"),
        (lambda d: d["config"].update(colour=1), "config"),
        (lambda d: d.update(threshold="low"), "threshold"),
        (lambda d: d.update(thresholds={"square": "low"}), "thresholds"),
    ],
)
def test_a_bad_database_names_the_file_and_reason(db: GestureDatabase, tmp_path: Path, edit, words: str) -> None:
    data = db.to_json()
    edit(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(DataFileError) as exc:
        GestureDatabase.load(path)
    assert str(path) in str(exc.value) and words in str(exc.value)


def test_not_json_is_a_data_file_error(tmp_path: Path) -> None:
    path = tmp_path / "x.json"
    path.write_text("{nope")
    with pytest.raises(DataFileError, match="not JSON"):
        GestureDatabase.load(path)


