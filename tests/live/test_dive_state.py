"""One owner of a dive's state: the session keeps the macros, the live composer reads them.

The bug this guards against: a program that defines macro 1 is refused (here by the envelope's
depth limit); the composer must not believe macro 1 exists afterwards, or it accepts
``1 RUN EXECUTE`` and the session refuses it.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from robochat.interpreter import Session
from robochat.language import Composer
from robochat.language.nodes import Action, MacroDef
from robochat.live import TokenStream, replay
from robochat.live.feedback import to_json, topic

# Defines macro 1, then dives past the envelope's 40 m: refused before anything moves.
REFUSED = "1 MACRO HOVER END 9 9 DEPTH GOTO_DEPTH EXECUTE"
RUN_1 = "1 RUN EXECUTE"


def feed(stream: TokenStream, text: str, t: float) -> float:
    for word in text.split():
        stream.card(t, word)
        t += 1.0
    return t


def statuses(events: list) -> list[str]:
    return [e.status for e in events if topic(e) == "program"]


def rejected(events: list) -> list[str]:
    return [e.reason for e in events if e.kind == "token" and not e.accepted]


def test_a_refused_program_leaves_no_macro_in_the_live_composer() -> None:
    session = Session()
    stream = TokenStream(session)
    t = feed(stream, REFUSED, 0.0)
    assert statuses(stream.events) == ["refused"]
    assert dict(session.macros) == {} and dict(stream.composer.macros) == {}
    feed(stream, RUN_1, t)
    stream.finish(t + 5)
    # The composer refuses the RUN at once, as the session would: no second program at all.
    assert statuses(stream.events) == ["refused"]
    assert rejected(stream.events)[0] == "macro 1 is not defined (defined macros: none)"


def test_a_refused_program_leaves_no_macro_in_a_replay(tmp_path: Path) -> None:
    journal = tmp_path / "dive.jsonl"
    records: list[dict] = [{"type": "session", "version": 1, "source": "test"}]
    for i, word in enumerate(f"{REFUSED} {RUN_1}".split()):
        records.append({"type": "card", "t": float(i), "token": word, "marker": -1, "since": float(i)})
    records.append({"type": "end", "t": 20.0, "frames": 0})
    journal.write_text("".join(json.dumps(r) + "\n" for r in records))
    res = replay(journal)
    assert [e.status for e in res.of("program")] == ["refused"]
    assert [e.reason for e in res.of("token") if not e.accepted][0] == "macro 1 is not defined (defined macros: none)"
    assert dict(res.session.macros) == {}


def test_a_macro_the_robot_kept_is_runnable_in_the_next_program() -> None:
    session = Session()
    stream = TokenStream(session)
    t = feed(stream, "1 MACRO HOVER END EXECUTE", 0.0)
    t = feed(stream, RUN_1, t)
    stream.finish(t)
    assert statuses(stream.events) == ["running", "finished", "running", "finished"]
    assert dict(session.macros) == {1: MacroDef(1, (Action("HOVER"),))}


def test_a_macro_of_a_program_still_running_is_not_there_yet_and_the_diver_is_told_why() -> None:
    session = Session()
    stream = TokenStream(session)
    t = feed(stream, "1 MACRO HOVER END 5 DURATION HOVER EXECUTE", 0.0)  # runs for 5 s
    t = feed(stream, "1 RUN", t)
    (why,) = rejected(stream.events)
    assert why.startswith("macro 1 is not defined") and why.endswith("the program that defines it has not finished yet")
    stream.composer.clear()
    stream.advance(t + 5.0)  # it finished: the session keeps macro 1, and the composer sees it
    feed(stream, RUN_1, t + 5.0)
    stream.finish(t + 20.0)
    assert statuses(stream.events) == ["running", "finished", "running", "finished"]


def test_a_composer_reads_its_source_at_every_token() -> None:
    class Table:
        macros: dict[int, MacroDef] = {}

    table = Table()
    composer = Composer(source=table)
    assert composer.feed("1").accepted and not composer.feed("RUN").accepted
    composer.clear()
    table.macros = {1: MacroDef(1, (Action("HOVER"),))}
    assert composer.feed("1").accepted and composer.feed("RUN").accepted
    fb = composer.feed("EXECUTE")
    assert fb.program is not None
    assert dict(composer.macros) == {1: MacroDef(1, (Action("HOVER"),))}  # a source is only read


# A program: define macro k (kept; refused by the depth limit; e-stopped after the definition;
# e-stopped before it), or run macro k.
KINDS = ["define", "define_refused", "define_estopped", "estopped_before_define", "run"]
programs = st.lists(st.tuples(st.sampled_from(KINDS), st.integers(1, 3)), min_size=1, max_size=8)


def program_text(kind: str, k: int) -> str:
    return {
        "define": f"{k} MACRO HOVER END EXECUTE",
        "define_refused": f"{k} MACRO HOVER END 9 9 DEPTH GOTO_DEPTH EXECUTE",
        "define_estopped": f"{k} MACRO HOVER END 5 DURATION HOVER EXECUTE",
        "estopped_before_define": f"5 DURATION HOVER {k} MACRO HOVER END EXECUTE",
        "run": f"{k} RUN EXECUTE",
    }[kind]


@pytest.mark.slow
@given(programs)
def test_the_composers_macros_are_always_the_sessions(seq: list[tuple[str, int]]) -> None:
    session = Session()
    stream = TokenStream(session)
    t = 0.0
    kept: set[int] = set()  # what the documented semantics keep: as far as each program got
    for kind, k in seq:
        known = set(session.macros)
        n_tokens = len(stream.of("token"))
        t = feed(stream, program_text(kind, k), t)
        if kind == "run":
            run = [e for e in stream.of("token")[n_tokens:] if e.token == "RUN"]
            assert run[0].accepted == (k in known)  # the composer accepts a RUN iff the session has it
        if "estopped" in kind:
            stream.card(t + 1.0, "ESTOP")  # during the 5 s HOVER
            stream.card(t + 2.0, "RESUME")
        stream.advance(t + 100.0)  # whatever ran is over
        t += 100.0
        if kind in ("define", "define_estopped"):
            kept.add(k)
        assert dict(stream.composer.macros) == dict(session.macros)
        stream.composer.clear()  # a RUN the composer refused leaves "EXECUTE" unfed: start over
    stream.finish(t)
    assert dict(stream.composer.macros) == dict(session.macros)
    # The composer never hands the robot a RUN of a macro the session does not have.
    assert not any("is not defined" in to_json(e)["message"] for e in stream.of("program"))
    assert set(session.macros) == kept


def test_a_composer_takes_macros_or_a_source_not_both() -> None:
    with pytest.raises(ValueError, match="not both"):
        Composer(macros={}, source=Session())
