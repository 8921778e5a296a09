"""Holes: a gesture the robot could not take never silently changes the program (issue 21).

The gesture's :class:`~robochat.gestures.result.Verdict` decides what the stream does with it:

* NOT_A_GESTURE (a stray movement far from every gesture) is ignored, and the diver told so.
* UNSURE (or a "which one?", or accepted tokens the composer refused) opens a :class:`Hole` at
  that place in the program. The gesture drawn right after it is its redraw and takes its
  place (an hourglass there deletes the token before it); the DELETE card leaves it out; CLEAR
  discards it with the unfinished program.
* Every other card shown while it is open, EXECUTE included, is *held*: neither dropped nor
  appended. Gestures after held tokens are held too (they may belong after them).
* While tokens are held, DELETE takes back the last held one, as DELETE always does, and the
  hole stays: removing the hole would run the token the diver deleted. Only with nothing held
  does DELETE remove the hole, and only then does a gesture fill it.
* A stray movement the recogniser was unsure of must not block the program, and a real
  gesture must never be left out unasked. So when EXECUTE is held and the program *without*
  the hole (what came before it, then the held tokens) is complete and plans, the robot reads
  that back (READY: its actions and seconds, "without the gesture not understood after ..."):
  the OK card runs it (the hole SKIPPED, the held tokens fed in order); anything else leaves
  the offer (a DELETE takes back the held EXECUTE, CLEAR starts again). Otherwise held tokens
  never reach the composer. EXECUTE never runs a program with an unresolved refusal that the
  diver did not leave out.

:class:`HoleKeeper` is the part of :class:`~robochat.live.stream.TokenStream` that does this.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from robochat.errors import RoboChatError
from robochat.interpreter import Session, Signal
from robochat.live.feedback import FeedbackEvent, HeldEvent, HoleEvent, HoleStatus

if TYPE_CHECKING:
    from robochat.language import Composer, Program

__all__ = ["RESOLVE", "Held", "Hole", "HoleKeeper"]

#: What resolves a hole, as the diver is told.
RESOLVE = "draw the gesture again, show the DELETE card to leave it out, or CLEAR"


@dataclass(frozen=True)
class Hole:
    """An open refusal: the program's tokens before it, the closest gesture, the candidates
    of a "which one?"."""

    t: float
    after: tuple[str, ...]
    gesture: str | None
    candidates: tuple[str, ...]
    reason: str

    def what(self) -> str:
        if len(self.candidates) > 1:
            return " or ".join(self.candidates) + "?"
        return f"closest: {self.gesture}" if self.gesture else "not understood"


@dataclass(frozen=True)
class Held:
    """What was shown while a hole is open: a card's token, an accepted gesture's tokens (all
    or nothing), or none (a gesture not understood after held tokens, shown as ``?``)."""

    words: tuple[str, ...]
    source: str
    gesture: str | None


class HoleKeeper:
    """The hole and the held tokens of a :class:`~robochat.live.stream.TokenStream`."""

    composer: Composer
    session: Session
    _hole: Hole | None
    _held: list[Held]
    # The program without the hole, read back after a held EXECUTE: (how many were held then, it).
    _without: tuple[int, Program] | None = None

    if TYPE_CHECKING:

        def _emit(self, ev: FeedbackEvent) -> None: ...
        def _signal(self, t: float, signal: Signal, detail: str = "") -> None: ...
        def _feed(
            self, t: float, words: list[str], source: str, *, signal: bool = True, confirmed: bool = False
        ) -> bool: ...

    @property
    def hole(self) -> Hole | None:
        """The open refusal (None: the program has none)."""
        return self._hole

    @property
    def without(self) -> Program | None:
        """The program read back without the hole after a held EXECUTE, which OK would run."""
        offer = self._without
        return offer[1] if offer is not None and offer[0] == len(self._held) else None

    @property
    def held(self) -> tuple[str, ...]:
        """The tokens waiting for the hole to be resolved, in the order shown."""
        return tuple(w for unit in self._held for w in (unit.words or ("?",)))

    def _refused(self, t: float, best: str | None, candidates: tuple[str, ...]) -> None:
        """An UNSURE gesture (``candidates``: a "which one?"): a hole, or held after held tokens."""
        if self._hole is not None and self._held:
            self._hold(t, Held((), "gesture", best))
            return
        self._open(t, best, candidates, f"the gesture was not understood: {RESOLVE}")
        if candidates:
            self._signal(t, Signal.WHICH_ONE, " or ".join(candidates) + "? draw it again")
        else:
            self._signal(t, Signal.NOT_UNDERSTOOD, "draw it again" + (f" (closest: {best})" if best else ""))

    def _open(self, t: float, gesture: str | None, candidates: tuple[str, ...], reason: str) -> None:
        if self._hole is not None:
            return  # one hole at a time: the gesture event already told the diver
        self._hole = Hole(t, self.composer.pending, gesture, candidates, reason)
        self._emit(HoleEvent(t=t, status=HoleStatus.OPENED, after=self._hole.after, gesture=gesture,
                             candidates=candidates, reason=f"{self._hole.what()}; {reason}"))  # fmt: skip

    def _gesture_while_open(self, t: float, words: list[str], gesture: str | None) -> None:
        """An accepted gesture's ``words`` while a hole is open (the stream feeds them itself
        when none is)."""
        if self._held:
            # After held tokens a gesture may belong after them, not in the hole: held too.
            self._hold(t, Held(tuple(words), "gesture", gesture))
            return
        # The gesture right after the refusal is its redraw and takes the hole's place, the
        # hourglass too (a refused DELETE drawn again must delete); the DELETE card leaves it out.
        if words == ["CLEAR"]:
            self._clear(t, "gesture")
        elif self._feed(t, words, "gesture"):
            self._resolve(t, HoleStatus.FILLED, f"filled by {gesture} ({' '.join(words)})")

    def _misfit(self, t: float, gesture: str | None) -> None:
        """An accepted gesture whose tokens the composer refused, with no hole open: a hole."""
        self._open(t, gesture, (), f"its tokens do not fit the program: {RESOLVE}")

    def _while_open(self, t: float, word: str) -> None:
        """A card while a hole is open: DELETE and CLEAR resolve it, any other is held.

        DELETE takes back the last token shown, as it always does: with tokens held after the
        hole, that is the last held one (the hole stays). Removing the hole instead would run
        the token the diver deleted."""
        if word == "DELETE" and self._held:
            gone = self._held.pop()
            what = f"DELETE took back the held {' '.join(gone.words) or '?'}; the hole stays"
            self._emit(HeldEvent(t=t, token="DELETE", held=self.held, reason=f"{what}; {RESOLVE}"))
            self._signal(t, Signal.HELD, what)
        elif word == "DELETE":
            self._resolve(t, HoleStatus.REMOVED, "the DELETE card left it out")
            self._signal(t, Signal.ACCEPTED, "DELETE: the hole is gone")
        elif word == "CLEAR":
            self._clear(t, "card")
        elif word == "OK":
            self._ok_without(t)
        else:
            self._hold(t, Held((word,), "card", None))

    def _hold(self, t: float, unit: Held) -> None:
        hole = self._hole
        assert hole is not None
        self._held.append(unit)
        if unit.words == ("EXECUTE",):
            what = "EXECUTE waits: the program has a token the robot could not take"
        elif unit.words:
            what = f"waits for the hole after [{' '.join(hole.after)}] ({hole.what()})"
        else:
            what = "a gesture not understood after held tokens: held as ?"
        self._emit(HeldEvent(t=t, token=" ".join(unit.words) or "?", held=self.held, reason=f"{what}; {RESOLVE}"))
        self._signal(t, Signal.HELD, what)
        if unit.words == ("EXECUTE",):
            self._offer_without(t)

    def _offer_without(self, t: float) -> None:
        """A held EXECUTE: read back the program without the hole, if it is one (module docstring)."""
        hole = self._hole
        assert hole is not None
        words = [w for unit in self._held for w in unit.words]
        if any(not unit.words for unit in self._held):
            return  # a gesture not understood is held too: nothing to read back
        answers = self.composer.trial(words)
        handed = [fb.program for fb in answers if fb.program is not None]
        if len(answers) != len(words) or not all(fb.accepted for fb in answers) or len(handed) != 1:
            return
        try:
            plan = self.session.plan(handed[0])
        except RoboChatError:
            return  # it would be refused: the hole stays the thing to resolve
        self._without = (len(self._held), handed[0])
        where = f"after [{' '.join(hole.after)}]" if hole.after else "at the start"
        self._signal(t, Signal.READY, f"without the gesture not understood {where}: {len(plan)} actions,"
                     f" {plan.duration:g} s; show OK to run it so, or CLEAR")  # fmt: skip

    def _ok_without(self, t: float) -> None:
        """The OK card while a hole is open: runs the program read back without it, if any."""
        if self.without is None or self._held[-1].words != ("EXECUTE",):
            self._feed(t, ["OK"], "card")  # nothing to confirm: the composer says so
            return
        held, self._held = self._held, []
        self._resolve(t, HoleStatus.SKIPPED, "OK: the diver ran the program read back without it")
        self._signal(t, Signal.ACCEPTED, "OK: the program runs without the gesture not understood")
        for unit in held:  # they fit (the read-back checked): the EXECUTE at the end runs it
            self._feed(t, list(unit.words), "held", signal=False, confirmed=True)

    def _clear(self, t: float, source: str) -> None:
        hole = self._hole
        assert hole is not None
        dropped, self._held, self._hole, self._without = self.held, [], None, None
        self._emit(HoleEvent(t=t, status=HoleStatus.CLEARED, after=hole.after, gesture=hole.gesture,
                             candidates=hole.candidates, held=dropped,
                             reason="CLEAR discarded the program, the hole and the held tokens"))  # fmt: skip
        self._feed(t, ["CLEAR"], source)

    def _resolve(self, t: float, status: HoleStatus, reason: str) -> None:
        """The hole filled or removed; only ever with nothing held (see the module docstring)."""
        hole = self._hole
        assert hole is not None and not self._held
        self._hole, self._without = None, None
        self._emit(HoleEvent(t=t, status=status, after=hole.after, gesture=hole.gesture,
                             candidates=hole.candidates, held=(), reason=reason))  # fmt: skip
