"""Program integrity (issue 21): a gesture the robot could not take never silently changes the
program. Unsure gestures leave a hole, cards meanwhile are held, EXECUTE never runs a program
with an unresolved refusal; stray movements are ignored."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from robochat.gestures.observation import Observation
from robochat.gestures.result import Recognition, Refusal, Verdict
from robochat.interpreter import Session
from robochat.language import Program, parse_program
from robochat.live.feedback import HoleStatus, to_json
from robochat.live.stream import TokenStream

OBS = Observation(points=np.zeros((0, 4)))
T = [0.0]


def stream() -> TokenStream:
    T[0] = 0.0
    return TokenStream(Session())


def cards(s: TokenStream, text: str) -> None:
    for w in text.split():
        T[0] += 1.0
        s.card(T[0], w)


def accepted(s: TokenStream, gesture: str, tokens: str) -> None:
    T[0] += 1.0
    s.gesture(T[0], T[0] - 0.5, OBS, Recognition(gesture, best=gesture), tuple(tokens.split()))


def unsure(s: TokenStream, best: str = "two") -> None:
    T[0] += 1.0
    rec = Recognition(None, best=best, reason="refused by its acceptance model", verdict=Verdict.UNSURE,
                      refusal=Refusal.MODEL)  # fmt: skip
    s.gesture(T[0], T[0] - 0.5, OBS, rec, ())


def stray(s: TokenStream) -> None:
    T[0] += 1.0
    rec = Recognition(None, best="five", reason="far from everything", verdict=Verdict.NOT_A_GESTURE,
                      refusal=Refusal.MODEL)  # fmt: skip
    s.gesture(T[0], T[0] - 0.5, OBS, rec, ())


def ran(s: TokenStream) -> list[Program]:
    s.finish(T[0] + 1000.0)
    return list(s.programs)


FIG1 = "4 REPEAT 9 0 ANGLE 2 DURATION TURN_LEFT MOVE_FORWARD END EXECUTE"


# -- the journal example (both ran a program the diver never composed before) ---------
def test_a_refused_two_before_duration_runs_nothing() -> None:
    s = stream()
    cards(s, "4 REPEAT 9 0 ANGLE")
    unsure(s)
    cards(s, "DURATION TURN_LEFT MOVE_FORWARD END EXECUTE")
    assert ran(s) == []
    assert s.held == ("DURATION", "TURN_LEFT", "MOVE_FORWARD", "END", "EXECUTE")
    held = [e for e in s.events if e.kind == "held"]
    assert "EXECUTE" in held[-1].reason and "DELETE" in held[-1].reason  # why, and what resolves it


def test_a_refused_two_before_repeat_runs_nothing() -> None:
    s = stream()
    unsure(s)
    cards(s, "REPEAT HOVER MOVE_FORWARD END EXECUTE")
    assert ran(s) == []


def test_the_two_redrawn_at_once_fills_the_hole() -> None:
    s = stream()
    cards(s, "4 REPEAT 9 0 ANGLE")
    unsure(s)
    accepted(s, "two", "2")  # the diver, told "not understood", redraws the 2
    cards(s, "DURATION TURN_LEFT MOVE_FORWARD END EXECUTE")
    assert ran(s) == [parse_program(FIG1)]
    holes = [e for e in s.events if e.kind == "hole"]
    assert [h.status for h in holes] == [HoleStatus.OPENED, HoleStatus.FILLED]
    assert holes[0].after == ("4", "REPEAT", "9", "0", "ANGLE")


def test_a_gesture_after_held_cards_is_held_not_put_in_the_hole() -> None:
    # "2 5 DURATION": the 2 refused, then cards, then the 5: the 5 belongs after the cards.
    s = stream()
    cards(s, "HOVER")
    unsure(s)
    cards(s, "MOVE_FORWARD")
    accepted(s, "five", "5")
    cards(s, "DURATION HOVER EXECUTE")
    assert ran(s) == [] and s.held == ("MOVE_FORWARD", "5", "DURATION", "HOVER", "EXECUTE")
    cards(s, "DELETE")  # the last card shown goes, not the hole: nothing runs the diver took back
    assert ran(s) == [] and s.held == ("MOVE_FORWARD", "5", "DURATION", "HOVER")


def test_a_gesture_refused_after_held_cards_keeps_its_own_place() -> None:
    s = stream()
    cards(s, "HOVER")
    unsure(s)
    cards(s, "MOVE_FORWARD")
    unsure(s, "half_arrow")
    cards(s, "EXECUTE")
    assert s.held == ("MOVE_FORWARD", "?", "EXECUTE")  # the refused gesture keeps its place
    cards(s, "DELETE")  # takes back the held EXECUTE; the first hole stays
    assert ran(s) == [] and s.hole is not None and s.hole.after == ("HOVER",)
    assert s.held == ("MOVE_FORWARD", "?")


def test_a_redraw_right_away_runs_the_program_meant() -> None:
    s = stream()
    unsure(s, "five")
    accepted(s, "two", "2")
    cards(s, "REPEAT HOVER END EXECUTE")
    assert ran(s) == [parse_program("2 REPEAT HOVER END EXECUTE")]


def test_delete_removes_the_hole_and_clear_discards_everything() -> None:
    s = stream()
    cards(s, "HOVER")
    unsure(s)
    cards(s, "MOVE_FORWARD EXECUTE")
    assert ran(s) == []
    cards(s, "DELETE")  # takes back the last card shown, the held EXECUTE; the hole stays
    assert ran(s) == [] and s.hole is not None and s.held == ("MOVE_FORWARD",)
    cards(s, "DELETE DELETE")  # MOVE_FORWARD, then the hole: the diver meant nothing there
    assert s.hole is None and s.held == ()
    cards(s, "MOVE_FORWARD EXECUTE")
    assert ran(s) == [parse_program("HOVER MOVE_FORWARD EXECUTE")]
    s2 = stream()
    cards(s2, "HOVER")
    unsure(s2)
    cards(s2, "MOVE_FORWARD EXECUTE CLEAR TURN_LEFT EXECUTE")
    assert ran(s2) == [parse_program("TURN_LEFT EXECUTE")]
    assert [e.status for e in s2.events if e.kind == "hole"] == [HoleStatus.OPENED, HoleStatus.CLEARED]


def test_a_redrawn_hourglass_deletes_as_the_diver_meant() -> None:
    # The DELETE hourglass corrects a card; refused, then drawn again: it must delete TURN_RIGHT.
    s = stream()
    cards(s, "3 REPEAT MOVE_FORWARD TURN_RIGHT")
    unsure(s, "hourglass")
    accepted(s, "hourglass", "DELETE")
    cards(s, "HOVER END EXECUTE")
    assert ran(s) == [parse_program("3 REPEAT MOVE_FORWARD HOVER END EXECUTE")]


def test_delete_takes_back_a_whole_gesture_a_card_at_a_time_before_it() -> None:
    # A gesture misread (a 5 taken for "2 DURATION HOVER"): the DELETE card takes all of it back,
    # as it went in, and the redraw goes where the diver meant it.
    s = stream()
    cards(s, "MOVE_FORWARD")
    accepted(s, "square", "2 DURATION HOVER")
    cards(s, "DELETE")
    assert s.pending == ("MOVE_FORWARD",)
    sig = [e for e in s.events if e.kind == "signal"][-1]
    assert "2 DURATION HOVER" in sig.detail
    accepted(s, "five", "5")
    cards(s, "DURATION HOVER TURN_LEFT DELETE EXECUTE")  # then cards, one token each
    assert ran(s) == [parse_program("MOVE_FORWARD 5 DURATION HOVER EXECUTE")]
    # The hourglass is a DELETE too; after it, the next DELETE takes the card before the gesture.
    s = stream()
    cards(s, "HOVER MOVE_FORWARD")
    accepted(s, "half_arrow", "9 0 ANGLE TURN_LEFT")
    accepted(s, "hourglass", "DELETE")
    assert s.pending == ("HOVER", "MOVE_FORWARD")
    cards(s, "DELETE")
    assert s.pending == ("HOVER",)


def test_delete_takes_back_held_cards_last_first_and_the_hole_stays_until_none_is_held() -> None:
    s = stream()
    cards(s, "4 REPEAT 9 0 ANGLE")
    unsure(s)
    cards(s, "DURATION TURN_LEFT END EXECUTE")
    cards(s, "DELETE")  # the last card shown: removing the hole instead would run what follows
    assert ran(s) == [] and s.hole is not None and s.held == ("DURATION", "TURN_LEFT", "END")
    cards(s, "DELETE DELETE DELETE")
    assert ran(s) == [] and s.hole is not None and s.held == ()
    cards(s, "DELETE")  # nothing held: now the hole goes
    assert s.hole is None and ran(s) == []


def stray_unsure(s: TokenStream) -> None:
    """A stray movement the recogniser is unsure of (most are): it leaves a hole."""
    unsure(s, "five")


def test_a_stray_hole_does_not_block_ok_runs_the_program_read_back_without_it() -> None:
    s = stream()
    cards(s, "2 DURATION HOVER")
    stray_unsure(s)
    cards(s, "MOVE_FORWARD EXECUTE")
    assert ran(s) == [] and s.hole is not None
    ready = [e for e in s.events if e.kind == "signal"][-1]
    assert ready.signal.value == "ready" and "2 actions" in ready.detail and "OK" in ready.detail
    cards(s, "OK")
    assert s.hole is None and s.held == ()
    assert ran(s) == [parse_program("2 DURATION HOVER MOVE_FORWARD EXECUTE")]
    assert [e.status for e in s.events if e.kind == "hole"] == [HoleStatus.OPENED, HoleStatus.SKIPPED]


def test_a_refused_gesture_the_program_needs_is_never_read_back_without_it() -> None:
    # The case: without the 2, DURATION cannot follow ANGLE: nothing to offer, OK runs nothing.
    s = stream()
    cards(s, "4 REPEAT 9 0 ANGLE")
    unsure(s)
    cards(s, "DURATION TURN_LEFT MOVE_FORWARD END EXECUTE OK")
    assert ran(s) == [] and s.hole is not None
    assert not any(e.kind == "signal" and e.signal.value == "ready" for e in s.events)


def test_the_offer_goes_with_the_held_execute() -> None:
    s = stream()
    cards(s, "HOVER")
    stray_unsure(s)
    cards(s, "MOVE_FORWARD EXECUTE DELETE OK")  # DELETE took back the EXECUTE: no offer left
    assert ran(s) == [] and s.held == ("MOVE_FORWARD",)
    cards(s, "EXECUTE")
    accepted(s, "two", "2")  # held after held cards: the offer is gone too
    cards(s, "OK")
    assert ran(s) == [] and s.hole is not None


def test_with_confirm_the_ok_without_the_hole_is_the_confirmation() -> None:
    T[0] = 0.0
    s = TokenStream(Session(), confirm=20.0)
    cards(s, "HOVER")
    stray_unsure(s)
    cards(s, "MOVE_FORWARD EXECUTE OK")
    assert s.awaiting is None and ran(s) == [parse_program("HOVER MOVE_FORWARD EXECUTE")]


def test_accepted_tokens_that_do_not_fit_leave_a_hole() -> None:
    s = stream()
    cards(s, "3 REPEAT")
    accepted(s, "hourglass", "DELETE")  # fine: deletes REPEAT
    cards(s, "REPEAT HOVER")
    accepted(s, "two", "2 END")  # "2 END" cannot follow an action
    cards(s, "END EXECUTE")
    assert ran(s) == [] and s.hole is not None


def test_a_stray_movement_is_ignored_and_the_diver_told() -> None:
    s = stream()
    cards(s, "2 DURATION HOVER")
    stray(s)
    cards(s, "MOVE_FORWARD EXECUTE")
    assert ran(s) == [parse_program("2 DURATION HOVER MOVE_FORWARD EXECUTE")]
    g = [e for e in s.events if e.kind == "gesture"][0]
    assert g.verdict == "not_a_gesture" and "NOT A GESTURE" in g.describe() and to_json(g)["verdict"] == g.verdict


def test_an_unsure_gesture_while_a_hole_is_open_keeps_the_one_hole() -> None:
    s = stream()
    unsure(s)
    unsure(s)
    stray(s)
    assert [e.status for e in s.events if e.kind == "hole"] == [HoleStatus.OPENED]
    accepted(s, "five", "5")
    cards(s, "DURATION HOVER EXECUTE")
    assert ran(s) == [parse_program("5 DURATION HOVER EXECUTE")]


def test_estop_and_resume_are_never_held() -> None:
    s = stream()
    cards(s, "HOVER")
    unsure(s)
    cards(s, "ESTOP RESUME")
    assert s.held == () and [e.kind for e in s.events if e.kind in ("estop", "resume")] == ["estop", "resume"]


# -- the property: whatever the diver does, what runs is what the diver composed ----------------
CARDS = ("2", "3", "DURATION", "SPEED", "HOVER", "MOVE_FORWARD", "TURN_LEFT", "REPEAT", "END", "EXECUTE", "DELETE")
GESTURES = {
    "two": "2",
    "five": "5",
    "hourglass": "DELETE",
    "half_arrow": "9 0 ANGLE TURN_LEFT",
    "triangle": "MOVE_FORWARD",
}
unit = st.one_of(
    st.sampled_from(CARDS).map(lambda w: ("card", w)), st.sampled_from(sorted(GESTURES)).map(lambda g: ("g", g))
)
# What the diver does with a gesture: 0 drawn fine; 1-2 refused that many times, then redrawn
# at once; 3 refused, then k cards (held) and the DELETE card; 4 refused, k cards and CLEAR;
# 5 refused and the diver carries on (at least one card: a gesture drawn right after a refusal
# is its redraw). Stray movements anywhere.
fate = st.tuples(st.integers(0, 5), st.integers(0, 2), st.booleans())


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(unit, fate), max_size=14))
# Found by this property in a clean clone: a DELETE meant for the held DURATION removed the hole
# instead, and HOVER 2 2 2 DURATION ran.
@example([(("g", "five"), (5, 0, False)),
          *[(("card", w), (0, 0, False)) for w in ("2", "2", "2", "DURATION", "DELETE", "EXECUTE")]])
# DELETE right after a gesture takes back all its tokens, in the composition as in the stream.
@example([(("card", "MOVE_FORWARD"), (0, 0, False)), (("g", "half_arrow"), (0, 0, False)),
          (("card", "DELETE"), (0, 0, False)), (("card", "EXECUTE"), (0, 0, False))])
def test_nothing_runs_that_the_diver_did_not_compose(plan: list[tuple[tuple[str, str], tuple[int, int, bool]]]) -> None:
    s = stream()
    composed: list[tuple[str, str]] = []  # what the diver composed: cards and gestures taken at once
    unresolved = False  # a refusal left open: from there on, only the prefix may run
    for (kind, what), (how, k, noise) in plan:
        if noise:
            stray(s)
        if kind == "card":
            cards(s, what)
            composed.append(("card", what))
            continue
        words = GESTURES[what]
        if unresolved:
            (accepted(s, what, words) if how == 0 else unsure(s, what))
            continue
        shown = ["HOVER", "MOVE_FORWARD"][: max(k, 1) if how == 5 else k]
        if how == 0 or how in (1, 2):
            for _ in range(how):
                unsure(s, what)
            accepted(s, what, words)
            if s.hole is not None:  # its tokens do not fit: the diver leaves them out
                cards(s, "DELETE")
            else:
                composed.append((what, words))
            cards(s, " ".join(shown))
            composed.extend(("card", w) for w in shown)
        elif how == 3:
            unsure(s, what)
            cards(s, " ".join(shown) + " DELETE")
            composed.extend(("card", w) for w in shown)
        elif how == 4:
            unsure(s, what)
            cards(s, " ".join(shown) + " CLEAR")
            composed.extend(("card", w) for w in [*shown, "CLEAR"])
        else:
            unsure(s, what)
            cards(s, " ".join(shown))
            composed.extend(("card", w) for w in shown)
        unresolved = s.hole is not None
    got = ran(s)
    ref = TokenStream(Session())
    for i, (what, w) in enumerate(composed):
        if what == "card":
            ref.card(float(i), w)
        else:  # a gesture taken at once: what the diver meant, shown as one unit
            ref.gesture(float(i), i - 0.5, OBS, Recognition(what, best=what), tuple(w.split()))
    ref.finish(10_000.0)
    want = list(ref.programs)
    # Never a program the diver did not compose: what ran is what the composition runs, or the
    # part of it before a refusal left open.
    assert got == want[: len(got)]
    if not unresolved:
        assert got == want


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(CARDS), st.booleans()), max_size=16))
@example([("HOVER", False), ("MOVE_FORWARD", True), ("EXECUTE", False), ("2", True), ("REPEAT", False)])
@example([("HOVER", False), ("DURATION", True), ("DELETE", False), ("EXECUTE", False)])  # read back HOVER, meant ()
@example([("HOVER", False), ("MOVE_FORWARD", True), ("EXECUTE", False)])  # the OK runs HOVER MOVE_FORWARD
def test_a_diver_who_only_answers_the_read_back_never_runs_what_it_did_not_compose(
    shown: list[tuple[str, bool]],
) -> None:
    # Unsure stray movements anywhere. The diver answers the robot only with OK, shown when the
    # robot reads back, without its hole, the program the diver meant (what its cards alone run;
    # a diver reads the read-back before the OK, as the benchmark's READY-only diver does). So it
    # shows no DELETE that would remove a hole (the answer to "not understood", docs/dialogue.md).
    # What runs is what the cards alone run, or the part of it before a hole it could not leave
    # out. (A read-back can differ from what was meant: a DELETE after a held card takes that
    # card back, where the cards alone refuse it and DELETE takes back the card before.)
    ref = TokenStream(Session())
    s = stream()
    for word, stray_before in shown:
        if stray_before:
            stray_unsure(s)
        if word == "DELETE" and s.hole is not None and not s.held:
            continue
        cards(s, word)
        ref.card(T[0], word)
        meant, done = list(ref.programs), len(list(s.programs))
        if s.without is not None and done < len(meant) and s.without == meant[done]:
            cards(s, "OK")
    got = ran(s)
    ref.finish(T[0] + 1000.0)
    assert got == list(ref.programs)[: len(got)]


# -- with the shipped recogniser: the verdict, the journal and replay ---------------------------
def _noise(seed: int, kind: str) -> Observation:
    from robochat.gestures.sim.families import draw_family_noise, family_traits

    rng = np.random.default_rng(seed)
    tr = family_traits("rushed", rng)
    for k in FAMILY_NOISE_ORDER:
        obs = draw_family_noise(k, tr, rng)
        if k == kind:
            return obs
    raise AssertionError(kind)


FAMILY_NOISE_ORDER = ("zigzag", "wave", "loop", "arc")


def _coil() -> Observation:
    t = np.linspace(0, 3, 90)
    still = np.column_stack([t, np.full_like(t, 100.0), np.full_like(t, 100.0)])
    coil = np.column_stack([t, 320 + 60 * np.cos(12 * t) + 20 * t, 240 + 60 * np.sin(12 * t)])
    return Observation.from_tracks({0: still, 1: coil})


def test_the_recogniser_gives_a_verdict_from_its_own_decision(shipped_database) -> None:
    from robochat.gestures import Recognizer

    rec = Recognizer(shipped_database)
    unsure_one = rec.recognize(_noise(0, "zigzag"))  # a zigzag close enough to look like a gesture
    far_one = rec.recognize(_coil())  # a coil of a dozen turns, far from every gesture
    assert not unsure_one and unsure_one.verdict is Verdict.UNSURE and unsure_one.refusal is not None
    assert not far_one and far_one.verdict is Verdict.NOT_A_GESTURE and far_one.margin < 0
    assert rec.recognize(Observation(points=np.zeros((0, 4)))).verdict is Verdict.NOT_A_GESTURE
    js = unsure_one.to_json()
    assert js["verdict"] == "unsure" and js["refusal"] == unsure_one.refusal.value and "margin" in js


@pytest.mark.parametrize("ok", [(), ("OK",)])
def test_replay_reproduces_holes_and_held_cards(tmp_path, shipped_database, ok: tuple[str, ...]) -> None:
    from robochat.live.feedback import CardEvent, GestureEvent
    from robochat.live.journal import Journal, read_journal
    from robochat.live.replay import replay

    src = tmp_path / "dive.jsonl"
    with Journal(src) as jr:  # a journal as an older RoboChat wrote it: inputs only, no verdicts
        jr.header(source="test")
        t = 0.0
        for w in "2 DURATION HOVER".split():
            t += 1.0
            jr.event(CardEvent(t=t, token=w, since=t))
        obs = _noise(0, "zigzag")
        obs = Observation(points=obs.points + np.array([t + 0.5, 0, 0, 0]), side=obs.side)
        t = float(obs.points[:, 0].max())
        jr.event(GestureEvent(t=t, t_start=t - 1.0, observation=obs))
        for w in ("MOVE_FORWARD", "EXECUTE", *ok):
            t += 1.0
            jr.event(CardEvent(t=t, token=w, since=t))
        jr.write({"type": "end", "t": t + 1.0, "frames": 0})
    out1, out2 = tmp_path / "r1.jsonl", tmp_path / "r2.jsonl"
    res = replay(src, database=shipped_database, journal=out1)
    kinds = [r["type"] for r in read_journal(out1)]
    assert "hole" in kinds and kinds.count("held") == 2
    if ok:  # the zigzag's hole, skipped by the diver's OK to the read-back: the program ran
        assert res.programs == (parse_program("2 DURATION HOVER MOVE_FORWARD EXECUTE"),)
        assert [r["status"] for r in read_journal(out1) if r["type"] == "hole"] == ["opened", "skipped"]
    else:  # the zigzag left a hole: EXECUTE is held, nothing ran
        assert res.programs == ()
    replay(out1, database=shipped_database, journal=out2)

    def told(path):
        return [{k: v for k, v in r.items() if k != "replay_of"} for r in read_journal(path) if r["type"] != "session"]

    assert told(out1) == told(out2)
