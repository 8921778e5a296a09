"""Features to RoboChat tokens through the vocabulary file."""

from __future__ import annotations

from pathlib import Path

import pytest

from robochat.errors import DataFileError
from robochat.gestures import Features, Recognition, default_vocabulary, load_vocabulary
from robochat.gestures.vocabulary import number_tokens

HEAD = "schema = 'robochat.vocabulary/1'\n[gestures.a]\nemit = ['A']\n"


def _rec(gesture: str | None, **features: object) -> Recognition:
    base: dict[str, object] = {
        "size": 3.0, "size_unit": "card", "orientation": 0.0, "duration": 2.0, "handedness": None,
    }
    base.update(features)
    return Recognition(gesture=gesture, best=gesture, error=0.0, features=Features(**base))  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("value", "tokens"),
    [
        (90, ("9", "0")),
        (0.5, ("0", "POINT", "5")),
        (2.0, ("2",)),
        (135, ("1", "3", "5")),
        (0, ("0",)),
        (1.25, ("1", "POINT", "2", "5")),
    ],
)
def test_numbers_become_digit_tokens(value: float, tokens: tuple[str, ...]) -> None:
    assert number_tokens(value) == tokens


def test_half_arrow_handedness_picks_the_turn_and_orientation_the_angle() -> None:
    voc = default_vocabulary()
    assert voc.tokens_for(_rec("half_arrow", handedness="left", orientation=92.0)) == ("9", "0", "ANGLE", "TURN_LEFT")
    assert voc.tokens_for(_rec("half_arrow", handedness="right", orientation=130.0)) == (
        "1", "3", "5", "ANGLE", "TURN_RIGHT",
    )
    # 45 degree bins wrap around: 350 degrees is the 0 bin.
    assert voc.tokens_for(_rec("half_arrow", handedness="left", orientation=350.0))[:2] == ("0", "ANGLE")
    # Without a handedness the turn direction is unknown: nothing is emitted.
    assert voc.tokens_for(_rec("half_arrow", handedness=None)) == ()


def test_triangle_speed_levels_from_size_and_duration_from_time() -> None:
    voc = default_vocabulary()
    small = voc.tokens_for(_rec("triangle", size=1.0, duration=2.2))
    medium = voc.tokens_for(_rec("triangle", size=3.0, duration=2.6))
    large = voc.tokens_for(_rec("triangle", size=6.0, duration=30.0))
    assert small == ("0", "POINT", "2", "SPEED", "2", "DURATION", "MOVE_FORWARD")
    assert medium == ("0", "POINT", "5", "SPEED", "3", "DURATION", "MOVE_FORWARD")
    assert large == ("1", "SPEED", "9", "DURATION", "MOVE_FORWARD")
    # Pixels are converted with the vocabulary's card size (60 px by default).
    assert voc.tokens_for(_rec("triangle", size=300.0, size_unit="px"))[:4] == ("1", "SPEED", "2", "DURATION")


def test_plain_gestures_and_rejections() -> None:
    voc = default_vocabulary()
    assert voc.tokens_for(_rec("square", duration=4.4)) == ("4", "DURATION", "HOVER")
    assert voc.tokens_for(_rec("hourglass")) == ("DELETE",)
    assert voc.tokens_for(_rec("two")) == ("2",)
    assert voc.tokens_for(_rec("five")) == ("5",)
    assert voc.tokens_for(Recognition(gesture=None, reason="nothing")) == ()
    assert voc.tokens_for(_rec("circle")) == ()


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("schema = 'x'\n", "schema"),
        ("schema = 'robochat.vocabulary/1'\n[gestures.a]\nemit = ['lower']\n", "tokens"),
        (HEAD + "parameters = [{parameter='SPEED', feature='colour', step=1}]\n", "feature"),
        (HEAD + "parameters = [{parameter='SPEED', feature='size', bins=[1, 2], values=[1, 2]}]", "values"),
        (HEAD + "parameters = [{parameter='SPEED', feature='size', bins=[2, 1], values=[1, 2, 3]}]", "ascending"),
        ("schema = 'robochat.vocabulary/1'\n[gestures.a]\nemit = []\n", "emits nothing"),
        ("schema = 'robochat.vocabulary/1'\n[gestures.a\n", "TOML"),
    ],
)
def test_a_bad_vocabulary_names_the_file_and_reason(tmp_path: Path, text: str, words: str) -> None:
    f = tmp_path / "voc.toml"
    f.write_text(text, encoding="utf-8")
    with pytest.raises(DataFileError) as exc:
        load_vocabulary(f)
    assert str(f) in str(exc.value)
    assert words in str(exc.value)


def test_a_custom_vocabulary(tmp_path: Path) -> None:
    f = tmp_path / "voc.toml"
    f.write_text(
        "schema = 'robochat.vocabulary/1'\n[gestures.circle]\nemit = ['ASCEND']\n"
        "parameters = [{parameter='DURATION', feature='duration', bins=[1.0], values=[0.5, 2]}]\n",
        encoding="utf-8",
    )
    voc = load_vocabulary(f)
    assert voc.tokens_for(_rec("circle", duration=0.4)) == ("0", "POINT", "5", "DURATION", "ASCEND")
    assert voc.tokens_for(_rec("circle", duration=1.4)) == ("2", "DURATION", "ASCEND")


def test_a_recognition_gives_its_tokens(tmp_path: Path) -> None:
    turn = _rec("half_arrow", handedness="left", orientation=92.0)
    assert turn.tokens() == ("9", "0", "ANGLE", "TURN_LEFT") == default_vocabulary().tokens_for(turn)
    assert _rec(None).tokens() == ()
    f = tmp_path / "voc.toml"
    f.write_text("schema = 'robochat.vocabulary/1'\n[gestures.half_arrow]\nemit = ['HOVER']\n", encoding="utf-8")
    assert turn.tokens(load_vocabulary(f)) == ("HOVER",)
