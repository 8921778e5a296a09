"""Words to tokens: text files and token streams become one kind of token list.

Text: words separated by whitespace, case-insensitive, ``#`` starts a comment to the end of the
line; a word of digits (``90``) or a decimal (``2.5``) stands for its digit and POINT tokens.
A token stream (cards, gestures) is a sequence of words, one token each.

Tokens are ASCII: only ``0``-``9`` are digits (``\u0669`` or a fullwidth nine is not), and
case is folded the ASCII way, so ``TAKE_P\u0131CTURE`` (a dotless i) is not ``TAKE_PICTURE``.
A UTF-8 byte order mark at the start of a text is ignored.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from robochat.errors import RoboChatSyntaxError
from robochat.language.profile import EDITING, OUT_OF_BAND, Profile, default_profile

__all__ = ["Tok", "canonical_word", "describe_word", "is_digit", "tokenize", "tokenize_words"]

_NUMBER = re.compile(r"[0-9]+(?:\.[0-9]+)?\Z", re.ASCII)
_ASCII_UPPER = str.maketrans("abcdefghijklmnopqrstuvwxyz", "ABCDEFGHIJKLMNOPQRSTUVWXYZ")


def canonical_word(raw: str) -> str:
    """The word as the vocabulary spells it: stripped, ASCII letters upper-cased, nothing else
    folded (``str.upper`` maps ``\u017f`` to ``S``, so ``\u017fPEED`` would pass as ``SPEED``)."""
    return raw.strip().translate(_ASCII_UPPER)


def is_digit(word: str) -> bool:
    """One ASCII digit (``str.isdigit`` also accepts ``\u00b2`` and other scripts' digits)."""
    return len(word) == 1 and "0" <= word <= "9"


@dataclass(frozen=True)
class Tok:
    """One token. ``kind`` is the grammar terminal, ``word`` the canonical upper-case word.

    ``index`` is the position in the token list (0-based). ``line``/``column`` (1-based) are
    set for text; ``text`` is what the source said (``90`` yields two tokens with text "90").
    """

    kind: str
    word: str
    index: int
    line: int | None = None
    column: int | None = None
    text: str = ""


def describe_word(word: str, profile: Profile, shown: str | None = None) -> str | None:
    """Why a word cannot be a token of a program, or None when it can (``shown``: as written)."""
    if word in EDITING:
        return f"{word} is an editing token of the live composer; it cannot appear in a file"
    if word == "OK":
        return "OK confirms a program read back before it runs (watch --confirm); it is never part of a program"
    if word in OUT_OF_BAND:
        return f"{word} is out of band: it goes to the emergency-stop channel, never into a program"
    if is_digit(word):
        return None
    if word in profile.words():
        return None
    return f"unknown token {shown or word!r}: not in the vocabulary of profile {profile.name!r}"


def _classify(word: str, profile: Profile, words: dict[str, str]) -> str:
    if is_digit(word):
        return "DIGIT"
    return words.get(word, "")


def tokenize(
    source: str, *, profile: Profile | None = None, filename: str | None = None, allow_editing: bool = False
) -> list[Tok]:
    """Split program text into tokens with line and column.

    Raises :class:`RoboChatSyntaxError` at the first unknown word. Editing and out-of-band
    words are errors in text unless ``allow_editing`` (then they come back with their own kind).
    """
    prof = profile or default_profile()
    words = prof.words()
    out: list[Tok] = []
    if source.startswith("\ufeff"):  # a BOM; columns stay those an editor shows
        source = source[1:]
    for lineno, line in enumerate(source.splitlines(), start=1):
        code = line.split("#", 1)[0]
        for m in re.finditer(r"\S+", code):
            raw = m.group(0)
            col = m.start() + 1
            word = canonical_word(raw)
            if _NUMBER.match(word):
                offset = 0
                for ch in word:
                    kind = "POINT" if ch == "." else "DIGIT"
                    out.append(Tok(kind, "POINT" if ch == "." else ch, len(out), lineno, col + offset, raw))
                    offset += 1
                continue
            kind = _classify(word, prof, words)
            problem = None if kind else describe_word(word, prof, raw)
            if kind in EDITING + OUT_OF_BAND and not allow_editing:
                problem = describe_word(word, prof)
            if problem:
                raise RoboChatSyntaxError(
                    problem, token=raw, index=len(out), line=lineno, column=col, source=source,
                    expected=(), filename=filename,
                )  # fmt: skip
            out.append(Tok(kind, word, len(out), lineno, col, raw))
    return out


def tokenize_words(words: Iterable[str], *, profile: Profile | None = None, allow_editing: bool = False) -> list[Tok]:
    """Tokens of a stream of words (one token per word; ``90`` is not split here)."""
    prof = profile or default_profile()
    table = prof.words()
    seq: Sequence[str] = [str(w) for w in words]
    out: list[Tok] = []
    for i, raw in enumerate(seq):
        word = canonical_word(raw)
        kind = _classify(word, prof, table)
        problem = None if kind else describe_word(word, prof, raw)
        if kind in EDITING + OUT_OF_BAND and not allow_editing:
            problem = describe_word(word, prof)
        if problem:
            raise RoboChatSyntaxError(problem, token=raw, index=i, tokens=seq)
        out.append(Tok(kind, word, i, text=raw))
    return out
