"""Parse RoboChat: tokens -> Lark LALR -> a frozen AST with positions.

Lark's exceptions are mapped to :class:`RoboChatSyntaxError` here, at the boundary, and the
tree is converted to the AST after parsing (so no Lark ``VisitError`` wraps our errors).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from decimal import Decimal

from lark import Token, Tree
from lark.exceptions import UnexpectedInput, UnexpectedToken

from robochat.errors import EnvelopeError, PositionalError, RoboChatSyntaxError
from robochat.language.checker import rule_digits, rule_nesting
from robochat.language.explain import expand_expected, explain_unexpected
from robochat.language.grammar import lark_parser, to_lark
from robochat.language.lexer import Tok, tokenize, tokenize_words
from robochat.language.nodes import (
    Action,
    MacroDef,
    Pos,
    Program,
    Repeat,
    Reset,
    RunMacro,
    Script,
    SetParam,
    Stmt,
)
from robochat.language.profile import Profile, default_profile

__all__ = ["parse", "parse_program", "parse_tokens", "parse_toks", "to_lark"]


def _pos(tok: Tree | Token) -> Pos:
    t = _first(tok)
    return Pos(int(t.start_pos or 0), t.line, t.column)


def _first(tree: Tree | Token) -> Token:
    while isinstance(tree, Tree):
        tree = tree.children[0]
    return tree


def _whole(tree: Tree) -> int:
    return int("".join(str(c) for c in tree.children))


def _decimal(tree: Tree) -> float:
    whole, _point, *frac = tree.children
    return float(Decimal(f"{_whole(whole)}.{''.join(str(c) for c in frac)}"))


def _stmts(children: Iterable[Tree | Token]) -> tuple[Stmt, ...]:
    return tuple(_stmt(c) for c in children if isinstance(c, Tree))


def _stmt(tree: Tree) -> Stmt:
    kind = tree.data
    ch = tree.children
    if kind == "action":
        return Action(str(ch[0]), _pos(ch[0]))
    if kind == "reset":
        return Reset(_pos(ch[0]))
    if kind == "setter":
        num, param = ch
        value = float(_whole(num)) if num.data == "whole" else _decimal(num)
        return SetParam(str(param), value, _pos(num), _pos(param))
    if kind in ("repeat", "macro"):
        num, keyword, *body, _end = ch
        cls = Repeat if kind == "repeat" else MacroDef
        return cls(_whole(num), _stmts(body), _pos(num), _pos(keyword))
    if kind == "run":
        num, keyword = ch
        return RunMacro(_whole(num), _pos(num), _pos(keyword))
    raise AssertionError(f"grammar rule {kind!r} has no AST node")  # pragma: no cover


def _program(tree: Tree, at: Pos) -> Program:
    return Program(_stmts(tree.children), at)


def _syntax_error(
    exc: UnexpectedInput, toks: Sequence[Tok], profile: Profile, source: str | None, filename: str | None
) -> RoboChatSyntaxError:
    expected: set[str] = set(getattr(exc, "expected", ()) or ())
    tok = getattr(exc, "token", None)
    index = len(toks) if tok is None or tok.type == "$END" else int(tok.start_pos or 0)
    message, at = explain_unexpected(toks, index, expected, profile)
    words = [t.text or t.word for t in toks]
    if at < len(toks):
        t = toks[at]
        line, col, shown = t.line, t.column, t.word
        if t.text and t.line is not None and len(t.text) > 1 and t.kind in ("DIGIT", "POINT"):
            shown = t.word
    else:
        shown = None
        line, col = None, None
        if source is not None:
            lines = source.splitlines() or [""]
            line, col = len(lines), len(lines[-1].rstrip()) + 2 if lines[-1].strip() else 1
    return RoboChatSyntaxError(
        message,
        token=shown,
        index=at,
        line=line,
        column=col,
        expected=expand_expected(expected - {"$END"}, profile),
        source=source,
        tokens=None if source is not None else words,
        filename=filename,
    )


def _bounds(toks: Sequence[Tok], profile: Profile) -> tuple[str, str | None, int, Tok] | None:
    """The first token past the lexical bounds: a number too long, or a block nested too deep.

    Checked on the tokens, before the parser builds anything, so a hostile file costs time
    in proportion to its length (no recursion as deep as the nesting, no 5000-digit int)."""
    digits = 0
    depth = 0
    for t in toks:
        kind = t.kind
        if kind == "DIGIT":
            digits += 1
            problem = rule_digits(digits)
            if problem:
                return problem.message, None, digits, t
            continue
        if kind != "POINT":
            digits = 0
        if kind in ("REPEAT", "MACRO"):
            depth += 1
            problem = rule_nesting(depth, profile)
            if problem:
                return problem.message, "max_nesting", depth, t
        elif kind == "END" and depth:
            depth -= 1
        elif kind == "EXECUTE":
            depth = 0
    return None


def parse_toks(
    toks: Sequence[Tok], *, profile: Profile | None = None, source: str | None = None, filename: str | None = None
) -> Script:
    """Parse already-lexed tokens into a :class:`Script`."""
    prof = profile or default_profile()
    bad = _bounds(toks, prof)
    if bad is not None:
        message, limit, value, t = bad
        where = {
            "token": t.word, "index": t.index, "line": t.line, "column": t.column, "source": source,
            "tokens": None if source is not None else [x.text or x.word for x in toks], "filename": filename,
        }  # fmt: skip
        err: PositionalError
        if limit is None:
            err = RoboChatSyntaxError(message, **where)  # type: ignore[arg-type]
        else:
            err = EnvelopeError(message, limit=limit, value=value, **where)
        raise err
    try:
        tree = lark_parser().parse([to_lark(t) for t in toks], start="start")  # type: ignore[arg-type]
    except UnexpectedToken as exc:
        raise _syntax_error(exc, toks, prof, source, filename) from None
    except UnexpectedInput as exc:  # pragma: no cover - the pass-through lexer raises no others
        raise _syntax_error(exc, toks, prof, source, filename) from None
    programs: list[Program] = []
    children = tree.children
    # children alternate: program (EXECUTE program)*; a program's position is its first token
    next_start = 0
    for child in children:
        if isinstance(child, Token):
            next_start = int(child.start_pos or 0) + 1
            continue
        first = toks[next_start] if next_start < len(toks) else None
        at = Pos(next_start, first.line, first.column) if first else Pos(next_start)
        programs.append(_program(child, at))
    if len(programs) > 1 and not programs[-1].body:
        programs.pop()  # the file ended with EXECUTE
    elif len(programs) == 1 and not programs[0].body:
        programs.pop()
    return Script(tuple(programs))


def parse(source: str, *, profile: Profile | None = None, filename: str | None = None) -> Script:
    """Parse the text of a ``.rc`` file (programs separated by EXECUTE)."""
    toks = tokenize(source, profile=profile, filename=filename)
    return parse_toks(toks, profile=profile, source=source, filename=filename)


def parse_tokens(words: Iterable[str], *, profile: Profile | None = None) -> Script:
    """Parse a token stream (one word per card), positions are token indices."""
    toks = tokenize_words(words, profile=profile)
    return parse_toks(toks, profile=profile)


def parse_program(source: str, *, profile: Profile | None = None, filename: str | None = None) -> Program:
    """Parse text holding exactly one program (a trailing EXECUTE is optional)."""
    script = parse(source, profile=profile, filename=filename)
    if len(script.programs) != 1:
        raise RoboChatSyntaxError(
            f"expected exactly one program, found {len(script.programs)}",
            index=0, line=1, column=1, source=source, filename=filename,
        )  # fmt: skip
    return script.programs[0]
