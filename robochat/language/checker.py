"""Checks that need no robot: ranges, REPEAT limit, unknown macros, recursion.

Each rule is a small function returning the problem as a :class:`Finding` (or None), so the
batch checker (on the AST) and the live composer (token by token) apply the very same rules.
A finding is a value: its kind, the token and position it is about, and the facts its message
is rendered from; a caller that acts on a finding reads ``kind`` and ``facts``, never the words.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from enum import Enum
from typing import Any

from robochat.errors import EnvelopeError, RoboChatSemanticError
from robochat.language.nodes import Action, MacroDef, Pos, Program, Repeat, RunMacro, Script, SetParam, Stmt
from robochat.language.profile import Profile, default_profile

__all__ = [
    "MAX_DIGITS",
    "CheckedProgram",
    "Finding",
    "FindingKind",
    "MacroGraph",
    "check_program",
    "check_script",
    "macro_calls",
    "rule_digits",
    "rule_macro_def",
    "rule_nesting",
    "rule_param",
    "rule_repeat",
    "rule_run",
]

#: macro number -> the macro numbers its body runs
MacroGraph = Mapping[int, frozenset[int]]

#: The most digits a number may have (leading zeros included): every value a profile can
#: sensibly allow fits, and a float holds such a whole number exactly.
MAX_DIGITS = 15


class FindingKind(Enum):
    """What a check found; each member's value is the template its message is rendered from."""

    TOO_MANY_DIGITS = "a number has at most {limit} digits; this digit would be number {digits}"
    """A number longer than :data:`MAX_DIGITS` (facts: limit, digits)."""
    NESTED_TOO_DEEP = "blocks nested {depth} deep; limit max_nesting = {limit}"
    """REPEAT/MACRO blocks deeper than the envelope's ``max_nesting`` (facts: depth, limit)."""
    OUT_OF_RANGE = "{param} {value:g}{unit} is outside the allowed range {min:g} to {max:g}{unit}"
    """A parameter's value outside the profile's range (facts: param, value, unit, min, max)."""
    REPEAT_TOO_MANY = "REPEAT count {count} is above the limit of {limit} (limits.max_repeat)"
    """A REPEAT count above ``limits.max_repeat`` (facts: count, limit)."""
    MACRO_NOT_AT_TOP = "MACRO {number} is defined inside {inside}: macros are defined at the top level of a program"
    """A MACRO inside a block (facts: number, inside)."""
    MACRO_RUNS_ITSELF = "macro {number} runs itself: recursion is not allowed"
    """RUN of the macro being defined (facts: number)."""
    MACRO_UNDEFINED = "macro {number} is not defined (defined macros: {known})"
    """RUN of a macro nobody defined (facts: number, defined: the defined numbers, known: them as text)."""
    MACRO_RECURSION = "recursion: macro {chain}; a macro may not run itself, even through others"
    """RUN that reaches the macro being defined through others (facts: number, path, chain)."""
    UNKNOWN_PARAMETER = "unknown parameter {param}"
    """A parameter the profile does not have (facts: param)."""
    UNKNOWN_ACTION = "unknown action {name} for profile {profile!r}"
    """An action the profile does not have (facts: name, profile)."""


@dataclass(frozen=True)
class Finding:
    """One problem a check found. ``token`` and ``position`` (the token's 0-based index in the
    stream, None until a caller places it) say where; ``facts`` hold the values the message is
    rendered from (:attr:`message`, also ``str(finding)``)."""

    kind: FindingKind
    facts: tuple[tuple[str, Any], ...] = ()
    token: str = ""
    position: int | None = None

    @classmethod
    def of(cls, kind: FindingKind, **facts: Any) -> Finding:
        return cls(kind, tuple(facts.items()))

    def fact(self, name: str) -> Any:
        return dict(self.facts)[name]

    def at(self, token: str, position: int | None) -> Finding:
        return replace(self, token=token, position=position)

    @property
    def message(self) -> str:
        return self.kind.value.format(**dict(self.facts))

    def __str__(self) -> str:
        return self.message


def rule_digits(n_digits: int) -> Finding | None:
    if n_digits > MAX_DIGITS:
        return Finding.of(FindingKind.TOO_MANY_DIGITS, limit=MAX_DIGITS, digits=n_digits)
    return None


def rule_nesting(depth: int, profile: Profile) -> Finding | None:
    """``depth``: how many REPEAT/MACRO blocks the new block is inside, plus one."""
    limit = profile.envelope.max_nesting
    if depth > limit:
        return Finding.of(FindingKind.NESTED_TOO_DEEP, depth=depth, limit=limit)
    return None


def rule_param(param: str, value: float, profile: Profile) -> Finding | None:
    spec = profile.parameters[param]
    if not spec.min <= value <= spec.max:
        unit = f" {spec.unit}" if spec.unit else ""
        return Finding.of(FindingKind.OUT_OF_RANGE, param=param, value=value, unit=unit, min=spec.min, max=spec.max)
    return None


def rule_repeat(count: int, profile: Profile) -> Finding | None:
    limit = profile.limits.max_repeat
    if count > limit:
        return Finding.of(FindingKind.REPEAT_TOO_MANY, count=count, limit=limit)
    return None


def rule_macro_def(number: int, inside: str | None) -> Finding | None:
    if inside is not None:
        return Finding.of(FindingKind.MACRO_NOT_AT_TOP, number=number, inside=inside)
    return None


def _reaches(graph: MacroGraph, start: int, target: int) -> list[int] | None:
    """A call path start -> ... -> target, or None."""
    stack: list[tuple[int, list[int]]] = [(start, [start])]
    seen: set[int] = set()
    while stack:
        node, path = stack.pop()
        if node == target:
            return path
        if node in seen:
            continue
        seen.add(node)
        for nxt in graph.get(node, ()):
            stack.append((nxt, path + [nxt]))
    return None


def rule_run(number: int, graph: MacroGraph, defining: int | None) -> Finding | None:
    if defining is not None and number == defining:
        return Finding.of(FindingKind.MACRO_RUNS_ITSELF, number=number)
    if number not in graph:
        defined = tuple(sorted(graph))
        known = ", ".join(str(n) for n in defined) or "none"
        return Finding.of(FindingKind.MACRO_UNDEFINED, number=number, defined=defined, known=known)
    if defining is not None:
        path = _reaches(graph, number, defining)
        if path:
            chain = " -> ".join(str(n) for n in [defining, *path])
            return Finding.of(FindingKind.MACRO_RECURSION, number=number, path=tuple(path), chain=chain)
    return None


def macro_calls(body: Sequence[Stmt]) -> frozenset[int]:
    """The macro numbers a body runs (directly, at any nesting)."""
    out: set[int] = set()
    for s in body:
        if isinstance(s, RunMacro):
            out.add(s.number)
        elif isinstance(s, Repeat | MacroDef):
            out |= macro_calls(s.body)
    return frozenset(out)


class _Checker:
    def __init__(self, profile: Profile, macros: Mapping[int, MacroDef], ctx: dict[str, object]) -> None:
        self.profile = profile
        self.macros = dict(macros)
        self.graph: dict[int, frozenset[int]] = {n: macro_calls(m.body) for n, m in self.macros.items()}
        self.ctx = ctx

    def fail(self, finding: Finding, pos: Pos, token: str) -> RoboChatSemanticError:
        placed = finding.at(token, pos.index)
        err = RoboChatSemanticError(
            placed.message,
            token=token,
            index=pos.index,
            line=pos.line,
            column=pos.column,
            **self.ctx,  # type: ignore[arg-type]
        )
        err.finding = placed
        return err

    def nesting(self, s: Repeat | MacroDef, depth: int) -> None:
        problem = rule_nesting(depth, self.profile)
        if problem:
            pos = s.keyword_pos
            raise EnvelopeError(
                problem.message, limit="max_nesting", value=depth, token="REPEAT" if isinstance(s, Repeat) else "MACRO",
                index=pos.index, line=pos.line, column=pos.column, **self.ctx,  # type: ignore[arg-type]
            )  # fmt: skip

    def body(self, body: Sequence[Stmt], inside: str | None, defining: int | None, depth: int = 0) -> None:
        for s in body:
            if isinstance(s, SetParam):
                if s.param not in self.profile.parameters:
                    raise self.fail(Finding.of(FindingKind.UNKNOWN_PARAMETER, param=s.param), s.param_pos, s.param)
                problem = rule_param(s.param, s.value, self.profile)
                if problem:
                    raise self.fail(problem, s.param_pos, s.param)
            elif isinstance(s, Repeat):
                problem = rule_repeat(s.count, self.profile)
                if problem:
                    raise self.fail(problem, s.keyword_pos, "REPEAT")
                self.nesting(s, depth + 1)
                self.body(s.body, inside or "a REPEAT", defining, depth + 1)
            elif isinstance(s, MacroDef):
                problem = rule_macro_def(s.number, inside)
                if problem:
                    raise self.fail(problem, s.keyword_pos, "MACRO")
                self.nesting(s, depth + 1)
                self.body(s.body, f"MACRO {s.number}", s.number, depth + 1)
                self.macros[s.number] = s
                self.graph[s.number] = macro_calls(s.body)
            elif isinstance(s, RunMacro):
                problem = rule_run(s.number, self.graph, defining)
                if problem:
                    raise self.fail(problem, s.keyword_pos, "RUN")
            elif isinstance(s, Action) and s.name not in self.profile.actions:
                found = Finding.of(FindingKind.UNKNOWN_ACTION, name=s.name, profile=self.profile.name)
                raise self.fail(found, s.pos, s.name)


def check_program(
    program: Program,
    *,
    profile: Profile | None = None,
    macros: Mapping[int, MacroDef] | None = None,
    source: str | None = None,
    tokens: Sequence[str] | None = None,
    filename: str | None = None,
) -> dict[int, MacroDef]:
    """Check one program against the profile and the session's macros.

    Returns the macro table after the program (the input table is not modified). Raises
    :class:`RoboChatSemanticError` pointing at the offending token.
    """
    prof = profile or default_profile()
    ctx: dict[str, object] = {"source": source, "tokens": tokens, "filename": filename}
    checker = _Checker(prof, macros or {}, ctx)
    checker.body(program.body, None, None)
    return checker.macros


@dataclass(frozen=True, eq=False)
class CheckedProgram:
    """A program :func:`check_program` passed: the ``profile`` and the macro table (``before``)
    it was checked against, and the table after it (``macros``). The live composer hands one
    back on EXECUTE, and a :class:`~robochat.interpreter.Session` whose profile and macros are
    still those takes it without checking it again (:meth:`holds_for`)."""

    program: Program
    profile: Profile
    before: Mapping[int, MacroDef]
    macros: Mapping[int, MacroDef]
    #: The program as text (:func:`~robochat.language.render.render_text`), rendered once by
    #: the composer for the read-back and the program's events; None: not rendered.
    text: str | None = None

    def holds_for(self, profile: Profile, macros: Mapping[int, MacroDef]) -> bool:
        """Whether the check still holds: the same profile and the same macros (a program
        defining a macro may have ended, or been cut, since the composer checked this one)."""
        same_profile = profile is self.profile or profile == self.profile
        return same_profile and (macros is self.before or dict(macros) == dict(self.before))


def check_script(
    script: Script,
    *,
    profile: Profile | None = None,
    macros: Mapping[int, MacroDef] | None = None,
    source: str | None = None,
    tokens: Sequence[str] | None = None,
    filename: str | None = None,
) -> dict[int, MacroDef]:
    """Check every program in order; macros carry over from one program to the next."""
    table = dict(macros or {})
    for p in script.programs:
        table = check_program(p, profile=profile, macros=table, source=source, tokens=tokens, filename=filename)
    return table
