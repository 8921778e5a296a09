"""Grammar-aware choice (issue 11 item 3): the composer's state decides between close candidates."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from robochat.gestures import Recognition, default_database, default_vocabulary
from robochat.gestures.observation import Observation
from robochat.gestures.result import Refusal, Verdict
from robochat.gestures.sim.simulate import SimulatedDiver, simulate
from robochat.interpreter import Session
from robochat.language import Composer, parse_program
from robochat.live.choice import Candidates, GrammarChoice, fits
from robochat.live.journal import Journal
from robochat.live.replay import replay
from robochat.live.stream import TokenStream

OBS = Observation(points=np.zeros((0, 4)))


@pytest.fixture(scope="module")
def chooser() -> GrammarChoice:
    return GrammarChoice(default_database(), default_vocabulary())


def rec(gesture: str | None, best: str, error: float, reason: str = "") -> Recognition:
    """A recognition; a rejected one with a reason was refused by the ratio test (the decision
    says so as a value: the reason is for people)."""
    if gesture is None and reason:
        return Recognition(gesture=None, best=best, error=error, reason=reason, verdict=Verdict.UNSURE,
                           refusal=Refusal.RATIO, rival="five")  # fmt: skip
    return Recognition(gesture=gesture, best=best, error=error, reason=reason)


def test_fits_leaves_the_composer_as_it_was() -> None:
    c = Composer()
    for w in ("3", "REPEAT"):
        c.feed(w)
    before = c.pending
    assert fits(c, ["TURN_LEFT"]) and not fits(c, ["EXECUTE", "END"]) and not fits(c, [])
    assert c.pending == before
    assert fits(c, ["DELETE"]) and c.pending == before


def test_runner_up_taken_when_the_best_cannot_come_next(chooser: GrammarChoice) -> None:
    c = Composer()  # empty program: DELETE has nothing to delete
    best = rec("hourglass", "hourglass", 0.0010)
    two = rec("two", "two", 0.0025)
    got = chooser.choose(Candidates.of(best, two), c)
    assert got.action == "grammar" and got.tokens == ("2",) and got.recognition is two
    # Too far behind: the best stands (and the composer will refuse it, as without the grammar).
    far = rec("two", "two", 0.0010 * 3.5)
    assert chooser.choose(Candidates.of(best, far), c).action == "best"
    # Where DELETE fits, it is taken whatever the runner-up.
    c.feed("HOVER")
    assert chooser.choose(Candidates.of(best, two), c).tokens == ("DELETE",)


def test_two_close_candidates_that_both_fit_ask_which_one(chooser: GrammarChoice) -> None:
    c = Composer()
    reason = "best match two (0.00100) is not clearly better than five (0.00120); ratio above 0.5"
    best = rec(None, "two", 0.0010, reason)
    five = rec("five", "five", 0.0012)
    got = chooser.choose(Candidates.of(best, five), c)
    assert got.action == "ask" and got.recognition is None and not got.tokens
    assert [g for g, _t, _f in got.candidates] == ["two", "five"]
    # One of the two cannot come next: no need to ask.
    c.feed("HOVER")
    delete = rec("hourglass", "hourglass", 0.0012)
    got = chooser.choose(Candidates.of(best, delete), Composer())
    assert got.action == "grammar" and got.tokens == ("2",)
    # Above its own threshold the best was never a candidate: rejected as before.
    bad = rec(None, "two", 1.0, reason)
    assert chooser.choose(Candidates.of(bad, five), c).action == "none"


def test_the_stream_records_the_choice_and_sends_which_one(chooser: GrammarChoice) -> None:
    stream = TokenStream(Session(), chooser=chooser)
    reason = "best match two (0.00100) is not clearly better than five (0.00120); ratio above 0.5"
    stream.gesture(1.0, 0.5, OBS, Candidates.of(rec(None, "two", 0.001, reason), rec("five", "five", 0.0012)), ())
    which = [e for e in stream.events if e.kind == "which"]
    assert len(which) == 1 and which[0].candidates == ("two", "five")
    assert "WHICH ONE?" in which[0].describe()
    assert json.loads(json.dumps(which[0].to_json()))["tokens"] == [["2"], ["5"]]
    g = next(e for e in stream.events if e.kind == "gesture")
    assert g.recognition["choice"]["action"] == "ask" and stream.composer.pending == ()
    stream.gesture(2.0, 1.5, OBS, Candidates.of(rec("hourglass", "hourglass", 0.001), rec("two", "two", 0.002)), ())
    assert stream.composer.pending == ("2",)
    g = [e for e in stream.events if e.kind == "gesture"][-1]
    assert g.gesture == "two" and g.recognition["choice"]["action"] == "grammar"


def test_replay_reproduces_the_grammar_choice(chooser: GrammarChoice, tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    diver = SimulatedDiver.random(rng, "x")
    path = tmp_path / "j.jsonl"
    with Journal(path) as jr:
        jr.header(source="test", grammar=True)
        stream = TokenStream(Session(), chooser=chooser)
        stream.subscribe(jr.event, first=True)
        t = 0.0
        for word in ("3", "REPEAT"):
            t += 1.0
            stream.card(t, word)
        for g in ("half_arrow", "hourglass", "half_arrow"):
            obs = simulate(g, rng, diver, t0=t + 1.0).observation
            t = float(obs.points[:, 0].max())
            stream.gesture(t, t - 1.0, obs, chooser.recognize(obs), ())
        for word in ("END", "EXECUTE"):
            t += 1.0
            stream.card(t, word)
        stream.finish(t + 60)
    again = replay(path)
    choices = [e.recognition.get("choice") for e in stream.events if e.kind == "gesture"]
    assert all(c is not None for c in choices)
    assert [e.recognition.get("choice") for e in again.events if e.kind == "gesture"] == choices
    assert list(again.programs) == list(stream.programs)
    plain = replay(path, grammar=False)
    assert all("choice" not in e.recognition for e in plain.events if e.kind == "gesture")
    assert math.isfinite(len(parse_program("3 REPEAT TURN_LEFT END EXECUTE").body))
