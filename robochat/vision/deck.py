"""Card decks: which marker id stands for which token, and which two cards draw gestures.

A deck is a TOML file (the default ships as ``robochat/data/deck.toml``)::

    [deck]
    name = "default"
    dictionary = "DICT_APRILTAG_36h11"   # any predefined ArUco / AprilTag dictionary

    [gesture]                            # the two gesture cards (paper IV-G)
    origin = 50
    free = 51

    [cards]                              # marker id = token
    0 = "0"
    11 = "REPEAT"

Tokens are checked against the language vocabulary of the robot profile. Every error names
the file, the line and the reason: tomllib gives no line numbers for keys, so we find the
line by scanning the text.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from robochat._resources import data_file
from robochat.errors import DataFileError, InputError
from robochat.fileio import read_text
from robochat.language.profile import Profile, default_profile
from robochat.vision.markers import DEFAULT_DICTIONARY, dictionary_size

__all__ = ["Deck", "default_deck", "load_deck", "parse_deck"]


@dataclass(frozen=True)
class Deck:
    """A card deck. ``cards`` maps marker id to token (upper case)."""

    cards: Mapping[int, str]
    origin: int
    free: int
    dictionary: str = DEFAULT_DICTIONARY
    name: str = "deck"
    path: str | None = None

    def token(self, marker_id: int) -> str | None:
        return self.cards.get(marker_id)

    def marker_for(self, token: str) -> int:
        """The (lowest) marker id of a token; :class:`InputError` if the deck lacks it."""
        word = token.upper()
        for marker_id in sorted(self.cards):
            if self.cards[marker_id] == word:
                return marker_id
        raise InputError(f"the deck {self.name!r} has no card for {token!r}")

    @property
    def gesture_cards(self) -> tuple[int, int]:
        return (self.origin, self.free)


_MAX_ID_DIGITS = 9  # every marker dictionary has fewer than 10**9 ids


def _is_id(text: str) -> bool:
    """ASCII digits only (``str.isdigit`` takes ``²``), and few enough for ``int()``."""
    t = text.strip()
    return 0 < len(t) <= _MAX_ID_DIGITS and t.isascii() and t.isdigit()


def _line_of(text: str, section: str | None, key: str) -> int | None:
    """1-based line where ``key`` is assigned (inside ``[section]`` when given)."""
    current: str | None = None
    pattern = re.compile(rf"""^\s*(?:"{re.escape(key)}"|'{re.escape(key)}'|{re.escape(key)})\s*=""")
    for number, line in enumerate(text.splitlines(), start=1):
        head = re.match(r"^\s*\[\s*([^\]]+?)\s*\]", line)
        if head:
            current = head.group(1)
            if section is None and current == key:
                return number
            continue
        if (section is None or current == section) and pattern.match(line):
            return number
    return None


def _section_line(text: str, section: str) -> int | None:
    for number, line in enumerate(text.splitlines(), start=1):
        if re.match(rf"^\s*\[\s*{re.escape(section)}\s*\]", line):
            return number
    return None


def _duplicate_key(text: str, section: str) -> tuple[str, int] | None:
    """The first key assigned twice in ``[section]`` as (key, line of the second time)."""
    seen: dict[str, int] = {}
    current: str | None = None
    for number, line in enumerate(text.splitlines(), start=1):
        head = re.match(r"^\s*\[\s*([^\]]+?)\s*\]", line)
        if head:
            current = head.group(1)
            continue
        if current != section:
            continue
        m = re.match(r"""^\s*(?:"([^"]*)"|'([^']*)'|([A-Za-z0-9_-]+))\s*=""", line)
        if not m:
            continue
        key = next(g for g in m.groups() if g is not None)
        norm = (key.lstrip("0") or "0") if key.isdigit() else key
        if norm in seen:
            return key, number
        seen[norm] = number
    return None


def parse_deck(text: str, *, path: str = "<deck>", profile: Profile | None = None) -> Deck:
    """Parse and validate a deck; :class:`DataFileError` names ``path``, the line and why."""
    dup = _duplicate_key(text, "cards")
    if dup is not None:
        key, where = dup
        raise DataFileError(f"marker id {key} is given twice in [cards]", path=path, line=where)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        raise DataFileError(
            f"not valid TOML: {exc}", path=path, line=int(m.group(1)) if m else None
        ) from None
    prof = profile or default_profile()
    vocabulary = set(prof.vocabulary())

    head = data.get("deck", {})
    if not isinstance(head, dict):
        raise DataFileError("[deck] must be a table", path=path, line=_line_of(text, None, "deck"))
    dictionary = head.get("dictionary", DEFAULT_DICTIONARY)
    try:
        size = dictionary_size(str(dictionary))
    except InputError as exc:
        raise DataFileError(str(exc), path=path, line=_line_of(text, "deck", "dictionary")) from None
    name = str(head.get("name", Path(path).stem))

    def marker_id(value: Any, section: str, key: str, what: str) -> int:
        line = _line_of(text, section, key)
        if isinstance(value, str) and _is_id(value):
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int):
            raise DataFileError(f"{what}: expected a marker id (an integer), got {value!r}", path=path, line=line)
        if not 0 <= value < size:
            raise DataFileError(
                f"{what}: marker id {value} is outside {dictionary} (0..{size - 1})", path=path, line=line
            )
        return value

    gesture = data.get("gesture")
    if not isinstance(gesture, dict) or "origin" not in gesture or "free" not in gesture:
        line = _section_line(text, "gesture")
        raise DataFileError(
            "no gesture cards: the deck needs a [gesture] table with `origin = <id>` and `free = <id>`",
            path=path,
            line=line if line is not None else 1,
        )
    origin = marker_id(gesture["origin"], "gesture", "origin", "[gesture] origin")
    free = marker_id(gesture["free"], "gesture", "free", "[gesture] free")
    if origin == free:
        raise DataFileError(
            f"the gesture cards must differ; origin and free are both {origin}",
            path=path,
            line=_line_of(text, "gesture", "free"),
        )

    table = data.get("cards")
    if not isinstance(table, dict) or not table:
        line = _section_line(text, "cards")
        raise DataFileError(
            "no cards: the deck needs a [cards] table of `<marker id> = \"<token>\"`",
            path=path,
            line=line if line is not None else 1,
        )
    cards: dict[int, str] = {}
    for key, token in table.items():
        line = _line_of(text, "cards", key)
        if not _is_id(key):
            raise DataFileError(
                f"[cards] key {key[:20]!r} is not a marker id (an integer of at most {_MAX_ID_DIGITS} digits)",
                path=path,
                line=line,
            )
        mid = marker_id(int(key), "cards", key, f"[cards] {key}")
        if mid in cards:
            raise DataFileError(f"marker id {mid} is given twice in [cards]", path=path, line=line)
        if mid in (origin, free):
            role = "origin" if mid == origin else "free"
            raise DataFileError(
                f"marker id {mid} is already the {role} gesture card; a card has one meaning",
                path=path,
                line=line,
            )
        if not isinstance(token, str) or not token.isascii() or token.upper() not in vocabulary:
            raise DataFileError(
                f"unknown token {token!r} for marker {mid}; expected a word of the profile "
                f"{prof.name!r} (see `robochat tokens`)",
                path=path,
                line=line,
            )
        cards[mid] = token.upper()
    return Deck(cards=cards, origin=origin, free=free, dictionary=str(dictionary), name=name, path=path)


def load_deck(path: str | Path, *, profile: Profile | None = None) -> Deck:
    """Read a deck file; a missing file is a :class:`SourceError`, a bad one a :class:`DataFileError`."""
    p = Path(path)
    return parse_deck(read_text(p, "the deck"), path=str(p), profile=profile)


@cache
def default_deck() -> Deck:
    """The deck shipped in the package (``robochat/data/deck.toml``)."""
    return load_deck(data_file("deck.toml"))
