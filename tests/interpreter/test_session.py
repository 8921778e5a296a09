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
