"""Plain-words explanations of syntax errors, shared by the batch parser and the composer."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from robochat.language.lexer import Tok
from robochat.language.profile import Profile

__all__ = ["expand_expected", "explain_unexpected", "number_text", "open_blocks"]

_CONSUMERS = {"PARAM", "REPEAT", "MACRO", "RUN"}


def expand_expected(kinds: Iterable[str], profile: Profile) -> tuple[str, ...]:
    """Token classes to the words a diver could show, in vocabulary order."""
    ks = set(kinds)
    return tuple(w for w in profile.vocabulary() if profile.kind(w) in ks)


def _say(kinds: Iterable[str], profile: Profile) -> str:
    names = {
        "DIGIT": "a digit",
        "POINT": "POINT",
        "PARAM": f"a parameter ({', '.join(profile.parameters)})",
        "ACTION": "an action",
        "$END": "the end of the input",
    }
    order = ["DIGIT", "POINT", "PARAM", "ACTION", "RESET", "REPEAT", "MACRO", "RUN", "END", "EXECUTE", "$END"]
    ks = [k for k in order if k in set(kinds)]
    words = [names.get(k, k) for k in ks]
    if len(words) <= 1:
        return "".join(words) or "nothing"
    return ", ".join(words[:-1]) + " or " + words[-1]


def number_text(tokens: Sequence[Tok], end: int) -> str:
    """The number written by the digit/POINT tokens just before ``end`` (``9 0`` -> ``90``)."""
    i = end
    while i > 0 and tokens[i - 1].kind in ("DIGIT", "POINT"):
        i -= 1
    return "".join("." if t.kind == "POINT" else t.word for t in tokens[i:end])


def open_blocks(tokens: Sequence[Tok], end: int) -> list[Tok]:
    """REPEAT/MACRO tokens before ``end`` that no END has closed yet (innermost last)."""
    stack: list[Tok] = []
    for t in tokens[:end]:
        if t.kind in ("REPEAT", "MACRO"):
            stack.append(t)
        elif t.kind == "END" and stack:
            stack.pop()
        elif t.kind == "EXECUTE":
            stack.clear()
    return stack


def _where(t: Tok) -> str:
    return f"{t.line}:{t.column}" if t.line is not None else f"token {t.index + 1}"


def explain_unexpected(tokens: Sequence[Tok], index: int, expected: Iterable[str], profile: Profile) -> tuple[str, int]:
    """Why ``tokens[index]`` (or the end, when ``index == len(tokens)``) cannot come here.

    Returns the message and the index of the token the error should point at.
    """
    exp = set(expected) - {"$END"} if index < len(tokens) else set(expected)
    found = tokens[index] if index < len(tokens) else None
    prev = tokens[index - 1] if index > 0 else None
    what = found.word if found else "the end of the input"
    if prev is not None and prev.kind == "POINT" and exp <= {"DIGIT"}:
        return f"POINT must be followed by a digit, not {what}", index
    if prev is not None and prev.kind == "DIGIT" and exp and exp <= _CONSUMERS | {"DIGIT", "POINT"}:
        num = number_text(tokens, index)
        if "REPEAT" not in exp:  # after a decimal point only a parameter fits
            if found is not None and found.kind in ("REPEAT", "MACRO", "RUN"):
                return (
                    f"{found.word} needs a whole number, but {num} has a decimal point "
                    f"(a fraction can only set a parameter)",
                    index,
                )
            return f"the number {num} must be followed by a parameter ({', '.join(profile.parameters)})", index
        return f"the number {num} must be followed by a parameter, REPEAT, MACRO or RUN, not {what}", index
    if found is not None:
        if found.kind == "END":
            return "END without a matching REPEAT or MACRO", index
        if found.kind in ("PARAM", "REPEAT", "MACRO", "RUN"):
            role = {
                "PARAM": f"the value to set, e.g. 2 {found.word}",
                "REPEAT": "how many times, e.g. 4 REPEAT",
                "MACRO": "the macro's number, e.g. 1 MACRO",
                "RUN": "the macro's number, e.g. 1 RUN",
            }[found.kind]
            return f"{found.word} must follow a number: {role}", index
        if found.kind == "POINT":
            return "POINT must follow a digit (write 0 POINT 5, not POINT 5)", index
    blocks = open_blocks(tokens, index)
    if "END" in exp and blocks:
        blk = blocks[-1]
        if found is None:
            return f"this {blk.word} is never closed: expected END before the end of the input", blk.index
        return f"this {blk.word} is never closed: expected END before {what} at {_where(found)}", blk.index
    return f"unexpected {what}; expected {_say(exp, profile)}", index
