"""The Lark parser for ``grammar/robochat.lark``, built once.

We feed Lark our own tokens (see :mod:`robochat.language.lexer`), so the grammar declares its
terminals and Lark gets a pass-through lexer.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from functools import cache
from typing import TYPE_CHECKING, Any

from lark import Lark, Token
from lark.lexer import Lexer

from robochat._resources import shared_file

if TYPE_CHECKING:  # pragma: no cover
    from robochat.language.lexer import Tok

__all__ = ["TERMINALS", "grammar_text", "lark_parser", "to_lark"]

#: Token classes the grammar declares.
TERMINALS = ("DIGIT", "POINT", "PARAM", "ACTION", "RESET", "REPEAT", "MACRO", "RUN", "END", "EXECUTE")


class _PassThrough(Lexer):
    """Lark 'lexer' whose input is already a sequence of :class:`lark.Token`."""

    def __init__(self, lexer_conf: Any) -> None:
        pass

    def lex(self, data: Iterable[Token]) -> Iterator[Token]:  # type: ignore[override]
        yield from data


@cache
def grammar_text() -> str:
    return shared_file("grammar", "robochat.lark").read_text(encoding="utf-8")


@cache
def lark_parser() -> Lark:
    """The LALR parser (strict: any conflict in the grammar is an error), built on first use."""
    return Lark(
        grammar_text(),
        parser="lalr",
        lexer=_PassThrough,
        start=["start", "live"],
        strict=True,
        propagate_positions=False,
        maybe_placeholders=False,
    )


def to_lark(t: Tok) -> Token:
    """A lark Token carrying our token's index in ``start_pos``."""
    return Token(t.kind, t.word, start_pos=t.index, line=t.line, column=t.column)
