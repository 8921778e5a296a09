"""The live composer, as a diver experiences it."""

from __future__ import annotations

import pytest
from hypothesis import given, settings

from robochat.errors import RoboChatSemanticError, RoboChatSyntaxError
from robochat.language import Action, Composer, MacroDef, Pos, Program, Script, parse_program, parse_tokens, render
from robochat.testing import scripts


def feed_all(c: Composer, text: str) -> list:  # type: ignore[type-arg]
    return [c.feed(w) for w in text.split()]


def test_fig1_token_by_token_hands_back_the_checked_program() -> None:
    c = Composer()
    fbs = feed_all(c, "4 REPEAT 9 0 ANGLE 2 DURATION TURN_LEFT MOVE_FORWARD END EXECUTE")
    assert all(fb.accepted for fb in fbs)
    assert [fb.program for fb in fbs[:-1]] == [None] * 10
    assert fbs[-1].program == parse_program("4 REPEAT 9 0 ANGLE 2 DURATION TURN_LEFT MOVE_FORWARD END")
    assert c.pending == ()


def test_a_token_that_cannot_fit_is_rejected_at_once_with_reasons_and_choices() -> None:
    c = Composer()
    feed_all(c, "4 REPEAT 9 0")
    fb = c.feed("TURN_LEFT")
    assert not fb.accepted
    assert "the number 90 must be followed by a parameter, REPEAT, MACRO or RUN" in fb.reason
    assert {"ANGLE", "DURATION", "POINT"} <= set(fb.expected)
    assert c.pending == ("4", "REPEAT", "9", "0")
    assert isinstance(fb.error, RoboChatSyntaxError) and fb.error.index == 4


def test_semantic_checks_happen_at_the_token() -> None:
    c = Composer()
    fb = feed_all(c, "4 0 0 ANGLE")[-1]
    assert not fb.accepted and "outside the allowed range" in fb.reason
    assert isinstance(fb.error, RoboChatSemanticError)
    c.clear()
    assert not feed_all(c, "7 RUN")[-1].accepted


def test_execute_with_an_open_block_is_refused_and_the_program_kept() -> None:
    c = Composer()
    feed_all(c, "2 REPEAT HOVER")
    fb = c.feed("EXECUTE")
    assert not fb.accepted and "REPEAT is never closed" in fb.reason
    assert c.pending == ("2", "REPEAT", "HOVER")
    assert "END" in fb.expected


def test_delete_and_clear() -> None:
    c = Composer()
    feed_all(c, "4 REPEAT 9")
    assert c.feed("DELETE").reason == "deleted 9"
    assert c.pending == ("4", "REPEAT")
    assert c.feed("CLEAR").accepted and c.pending == ()
    assert not c.feed("DELETE").accepted


def test_macros_persist_across_programs_and_estop_never_enters() -> None:
    c = Composer()
    feed_all(c, "1 MACRO TAKE_PICTURE END EXECUTE")
    assert c.macros == {1: MacroDef(1, (Action("TAKE_PICTURE"),))}
    assert feed_all(c, "1 RUN EXECUTE")[-1].program is not None
    fb = c.feed("ESTOP")
    assert not fb.accepted and "out of band" in fb.reason
    assert Composer(macros=c.macros).feed("1").accepted


def test_delete_after_an_action_does_not_duplicate_it() -> None:
    # Regression: Lark's tree builder reuses child lists, so shared parser copies corrupted
    # the program handed back after a DELETE (found by the vision stream's tests).
    c = Composer()
    fb = feed_all(c, "3 DURATION 9 0 ANGLE TURN_LEFT 4 DELETE EXECUTE")[-1]
    assert fb.program == parse_program("3 DURATION 9 0 ANGLE TURN_LEFT")


def test_feed_all_is_all_or_nothing() -> None:
    c = Composer()
    feed_all(c, "4 REPEAT")
    fbs = c.feed_all(["9", "0", "ANGLE", "END", "TURN_LEFT"])  # END is fine, TURN_LEFT after it is too
    assert all(fb.accepted for fb in fbs)
    c.clear()
    feed_all(c, "2 DURATION")
    fbs = c.feed_all(["9", "0", "ANGLE", "END"])  # END without a block: the whole unit goes
    assert [fb.accepted for fb in fbs] == [True, True, True, False]
    assert c.pending == ("2", "DURATION")
    fbs = c.feed_all(["HOVER", "EXECUTE", "END"])  # a program handed back is not taken back
    assert fbs[1].program is not None and not fbs[2].accepted and c.pending == ()


def _with_positions(node: object) -> object:
    """A node as nested tuples, positions included (they take no part in ``==``)."""
    import dataclasses

    if isinstance(node, tuple):
        return tuple(_with_positions(n) for n in node)
    if dataclasses.is_dataclass(node):
        return (type(node).__name__, *(_with_positions(getattr(node, f.name)) for f in dataclasses.fields(node)))
    return node


@pytest.mark.slow
@settings(max_examples=80)
@given(scripts())
def test_the_tree_built_token_by_token_is_the_batch_parsers_positions_included(script: Script) -> None:
    """EXECUTE parses nothing again: the composer's tree is the batch parser's (issue 23)."""
    composer = Composer()
    for program in script.programs:
        words = list(render(program))  # its tokens, EXECUTE last
        fbs = composer.feed_all(words)
        assert all(fbs), [fb.reason for fb in fbs if not fb]
        got = fbs[-1].program
        want = parse_tokens(words).programs
        assert got == (want[0] if want else Program(()))
        assert _with_positions(got) == _with_positions(want[0] if want else Program((), Pos(0)))
        checked = fbs[-1].checked
        assert checked is not None and checked.program is got and checked.profile is composer.profile


def test_a_checked_program_holds_only_for_the_macros_it_was_checked_against() -> None:
    composer = Composer()
    defined = composer.feed_all("1 MACRO MOVE_FORWARD END EXECUTE".split())[-1].checked
    assert defined is not None and defined.holds_for(composer.profile, {})
    runs = composer.feed_all("1 RUN EXECUTE".split())[-1].checked
    assert runs is not None and runs.holds_for(composer.profile, defined.macros)
    assert not runs.holds_for(composer.profile, {})  # the macro's program was cut: check again
