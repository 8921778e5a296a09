"""The RoboChat abstract syntax tree: frozen dataclasses with positions.

Positions do not take part in equality, so ``parse(render(ast)) == ast`` holds although the
rendered text puts tokens elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = [
    "Action",
    "MacroDef",
    "Pos",
    "Program",
    "Repeat",
    "Reset",
    "RunMacro",
    "Script",
    "SetParam",
    "Stmt",
]


@dataclass(frozen=True)
class Pos:
    """Where a node starts: token index in the stream (0-based); line/column (1-based) for text."""

    index: int
    line: int | None = None
    column: int | None = None


_NOPOS = Pos(0)


def _pos() -> Pos:
    return field(default=_NOPOS, compare=False, repr=False)  # type: ignore[return-value]


@dataclass(frozen=True)
class SetParam:
    """``<value> PARAM``: set a parameter. ``pos`` is the first digit, ``param_pos`` the PARAM."""

    param: str
    value: float
    pos: Pos = _pos()
    param_pos: Pos = _pos()


@dataclass(frozen=True)
class Action:
    """An action word; it reads the current parameters when it runs."""

    name: str
    pos: Pos = _pos()


@dataclass(frozen=True)
class Reset:
    """``RESET``: every parameter back to the profile's default."""

    pos: Pos = _pos()


@dataclass(frozen=True)
class Repeat:
    """``<count> REPEAT body END``. ``keyword_pos`` is the REPEAT token."""

    count: int
    body: tuple[Stmt, ...]
    pos: Pos = _pos()
    keyword_pos: Pos = _pos()


@dataclass(frozen=True)
class MacroDef:
    """``<number> MACRO body END``: define (not run) a macro."""

    number: int
    body: tuple[Stmt, ...]
    pos: Pos = _pos()
    keyword_pos: Pos = _pos()


@dataclass(frozen=True)
class RunMacro:
    """``<number> RUN``: run a macro defined earlier in the session."""

    number: int
    pos: Pos = _pos()
    keyword_pos: Pos = _pos()


Stmt = SetParam | Action | Reset | Repeat | MacroDef | RunMacro


@dataclass(frozen=True)
class Program:
    """The statements up to one EXECUTE."""

    body: tuple[Stmt, ...]
    pos: Pos = _pos()


@dataclass(frozen=True)
class Script:
    """A file: programs separated by EXECUTE."""

    programs: tuple[Program, ...]
