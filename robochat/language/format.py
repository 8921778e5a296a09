"""``robochat fmt``: the canonical layout of a program file, keeping its comments and blank lines.

The canonical tokens are those of :func:`~robochat.language.render.render` (card words, one
digit per token, every program closed by EXECUTE); the layout is that of
:func:`~robochat.language.render.render_pretty` (one statement per line, blocks indented two
spaces). Formatting works on the lexed tokens rather than on the AST, so that each comment
stays attached to the token it followed:

* a comment alone on its line goes before the line of the next token, at its indentation;
* a comment after code stays at the end of the line of the token it followed (two spaces,
  then the comment), unless that token is no longer last on its line (a number split over
  lines): then it goes on its own line before it;
* a run of blank lines between two lines becomes one blank line; blank lines at the start and
  the end of the file go.

The result parses to the same programs, keeps every comment's text in order, and is its own
canonical form (``format_source(format_source(s)) == format_source(s)``).
"""

from __future__ import annotations

from dataclasses import dataclass
from decimal import Decimal

from robochat.language.checker import check_script
from robochat.language.lexer import Tok, tokenize
from robochat.language.parser import parse_toks
from robochat.language.profile import Profile
from robochat.language.render import number_tokens

__all__ = ["Comment", "comments", "format_source"]

_INDENT = "  "


@dataclass(frozen=True)
class Comment:
    """A ``#`` comment: where it starts (1-based), its text (``#`` included, trailing blanks
    removed) and whether it is alone on its line."""

    line: int
    column: int
    text: str
    own_line: bool


def comments(source: str) -> list[Comment]:
    """Every comment of ``source``, in order (lines split as the lexer splits them)."""
    out = []
    for lineno, line in enumerate(source.splitlines(), start=1):
        col = line.find("#")
        if col >= 0:
            out.append(Comment(lineno, col + 1, line[col:].rstrip(), not line[:col].strip()))
    return out


@dataclass(frozen=True)
class _Line:
    """One output line: its canonical words, its indentation, and the source tokens it holds."""

    words: tuple[str, ...]
    depth: int
    toks: tuple[Tok, ...]
    comment_depth: int  # where a comment just before it is indented (inside the block before END)


def _pos(t: Tok) -> tuple[int, int]:
    return (t.line or 0, t.column or 0)


def _number(run: list[Tok], consumer: Tok) -> tuple[str, ...]:
    text = "".join("." if t.kind == "POINT" else t.word for t in run)
    value: float | int = float(Decimal(text)) if consumer.kind == "PARAM" else int(text)
    return number_tokens(value)


def _lines(toks: list[Tok]) -> list[_Line]:
    """The canonical statement lines of already-parsed tokens (so their structure is valid)."""
    out: list[_Line] = []
    depth, i = 0, 0
    while i < len(toks):
        t = toks[i]
        if t.kind in ("DIGIT", "POINT"):
            j = i
            while toks[j].kind in ("DIGIT", "POINT"):
                j += 1
            group, consumer = toks[i : j + 1], toks[j]
            out.append(_Line(_number(group[:-1], consumer) + (consumer.word,), depth, tuple(group), depth))
            if consumer.kind in ("REPEAT", "MACRO"):
                depth += 1
            i = j + 1
            continue
        if t.kind == "END":
            depth -= 1
            out.append(_Line(("END",), depth, (t,), depth + 1))
        else:
            out.append(_Line((t.word,), depth, (t,), depth))
        i += 1
    if toks and toks[-1].kind != "EXECUTE":
        out.append(_Line(("EXECUTE",), 0, (), 0))  # the last EXECUTE may be omitted; canonically it is not
    return out


class _Writer:
    """Emits lines and comments in source order, keeping one blank line where the source had any."""

    def __init__(self, source: str) -> None:
        self.blank = [not line.strip() for line in source.splitlines()]
        self.out: list[str] = []
        self.last_line: int | None = None  # the source line of what was emitted last

    def _gap(self, line: int) -> None:
        if self.last_line is not None and any(self.blank[self.last_line : line - 1]):
            self.out.append("")
        self.last_line = max(line, self.last_line or 0)

    def comment(self, c: Comment, depth: int) -> None:
        self._gap(c.line)
        self.out.append(_INDENT * depth + c.text)

    def line(self, ln: _Line, trailing: Comment | None) -> None:
        if ln.toks:
            self._gap(ln.toks[0].line or 0)
            self.last_line = max(self.last_line or 0, ln.toks[-1].line or 0)
        text = _INDENT * ln.depth + " ".join(ln.words)
        self.out.append(text + (f"  {trailing.text}" if trailing else ""))


def _layout(source: str, lines: list[_Line]) -> str:
    pending = comments(source)
    w = _Writer(source)
    real = [ln for ln in lines if ln.toks]
    for k, ln in enumerate(real):
        end = _pos(ln.toks[-1])
        while pending and (pending[0].line, pending[0].column) < end:
            w.comment(pending.pop(0), ln.comment_depth)
        nxt = _pos(real[k + 1].toks[0]) if k + 1 < len(real) else None
        trailing = None
        if pending and not pending[0].own_line and (nxt is None or (pending[0].line, pending[0].column) < nxt):
            trailing = pending.pop(0)
        w.line(ln, trailing)
    for ln in lines[len(real) :]:  # the EXECUTE the file left implicit
        w.line(ln, None)
    for c in pending:
        w.comment(c, 0)
    return "\n".join(w.out) + "\n" if w.out else ""


def format_source(
    source: str, *, profile: Profile | None = None, filename: str | None = None, oneline: bool = False
) -> str:
    """The canonical form of a program file, comments and blank lines kept.

    ``oneline``: all the tokens on one line (the form of the paper's Fig. 1), the comments on
    lines of their own before it, except one that ended the last line. Raises the language's
    errors (syntax, unknown macro, range ...) for an invalid file: only a valid file is formatted.
    """
    toks = tokenize(source, profile=profile, filename=filename)
    script = parse_toks(toks, profile=profile, source=source, filename=filename)
    check_script(script, profile=profile, source=source, filename=filename)
    lines = _lines(toks)
    if oneline and lines:
        words = tuple(w for ln in lines for w in ln.words)
        lines = [_Line(words, 0, tuple(toks), 0)]
    return _layout(source, lines)
