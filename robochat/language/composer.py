"""The live composer: a program built one token (card or gesture) at a time.

Every token is checked the moment it arrives: syntax through Lark's interactive parser, and
the checks that need no robot (ranges, REPEAT limit, unknown macros, recursion) through the
same rules as :mod:`robochat.language.checker`. A rejected token changes nothing, and the
diver is told why and which tokens would fit. DELETE undoes the last token, CLEAR discards
the unfinished program, EXECUTE hands back the checked program. The program's tree is built
as the tokens arrive (nothing is parsed again on EXECUTE), and EXECUTE runs the batch checker on
it once: the :class:`~robochat.language.checker.CheckedProgram` it hands back reaches a session
that runs it without checking it again.

The macros defined by earlier programs come from a :class:`MacroSource`. In a live session
that is a :class:`MacroTable` the live layer keeps up to date with the
:class:`~robochat.interpreter.Session`, which keeps only what programs that ran defined: a
program the robot refused leaves no macro behind, here either. A composer on its own (no source)
keeps its own table and counts every program it hands back as run.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from decimal import Decimal
from typing import Protocol

from lark.exceptions import UnexpectedToken

from robochat.errors import RoboChatError, RoboChatSemanticError, RoboChatSyntaxError
from robochat.language.checker import (
    CheckedProgram,
    Finding,
    check_program,
    macro_calls,
    rule_digits,
    rule_macro_def,
    rule_nesting,
    rule_param,
    rule_repeat,
    rule_run,
)
from robochat.language.explain import expand_expected, explain_unexpected, number_text
from robochat.language.grammar import lark_parser, to_lark
from robochat.language.lexer import Tok, canonical_word, describe_word
from robochat.language.nodes import Action, MacroDef, Pos, Program, Repeat, Reset, RunMacro, SetParam, Stmt
from robochat.language.profile import EDITING, OUT_OF_BAND, Profile, default_profile
from robochat.language.render import render_text

__all__ = ["Composer", "Feedback", "MacroSource", "MacroTable"]


class MacroSource(Protocol):
    """Read-only: the macros earlier programs defined (a session, or the composer's own table)."""

    @property
    def macros(self) -> Mapping[int, MacroDef]: ...


@dataclass
class MacroTable:
    """A macro table held as a value: the composer's own when it has no source (every program
    handed back counts as run). The live layer gives the composer a read-only view of its
    session's macros instead (any :class:`MacroSource`), so the language never imports the
    interpreter."""

    macros: Mapping[int, MacroDef]


@dataclass(frozen=True)
class Feedback:
    """What happened to one fed token."""

    token: str
    accepted: bool
    reason: str = ""
    expected: tuple[str, ...] = ()
    pending: tuple[str, ...] = ()
    program: Program | None = None
    error: RoboChatError | None = None
    #: The checker's finding when a check rule refused the token (kind, token, position, facts).
    finding: Finding | None = None
    #: On EXECUTE: ``program`` as the checker passed it, with what it was checked against.
    checked: CheckedProgram | None = None

    def __bool__(self) -> bool:
        return self.accepted


@dataclass(frozen=True)
class _Block:
    kind: str  # REPEAT or MACRO
    number: int
    runs: frozenset[int] = frozenset()
    pos: Pos = Pos(0)  # its number's first digit
    keyword_pos: Pos = Pos(0)


@dataclass(frozen=True)
class _State:
    """Everything the composer knows after a prefix of tokens (immutable but for the parser)."""

    parser: object  # lark InteractiveParser, copied before every feed
    toks: tuple[Tok, ...] = ()
    words: tuple[str, ...] = ()
    blocks: tuple[_Block, ...] = ()
    graph: Mapping[int, frozenset[int]] = field(default_factory=dict)  # macros this program defines
    # The tree so far: the program's statements, then those of each open block (innermost last).
    bodies: tuple[tuple[Stmt, ...], ...] = ((),)


class Composer:
    """Feed tokens with :meth:`feed`; on EXECUTE the returned :class:`Feedback` holds the program.

    ``source`` is where the macros of earlier programs are read, at every token (in a live
    session: the session, see the module docstring). Without one, ``macros`` (macro number ->
    definition) starts the composer's own table, which each program handed back updates.
    """

    def __init__(
        self,
        profile: Profile | None = None,
        macros: Mapping[int, MacroDef] | None = None,
        *,
        source: MacroSource | None = None,
    ) -> None:
        if source is not None and macros is not None:
            raise ValueError("give the composer macros or a source of macros, not both")
        self.profile = profile or default_profile()
        self._own: MacroTable | None = None
        if source is None:
            source = self._own = MacroTable(dict(macros or {}))
        self.source: MacroSource = source
        self._accepts: dict[tuple[object, ...], tuple[str, ...]] = {}
        self._stack: list[_State] = [self._fresh()]

    @property
    def macros(self) -> Mapping[int, MacroDef]:
        """The macros earlier programs defined, as the source says now."""
        return self.source.macros

    def _known(self) -> dict[int, frozenset[int]]:
        """Which macros each macro of earlier programs runs, read from the source now (a diver's
        table holds a handful of macros: no cache to go stale)."""
        return {n: macro_calls(m.body) for n, m in self.source.macros.items()}

    def _fresh(self) -> _State:
        parser = lark_parser().parse_interactive(start="live")
        # The composer only asks Lark whether tokens fit; it builds the program's tree itself
        # (_grown). Without callbacks Lark builds no trees (it reduces into fresh lists), so
        # parser copies can share the value stack: tree building mutates children in place.
        conf = copy.copy(parser.parser_state.parse_conf)
        conf.callbacks = {}
        parser.parser_state.parse_conf = conf
        return _State(parser)

    @property
    def pending(self) -> tuple[str, ...]:
        """The unfinished program's tokens."""
        return self._stack[-1].words

    def expected(self) -> tuple[str, ...]:
        """The tokens the grammar would accept next (semantic checks may still refuse one)."""
        parser = self._stack[-1].parser
        # What LALR accepts depends only on the state stack: cache it, accepts() is costly.
        key = tuple(parser.parser_state.state_stack)  # type: ignore[attr-defined]
        hit = self._accepts.get(key)
        if hit is None:
            hit = self._accepts[key] = expand_expected(parser.accepts(), self.profile)  # type: ignore[attr-defined]
        return hit

    def clear(self) -> None:
        """Discard the unfinished program."""
        self._stack = [self._fresh()]

    def _reject(self, word: str, reason: str, err: RoboChatError | None = None) -> Feedback:
        return Feedback(word, False, reason, self.expected(), self.pending, None, err)

    def _ok(self, word: str, program: Program | None = None, reason: str = "") -> Feedback:
        return Feedback(word, True, reason, self.expected(), self.pending, program)

    def would_accept(self, words: Sequence[str]) -> bool:
        """Whether :meth:`feed_all` would accept every one of ``words`` now (none: False). The
        composer is left as it was, its macro table included (a trial EXECUTE defines nothing)."""
        return bool(words) and all(fb.accepted for fb in self.trial(words))

    def trial(self, words: Sequence[str]) -> tuple[Feedback, ...]:
        """What :meth:`feed_all` would answer to ``words`` now (the programs an EXECUTE would
        hand back included), the composer left as it was, its macro table included."""
        trial = copy.copy(self)
        # The states are immutable (the parser is copied before every feed): the trial gets its
        # own stack, and no macro table of its own to update on EXECUTE.
        trial._stack = list(self._stack)
        trial._own = None
        return trial.feed_all([str(w).upper() for w in words])

    def feed_all(self, words: Sequence[str]) -> tuple[Feedback, ...]:
        """Feed several tokens as one unit (say, all a gesture emits): all or nothing.

        Stops at the first rejected token and puts the composer back as it was before the first
        word, so the feedback ends with that rejection. A program handed back on an EXECUTE within
        ``words`` is not taken back: the rollback reaches only to the last EXECUTE.
        """
        saved = list(self._stack)
        out: list[Feedback] = []
        for w in words:
            fb = self.feed(w)
            out.append(fb)
            if fb.program is not None:
                saved = list(self._stack)
            if not fb.accepted:
                self._stack = saved
                break
        return tuple(out)

    def feed(self, word: str) -> Feedback:
        """Offer one token. Never raises for bad tokens: the feedback says what was wrong."""
        w = canonical_word(str(word))
        if w == "DELETE":
            if len(self._stack) == 1:
                return self._reject(w, "DELETE: there is no token to delete")
            gone = self._stack.pop().toks[-1].word
            return self._ok(w, reason=f"deleted {gone}")
        if w == "CLEAR":
            self.clear()
            return self._ok(w, reason="cleared the unfinished program")
        if w in OUT_OF_BAND:
            if w == "OK":
                why = "OK confirms a program read back (--confirm): there is none to confirm"
                index = len(self._stack[-1].toks)
                return self._reject(w, why, RoboChatSyntaxError(why, token=w, index=index, tokens=self._words_with(w)))
            return self._reject(w, f"{w} is out of band: route it to the emergency-stop channel")
        state = self._stack[-1]
        index = len(state.toks)
        kind = self.profile.kind(w) or ""
        if not kind or kind in EDITING:
            problem = describe_word(w, self.profile) or f"unknown token {w!r}"
            err: RoboChatError = RoboChatSyntaxError(problem, token=w, index=index, tokens=self._words_with(w))
            return self._reject(w, problem, err)
        tok = Tok(kind, w, index, text=w)
        toks = state.toks + (tok,)
        parser = state.parser.copy(deepcopy_values=False)  # type: ignore[attr-defined]
        try:
            parser.feed_token(to_lark(tok))
        except UnexpectedToken as exc:
            reason, _at = explain_unexpected(toks, index, set(exc.expected or ()), self.profile)
            err = RoboChatSyntaxError(
                reason, token=w, index=index, tokens=self._words_with(w),
                expected=expand_expected(exc.expected or (), self.profile),
            )  # fmt: skip
            return self._reject(w, reason, err)
        new, trouble = self._semantics(state, tok, toks)
        if trouble:
            found = trouble.at(w, index)
            err = RoboChatSemanticError(found.message, token=w, index=index, tokens=self._words_with(w))
            err.finding = found
            return replace(self._reject(w, found.message, err), finding=found)
        assert new is not None
        new = replace(new, parser=parser, toks=toks)
        if kind == "EXECUTE":
            return self._execute(w, new)
        self._stack.append(new)
        return self._ok(w)

    def _words_with(self, word: str) -> list[str]:
        return [*self.pending, word]

    def _semantics(self, state: _State, tok: Tok, toks: tuple[Tok, ...]) -> tuple[_State | None, Finding | None]:
        """Apply the checker's rules to the token that just parsed; the new state or a problem."""
        blocks, graph = state.blocks, state.graph
        num = number_text(toks, tok.index)
        defining = next((b.number for b in blocks if b.kind == "MACRO"), None)
        problem: Finding | None = None
        if tok.kind == "DIGIT":
            problem = rule_digits(sum(ch != "." for ch in number_text(toks, tok.index + 1)))
        elif tok.kind == "PARAM":
            problem = rule_param(tok.word, float(num), self.profile)
        elif tok.kind in ("REPEAT", "MACRO"):
            problem = rule_nesting(len(blocks) + 1, self.profile)
        if problem:
            return None, problem
        head = Pos(tok.index - len(num))  # where the number before the keyword starts
        if tok.kind == "REPEAT":
            problem = rule_repeat(int(num), self.profile)
            blocks = blocks + (_Block("REPEAT", int(num), pos=head, keyword_pos=Pos(tok.index)),)
        elif tok.kind == "MACRO":
            inside = None
            if blocks:
                inside = "a REPEAT" if blocks[0].kind == "REPEAT" else f"MACRO {blocks[0].number}"
            problem = rule_macro_def(int(num), inside)
            blocks = blocks + (_Block("MACRO", int(num), pos=head, keyword_pos=Pos(tok.index)),)
        elif tok.kind == "RUN":
            problem = rule_run(int(num), {**self._known(), **graph}, defining)
            blocks = tuple(replace(b, runs=b.runs | {int(num)}) if b.kind == "MACRO" else b for b in blocks)
        closed = None
        if tok.kind == "END" and blocks:
            closed, blocks = blocks[-1], blocks[:-1]
            if closed.kind == "MACRO":
                graph = {**graph, closed.number: closed.runs}
        if problem:
            return None, problem
        bodies = _grown(state.bodies, tok, num, head, closed)
        return _State(state.parser, toks, state.words + (tok.word,), blocks, graph, bodies), None

    def _execute(self, word: str, state: _State) -> Feedback:
        program = Program(state.bodies[0], Pos(0))
        tokens = [t.word for t in state.toks]
        before = self.macros
        try:  # the incremental rules already passed; this is the batch checker's word on it
            macros = check_program(program, profile=self.profile, macros=before, tokens=tokens)
        except RoboChatSemanticError as err:
            return self._reject(word, err.message, err)
        if self._own is not None:
            self._own.macros = macros
        self._stack = [self._fresh()]
        checked = CheckedProgram(program, self.profile, before, macros, render_text(program))
        return Feedback(word, True, "program complete", self.expected(), (), program, checked=checked)


def _grown(
    bodies: tuple[tuple[Stmt, ...], ...], tok: Tok, num: str, head: Pos, closed: _Block | None
) -> tuple[tuple[Stmt, ...], ...]:
    """The tree after ``tok`` (it parsed, and the rules passed): the node it completes appended
    to the innermost open body, as the batch parser builds it (``num``: the number written just
    before it, starting at ``head``; ``closed``: the block an END closes)."""
    kind = tok.kind
    at = Pos(tok.index)
    node: Stmt
    if kind in ("DIGIT", "POINT", "EXECUTE"):
        return bodies
    if kind in ("REPEAT", "MACRO"):
        return bodies + ((),)
    if kind == "END":
        assert closed is not None
        cls = Repeat if closed.kind == "REPEAT" else MacroDef
        node = cls(closed.number, bodies[-1], closed.pos, closed.keyword_pos)
        bodies = bodies[:-1]
    elif kind == "PARAM":
        whole, point, frac = num.partition(".")
        value = float(Decimal(f"{int(whole)}.{frac}")) if point else float(int(whole))
        node = SetParam(tok.word, value, head, at)
    elif kind == "ACTION":
        node = Action(tok.word, at)
    elif kind == "RESET":
        node = Reset(at)
    else:  # RUN
        node = RunMacro(int(num), head, at)
    return bodies[:-1] + (bodies[-1] + (node,),)
