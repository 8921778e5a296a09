"""The root of the live layer's own events (:class:`LiveEvent`); :mod:`.feedback` holds them all."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

__all__ = ["LiveEvent"]


@dataclass(frozen=True)
class LiveEvent:
    """An event of the live layer's own (see the module docstring)."""

    t: float
    kind: ClassVar[str] = "event"

    def describe(self) -> str:
        return f"{self.t:8.2f} s  {self.kind}"

    def to_json(self) -> dict[str, Any]:
        return {"type": self.kind, "t": float(self.t)}
