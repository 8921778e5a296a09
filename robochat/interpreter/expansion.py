"""What a program expands to, worked out without expanding it.

Two facts about a statement are cheap to compute from its tree and the macro table, and do
not depend on the parameters it starts from:

* how many actions it expands to (a REPEAT: count x its body; a RUN: its macro's body);
* its effect on the parameters: whether it RESETs them, and the last value it gives each
  (setters take literal values, so running a body twice leaves what running it once does).

With them the planner refuses a program that expands past ``max_actions`` before expanding
anything, skips in O(1) the statements that expand to no action at all, and a session finds
the parameters and macros after the first *n* actions of a stopped program by skipping whole
iterations instead of replaying them. The work is bounded by the program's size (times its
nesting), never by what it expands to.

Macros are defined at the top level only, so the counts and effects stay valid between two
top-level MACRO statements; :meth:`Expansion.define` forgets them.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, MutableMapping, Sequence
from dataclasses import dataclass

from robochat.language.nodes import Action, MacroDef, Pos, Repeat, Reset, RunMacro, SetParam, Stmt

__all__ = ["Effect", "Expansion", "Site"]

#: Where an error inside a macro defined by an earlier program points: the RUN of this one.
Site = tuple[Pos, str] | None


@dataclass(frozen=True)
class Effect:
    """What a statement does to the parameters: ``reset`` (a RESET ran), then ``assigns``
    (parameter -> (value, position of the setter), the last of each). ``nest`` is how many
    block levels the statement occupies (a REPEAT around a RUN of a macro with a REPEAT: 3)."""

    reset: bool
    assigns: Mapping[str, tuple[float, Pos]]
    nest: int

    def apply(self, params: MutableMapping[str, float], defaults: Mapping[str, float], set_at: dict[str, Pos]) -> None:
        if self.reset:
            params.clear()
            params.update(defaults)
            set_at.clear()
        for name, (value, pos) in self.assigns.items():
            params[name] = value
            set_at[name] = pos


_NOTHING = Effect(False, {}, 0)
_RESET = Effect(True, {}, 0)


class Expansion:
    """Counts and effects of statements under a live macro table (shared, not copied)."""

    def __init__(self, macros: Mapping[int, MacroDef], params: Iterable[str]) -> None:
        self.macros = macros
        self.known = frozenset(params)
        self._counts: dict[int, int] = {}
        self._effects: dict[int, Effect | None] = {}
        self._active: list[int] = []
        self._seen = 0

    def define(self) -> None:
        """A top-level MACRO changed the table: forget what depended on it."""
        self._counts.clear()
        self._effects.clear()

    # -- counts ------------------------------------------------------------------------------
    def count_body(self, body: Sequence[Stmt]) -> int:
        return sum(self.count(st) for st in body)

    def count(self, st: Stmt) -> int:
        """Actions ``st`` expands to (a RUN of an undefined or recursive macro counts 0: the
        expander reports it when it gets there)."""
        if isinstance(st, Action):
            return 1
        if isinstance(st, Repeat):
            key = id(st)
            hit = self._counts.get(key)
            if hit is None:
                hit = self._counts[key] = st.count * self.count_body(st.body) if st.count > 0 else 0
            return hit
        if isinstance(st, RunMacro):
            number = st.number
            macro = self.macros.get(number)
            if macro is None or number in self._active:
                return 0
            key = -1 - number  # macro numbers are >= 0: no clash with the ids of nodes
            hit = self._counts.get(key)
            if hit is None:
                self._active.append(number)
                try:
                    hit = self._counts[key] = self.count_body(macro.body)
                finally:
                    self._active.pop()
            return hit
        return 0

    def total(self, body: Sequence[Stmt]) -> int:
        """Actions a whole program expands to, its own MACRO definitions included (on a copy
        of the macro table: this one is left as it was)."""
        table = dict(self.macros)
        scratch = Expansion(table, self.known)
        n = 0
        for st in body:
            if isinstance(st, MacroDef):
                table[st.number] = st
                scratch.define()
            else:
                n += scratch.count(st)
        return n

    # -- effects -----------------------------------------------------------------------------
    def effect(self, st: Stmt) -> Effect | None:
        """The effect of ``st`` on the parameters, or None when expanding it would raise (an
        unknown parameter or macro, recursion, a MACRO inside it): the caller then expands it
        statement by statement and reports the error at the right token."""
        if isinstance(st, SetParam):
            if st.param not in self.known:
                return None
            return Effect(False, {st.param: (float(st.value), st.param_pos)}, 0)
        if isinstance(st, Reset):
            return _RESET
        if isinstance(st, Action):
            return _NOTHING
        if isinstance(st, Repeat):
            key = id(st)
            if key not in self._effects:
                inner = self.effect_body(st.body)
                runs = st.count > 0
                self._effects[key] = (
                    None
                    if inner is None
                    else Effect(inner.reset and runs, inner.assigns if runs else {}, inner.nest + 1)
                )
            return self._effects[key]
        if isinstance(st, RunMacro):
            number = st.number
            macro = self.macros.get(number)
            if macro is None or number in self._active:
                return None
            key = -1 - number
            if key not in self._effects:
                self._active.append(number)
                try:
                    inner = self.effect_body(macro.body)
                finally:
                    self._active.pop()
                self._effects[key] = None if inner is None else Effect(inner.reset, inner.assigns, inner.nest + 1)
            return self._effects[key]
        return None  # a MACRO inside a block: let the expander deal with it

    def effect_body(self, body: Sequence[Stmt]) -> Effect | None:
        reset = False
        assigns: dict[str, tuple[float, Pos]] = {}
        nest = 0
        for st in body:
            e = self.effect(st)
            if e is None:
                return None
            if e.reset:
                reset = True
                assigns = dict(e.assigns)
            else:
                assigns.update(e.assigns)
            nest = max(nest, e.nest)
        return Effect(reset, assigns, nest)

    # -- seeking -----------------------------------------------------------------------------
    def seek(
        self,
        body: Sequence[Stmt],
        k: int,
        params: dict[str, float],
        defaults: Mapping[str, float],
        here: set[int],
    ) -> tuple[Action, Site] | None:
        """Walk a program to its ``k``-th action (from 1) without expanding what comes before:
        ``params`` (and the macro table, if mutable) end as they are when that action starts;
        returns it with its error site, or None when the program has fewer actions.
        ``here`` collects the macros this program defines."""
        self._seen = 0
        set_at: dict[str, Pos] = {}
        table = self.macros
        for st in body:
            if isinstance(st, MacroDef):
                if isinstance(table, MutableMapping):
                    table[st.number] = st
                here.add(st.number)
                self.define()
                continue
            found = self._seek_stmt(st, k, params, defaults, set_at, None, here)
            if found is not None:
                return found
        return None

    def _seek_body(
        self, body: Sequence[Stmt], k: int, params: dict[str, float], defaults: Mapping[str, float],
        set_at: dict[str, Pos], site: Site, here: set[int],
    ) -> tuple[Action, Site] | None:  # fmt: skip
        for st in body:
            found = self._seek_stmt(st, k, params, defaults, set_at, site, here)
            if found is not None:
                return found
        return None

    def _seek_stmt(
        self, st: Stmt, k: int, params: dict[str, float], defaults: Mapping[str, float],
        set_at: dict[str, Pos], site: Site, here: set[int],
    ) -> tuple[Action, Site] | None:  # fmt: skip
        if isinstance(st, Action):
            self._seen += 1
            return (st, site) if self._seen == k else None
        if isinstance(st, SetParam):
            params[st.param] = float(st.value)
            set_at[st.param] = st.param_pos
            return None
        if isinstance(st, Reset):
            _RESET.apply(params, defaults, set_at)
            return None
        if isinstance(st, MacroDef):
            return None
        c = self.count(st)
        if self._seen + c < k:  # the k-th action is further on: skip this statement whole
            eff = self.effect(st)
            if eff is not None:
                eff.apply(params, defaults, set_at)
            self._seen += c
            return None
        if isinstance(st, Repeat):
            per = self.count_body(st.body)
            skip = (k - self._seen - 1) // per  # whole iterations that end before the k-th action
            if skip:
                eff = self.effect_body(st.body)
                if eff is not None:
                    eff.apply(params, defaults, set_at)
                self._seen += skip * per
            return self._seek_body(st.body, k, params, defaults, set_at, site, here)
        number = st.number
        macro = self.macros[number]
        inner = site
        if inner is None and number not in here:
            inner = (st.keyword_pos, f"{number} RUN")
        self._active.append(number)
        try:
            return self._seek_body(macro.body, k, params, defaults, set_at, inner, here)
        finally:
            self._active.pop()
