"""Read-back and confirm (issue 21, --confirm): a program runs only once the diver confirms it."""

from __future__ import annotations

import io
from pathlib import Path

from robochat.interpreter import Session, Signal, SignalEvent
from robochat.language import parse_program
from robochat.live.feedback import CardEvent
from robochat.live.journal import Journal
from robochat.live.replay import replay
from robochat.live.stream import TokenStream
from robochat.vision.deck import default_deck


def cards(s: TokenStream, text: str, t: float) -> float:
    for w in text.split():
        t += 1.0
        s.card(t, w)
    return t


def statuses(s: TokenStream) -> list[str]:
    return [e.status for e in s.events if getattr(e, "kind", "") == "program" or hasattr(e, "status")]


def test_off_by_default_the_program_runs_at_once() -> None:
    s = TokenStream(Session())
    cards(s, "HOVER EXECUTE", 0.0)
    assert s.programs == [parse_program("HOVER EXECUTE")] and s.awaiting is None


def test_execute_again_or_ok_runs_the_program_read_back() -> None:
    for answer in ("EXECUTE", "OK"):
        s = TokenStream(Session(), confirm=20.0)
        t = cards(s, "2 DURATION HOVER MOVE_FORWARD EXECUTE", 0.0)
        assert s.programs == [] and s.awaiting == parse_program("2 DURATION HOVER MOVE_FORWARD EXECUTE")
        awaiting = [e for e in s.events if getattr(e, "status", "") == "awaiting"][0]
        assert "2 actions, 4 s" in awaiting.message  # the summary read back
        ready = [e for e in s.events if isinstance(e, SignalEvent)][-1]
        assert ready.signal is Signal.READY and "2 actions" in ready.detail
        cards(s, answer, t + 3.0)
        s.finish(t + 30)
        assert s.programs == [parse_program("2 DURATION HOVER MOVE_FORWARD EXECUTE")]
        assert s.session.last_result is not None and s.session.last_result.status == "finished"


def test_clear_the_estop_and_the_timeout_cancel() -> None:
    for how in ("CLEAR", "ESTOP", "wait"):
        s = TokenStream(Session(), confirm=5.0)
        t = cards(s, "HOVER EXECUTE", 0.0)
        if how == "wait":
            s.advance(t + 6.0)
            cards(s, "EXECUTE", t + 6.0)  # too late: the composer's EXECUTE has no program
        else:
            cards(s, how, t)
        s.finish(t + 60)
        assert s.programs == [] and s.awaiting is None, how
        assert "cancelled" in statuses(s)


def test_ok_with_nothing_to_confirm_is_not_understood_and_changes_nothing() -> None:
    s = TokenStream(Session(), confirm=5.0)
    t = cards(s, "HOVER OK", 0.0)
    assert s.pending == ("HOVER",)
    sig = [e for e in s.events if isinstance(e, SignalEvent)][-1]
    assert sig.signal is Signal.NOT_UNDERSTOOD and "OK" in sig.detail
    cards(s, "EXECUTE OK", t)
    s.finish(t + 30)
    assert s.programs == [parse_program("HOVER EXECUTE")]


def test_the_ok_card_is_in_the_deck() -> None:
    assert default_deck().marker_for("OK") == 36


def test_replay_does_as_the_session_did(tmp_path) -> None:  # type: ignore[no-untyped-def]
    out = io.StringIO()
    jr = Journal(out)
    jr.header(source="test", confirm=5.0)
    for i, w in enumerate("HOVER EXECUTE".split(), start=1):
        jr.event(CardEvent(t=float(i), token=w, since=float(i)))
    jr.write({"type": "end", "t": 20.0, "frames": 0})
    path = tmp_path / "j.jsonl"
    path.write_text(out.getvalue())
    assert replay(path).programs == ()  # read back, never confirmed
    assert replay(path, confirm=False).programs == (parse_program("HOVER EXECUTE"),)


def test_a_profile_can_turn_the_read_back_on(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import pytest

    from robochat.errors import DataFileError
    from robochat.language.profile import load_profile

    shipped = (Path(__file__).resolve().parents[2] / "robochat" / "data" / "profile.toml").read_text()
    good = tmp_path / "p.toml"
    good.write_text(shipped.replace("[profile]\n", "[profile]\nconfirm = 7\n", 1))
    assert load_profile(good).confirm == 7.0
    bad = tmp_path / "bad.toml"
    bad.write_text(shipped.replace("[profile]\n", "[profile]\nconfirm = -1\n", 1))
    with pytest.raises(DataFileError, match="confirm"):
        load_profile(bad)
    out = io.StringIO()
    jr = Journal(out)
    jr.header(source="an older journal")  # no "confirm" in its header: the profile decides
    for i, w in enumerate("HOVER EXECUTE".split(), start=1):
        jr.event(CardEvent(t=float(i), token=w, since=float(i)))
    path = tmp_path / "j.jsonl"
    path.write_text(out.getvalue())
    assert replay(path, profile=load_profile(good)).programs == ()
    assert replay(path).programs == (parse_program("HOVER EXECUTE"),)
