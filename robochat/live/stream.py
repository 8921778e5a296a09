"""One token stream: cards and gestures, in source-time order, into the composer and the robot.

:class:`TokenStream` receives the session's inputs already merged in time order (the frame
loop of :mod:`robochat.vision.frontend`, or a journal being replayed) and does the rest:

* ESTOP goes straight to the interpreter's e-stop channel (it never enters a program), RESUME
  releases the latch; every other token goes to the live :class:`~robochat.language.Composer`.
* A gesture's tokens (e.g. ``9 0 ANGLE TURN_LEFT``) are all or nothing: if one is rejected,
  those already accepted are taken back, and the program is as before the gesture.
* A gesture the robot could not take (issue 21) never silently changes the program. Its
  :class:`~robochat.gestures.result.Verdict` decides. NOT_A_GESTURE (a stray movement far from
  every gesture) is ignored, and the diver told so. UNSURE (or a "which one?", or accepted
  tokens the composer refused) opens a *hole* at that place. The gesture drawn right after it
  is its redraw and takes its place (an hourglass there deletes the token before it); the
  DELETE card leaves it out; CLEAR discards it with the unfinished program. Every other card
  shown while it is open (EXECUTE included) is *held*: neither dropped nor appended, fed in
  order once the hole is resolved. Gestures after held tokens are held too (they may belong
  after them), a refused one as a hole of its own; a held token that no longer fits where it
  lands opens a hole that only the DELETE card or CLEAR resolve. So EXECUTE never runs a
  program with an unresolved refusal.
* With ``confirm`` (seconds; ``watch``/``replay --confirm``) the program is read back first: a
  ``program awaiting`` with its summary (actions, duration) and the READY signal; EXECUTE
  shown again or the OK card within ``confirm`` seconds runs it, CLEAR cancels it, and so do
  the e-stop and the time running out.
* An accepted EXECUTE hands the program to the robot at that source time. With an instant
  backend (the simulator) the program is clocked by the source: :meth:`advance` moves it, so
  an ESTOP at 12.0 s cuts a program that began at 10.0 s at exactly 12.0 s, on every run.
  A program shown while another runs waits its turn; an e-stop drops the waiting ones.
* With a real-time backend (a vehicle) the program runs on the robot's own thread and clock:
  each finished action is told on the source's thread as a
  :class:`~robochat.live.feedback.RobotActionEvent` (the robot's time and the source's), and
  with ``pace=True`` (a video file, a journal) :meth:`advance` waits for the wall clock (÷ the
  backend's ``time_scale``, a SITL speed-up) to reach each source time, so a card shown 4.6 s
  after EXECUTE reaches the robot 4.6 s after its program began.

Every event goes to ``on_event`` subscribers (the CLI's printer, the journal, the backend's
optional ``feedback(event)``).
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from robochat.errors import RoboChatError
from robochat.gestures.observation import Observation
from robochat.gestures.recognizer import Recognition
from robochat.gestures.result import Verdict
from robochat.interpreter import (
    ActionFinished,
    Event,
    Execution,
    ProgramEmergencyStopped,
    ProgramFailed,
    ProgramFinished,
    ProgramStarted,
    Session,
    Signal,
    SignalEvent,
)
from robochat.language import Composer, Program, render_text
from robochat.language.checker import FindingKind
from robochat.language.composer import Feedback
from robochat.language.nodes import MacroDef
from robochat.live.choice import GrammarChoice
from robochat.live.feedback import (
    CardEvent,
    EStopEvent,
    FeedbackEvent,
    GestureEvent,
    HeldEvent,
    HoleEvent,
    HoleStatus,
    ProgramAwaiting,
    ProgramCancelled,
    ProgramConfirmed,
    ProgramQueued,
    ProgramRefused,
    ResumeEvent,
    RobotActionEvent,
    TokenEvent,
    WhichEvent,
    topic,
)

__all__ = ["Hole", "TokenStream"]

Subscriber = Callable[[FeedbackEvent], None]
_log = logging.getLogger(__name__)
_PASSED_ON = (ProgramStarted, ActionFinished, ProgramFinished, ProgramFailed, ProgramEmergencyStopped)


def _guarded(fn: Subscriber) -> Subscriber:
    """A robot's lights failing must not end the dive: log the error and carry on."""

    def call(ev: FeedbackEvent) -> None:
        try:
            fn(ev)
        except Exception:  # noqa: BLE001
            _log.exception("backend feedback(%s) failed", ev.kind)

    return call


@dataclass(frozen=True)
class Hole:
    """An open refusal: the program's tokens before it, the closest gesture, the candidates;
    ``misfit`` the held tokens that did not fit once an earlier hole was resolved (empty: the
    hole of a gesture, which the next accepted gesture fills)."""

    t: float
    after: tuple[str, ...]
    gesture: str | None
    candidates: tuple[str, ...]
    reason: str
    misfit: tuple[str, ...] = ()

    def what(self) -> str:
        if self.misfit:
            return f"{' '.join(self.misfit)} does not fit"
        if len(self.candidates) > 1:
            return " or ".join(self.candidates) + "?"
        return f"closest: {self.gesture}" if self.gesture else "not understood"


@dataclass(frozen=True)
class _Unit:
    """Tokens held while a hole is open: a card's, or an accepted gesture's (all or nothing)."""

    words: tuple[str, ...]
    source: str
    gesture: str | None


def _answer(ev: FeedbackEvent) -> tuple[Signal, str] | None:
    """The signal an event of the robot or the e-stop is answered with (the composer's are
    signalled where they are decided)."""
    if isinstance(ev, ProgramStarted):
        return Signal.RUNNING, f"{ev.n_actions} actions, {ev.duration:g} s"
    if isinstance(ev, ProgramFinished):
        return Signal.FINISHED, f"{ev.n_actions} actions done"
    if isinstance(ev, ProgramFailed):
        return Signal.FINISHED, f"failed: {ev.error}"
    if isinstance(ev, ProgramRefused):
        return Signal.NOT_UNDERSTOOD, f"program refused: {ev.message}"
    if isinstance(ev, EStopEvent):
        return Signal.ESTOPPED, ev.reason
    if isinstance(ev, ResumeEvent):
        return Signal.ACCEPTED, "RESUME: e-stop released" if ev.released else "RESUME: nothing to release"
    return None


_RESOLVE = "draw the gesture again, show the DELETE card to leave it out, or CLEAR"


class TokenStream:
    """Feeds the composer and the robot from time-ordered inputs (see the module docstring)."""

    def __init__(
        self,
        session: Session,
        *,
        composer: Composer | None = None,
        subscribers: Sequence[Subscriber] = (),
        chooser: GrammarChoice | None = None,
        pace: bool = False,
        confirm: float | None = None,
    ) -> None:
        self.session = session
        # Read-back (issue 21): a program EXECUTE hands back waits this many source seconds for
        # EXECUTE again or OK before it runs; CLEAR cancels it. None: it runs at once.
        if confirm is not None and not (math.isfinite(confirm) and confirm > 0):
            raise ValueError(f"confirm must be a number of seconds > 0, got {confirm!r}")
        self.confirm = confirm
        self._awaiting: tuple[float, Program] | None = None
        # A :class:`~.choice.GrammarChoice`: gestures are decided against the composer's state.
        self.chooser = chooser
        # The session owns the macros; the composer reads them (a refused program leaves none).
        self.composer = composer or Composer(session.profile, source=session)
        self._subs: list[Subscriber] = list(subscribers)
        fb = getattr(session.backend, "feedback", None)
        if callable(fb):
            self._subs.append(_guarded(fb))
        trace = session.trace
        if trace is not None:  # the robot's answers go into the trace, between its actions

            def note(ev: FeedbackEvent) -> None:
                if isinstance(ev, SignalEvent):
                    try:
                        trace.note(ev.to_json())
                    except (OSError, ValueError) as exc:  # the next action's record reports it
                        _log.warning("the trace: cannot write the signal %s (%s)", ev.signal.value, exc)

            self._subs.append(note)
        self.stepped = getattr(session.backend, "clock", "real") == "simulated"
        self.t = 0.0
        self.programs: list[Program] = []
        self.events: list[FeedbackEvent] = []
        self._queue: deque[tuple[float, Program]] = deque()
        self._current: Execution | None = None
        self._hole: Hole | None = None
        self._held: list[_Unit] = []
        # A real-time robot's finished actions, from its thread, told on ours (see the module docstring).
        self._inbox: deque[ActionFinished] = deque()
        self._told: set[int] = set()  # real-time programs whose end has been told
        self._ticks: list[Callable[[], None]] = []
        self.pace = pace and not self.stepped
        self._wall0: float | None = None
        if not self.stepped:
            session.subscribe(self._from_robot)

    def of(self, kind: str) -> list[FeedbackEvent]:
        """The events so far of one journal ``type`` (card, gesture, token, program, action, ...)."""
        return [e for e in self.events if topic(e) == kind]

    def subscribe(self, fn: Subscriber, *, first: bool = False) -> None:
        """Deliver every event to ``fn``; ``first`` puts it before the others (the journal:
        an event is on disk before anyone, the backend included, acts on it)."""
        if first:
            self._subs.insert(0, fn)
        else:
            self._subs.append(fn)

    def _emit(self, ev: FeedbackEvent) -> None:
        self.events.append(ev)
        for fn in self._subs:
            fn(ev)
        answer = _answer(ev)
        if answer is not None:
            self._signal(ev.t, *answer)

    def _signal(self, t: float, signal: Signal, detail: str = "") -> None:
        """Tell the diver (docs/dialogue.md): one :class:`SignalEvent` to every subscriber."""
        self._emit(SignalEvent(t=t, signal=signal, detail=detail))

    # -- inputs ------------------------------------------------------------------------------
    def card(self, t: float, token: str, marker: int = -1, since: float | None = None) -> None:
        """A counted card at source time ``t``."""
        self.advance(t)
        self._emit(CardEvent(t=t, token=token, marker=marker, since=t if since is None else since))
        word = token.upper()
        if word == "ESTOP":
            self.estop(t, "ESTOP card")
        elif word == "RESUME":
            self._emit(ResumeEvent(t=t, released=self.session.release()))
        elif self._awaiting is not None and word in ("EXECUTE", "OK"):
            self._confirmed(t, word)
        elif self._awaiting is not None and word == "CLEAR":
            self._cancel(t, "cancelled by CLEAR", Signal.ACCEPTED)
        elif word == "OK":
            self._feed(t, [word], "card")  # nothing to confirm: the composer says so
        elif self._hole is not None:
            self._while_open(t, word)
        else:
            self._feed(t, [word], "card")

    def gesture(
        self,
        t: float,
        t_start: float,
        observation: Observation,
        recognition: Recognition,
        tokens: Sequence[str],
    ) -> None:
        """A recognised (or rejected: falsy ``recognition``) gesture that ended at ``t``.

        With a ``chooser`` the recognition (a :class:`~.choice.Candidates`) is decided against
        the composer's state first (grammar-aware choice); the choice goes into the event."""
        self.advance(t)
        choice = None
        if self.chooser is not None:
            choice = self.chooser.choose(recognition, self.composer)
            recognition = choice.recognition if choice.recognition is not None else recognition
            tokens = choice.tokens
        rec = recognition.to_json()
        ok = bool(recognition) if choice is None else choice.recognition is not None
        ask = choice is not None and choice.action == "ask"
        verdict = Verdict.ACCEPTED if ok else (Verdict.UNSURE if ask else recognition.verdict or Verdict.UNSURE)
        reason = "" if ok else (recognition.reason or "no gesture")
        if choice is not None:
            rec["choice"] = choice.to_json()
            if ask:
                reason = choice.reason
        self._emit(
            GestureEvent(
                t=t, t_start=t_start, gesture=recognition.gesture if ok else None, tokens=tuple(tokens) if ok else (),
                reason=str(reason), recognition=rec, observation=observation, verdict=verdict.value,
            )
        )  # fmt: skip
        if ask and choice is not None:
            self._emit(WhichEvent(t=t, candidates=tuple(c[0] for c in choice.candidates),
                                  tokens=tuple(c[1] for c in choice.candidates), reason=choice.reason))  # fmt: skip
        if ok and tokens:
            self._take_gesture(t, [w.upper() for w in tokens], recognition.gesture)
        elif verdict is Verdict.UNSURE:
            hole = self._hole
            if hole is not None and (hole.misfit or self._held):
                self._hold(t, _Unit((), "gesture", recognition.best))  # its own hole, in its place
                return
            cands = tuple(c[0] for c in choice.candidates) if ask and choice is not None else ()
            self._open(t, recognition.best, cands, f"the gesture was not understood: {_RESOLVE}")
            if ask:
                self._signal(t, Signal.WHICH_ONE, " or ".join(cands) + "? draw it again")
            else:
                self._signal(t, Signal.NOT_UNDERSTOOD, "draw it again" + (f" (closest: {recognition.best})"
                                                                         if recognition.best else ""))  # fmt: skip
        elif verdict is Verdict.NOT_A_GESTURE:
            self._signal(t, Signal.NOT_UNDERSTOOD, "not a gesture: ignored")

    def estop(self, t: float, reason: str = "ESTOP card") -> None:
        """The emergency stop at source time ``t``: at once, whatever the composer holds."""
        self.advance(t)
        self._queue.clear()
        if self._awaiting is not None:
            self._cancel(t, f"dropped by the e-stop ({reason})", None)
        self._emit(EStopEvent(t=t, reason=reason))
        cur = self._current
        if cur is not None and not cur.done and self.stepped:
            self._robot(cur.emergency_stop(t, reason))
        else:
            self.session.estop.trigger(reason, at=t)
            if cur is not None and not self.stepped:
                cur.wait(5.0)
                self._tell(cur)

    def advance(self, t: float) -> None:
        """Move the robot on to source time ``t`` (never backwards)."""
        t = max(float(t), self.t)
        if self.pace:
            self._pace(t)
        self.t = t
        if self._awaiting is not None and self.confirm is not None and t > self._awaiting[0] + self.confirm:
            self._cancel(self._awaiting[0] + self.confirm, f"not confirmed within {self.confirm:g} s",
                         Signal.NOT_UNDERSTOOD)  # fmt: skip
        while True:
            cur = self._current
            if cur is not None and not cur.done:
                if not self.stepped:
                    self._drain()
                    return
                self._robot(cur.advance(t))
                if not cur.done:
                    return
            if cur is not None and not self.stepped:
                self._tell(cur)  # a real-time program that ended since: say so, once
            if not self._queue:
                return
            t_exec, program = self._queue.popleft()
            end = cur.outcome.t_end if cur is not None and cur.outcome is not None else t_exec
            self._start(max(t_exec, end), program)

    def finish(self, t: float) -> None:
        """The source ended at ``t``: let the robot complete what it was given."""
        self.advance(t)
        for _ in range(100_000):  # one turn per queued program; the cap guards a bug, not the user
            if self.done:
                return
            cur = self._current
            if cur is not None and not cur.done:
                if self.stepped:
                    self.advance(cur.t0 + cur.plan.duration)
                    continue
                while cur.wait(0.05) is None:  # short waits: its actions are told as they end
                    if self.pace:  # the source has ended, its clock goes on: the diver's time
                        self.t = max(self.t, self._source_now())
                    self._drain()
                self._tell(cur)
            self.advance(self.t)

    # -- holes (module docstring) -------------------------------------------------------------
    @property
    def hole(self) -> Hole | None:
        """The open refusal (None: the program has none)."""
        return self._hole

    @property
    def held(self) -> tuple[str, ...]:
        """The tokens waiting for the hole to be resolved, in the order shown."""
        return tuple(w for unit in self._held for w in (unit.words or ("?",)))

    def _open(self, t: float, gesture: str | None, candidates: tuple[str, ...], reason: str,
              misfit: tuple[str, ...] = ()) -> None:  # fmt: skip
        if self._hole is not None:
            return  # one hole at a time: the gesture event already told the diver
        self._hole = Hole(t, self.composer.pending, gesture, candidates, reason, misfit)
        self._emit(HoleEvent(t=t, status=HoleStatus.OPENED, after=self._hole.after, gesture=gesture,
                             candidates=candidates, reason=f"{self._hole.what()}; {reason}"))  # fmt: skip

    def _take_gesture(self, t: float, words: list[str], gesture: str | None) -> None:
        hole = self._hole
        if hole is not None and (hole.misfit or self._held):
            # After held tokens a gesture may belong after them, not in the hole: held too.
            self._hold(t, _Unit(tuple(words), "gesture", gesture))
            return
        # The gesture right after the refusal is its redraw and takes the hole's place, the
        # hourglass too (a refused DELETE drawn again must delete); the DELETE card leaves it out.
        if hole is not None and words == ["CLEAR"]:
            self._clear(t, "gesture")
        elif self._feed(t, words, "gesture"):
            if hole is not None:
                self._resolve(t, HoleStatus.FILLED, f"filled by {gesture} ({' '.join(words)})")
        elif hole is None:
            self._open(t, gesture, (), f"its tokens do not fit the program: {_RESOLVE}")

    def _while_open(self, t: float, word: str) -> None:
        """A card while a hole is open: DELETE and CLEAR resolve it, any other is held.

        DELETE takes back the last token shown, as it always does: with tokens held after the
        hole, that is the last held one (the hole stays). Removing the hole instead would run
        the token the diver deleted."""
        if word == "DELETE" and self._held:
            gone = self._held.pop()
            what = f"DELETE took back the held {' '.join(gone.words) or '?'}; the hole stays"
            self._emit(HeldEvent(t=t, token="DELETE", held=self.held, reason=f"{what}; {_RESOLVE}"))
            self._signal(t, Signal.HELD, what)
        elif word == "DELETE":
            self._resolve(t, HoleStatus.REMOVED, "the DELETE card left it out")
            self._signal(t, Signal.ACCEPTED, "DELETE: the hole is gone")
        elif word == "CLEAR":
            self._clear(t, "card")
        else:
            self._hold(t, _Unit((word,), "card", None))

    def _hold(self, t: float, unit: _Unit) -> None:
        hole = self._hole
        assert hole is not None
        self._held.append(unit)
        if unit.words == ("EXECUTE",):
            what = "EXECUTE waits: the program has a token the robot could not take"
        elif unit.words:
            what = f"waits for the hole after [{' '.join(hole.after)}] ({hole.what()})"
        else:
            what = "a gesture not understood after held tokens: it leaves a hole of its own there"
        self._emit(HeldEvent(t=t, token=" ".join(unit.words) or "?", held=self.held, reason=f"{what}; {_RESOLVE}"))
        self._signal(t, Signal.HELD, what)

    def _clear(self, t: float, source: str) -> None:
        hole = self._hole
        assert hole is not None
        dropped, self._held, self._hole = self.held, [], None
        self._emit(HoleEvent(t=t, status=HoleStatus.CLEARED, after=hole.after, gesture=hole.gesture,
                             candidates=hole.candidates, held=dropped,
                             reason="CLEAR discarded the program, the hole and the held tokens"))  # fmt: skip
        self._feed(t, ["CLEAR"], source)

    def _resolve(self, t: float, status: HoleStatus, reason: str) -> None:
        hole = self._hole
        assert hole is not None
        held, self._hole = self._held, None
        self._held = []
        self._emit(HoleEvent(t=t, status=status, after=hole.after, gesture=hole.gesture,
                             candidates=hole.candidates, held=tuple(w for u in held for w in u.words),
                             reason=reason))  # fmt: skip
        for k, unit in enumerate(held):
            if not unit.words:  # a gesture refused while tokens were held: its hole opens here
                self._open(t, unit.gesture, (), f"the gesture was not understood: {_RESOLVE}")
                self._held = list(held[k + 1 :])
                return
            if not self._feed(t, list(unit.words), "held", signal=False):
                # It no longer fits where it now lands: it and what follows wait for the diver,
                # who leaves it out (DELETE card) or starts again (CLEAR); no gesture fills it.
                self._open(t, unit.gesture, (), f"the held {' '.join(unit.words)} does not fit here: show the"
                           " DELETE card to leave it out, or CLEAR", misfit=unit.words)  # fmt: skip
                self._held = list(held[k + 1 :])
                self._signal(t, Signal.NOT_UNDERSTOOD, f"the held {' '.join(unit.words)} does not fit")
                return

    # -- composing ---------------------------------------------------------------------------
    def _feed(self, t: float, words: list[str], source: str, *, signal: bool = True) -> bool:
        """Offer ``words`` as one unit; whether all were accepted (``signal``: answer the diver)."""
        # A gesture is all or nothing: the composer takes all its tokens back if one is rejected.
        # Programs handed back on an EXECUTE are run once the unit's answer is out.
        handed: list[Program] = []
        ok = True
        for word, fb in zip(words, self.composer.feed_all(words), strict=False):
            if not fb.accepted:
                what = f"{word} (from the gesture {' '.join(words)})" if source == "gesture" else word
                reason = self._explain(fb)
                self._emit(
                    TokenEvent(t=t, token=what, source=source, accepted=False, reason=reason,
                               expected=tuple(fb.expected), pending=self.composer.pending)
                )  # fmt: skip
                if signal:
                    self._signal(t, Signal.NOT_UNDERSTOOD, f"{what}: {reason}")
                ok = False
                break
            self._emit(TokenEvent(t=t, token=word, source=source, accepted=True, reason=fb.reason, pending=fb.pending))
            if fb.program is not None:
                handed.append(fb.program)
        if ok and signal and not handed:
            self._signal(t, Signal.ACCEPTED, " ".join(words))
        for program in handed:
            self._execute(t, program)
        return ok

    def _explain(self, fb: Feedback) -> str:
        """Say so when a macro is unknown only because the program defining it has not run yet:
        the session keeps a macro once that program ends (a refused one leaves none)."""
        reason = fb.reason
        if fb.finding is None or fb.finding.kind is not FindingKind.MACRO_UNDEFINED:
            return reason
        waiting = [p for _, p in self._queue]
        cur = self._current
        if cur is not None and not cur.done:
            waiting.insert(0, cur.plan.program)
        number = int(fb.finding.fact("number"))
        if any(isinstance(st, MacroDef) and st.number == number for p in waiting for st in p.body):
            return f"{reason}; the program that defines it has not finished yet"
        return reason

    def _execute(self, t: float, program: Program) -> None:
        if self.confirm is None:
            self._signal(t, Signal.READY, render_text(program))
            self._run(t, program)
            return
        if self._awaiting is not None:  # a newer program replaces one never confirmed
            self._cancel(t, "replaced by the next program", None)
        try:
            plan = self.session.plan(program)
        except RoboChatError as err:
            msg = err.describe() if hasattr(err, "describe") else str(err)
            self._emit(ProgramRefused(t=t, text=render_text(program), message=msg.splitlines()[0]))
            return
        summary = f"{len(plan)} actions, {plan.duration:g} s"
        self._awaiting = (t, program)
        how = f"show EXECUTE or OK within {self.confirm:g} s to run it, CLEAR to cancel"
        self._emit(ProgramAwaiting(t=t, text=render_text(program), message=f"{summary}; {how}"))
        self._signal(t, Signal.READY, f"{summary}: {how}")

    def _confirmed(self, t: float, word: str) -> None:
        assert self._awaiting is not None
        _t0, program = self._awaiting
        self._awaiting = None
        self._emit(ProgramConfirmed(t=t, text=render_text(program), message=f"confirmed by {word}"))
        self._signal(t, Signal.ACCEPTED, f"{word}: confirmed")
        self._run(t, program)

    def _cancel(self, t: float, why: str, signal: Signal | None) -> None:
        assert self._awaiting is not None
        _t0, program = self._awaiting
        self._awaiting = None
        self._emit(ProgramCancelled(t=t, text=render_text(program), message=why))
        if signal is not None:
            self._signal(t, signal, f"program {why}")

    @property
    def awaiting(self) -> Program | None:
        """The program read back and waiting for the diver's confirmation (``confirm``)."""
        return self._awaiting[1] if self._awaiting is not None else None

    def _run(self, t: float, program: Program) -> None:
        self.programs.append(program)
        cur = self._current
        if cur is not None and not cur.done:
            self._queue.append((t, program))
            self._emit(ProgramQueued(t=t, text=render_text(program)))
            return
        self._start(t, program)

    def _start(self, t: float, program: Program) -> None:
        try:
            if self.stepped:
                ex = self.session.start(program, t0=t)
            else:
                ex = self.session.run_async(program)
        except RoboChatError as err:
            msg = err.describe() if hasattr(err, "describe") else str(err)
            self._emit(ProgramRefused(t=t, text=render_text(program), message=msg.splitlines()[0]))
            return
        self._current = ex
        if self.stepped:
            self._robot(ex.advance(t))  # its ProgramStarted comes first
        else:
            # It runs on the robot's clock; the diver hears of it on the source's.
            if self.pace and self._wall0 is not None:
                # The program began now (connecting may have taken seconds): the cards after
                # EXECUTE reach it as long after its start as the diver showed them.
                self._wall0 = max(self._wall0, time.monotonic() - t / self._scale())
            self._emit(ProgramStarted(ex.program, t, len(ex.plan), ex.plan.duration, ex.text))

    # -- robot events ------------------------------------------------------------------------
    def _robot(self, events: list[Event]) -> None:
        # The interpreter's own events, as they are; an action is news when it is done.
        for ev in events:
            if isinstance(ev, _PASSED_ON):
                self._emit(ev)

    def _from_robot(self, ev: Event) -> None:
        # On the robot's thread: only queue (the subscribers run on the source's thread).
        if isinstance(ev, ActionFinished):
            self._inbox.append(ev)

    def _drain(self) -> None:
        while self._inbox:
            self._emit(RobotActionEvent(t=self.t, action=self._inbox.popleft()))
        for fn in self._ticks:
            fn()

    def on_tick(self, fn: Callable[[], None]) -> None:
        """Call ``fn()`` on the source's thread while a real-time robot runs: on every frame, and
        every 50 ms while the stream waits (pacing, the end of the source); e.g. telemetry."""
        self._ticks.append(fn)

    def _tell(self, ex: Execution) -> None:
        """A real-time program's actions and end, each told once, when it has ended."""
        self._drain()
        if ex.outcome is not None and ex.program not in self._told:
            self._told.add(ex.program)
            self._robot_result(ex)

    def _scale(self) -> float:
        scale = getattr(self.session.backend, "time_scale", 1.0)
        return float(scale) if isinstance(scale, int | float) and math.isfinite(scale) and scale > 0 else 1.0

    def _source_now(self) -> float:
        """The source time the wall clock is at (paced streams, once started)."""
        return (time.monotonic() - self._wall0) * self._scale() if self._wall0 is not None else self.t

    def _pace(self, t: float) -> None:
        """Wait until the wall clock reaches source time ``t`` (the first call sets the origin)."""
        scale = self._scale()
        if self._wall0 is None:
            self._wall0 = time.monotonic() - t / scale
        end = self._wall0 + t / scale
        while (left := end - time.monotonic()) > 0:
            time.sleep(min(left, 0.05))
            self.t = max(self.t, min(t, self._source_now()))
            self._drain()

    def _robot_result(self, ex: Execution) -> None:
        """How a real-time program ended, stamped with the source time we learnt it (its own
        times are on the robot's clock, in its trace)."""
        r = ex.outcome
        if r is None:
            return
        if r.status == "finished":
            ev: Event = ProgramFinished(r.program, self.t, r.n_done, r.pose, ex.text)
        elif r.status == "failed":
            ev = ProgramFailed(r.program, self.t, r.n_done + 1, str(r.error), ex.text)
        else:
            cut = ex.seq_offset + r.cut if r.cut else 0
            ev = ProgramEmergencyStopped(r.program, self.t, cut, r.n_done, self.session.estop.reason, r.pose, ex.text)
        self._emit(ev)

    @property
    def pending(self) -> tuple[str, ...]:
        """The tokens of the program being composed."""
        return self.composer.pending

    @property
    def done(self) -> bool:
        return (self._current is None or self._current.done) and not self._queue

    @property
    def current(self) -> Execution | None:
        """The program started last (running or ended), or None before the first."""
        return self._current

    @property
    def end_time(self) -> float:
        """When the robot will be done with what it has (the source time)."""
        cur = self._current
        if cur is None or cur.done:
            return self.t if cur is None or cur.outcome is None else max(self.t, cur.outcome.t_end)
        return cur.t0 + cur.plan.duration if self.stepped else math.inf
