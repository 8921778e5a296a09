"""One token stream: cards and gestures, in source-time order, into the composer and the robot.

:class:`TokenStream` receives the session's inputs already merged in time order (the frame
loop of :mod:`robochat.vision.frontend`, or a journal being replayed) and does the rest:

* ESTOP goes straight to the interpreter's e-stop channel (it never enters a program), RESUME
  releases the latch; every other token goes to the live :class:`~robochat.language.Composer`.
* A gesture's tokens (e.g. ``9 0 ANGLE TURN_LEFT``) are all or nothing: if one is rejected,
  those already accepted are taken back, and the program is as before the gesture.
* A gesture the robot could not take never silently changes the program: it is ignored (not a
  gesture) or leaves a hole that holds what follows (:mod:`robochat.live.holes`).
* With ``confirm`` the program is read back and waits for the diver (:mod:`robochat.live.readback`).
* Programs run on the robot clocked by the source, or on the robot's own clock, paced
  (:mod:`robochat.live.running`).

Every event goes to ``on_event`` subscribers (the CLI's printer, the journal, the backend's
optional ``feedback(event)``), and the robot's answer to it, a
:class:`~robochat.interpreter.SignalEvent`, after it.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Callable, Mapping, Sequence

from robochat.gestures.observation import Observation
from robochat.gestures.result import Recognition, Verdict
from robochat.gestures.vocabulary import Vocabulary, default_vocabulary
from robochat.interpreter import (
    ActionFinished,
    Execution,
    ProgramFailed,
    ProgramFinished,
    ProgramStarted,
    Session,
    Signal,
    SignalEvent,
)
from robochat.interpreter.signals import BOB_DEPTH, MOTION_FOR, AnswerEvent, MotionAnswer
from robochat.language import Composer, Program
from robochat.language.checker import FindingKind
from robochat.language.composer import Feedback
from robochat.language.nodes import MacroDef
from robochat.live.choice import GrammarChoice
from robochat.live.feedback import (
    CardEvent,
    EStopEvent,
    FeedbackEvent,
    GestureEvent,
    ProgramRefused,
    ResumeEvent,
    TokenEvent,
    WhichEvent,
    topic,
)
from robochat.live.holes import Held, Hole, HoleKeeper
from robochat.live.readback import Handed, ReadBack, bare
from robochat.live.running import Running

__all__ = ["Hole", "TokenStream"]

Subscriber = Callable[[FeedbackEvent], None]
_log = logging.getLogger(__name__)


def _guarded(fn: Subscriber) -> Subscriber:
    """A robot's lights failing must not end the dive: log the error and carry on."""

    def call(ev: FeedbackEvent) -> None:
        try:
            fn(ev)
        except Exception:  # noqa: BLE001
            _log.exception("backend feedback(%s) failed", ev.kind)

    return call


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


def _units_after(units: list[int], before: tuple[str, ...], after: tuple[str, ...]) -> list[int]:
    """The pending program's tokens in the units they were shown in (a card: 1, a gesture: all
    its tokens), once it went from ``before`` to ``after``."""
    if after[: len(before)] == before:  # tokens added (or none): one more unit
        return [*units, len(after) - len(before)] if len(after) > len(before) else list(units)
    if before[: len(after)] == after and sum(units) == len(before):  # tokens taken back
        kept = list(units)
        while kept and sum(kept) > len(after):
            kept.pop()
        return kept + ([len(after) - sum(kept)] if sum(kept) < len(after) else [])
    return [1] * len(after)  # cleared, executed, or a composer fed elsewhere: tokens one by one


class _SessionMacros:
    """The composer's macro source: the session's macros as they are now (read-only)."""

    def __init__(self, session: Session) -> None:
        self._session = session

    @property
    def macros(self) -> Mapping[int, MacroDef]:
        return self._session.macros


class TokenStream(HoleKeeper, ReadBack, Running):
    """Feeds the composer and the robot from time-ordered inputs (see the module docstring)."""

    def __init__(
        self,
        session: Session,
        *,
        composer: Composer | None = None,
        subscribers: Sequence[Subscriber] = (),
        chooser: GrammarChoice | None = None,
        vocabulary: Vocabulary | None = None,
        pace: bool = False,
        confirm: float | None = None,
        motion: bool = False,
    ) -> None:
        self.session = session
        # Motion answers (off by default): a heave bob for ACCEPTED, a yaw wiggle for NOT
        # UNDERSTOOD, offered to the backend only while the robot is idle and inside the envelope.
        self.motion = bool(motion)
        # Read-back (issue 21): a program EXECUTE hands back waits this many source seconds for
        # EXECUTE again or OK before it runs; CLEAR cancels it. None: it runs at once.
        if confirm is not None and not (math.isfinite(confirm) and confirm > 0):
            raise ValueError(f"confirm must be a number of seconds > 0, got {confirm!r}")
        self.confirm = confirm
        self._awaiting: tuple[float, Handed] | None = None
        # A :class:`~.choice.GrammarChoice`: gestures are decided against the composer's state.
        self.chooser = chooser
        # What a recognised gesture emits (without a chooser; the chooser has its own).
        self._vocabulary = vocabulary if vocabulary is not None or chooser is None else chooser.vocabulary
        # The session owns the macros; the composer reads them (a refused program leaves none)
        # through a read-only view, at each use: a program that ended since has replaced the
        # session's state, and a copy taken before it ended would be stale.
        self.composer = composer or Composer(session.profile, source=_SessionMacros(session))
        self._subs: list[Subscriber] = list(subscribers)
        fb = getattr(session.backend, "feedback", None)
        if callable(fb):
            self._subs.append(_guarded(fb))
        trace = session.trace
        if trace is not None:  # the robot's answers go into the trace, between its actions

            def note(ev: FeedbackEvent) -> None:
                if isinstance(ev, SignalEvent | AnswerEvent):
                    try:
                        trace.note(ev.to_json())
                    except (OSError, ValueError) as exc:  # the next action's record reports it
                        _log.warning("the trace: cannot write the signal %s (%s)", ev.signal.value, exc)

            self._subs.append(note)
        self.stepped = getattr(session.backend, "clock", "real") == "simulated"
        self.t = 0.0
        self.programs: list[Program] = []
        self.events: list[FeedbackEvent] = []
        self._queue: deque[tuple[float, Handed]] = deque()
        self._current: Execution | None = None
        self._hole: Hole | None = None
        self._held: list[Held] = []
        # How the pending program's tokens were shown: 1 per card, n per gesture (DELETE's unit).
        self._units: list[int] = [1] * len(self.composer.pending)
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
        """Tell the diver (docs/dialogue.md): one :class:`SignalEvent` to every subscriber, and
        with ``motion`` the motion answer that goes with it, when the robot may move."""
        self._emit(SignalEvent(t=t, signal=signal, detail=detail))
        answer = MOTION_FOR.get(signal) if self.motion else None
        if answer is not None and self._may_answer(answer):
            self._emit(AnswerEvent(t=t, answer=answer, signal=signal))

    def _may_answer(self, answer: MotionAnswer) -> bool:
        """Idle (no program running or waiting, no e-stop latched) and inside the envelope: a
        bob's lowest point no deeper than the envelope's maximum depth (a wiggle only turns)."""
        if not self.done or self.session.estop.latched:
            return False
        pose = getattr(self.session.backend, "pose", None)
        try:
            depth = float(pose[2])  # type: ignore[index]
        except (TypeError, ValueError, IndexError):
            return False  # a robot that cannot say where it is does not move to answer
        limit = self.session.profile.envelope.max_depth
        low = depth + (BOB_DEPTH if answer is MotionAnswer.YES else 0.0)
        return math.isfinite(depth) and 0.0 <= depth and low <= limit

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
        tokens: Sequence[str] | None = None,
    ) -> None:
        """A recognised (or rejected: falsy ``recognition``) gesture that ended at ``t``.

        With a ``chooser`` the recognition (a :class:`~.choice.Candidates`) is decided against
        the composer's state first (grammar-aware choice) and the choice, which goes into the
        event, says the tokens; without one they are the vocabulary's (``tokens`` overrides it)."""
        self.advance(t)
        choice = None
        if self.chooser is not None:
            choice = self.chooser.choose(recognition, self.composer)
            recognition = choice.recognition if choice.recognition is not None else recognition
            tokens = choice.tokens
        elif tokens is None:
            if self._vocabulary is None:
                self._vocabulary = default_vocabulary()
            tokens = tuple(self._vocabulary.tokens_for(recognition)) if recognition else ()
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
        if ok and tokens and self._hole is not None:
            self._gesture_while_open(t, [w.upper() for w in tokens], recognition.gesture)
        elif ok and tokens:
            if not self._feed(t, [w.upper() for w in tokens], "gesture"):
                self._misfit(t, recognition.gesture)
        elif verdict is Verdict.UNSURE:
            self._refused(t, recognition.best, tuple(c[0] for c in choice.candidates) if ask and choice else ())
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

    # -- composing ---------------------------------------------------------------------------
    def _feed(self, t: float, words: list[str], source: str, *, signal: bool = True, confirmed: bool = False) -> bool:
        """Offer ``words`` as one unit; whether all were accepted (``signal``: answer the diver;
        ``confirmed``: a program they hand back was read back and confirmed already)."""
        # A gesture is all or nothing: the composer takes all its tokens back if one is rejected.
        # Programs handed back on an EXECUTE are run once the unit's answer is out.
        handed: list[Handed] = []
        ok = True
        before = self.composer.pending
        detail = " ".join(words)
        if words == ["DELETE"] and self._units and sum(self._units) == len(before) and self._units[-1] > 1:
            # DELETE takes back the last thing shown: a card, or all of a gesture's tokens.
            n = self._units[-1]
            words, detail = ["DELETE"] * n, f"DELETE took back {' '.join(before[-n:])}"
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
                handed.append(fb.checked or fb.program)
        self._units = _units_after(self._units, before, self.composer.pending)
        if ok and signal and not handed:
            self._signal(t, Signal.ACCEPTED, detail)
        for program in handed:
            self._execute(t, program, confirmed=confirmed)
        return ok

    def _explain(self, fb: Feedback) -> str:
        """Say so when a macro is unknown only because the program defining it has not run yet:
        the session keeps a macro once that program ends (a refused one leaves none)."""
        reason = fb.reason
        if fb.finding is None or fb.finding.kind is not FindingKind.MACRO_UNDEFINED:
            return reason
        waiting = [bare(p) for _, p in self._queue]
        cur = self._current
        if cur is not None and not cur.done:
            waiting.insert(0, cur.plan.program)
        number = int(fb.finding.fact("number"))
        if any(isinstance(st, MacroDef) and st.number == number for p in waiting for st in p.body):
            return f"{reason}; the program that defines it has not finished yet"
        return reason

    @property
    def pending(self) -> tuple[str, ...]:
        """The tokens of the program being composed."""
        return self.composer.pending
