"""Hypothesis strategies for RoboChat programs, shipped so users can property-test their profiles.

Example::

    from hypothesis import given
    from robochat.testing import programs

    @given(programs())
    def test_my_robot_plans_every_program(program): ...

Everything generated is valid for the profile: values within range, REPEAT counts within the
limit (and small, to keep expansions cheap), RUN only of macros defined before, no recursion.
Needs the ``test`` extra (hypothesis).
"""

from __future__ import annotations

from collections.abc import Sequence
from decimal import Decimal

from hypothesis import strategies as st

from robochat.language.nodes import Action, MacroDef, Program, Repeat, Reset, RunMacro, Script, SetParam, Stmt
from robochat.language.profile import Profile, default_profile

__all__ = ["param_values", "programs", "scripts", "statements", "words"]


def param_values(profile: Profile, param: str) -> st.SearchStrategy[float]:
    """Values a diver can write for ``param``: up to two decimals, within the profile's range."""
    spec = profile.parameters[param]
    lo, hi = int(spec.min * 100), int(spec.max * 100)
    return st.integers(lo, hi).map(lambda c: float(Decimal(c) / 100)).filter(lambda v: spec.min <= v <= spec.max)


def _leaf(profile: Profile, macros: Sequence[int]) -> st.SearchStrategy[Stmt]:
    options: list[st.SearchStrategy[Stmt]] = [
        st.sampled_from(sorted(profile.actions)).map(Action),
        st.just(Reset()),
        st.sampled_from(sorted(profile.parameters)).flatmap(
            lambda p: param_values(profile, p).map(lambda v: SetParam(p, v))
        ),
    ]
    if macros:
        options.append(st.sampled_from(list(macros)).map(RunMacro))
    return st.one_of(options)


_CACHE: dict[tuple[int, tuple[int, ...], int, int], st.SearchStrategy[Stmt]] = {}


def statements(
    profile: Profile | None = None, macros: Sequence[int] = (), *, max_repeat: int = 3, max_depth: int = 3
) -> st.SearchStrategy[Stmt]:
    """One statement (possibly a nested REPEAT) that may RUN any of ``macros``."""
    prof = profile or default_profile()
    key = (id(prof), tuple(sorted(macros)), max_repeat, max_depth)
    if key not in _CACHE:  # building recursive strategies is slow; draws reuse them
        _CACHE[key] = _statements(prof, tuple(sorted(macros)), max_repeat, max_depth)
    return _CACHE[key]


def _statements(prof: Profile, macros: tuple[int, ...], max_repeat: int, max_depth: int) -> st.SearchStrategy[Stmt]:
    top = min(max_repeat, prof.limits.max_repeat)
    return st.recursive(
        _leaf(prof, macros),
        lambda inner: st.builds(
            lambda n, body: Repeat(n, tuple(body)), st.integers(0, top), st.lists(inner, max_size=4)
        ),
        max_leaves=4 ** max(1, max_depth - 1),
    )


@st.composite
def _program_and_macros(
    draw: st.DrawFn, profile: Profile, known: tuple[int, ...], max_repeat: int, max_len: int
) -> tuple[Program, tuple[int, ...]]:
    body: list[Stmt] = []
    defined = list(known)
    for _ in range(draw(st.integers(0, max_len))):
        if draw(st.integers(0, 5)) == 0:  # a macro definition now and then
            number = draw(st.integers(1, 99).filter(lambda n: n not in defined))
            inner = draw(st.lists(statements(profile, tuple(defined), max_repeat=max_repeat), max_size=3))
            body.append(MacroDef(number, tuple(inner)))
            defined.append(number)
        else:
            body.append(draw(statements(profile, tuple(defined), max_repeat=max_repeat)))
    return Program(tuple(body)), tuple(defined)


def programs(
    profile: Profile | None = None, macros: Sequence[int] = (), *, max_repeat: int = 3, max_len: int = 6
) -> st.SearchStrategy[Program]:
    """A valid program for a session whose macro table holds ``macros`` (numbers)."""
    prof = profile or default_profile()
    return _program_and_macros(prof, tuple(macros), max_repeat, max_len).map(lambda pm: pm[0])


@st.composite
def scripts(
    draw: st.DrawFn, profile: Profile | None = None, *, max_programs: int = 3, max_repeat: int = 3
) -> Script:
    """Several programs; macros defined by one program are run by later ones."""
    prof = profile or default_profile()
    known: tuple[int, ...] = ()
    out: list[Program] = []
    for _ in range(draw(st.integers(1, max_programs))):
        program, known = draw(_program_and_macros(prof, known, max_repeat, 5))
        out.append(program)
    return Script(tuple(out))


def words(profile: Profile | None = None, *, editing: bool = False) -> st.SearchStrategy[str]:
    """Any card word of the profile (valid in some place or other)."""
    prof = profile or default_profile()
    vocab = [w for w in prof.vocabulary() if editing or w not in ("DELETE", "CLEAR", "ESTOP", "RESUME")]
    return st.sampled_from(vocab)
