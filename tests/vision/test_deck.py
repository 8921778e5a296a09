"""Decks: the shipped one is valid and complete; a bad deck names the file, the line and why."""

from __future__ import annotations

from pathlib import Path

import pytest

from robochat.errors import DataFileError, SourceError
from robochat.language import default_profile
from robochat.vision.deck import default_deck, load_deck, parse_deck

GOOD_HEAD = '[deck]\nname = "t"\n\n[gesture]\norigin = 50\nfree = 51\n\n[cards]\n'


def test_default_deck_covers_the_vocabulary_with_distinct_markers() -> None:
    deck = default_deck()
    assert set(deck.cards.values()) == set(default_profile().vocabulary())
    assert deck.origin not in deck.cards and deck.free not in deck.cards and deck.origin != deck.free


def test_example_deck_is_valid(repo_root: Path) -> None:
    deck = load_deck(repo_root / "examples" / "deck.toml")
    assert deck.cards and deck.origin != deck.free


def _error(tmp_path: Path, text: str) -> DataFileError:
    path = tmp_path / "mydeck.toml"
    path.write_text(text)
    with pytest.raises(DataFileError) as info:
        load_deck(path)
    assert str(path) in str(info.value)
    return info.value


def test_duplicate_id_names_the_line(tmp_path: Path) -> None:
    err = _error(tmp_path, GOOD_HEAD + '1 = "4"\n2 = "REPEAT"\n1 = "END"\n')
    assert err.line == 11 and "twice" in err.reason


def test_same_id_written_differently_is_a_duplicate(tmp_path: Path) -> None:
    err = _error(tmp_path, GOOD_HEAD + '7 = "4"\n"07" = "END"\n')
    assert err.line == 10 and "twice" in err.reason


def test_unknown_token_names_the_line_and_the_token(tmp_path: Path) -> None:
    err = _error(tmp_path, GOOD_HEAD + '1 = "4"\n2 = "JUMP"\n')
    assert err.line == 10 and "JUMP" in err.reason


def test_missing_gesture_cards(tmp_path: Path) -> None:
    err = _error(tmp_path, '[cards]\n1 = "4"\n')
    assert "gesture" in err.reason and err.line is not None
    err = _error(tmp_path, '[gesture]\norigin = 5\n[cards]\n1 = "4"\n')
    assert err.line == 1 and "free" in err.reason


def test_gesture_card_reused_as_token_card(tmp_path: Path) -> None:
    err = _error(tmp_path, GOOD_HEAD + '50 = "4"\n')
    assert err.line == 9 and "origin" in err.reason


def test_marker_outside_the_dictionary(tmp_path: Path) -> None:
    err = _error(tmp_path, GOOD_HEAD + '9999 = "4"\n')
    assert err.line == 9 and "outside" in err.reason
    err = _error(tmp_path, '[deck]\ndictionary = "DICT_4X4_50"\n[gesture]\norigin = 60\nfree = 1\n[cards]\n2 = "4"\n')
    assert err.line == 4


def test_bad_toml_and_unknown_dictionary(tmp_path: Path) -> None:
    err = _error(tmp_path, GOOD_HEAD + "1 = FOUR\n")
    assert err.line == 9
    err = _error(tmp_path, '[deck]\ndictionary = "DICT_NOPE"\n' + GOOD_HEAD[8:])
    assert err.line == 2


def test_tokens_are_case_insensitive_and_other_dictionaries_work() -> None:
    text = '[deck]\ndictionary = "DICT_6X6_250"\n[gesture]\norigin = 0\nfree = 1\n[cards]\n2 = "move_forward"\n'
    deck = parse_deck(text)
    assert deck.cards == {2: "MOVE_FORWARD"} and deck.dictionary == "DICT_6X6_250"


def test_missing_deck_file_is_a_source_error(tmp_path: Path) -> None:
    with pytest.raises(SourceError):
        load_deck(tmp_path / "nope.toml")
