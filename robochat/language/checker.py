"""Checks that need no robot: ranges, REPEAT limit, unknown macros, recursion.

Each rule is a small function returning the problem in plain words (or None), so the batch
checker (on the AST) and the live composer (token by token) apply the very same rules.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from robochat.errors import EnvelopeError, RoboChatSemanticError
from robochat.language.nodes import Action, MacroDef, Pos, Program, Repeat, RunMacro, Script, SetParam, Stmt
from robochat.language.profile import Profile, default_profile

__all__ = [
    "MAX_DIGITS",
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


def rule_digits(n_digits: int) -> str | None:
    if n_digits > MAX_DIGITS:
        return f"a number has at most {MAX_DIGITS} digits; this digit would be number {n_digits}"
    return None


def rule_nesting(depth: int, profile: Profile) -> str | None:
    """``depth``: how many REPEAT/MACRO blocks the new block is inside, plus one."""
    limit = profile.envelope.max_nesting
    if depth > limit:
        return f"blocks nested {depth} deep; limit max_nesting = {limit}"
    return None


def rule_param(param: str, value: float, profile: Profile) -> str | None:
    spec = profile.parameters[param]
    if not spec.min <= value <= spec.max:
        unit = f" {spec.unit}" if spec.unit else ""
        return f"{param} {value:g}{unit} is outside the allowed range {spec.min:g} to {spec.max:g}{unit}"
    return None


def rule_repeat(count: int, profile: Profile) -> str | None:
    limit = profile.limits.max_repeat
    if count > limit:
        return f"REPEAT count {count} is above the limit of {limit} (limits.max_repeat)"
    return None


def rule_macro_def(number: int, inside: str | None) -> str | None:
    if inside is not None:
        return f"MACRO {number} is defined inside {inside}: macros are defined at the top level of a program"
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


def rule_run(number: int, graph: MacroGraph, defining: int | None) -> str | None:
    if defining is not None and number == defining:
        return f"macro {number} runs itself: recursion is not allowed"
    if number not in graph:
        known = ", ".join(str(n) for n in sorted(graph)) or "none"
        return f"macro {number} is not defined (defined macros: {known})"
    if defining is not None:
        path = _reaches(graph, number, defining)
        if path:
            chain = " -> ".join(str(n) for n in [defining, *path])
            return f"recursion: macro {chain}; a macro may not run itself, even through others"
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

    def fail(self, message: str, pos: Pos, token: str) -> RoboChatSemanticError:
        return RoboChatSemanticError(
            message,
            token=token,
            index=pos.index,
            line=pos.line,
            column=pos.column,
            **self.ctx,  # type: ignore[arg-type]
        )

    def nesting(self, s: Repeat | MacroDef, depth: int) -> None:
        problem = rule_nesting(depth, self.profile)
        if problem:
            pos = s.keyword_pos
            raise EnvelopeError(
                problem, limit="max_nesting", value=depth, token="REPEAT" if isinstance(s, Repeat) else "MACRO",
                index=pos.index, line=pos.line, column=pos.column, **self.ctx,  # type: ignore[arg-type]
            )  # fmt: skip

    def body(self, body: Sequence[Stmt], inside: str | None, defining: int | None, depth: int = 0) -> None:
        for s in body:
            if isinstance(s, SetParam):
                if s.param not in self.profile.parameters:
                    raise self.fail(f"unknown parameter {s.param}", s.param_pos, s.param)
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
                raise self.fail(f"unknown action {s.name} for profile {self.profile.name!r}", s.pos, s.name)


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
