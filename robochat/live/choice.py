"""Grammar-aware choice between a gesture's candidates (issue 11 item 3; the paper's future work).

The recogniser ranks gestures by shape alone. The live composer knows which tokens can come
next. :class:`GrammarChoice` puts the two together when the token stream feeds a gesture:

* the best candidate is accepted and its tokens fit the program: taken, as always;
* the best candidate's tokens cannot fit, but the runner-up's can and its error is within
  :data:`GRAMMAR_MARGIN` times the best's (and under its own threshold): the runner-up is
  taken (``action="grammar"``);
* the best and the runner-up are too close to tell (the recogniser's ratio test refused the
  best, both under their thresholds): if exactly one of them fits, it is taken; if both fit,
  the diver is asked "which one?" (``action="ask"``: nothing is fed, a ``which`` event is sent);
* otherwise the recogniser's decision stands.

The decision depends only on the observation, the database and the composer's state, so a
replay of the journal reproduces it; the journal's gesture record carries it
(``recognition["choice"]``). :meth:`GrammarChoice.recognize` prepares the observation once:
the recogniser decides on it, and the runner-up's own recognition comes from the same windows
matched against that gesture's references alone (the same thresholds; none of them pruned, as
the whole database's match may prune them), which measures its features (the runner-up's
angle, size and duration) for its tokens.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace

from robochat.gestures import GestureDatabase, Recognition, Recognizer, Vocabulary
from robochat.gestures.observation import Observation
from robochat.gestures.prepare.prepared import Rejected
from robochat.gestures.result import Refusal, Verdict
from robochat.language import Composer

__all__ = ["GRAMMAR_MARGIN", "Candidates", "Choice", "GrammarChoice", "fits"]

# The runner-up may replace a best candidate whose tokens cannot fit when its error is at most
# this many times the best's: the recogniser's ratio test asks for a factor 2 (max_ratio 0.5)
# to accept the best without the grammar's help.
GRAMMAR_MARGIN = 3.0


@dataclass(frozen=True)
class Candidates(Recognition):
    """The recogniser's decision (this :class:`Recognition` itself) with the runner-up's own
    recognition (``alternative``; None: no runner-up), for :meth:`GrammarChoice.choose`."""

    alternative: Recognition | None = None

    @classmethod
    def of(cls, best: Recognition, alternative: Recognition | None) -> Candidates:
        return cls(**{f.name: getattr(best, f.name) for f in fields(Recognition)}, alternative=alternative)

    def plain(self) -> Recognition:
        """The decision alone."""
        return Recognition(**{f.name: getattr(self, f.name) for f in fields(Recognition)})


@dataclass(frozen=True)
class Choice:
    """What the grammar made of a gesture: the recognition taken (None: nothing), its tokens,
    ``action`` (best, grammar, ask, none) and the candidates weighed."""

    recognition: Recognition | None
    tokens: tuple[str, ...]
    action: str
    candidates: tuple[tuple[str, tuple[str, ...], bool], ...] = ()  # (gesture, tokens, fits)
    reason: str = ""

    def to_json(self) -> dict[str, object]:
        return {
            "action": self.action,
            "gesture": self.recognition.gesture if self.recognition else None,
            "tokens": list(self.tokens),
            "candidates": [{"gesture": g, "tokens": list(t), "fits": f} for g, t, f in self.candidates],
            "reason": self.reason,
        }


def fits(composer: Composer, words: Sequence[str]) -> bool:
    """Whether the composer would accept all of ``words`` now (it is left as it was)."""
    return composer.would_accept(words)


class GrammarChoice:
    """Recognise (:meth:`recognize`, thread-safe) and choose against the composer (:meth:`choose`)."""

    def __init__(self, database: GestureDatabase, vocabulary: Vocabulary, *, margin: float = GRAMMAR_MARGIN) -> None:
        self.database = database
        self.vocabulary = vocabulary
        self.margin = float(margin)
        self.recognizer = Recognizer(database)
        # Each gesture's recogniser of its own references, for its recognition as the runner-up,
        # is built here (about 1 ms each), not on the first gesture that needs it.
        self._alone = {g: self._alone_recognizer(g) for g in database.gestures}

    def _alone_recognizer(self, gesture: str) -> Recognizer:
        db = self.database
        # Alone, a gesture has no rival: its threshold decides (an acceptance model weighs how
        # clearly a gesture beats the others).
        one = replace(db, references=db.by_gesture(gesture), gestures=(gesture,), max_ratio=math.inf, acceptance=None)
        return Recognizer(one)

    def _only(self, gesture: str) -> Recognizer:
        rec = self._alone.get(gesture)
        if rec is None:  # not one of the database's gestures (a recogniser given another database)
            rec = self._alone[gesture] = self._alone_recognizer(gesture)
        return rec

    def recognize(self, obs: Observation) -> Candidates:
        """The recogniser's decision on ``obs`` and the runner-up's own recognition (thread-safe),
        from one preparation of the observation (module docstring)."""
        windows = self.recognizer.prepare(obs)
        if isinstance(windows, Rejected):
            return Candidates.of(Recognition(gesture=None, reason=windows.reason, refusal=Refusal.NO_MATCH), None)
        best = self.recognizer.recognize_prepared(windows)
        other = best.runner_up
        if best.best is None or other is None or not math.isfinite(best.runner_up_error):
            return Candidates.of(best, None)
        return Candidates.of(best, self._only(other).recognize_prepared(windows))

    def tokens(self, r: Recognition | None) -> tuple[str, ...]:
        return tuple(self.vocabulary.tokens_for(r)) if r else ()

    def choose(self, cands: Recognition, composer: Composer) -> Choice:
        """Decide ``cands`` (a :class:`Candidates`; a plain recognition has no alternative)
        against the composer's state (module docstring)."""
        alt = cands.alternative if isinstance(cands, Candidates) else None
        best = cands.plain() if isinstance(cands, Candidates) else cands
        best_tokens = self.tokens(best)
        if best:
            fit = fits(composer, best_tokens)
            if fit or alt is None or not alt:
                return Choice(best, best_tokens, "best", ((str(best.gesture), best_tokens, fit),))
            alt_tokens = self.tokens(alt)
            alt_fit = fits(composer, alt_tokens)
            weighed = ((str(best.gesture), best_tokens, False), (str(alt.gesture), alt_tokens, alt_fit))
            if alt_fit and alt.error <= self.margin * best.error:
                return Choice(alt, alt_tokens, "grammar", weighed,
                              f"{best.gesture} cannot come next; {alt.gesture} can and is within "
                              f"{self.margin:g}x its error")  # fmt: skip
            return Choice(best, best_tokens, "best", weighed)
        # Refused: were the best and the runner-up both good, only too close to tell apart?
        close = (
            best.best is not None and alt is not None and bool(alt) and best.refusal is Refusal.RATIO
            and best.error <= self.database.threshold_for(best.best)
        )  # fmt: skip
        if not close or alt is None:
            return Choice(None, (), "none", (), best.reason)
        top = replace(best, gesture=best.best, reason="", verdict=Verdict.ACCEPTED, refusal=None)
        top_tokens = self.tokens(top)
        alt_tokens = self.tokens(alt)
        f1, f2 = fits(composer, top_tokens), fits(composer, alt_tokens)
        weighed = ((str(best.best), top_tokens, f1), (str(alt.gesture), alt_tokens, f2))
        if f1 and not f2:
            return Choice(top, top_tokens, "grammar", weighed, f"{alt.gesture} cannot come next")
        if f2 and not f1:
            return Choice(alt, alt_tokens, "grammar", weighed, f"{best.best} cannot come next")
        if f1 and f2:
            return Choice(None, (), "ask", weighed, f"{best.best} or {alt.gesture}? both fit; draw it again")
        return Choice(None, (), "none", weighed, best.reason)
