"""Hypothesis strategies for RoboChat programs, shipped so users can property-test their profiles.

Example::

    from hypothesis import given
    from robochat.testing import programs

    @given(programs())
    def test_my_robot_plans_every_program(program): ...

Everything generated is valid for the profile: values within range, REPEAT counts within the
limit (and small, to keep expansions cheap), RUN only of macros defined before, no recursion.
Needs the ``test`` extra (hypothesis).

May import: :mod:`robochat.language` and the shared root modules (it needs hypothesis: ``robochat[test]``).
"""

from collections.abc import Sequence as _Sequence
from decimal import Decimal as _Decimal

try:
    from hypothesis import strategies as _st
except ImportError as _exc:  # pragma: no cover - exercised by a test that hides hypothesis
    raise ImportError(
        "robochat.testing needs hypothesis, which is not installed: pip install 'robochat[test]' "
        "(or pip install hypothesis)",
        name=_exc.name,
    ) from _exc

from robochat.language import nodes as _nodes
from robochat.language.profile import Profile as _Profile
from robochat.language.profile import default_profile as _default_profile

__all__ = ["param_values", "programs", "scripts", "statements", "words"]


def param_values(profile: _Profile, param: str) -> _st.SearchStrategy[float]:
    """Values a diver can write for ``param``: up to two decimals, within the profile's range."""
    spec = profile.parameters[param]
    lo, hi = int(spec.min * 100), int(spec.max * 100)
    return _st.integers(lo, hi).map(lambda c: float(_Decimal(c) / 100)).filter(lambda v: spec.min <= v <= spec.max)


def _leaf(profile: _Profile, macros: _Sequence[int]) -> _st.SearchStrategy[_nodes.Stmt]:
    options: list[_st.SearchStrategy[_nodes.Stmt]] = [
        _st.sampled_from(sorted(profile.actions)).map(_nodes.Action),
        _st.just(_nodes.Reset()),
        _st.sampled_from(sorted(profile.parameters)).flatmap(
            lambda p: param_values(profile, p).map(lambda v: _nodes.SetParam(p, v))
        ),
    ]
    if macros:
        options.append(_st.sampled_from(list(macros)).map(_nodes.RunMacro))
    return _st.one_of(options)


_CACHE: dict[tuple[int, tuple[int, ...], int, int], _st.SearchStrategy[_nodes.Stmt]] = {}


def statements(
    profile: _Profile | None = None, macros: _Sequence[int] = (), *, max_repeat: int = 3, max_depth: int = 3
) -> _st.SearchStrategy[_nodes.Stmt]:
    """One statement (possibly a nested REPEAT) that may RUN any of ``macros``."""
    prof = profile or _default_profile()
    key = (id(prof), tuple(sorted(macros)), max_repeat, max_depth)
    if key not in _CACHE:  # building recursive strategies is slow; draws reuse them
        _CACHE[key] = _statements(prof, tuple(sorted(macros)), max_repeat, max_depth)
    return _CACHE[key]


def _statements(
    prof: _Profile, macros: tuple[int, ...], max_repeat: int, max_depth: int
) -> _st.SearchStrategy[_nodes.Stmt]:
    top = min(max_repeat, prof.limits.max_repeat)
    return _st.recursive(
        _leaf(prof, macros),
        lambda inner: _st.builds(
            lambda n, body: _nodes.Repeat(n, tuple(body)), _st.integers(0, top), _st.lists(inner, max_size=4)
        ),
        max_leaves=4 ** max(1, max_depth - 1),
    )


@_st.composite
def _program_and_macros(
    draw: _st.DrawFn, profile: _Profile, known: tuple[int, ...], max_repeat: int, max_len: int
) -> tuple[_nodes.Program, tuple[int, ...]]:
    body: list[_nodes.Stmt] = []
    defined = list(known)
    for _ in range(draw(_st.integers(0, max_len))):
        if draw(_st.integers(0, 5)) == 0:  # a macro definition now and then
            number = draw(_st.integers(1, 99).filter(lambda n: n not in defined))
            inner = draw(_st.lists(statements(profile, tuple(defined), max_repeat=max_repeat), max_size=3))
            body.append(_nodes.MacroDef(number, tuple(inner)))
            defined.append(number)
        else:
            body.append(draw(statements(profile, tuple(defined), max_repeat=max_repeat)))
    return _nodes.Program(tuple(body)), tuple(defined)


def programs(
    profile: _Profile | None = None, macros: _Sequence[int] = (), *, max_repeat: int = 3, max_len: int = 6
) -> _st.SearchStrategy[_nodes.Program]:
    """A valid program for a session whose macro table holds ``macros`` (numbers)."""
    prof = profile or _default_profile()
    return _program_and_macros(prof, tuple(macros), max_repeat, max_len).map(lambda pm: pm[0])


@_st.composite
def scripts(
    draw: _st.DrawFn, profile: _Profile | None = None, *, max_programs: int = 3, max_repeat: int = 3
) -> _nodes.Script:
    """Several programs; macros defined by one program are run by later ones."""
    prof = profile or _default_profile()
    known: tuple[int, ...] = ()
    out: list[_nodes.Program] = []
    for _ in range(draw(_st.integers(1, max_programs))):
        program, known = draw(_program_and_macros(prof, known, max_repeat, 5))
        out.append(program)
    return _nodes.Script(tuple(out))


def words(profile: _Profile | None = None, *, editing: bool = False) -> _st.SearchStrategy[str]:
    """Any card word of the profile (valid in some place or other)."""
    prof = profile or _default_profile()
    vocab = [w for w in prof.vocabulary() if editing or w not in ("DELETE", "CLEAR", "ESTOP", "RESUME")]
    return _st.sampled_from(vocab)
