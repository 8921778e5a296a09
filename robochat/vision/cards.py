"""Token cards: turn per-frame marker sightings into tokens, one per deliberate showing.

A card counts once when it has been seen steadily for ``hold`` seconds (default 0.3 s; on a
15 fps video that is 5 frame intervals), and must then leave the view (be unseen for more than
``release`` seconds) before the same card counts again: to enter ``4 4`` the diver shows the
4 twice. A drop-out shorter than ``release`` (motion blur, a fish) does not end a showing, and
neither does a gap with no frames at all (a live stream that stalls, frames dropped because
processing fell behind): only frames that show the view without the card end it, so a card held
through a stutter is never counted twice.
Tokens in ``immediate`` (ESTOP) bypass the hold and count on their first frame.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping
from dataclasses import dataclass

from robochat.errors import InputError, SourceError

__all__ = ["CountedCard", "CardDebouncer"]


@dataclass(frozen=True)
class CountedCard:
    """A card counted at source time ``t`` (s); its showing began at ``since``."""

    t: float
    marker: int
    token: str
    since: float
    immediate: bool = False


@dataclass
class _Showing:
    first: float
    last: float
    counted: bool = False


class CardDebouncer:
    """Count cards from the ids visible in successive frames (times must not decrease).

    ``frame_interval`` (s) is the source's nominal frame interval: a showing counts when it
    spans ``hold`` up to half a frame, so that "0.3 s at 15 fps" means 5 frame intervals and
    does not hinge on floating-point rounding of frame times.
    """

    def __init__(
        self,
        cards: Mapping[int, str],
        *,
        hold: float = 0.3,
        release: float = 0.25,
        frame_interval: float | None = None,
        immediate: Collection[str] = ("ESTOP",),
    ) -> None:
        if hold < 0 or release < 0:
            raise InputError(f"hold ({hold}) and release ({release}) must be >= 0 seconds")
        self.cards = dict(cards)
        self.hold = float(hold)
        self.release = float(release)
        self._slack = 0.5 * frame_interval if frame_interval else 1e-6
        self.immediate = frozenset(t.upper() for t in immediate)
        self._showing: dict[int, _Showing] = {}
        self._t = float("-inf")

    def reset(self) -> None:
        """Forget every showing (e.g. after a gap in the source)."""
        self._showing.clear()

    def update(self, t: float, visible: Iterable[int]) -> list[CountedCard]:
        """Feed the ids seen at time ``t``; returns the cards that count now (by marker id)."""
        t = float(t)
        if t < self._t:
            raise SourceError(f"frame time went back from {self._t} s to {t} s: the source's clock must not")
        self._t = t
        events: list[CountedCard] = []
        seen = {m for m in visible if m in self.cards}
        for marker in sorted(seen):
            s = self._showing.get(marker)
            if s is None:  # a showing ends only when frames without the card were seen (below)
                s = self._showing[marker] = _Showing(first=t, last=t)
            s.last = t
            if s.counted:
                continue
            token = self.cards[marker]
            urgent = token in self.immediate
            if urgent or t - s.first >= self.hold - self._slack:
                s.counted = True
                events.append(CountedCard(t=t, marker=marker, token=token, since=s.first, immediate=urgent))
        for marker in [m for m, s in self._showing.items() if m not in seen and t - s.last > self.release]:
            del self._showing[marker]
        return events

    @property
    def showing(self) -> dict[int, float]:
        """Cards in view and not yet counted: ``{marker: seconds seen so far}`` (for feedback)."""
        return {m: s.last - s.first for m, s in self._showing.items() if not s.counted}
