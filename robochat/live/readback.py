"""Read-back (issue 21, ``watch``/``replay --confirm``, ``confirm = S`` in a profile).

A program EXECUTE hands back is planned and read back first: a ``program awaiting`` with its
summary (actions, duration) and the READY signal. EXECUTE shown again or the OK card within
``confirm`` source seconds runs it; CLEAR cancels it, and so do the e-stop, a newer program and
the time running out. Without ``confirm`` the program runs at once.

:class:`ReadBack` is the part of :class:`~robochat.live.stream.TokenStream` that does this.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from robochat.errors import RoboChatError
from robochat.interpreter import Session, Signal
from robochat.language import Program, render_text
from robochat.language.checker import CheckedProgram
from robochat.live.feedback import (
    FeedbackEvent,
    ProgramAwaiting,
    ProgramCancelled,
    ProgramConfirmed,
    ProgramRefused,
)

__all__ = ["Handed", "ReadBack", "bare", "describe", "text_of"]

#: What an EXECUTE hands the robot: the program as the composer checked it (it reaches the
#: session, which does not check it again while its macros are those it was checked against).
Handed = CheckedProgram | Program


def bare(program: Handed) -> Program:
    """The program itself."""
    return program.program if isinstance(program, CheckedProgram) else program


def text_of(program: Handed) -> str:
    """The program as text: the composer's, rendered once, when it handed it along."""
    text = program.text if isinstance(program, CheckedProgram) else None
    return text if text is not None else render_text(bare(program))


def describe(err: RoboChatError) -> str:
    """An error's first line, as the diver's console shows it."""
    msg = err.describe() if hasattr(err, "describe") else str(err)
    return msg.splitlines()[0]


class ReadBack:
    """The program read back and waiting for the diver's confirmation."""

    session: Session
    confirm: float | None
    _awaiting: tuple[float, Handed] | None

    if TYPE_CHECKING:

        def _emit(self, ev: FeedbackEvent) -> None: ...
        def _signal(self, t: float, signal: Signal, detail: str = "") -> None: ...
        def _run(self, t: float, program: Handed) -> None: ...

    @property
    def awaiting(self) -> Program | None:
        """The program read back and waiting for the diver's confirmation (``confirm``)."""
        return bare(self._awaiting[1]) if self._awaiting is not None else None

    def _execute(self, t: float, program: Handed, *, confirmed: bool = False) -> None:
        """A program EXECUTE handed back at ``t``: run it, or read it back first (unless it
        was read back and ``confirmed`` already)."""
        text = text_of(program)
        if self.confirm is None or confirmed:
            self._signal(t, Signal.READY, text)
            self._run(t, program)
            return
        if self._awaiting is not None:  # a newer program replaces one never confirmed
            self._cancel(t, "replaced by the next program", None)
        try:
            plan = self.session.plan(program)
        except RoboChatError as err:
            self._emit(ProgramRefused(t=t, text=text, message=describe(err)))
            return
        summary = f"{len(plan)} actions, {plan.duration:g} s"
        self._awaiting = (t, program)
        how = f"show EXECUTE or OK within {self.confirm:g} s to run it, CLEAR to cancel"
        self._emit(ProgramAwaiting(t=t, text=text, message=f"{summary}; {how}"))
        self._signal(t, Signal.READY, f"{summary}: {how}")

    def _confirmed(self, t: float, word: str) -> None:
        assert self._awaiting is not None
        _t0, program = self._awaiting
        self._awaiting = None
        self._emit(ProgramConfirmed(t=t, text=text_of(program), message=f"confirmed by {word}"))
        self._signal(t, Signal.ACCEPTED, f"{word}: confirmed")
        self._run(t, program)

    def _cancel(self, t: float, why: str, signal: Signal | None) -> None:
        assert self._awaiting is not None
        _t0, program = self._awaiting
        self._awaiting = None
        self._emit(ProgramCancelled(t=t, text=text_of(program), message=why))
        if signal is not None:
            self._signal(t, signal, f"program {why}")

    def _expire(self, t: float) -> None:
        """Source time ``t`` is past the read-back's timeout: the program is cancelled."""
        if self._awaiting is not None and self.confirm is not None and t > self._awaiting[0] + self.confirm:
            self._cancel(self._awaiting[0] + self.confirm, f"not confirmed within {self.confirm:g} s",
                         Signal.NOT_UNDERSTOOD)  # fmt: skip
