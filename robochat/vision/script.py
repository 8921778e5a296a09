"""What a rendered diver scene shows: a :class:`Script` of card and gesture shots, the
:class:`Water` that spoils the picture, and the :class:`RenderResult` of a rendering.

:mod:`robochat.vision.render` draws these; they live apart so that a script can be built
(and tested) without the renderer.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["CardShot", "GestureShot", "RenderResult", "Script", "Water"]


@dataclass(frozen=True)
class Water:
    """How the water and the camera spoil the picture.

    ``transmission`` is the fraction of each B, G, R channel that survives the path through
    the water (red goes first); what is lost is replaced by the ``haze`` colour (BGR),
    which also lowers contrast. ``blur`` is the lens blur (Gaussian sigma, px at 640 px
    width), ``noise`` the sensor noise (std, grey levels), ``drift`` the camera's slow
    wander (px at 640 px width), ``motion_blur`` the exposure as a fraction of a frame.
    """

    transmission: tuple[float, float, float] = (0.80, 0.70, 0.38)
    haze: tuple[float, float, float] = (150.0, 118.0, 40.0)
    blur: float = 0.9
    noise: float = 5.0
    drift: float = 12.0
    motion_blur: float = 0.5
    snow: int = 40

    @classmethod
    def clear(cls) -> Water:
        """A swimming pool: little cast, no haze, no noise (for measurements)."""
        return cls(transmission=(1.0, 1.0, 1.0), haze=(0, 0, 0), blur=0.0, noise=0.0, drift=0.0, snow=0)


@dataclass(frozen=True)
class CardShot:
    """A token card held up from ``t`` for ``duration`` seconds."""

    token: str
    t: float
    duration: float


@dataclass(frozen=True)
class GestureShot:
    """A gesture (or a non-gesture, ``gesture="_noise"`` with a ``kind``) drawn from ``t``."""

    gesture: str
    t: float
    duration: float
    options: tuple[tuple[str, object], ...] = ()
    kind: str | None = None


@dataclass
class Script:
    """What the diver shows, built step by step; the cursor ``t`` advances as you add.

    ``hold`` is how long each card is held up, ``gap`` the pause between showings (longer
    than the card debouncer's release, so a repeated card counts twice), ``settle`` the
    pause after a gesture (longer than the capture timeout).
    """

    hold: float = 0.7
    gap: float = 0.4
    settle: float = 0.8
    t: float = 0.5
    shots: list[CardShot | GestureShot] = field(default_factory=list)

    def cards(self, text: str, *, hold: float | None = None, gap: float | None = None) -> Script:
        for word in text.split():
            h = self.hold if hold is None else hold
            self.shots.append(CardShot(word.upper(), self.t, h))
            self.t += h + (self.gap if gap is None else gap)
        return self

    def gesture(self, name: str, **options: object) -> Script:
        """Draw ``name`` with the simulated diver; options go to ``simulate`` (e.g. rotation_deg)."""
        # The drawing takes as long as the simulated diver needs: the renderer moves later shots.
        self.shots.append(GestureShot(name, self.t, 0.0, tuple(sorted(options.items()))))
        return self

    def noise(self, kind: str = "scribble", **options: object) -> Script:
        """Draw a non-gesture (scribble, near_line, circle, spiral, wander) with the gesture cards."""
        self.shots.append(GestureShot("_noise", self.t, 0.0, tuple(sorted(options.items())), kind=kind))
        return self

    def pause(self, seconds: float) -> Script:
        self.t += seconds
        return self


@dataclass(frozen=True)
class RenderResult:
    """What was rendered: the frame count and the shots with their final times."""

    path: Path
    frames: int
    fps: float
    size: tuple[int, int]
    shots: tuple[CardShot | GestureShot, ...]

    @property
    def duration(self) -> float:
        return self.frames / self.fps
