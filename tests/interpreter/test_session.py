"""Session: what reaches it from the live composer."""

from __future__ import annotations

import pytest

from robochat.interpreter import Session


def test_a_program_checked_by_the_composer_is_not_checked_again(monkeypatch) -> None:
    """Issue 23: EXECUTE's checked program reaches the session as it is; a session whose macros
    changed since (the defining program was cut) checks it again, and refuses it."""
    import robochat.language as language
    from robochat.errors import RoboChatSemanticError
    from robochat.language import Composer, MacroTable

    session = Session()
    table = MacroTable(session.macros)
    composer = Composer(session.profile, source=table)
    defines = composer.feed_all("1 MACRO MOVE_FORWARD END EXECUTE".split())[-1].checked
    table.macros = defines.macros  # as if the defining program had run
    runs = composer.feed_all("1 RUN EXECUTE".split())[-1].checked
    calls: list[object] = []
    real = language.check_program
    monkeypatch.setattr(language, "check_program", lambda *a, **k: calls.append(a) or real(*a, **k))
    assert session.run(defines).ok and calls == []
    assert session.run(runs).ok and calls == []
    again = Session()  # macro 1 never ran here
    with pytest.raises(RoboChatSemanticError, match="macro 1 is not defined"):
        again.run(runs)
    assert len(calls) == 1


def test_the_composers_text_of_a_program_is_the_one_its_events_carry(monkeypatch) -> None:
    """The composer renders a program once, on EXECUTE; the session hands that text to the
    execution, whose program events carry it, instead of rendering it again. A program that
    did not come through the composer is rendered by the execution, to the same text."""
    import robochat.interpreter.execution as execution
    from robochat.interpreter import ProgramFinished, ProgramStarted
    from robochat.language import Composer, parse_program, render_text

    session = Session()
    checked = Composer(session.profile).feed_all("3 REPEAT 9 0 ANGLE TURN_LEFT END EXECUTE".split())[-1].checked
    assert checked is not None and checked.text == render_text(checked.program)
    renders: list[object] = []
    monkeypatch.setattr(execution, "render_text", lambda p: renders.append(p) or render_text(p))
    seen: list[object] = []
    session.bus.subscribe(seen.append)
    ex = session.start(checked, t0=0.0)
    ex.advance(100.0)
    assert ex.text is checked.text and renders == []
    texts = [e.text for e in seen if isinstance(e, ProgramStarted | ProgramFinished)]
    assert texts == [checked.text, checked.text]
    plain = session.start(parse_program(checked.text), t0=100.0)
    assert plain.text == checked.text and len(renders) == 1
