"""A gesture database's thresholds and fields are validated when loaded (issue 13 items 3, 5)."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest

from robochat._resources import shared_file
from robochat.errors import DataFileError
from robochat.gestures import GestureDatabase

VALID: dict[str, Any] = json.loads(shared_file("gestures", "default_db.json").read_text(encoding="utf-8"))


def _mutated(change: Any) -> dict[str, Any]:
    data = copy.deepcopy(VALID)
    change(data)
    return data


def _set(path: str, value: Any):  # type: ignore[no-untyped-def]
    def change(data: dict[str, Any]) -> None:
        *head, last = path.split(".")
        node: Any = data
        for k in head:
            node = node[int(k)] if isinstance(node, list) else node[k]
        if isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value

    return change


def _scale_points(data: dict[str, Any]) -> None:
    data["references"][0]["points"] = [[v * 1e300 for v in row] for row in data["references"][0]["points"]]


BAD = [
    ("threshold NaN", _set("threshold", float("nan"))),
    ("threshold inf", _set("threshold", float("inf"))),
    ("threshold true", _set("threshold", True)),
    ("threshold string", _set("threshold", "0.003")),
    ("max_ratio NaN", _set("max_ratio", float("nan"))),
    ("per-gesture NaN", _set("thresholds", {"two": float("nan")})),
    ("per-gesture zero", _set("thresholds", {"two": 0})),
    ("thresholds a list", _set("thresholds", [1, 2])),
    ("points 1e300", _scale_points),
    ("points strings", _set("references.0.points", [["a", "b", "c"]] * 3)),
    ("points booleans", _set("references.0.points", [[True, False, True]] * 3)),
    ("frame_angle string", _set("references.0.frame_angle", "north")),
    ("frame_angle NaN", _set("references.0.frame_angle", float("nan"))),
    ("frame_mirrored string", _set("references.0.frame_mirrored", "false")),
    ("variants string", _set("references.0.variants", "identity")),
    ("variants of lists", _set("references.0.variants", [["identity"]])),
    ("source number", _set("references.0.source", 3)),
    ("gestures number", _set("gestures", 3)),
    ("handed of dicts", _set("handed", [{}])),
    ("decisions number", _set("decisions", 3)),
    ("decision a string", _set("decisions", ["x"])),
    (
        "decision error NaN",
        _set(
            "decisions", [{"gesture": "a", "variant": "b", "other": "c", "error": float("nan"), "action": "disabled"}]
        ),
    ),
    ("meta list", _set("meta", [1])),
    ("config points huge", _set("config", {**VALID["config"], "points": 10**12})),
    ("config points float", _set("config", {**VALID["config"], "points": 32.5})),
    ("config penalty NaN", _set("config", {**VALID["config"], "penalty": float("nan")})),
    ("config rotate string", _set("config", {**VALID["config"], "rotate": "yes"})),
    ("config time_mode bogus", _set("config", {**VALID["config"], "time_mode": "sideways"})),
]


@pytest.mark.parametrize(("name", "change"), BAD, ids=[n for n, _ in BAD])
def test_a_bad_field_is_a_data_file_error_naming_the_file(tmp_path: Path, name: str, change: Any) -> None:
    f = tmp_path / "db.json"
    f.write_text(json.dumps(_mutated(change)))
    with pytest.raises(DataFileError) as info:
        GestureDatabase.load(f)
    assert str(f) in str(info.value)


def test_the_shipped_database_still_loads() -> None:
    db = GestureDatabase.from_json(copy.deepcopy(VALID))
    assert db.references and db.threshold > 0


def test_a_number_written_as_text_is_shown_quoted(tmp_path: Path) -> None:
    # 'got 0.5' would read as a valid number: the user must see that the file holds the text "0.5"
    f = tmp_path / "db.json"
    f.write_text(json.dumps(_mutated(_set("max_ratio", "0.5"))))
    with pytest.raises(DataFileError, match="got '0.5'"):
        GestureDatabase.load(f)
