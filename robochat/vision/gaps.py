"""How a live stream's outages are handled and told: :class:`Backoff` (the reconnection
delays) and :class:`StreamGap` (a gap, as the journal records it). Re-exported by
:mod:`.streams`."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

__all__ = ["Backoff", "StreamGap"]


@dataclass(frozen=True)
class Backoff:
    """Reconnection delays: ``first`` s, times ``factor`` after each failure, at most
    ``longest`` s, for up to ``give_up`` s after the stream was lost, or before it was first
    reached (0: never reconnect). ``longest`` bounds how late a stream that came back is
    seen: 2 s, so that a camera back after an outage is read again within about 2 s."""

    first: float = 0.5
    factor: float = 2.0
    longest: float = 2.0
    give_up: float = 60.0

    def delays(self) -> Iterator[float]:
        d = self.first
        while True:
            yield d
            d = min(d * self.factor, self.longest)


@dataclass(frozen=True)
class StreamGap:
    """A live stream delivered nothing after its frame at ``t_start`` for ``seconds``: it came
    back (``resumed``) at ``t``, after ``attempts`` reconnections; or it was given up, and then
    ``t`` is ``t_start`` (nothing happens on the source's clock after its last frame). Source
    seconds throughout."""

    t: float
    t_start: float
    seconds: float
    attempts: int
    resumed: bool
    source: str
    reason: str = ""

    def describe(self) -> str:
        if self.resumed:
            return (
                f"{self.source}: no frames after {self.t_start:.2f} s; back at {self.t:.2f} s "
                f"({self.seconds:.1f} s, {self.attempts} reconnection(s))"
            )
        return (
            f"{self.source}: no frames after {self.t_start:.2f} s; gave up after {self.seconds:.1f} s "
            f"and {self.attempts} reconnection attempt(s)"
        )

    def to_json(self) -> dict[str, Any]:
        """The journal record (``type`` ``gap``; replay skips it: a gap is not an input)."""
        return {
            "type": "gap", "t": self.t, "t_start": self.t_start, "seconds": self.seconds,
            "attempts": self.attempts, "resumed": self.resumed, "source": self.source, "reason": self.reason,
        }  # fmt: skip
