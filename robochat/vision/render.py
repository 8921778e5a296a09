"""Rendered diver scenes: a script of cards and gestures over time, turned into a video.

A :class:`Script` says what the diver shows and when: token cards (``cards("4 REPEAT")``)
and gestures drawn with the two gesture cards (``gesture("two")``), the latter along the
tracks of the simulated divers of :mod:`robochat.gestures.sim.simulate`. :class:`SceneRenderer`
draws every frame: a water background with a sandy floor and marine snow, each card held by
an arm, perspective-warped, with its white quiet zone and label, then the water itself (a
blue-green colour cast, haze that lowers contrast), lens blur, motion blur on fast cards,
sensor noise and a slow camera drift. Videos are MJPG ``.avi`` or mp4v ``.mp4`` (the
headless OpenCV wheel has no H.264 encoder), or a folder of PNG frames.

Everything is drawn from one seeded generator: the same script and seed give the same video.
The script's types live in :mod:`robochat.vision.script`, the video writer in
:mod:`robochat.vision.video` (both re-exported here), and how a held card is drawn (its
texture, its perspective, motion blur, the diver's arm) in :mod:`robochat.vision._held_cards`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator
from pathlib import Path

import cv2
import numpy as np

from robochat.errors import InputError
from robochat.gestures.sim.simulate import SimulatedDiver, simulate, simulate_noise
from robochat.vision._held_cards import Track, card_quad, card_texture, draw_arm, paste
from robochat.vision.deck import Deck, default_deck
from robochat.vision.script import CardShot, GestureShot, RenderResult, Script, Water
from robochat.vision.video import write_video

__all__ = [
    "CardShot",
    "GestureShot",
    "RenderResult",
    "SceneRenderer",
    "Script",
    "Water",
    "render_video",
    "write_video",
]


class SceneRenderer:
    """Renders a :class:`Script` frame by frame (see the module docstring)."""

    def __init__(
        self,
        script: Script,
        *,
        deck: Deck | None = None,
        size: tuple[int, int] = (320, 240),
        fps: float = 15.0,
        seed: int = 0,
        water: Water | None = None,
        diver: SimulatedDiver | None = None,
        card_side: float | None = None,
        gesture_side: float | None = None,
        tail: float = 1.0,
    ) -> None:
        self.deck = deck or default_deck()
        self.size = (int(size[0]), int(size[1]))
        self.fps = float(fps)
        self.water = water or Water()
        self._scale = self.size[0] / 640.0
        self._rng = np.random.default_rng(seed)
        if diver is None:
            # A diver who has practised (the paper's divers were briefed): their own rhythm and
            # size, but deliberate pauses at the vertices and a steady hand.
            rough = SimulatedDiver.random(np.random.default_rng([seed, 1]), "scene-diver")
            diver = dataclasses.replace(
                rough, tremor_px=min(rough.tremor_px, 1.0), vertex_jitter=min(rough.vertex_jitter, 0.02),
                bow=min(rough.bow, 0.02), pause_prob=1.0, pause_mean=max(rough.pause_mean, 0.25),
                speed=min(rough.speed, 1.4), lead_in_prob=0.0, shear=0.0, aspect=1.0,
            )  # fmt: skip
        base = diver
        # The simulated divers are built for 640x480; shrink their sizes to this frame.
        self.diver = dataclasses.replace(
            base,
            size_px=base.size_px * self._scale * 1.15,
            card_side_px=(gesture_side or 64.0) * self._scale,
            drift_px=base.drift_px * self._scale,
            tremor_px=base.tremor_px * self._scale,
            origin_drift_px=base.origin_drift_px * self._scale,
            lead_out_prob=0.0,
            edge_entry_prob=0.0,
        )
        self.card_side = (card_side or 72.0) * self._scale
        self._textures: dict[tuple[int, str], np.ndarray] = {}
        self.tracks: list[Track] = []
        self.shots: list[CardShot | GestureShot] = []
        self._layout(script)
        end = max((float(tr.times[-1]) for tr in self.tracks), default=0.0)
        self.frames = int(math.ceil((max(end, self._end) + tail) * self.fps))
        self._background = self._make_background()
        self._snow = self._rng.uniform(0, 1, (self.water.snow, 4))
        self._noise = []
        for _ in range(8):
            field_ = np.empty((self.size[1], self.size[0] * 3), np.int16)  # randn's sigma is per channel
            cv2.setRNGSeed(int(self._rng.integers(0, 2**31 - 1)))
            cv2.randn(field_, 0.0, float(self.water.noise))  # type: ignore[call-overload]
            self._noise.append(field_.reshape(self.size[1], self.size[0], 3))
        levels = np.arange(256, dtype=np.float64)[:, None]
        trans = np.array(self.water.transmission)
        lut = levels * trans + np.array(self.water.haze) * (1.0 - trans)
        self._lut = np.clip(np.round(lut), 0, 255).astype(np.uint8).reshape(256, 1, 3)
        # Vignetting of the dome port: the corners lose about a third of their light.
        vy = np.linspace(-1.0, 1.0, self.size[1])[:, None]
        vx = np.linspace(-1.0, 1.0, self.size[0])[None, :]
        v = 1.0 - 0.33 * np.clip((vx**2 + vy**2) / 2.0, 0.0, 1.0) ** 1.5
        self._vignette = np.repeat((v * 255).astype(np.uint8)[..., None], 3, axis=2)

    # -- layout -------------------------------------------------------------------------

    def _layout(self, script: Script) -> None:
        w, h = self.size
        shift = 0.0  # gestures take as long as the diver needs: later shots move on
        self._end = script.t
        rng = self._rng
        for shot in script.shots:
            if isinstance(shot, CardShot):
                t0 = shot.t + shift
                self.shots.append(dataclasses.replace(shot, t=t0))
                self.tracks.append(self._card_track(shot.token, t0, shot.duration))
                continue
            t0 = shot.t + shift
            opts = dict(shot.options)
            common: dict[str, object] = {
                "origin_marker": self.deck.origin,
                "free_marker": self.deck.free,
                "fps": self.fps,
                "frame": (w, h),
                "t0": t0,
            }
            grng = np.random.default_rng(rng.integers(0, 2**32))
            try:
                if shot.gesture == "_noise":
                    drawing = simulate_noise(grng, self.diver, kind=shot.kind, **common, **opts)  # type: ignore[arg-type]
                else:
                    drawing = simulate(shot.gesture, grng, self.diver, **common, **opts)  # type: ignore[arg-type]
            except ValueError as exc:
                raise InputError(f"cannot draw gesture {shot.gesture!r}: {exc}") from None
            side = self.diver.card_side_px
            free_track = drawing.free_track
            origin_track = self._clear_of(drawing.origin_track, free_track, side)
            for marker, label, track in (
                (self.deck.origin, "ORIGIN", origin_track),
                (self.deck.free, "FREE", free_track),
            ):
                if len(track) < 2:
                    continue
                arm = (float(track[0, 1]), float(h + 20)) if marker == self.deck.origin else (float(w + 20), float(h))
                self.tracks.append(
                    Track(
                        marker, label, track[:, 0], track[:, 1:3], side,
                        roll=float(rng.normal(0, 8)), yaw=float(rng.normal(0, 12)),
                        pitch=float(rng.normal(0, 10)), arm_from=arm,
                    )
                )  # fmt: skip
            end = float(drawing.observation.points[:, 0].max())
            duration = end - t0
            self.shots.append(dataclasses.replace(shot, t=t0, duration=duration))
            shift += duration + script.settle
        self._end = script.t + shift

    def _clear_of(self, origin: np.ndarray, free: np.ndarray, side: float) -> np.ndarray:
        """Move the origin card (track (M, 3)) beside the drawing so the free card never covers it.

        The simulated divers place the origin card by the marker alone; our cards are taller
        (quiet zone and label), so on a small frame the drawing could pass over the origin.
        Moving the origin as a whole changes nothing the recognizer sees but a translation.
        """
        if len(origin) == 0 or len(free) == 0:
            return origin
        w, h = self.size
        # Keep the whole card, quiet zone and label, inside the frame whatever the drift.
        edge = np.array([1.0, 0.8]) * side + self.water.drift * self._scale
        low_edge = 1.3 * side + self.water.drift * self._scale
        centre = origin[:, 1:3].mean(axis=0)
        inside = np.clip(centre, edge, [w - edge[0], h - low_edge])
        origin = origin.copy()
        origin[:, 1:3] += inside - centre
        lo, hi = free[:, 1:3].min(axis=0), free[:, 1:3].max(axis=0)
        here = origin[:, 1:3].mean(axis=0)
        # Two cards overlap when their centres are closer than a card (label included).
        half = np.array([1.6, 1.95]) * side
        if np.any(here < lo - half) or np.any(here > hi + half):
            return origin
        mid = float((lo[1] + hi[1]) / 2)
        spots = [
            (lo[0] - half[0] - 4, mid), (hi[0] + half[0] + 4, mid),
            ((lo[0] + hi[0]) / 2, hi[1] + half[1] + 4), ((lo[0] + hi[0]) / 2, lo[1] - half[1] - 4),
        ]  # fmt: skip
        inside = [p for p in spots if edge[0] <= p[0] <= w - edge[0] and edge[1] <= p[1] <= h - low_edge]
        if not inside:
            return origin
        target = np.array(inside[0])
        out = origin.copy()
        out[:, 1:3] += target - here
        return out

    def _card_track(self, token: str, t0: float, duration: float) -> Track:
        w, h = self.size
        rng = self._rng
        marker = self.deck.marker_for(token)
        n = max(2, int(math.ceil(duration * self.fps)) + 1)
        times = t0 + np.linspace(0.0, duration, n)
        cx = w / 2 + rng.normal(0, 0.08 * w)
        cy = h / 2 + rng.normal(0, 0.06 * h) - 0.05 * h
        # A hand-held card sways a little and comes to rest after being raised.
        phase = rng.uniform(0, 2 * math.pi, 2)
        s = np.linspace(0.0, duration, n)
        sway = 2.5 * self._scale * np.column_stack([np.sin(2.1 * s + phase[0]), np.sin(1.7 * s + phase[1])])
        rise = (np.clip(1.0 - s / 0.15, 0, 1) ** 2)[:, None] * np.array([0.0, 0.12 * h])
        xy = np.array([cx, cy]) + sway + rise
        side = self.card_side * math.exp(rng.normal(0, 0.1))
        arm = (float(cx + rng.normal(0, 0.2 * w)), float(h + 20))
        return Track(
            marker, token, times, xy, side,
            roll=float(rng.normal(0, 10)), yaw=float(rng.normal(0, 15)), pitch=float(rng.normal(0, 12)),
            arm_from=arm,
        )  # fmt: skip

    # -- drawing ------------------------------------------------------------------------

    def _make_background(self) -> np.ndarray:
        """Water above, a sandy floor below; larger than the frame so the camera can drift."""
        w, h = self.size
        pad = int(math.ceil(1.6 * self.water.drift * self._scale)) + 4  # the drift reaches 1.5 x drift
        H, W = h + 2 * pad, w + 2 * pad
        y = np.linspace(0.0, 1.0, H)[:, None]
        x = np.linspace(0.0, 1.0, W)[None, :]
        light = 1.0 - 0.35 * y - 0.1 * (x - 0.5) ** 2
        water = np.stack([200 * light, 185 * light, 150 * light], axis=-1)
        horizon = 0.72 + 0.04 * np.sin(6.0 * x + self._rng.uniform(0, 6))
        sand = np.array([150.0, 175.0, 190.0])
        white = self._rng.normal(0.0, 1.0, (H, W))
        grain = cv2.GaussianBlur(white, (0, 0), 2.0 * max(self._scale, 0.5)) * 25.0
        ripples = 12.0 * np.sin(40.0 * y + 7.0 * np.sin(9.0 * x))
        floor = sand * (0.8 + 0.2 * (y - 0.7) / 0.3)[..., None] + (grain + ripples)[..., None]
        mask = np.clip((y - horizon) * 40.0, 0.0, 1.0)[..., None]
        img = water * (1 - mask) + floor * mask
        # Shafts of sunlight slanting down through the water, fading with depth.
        rays = np.zeros((H, W))
        for _ in range(5):
            x0, width, tilt = self._rng.uniform(0.0, 1.0), self._rng.uniform(0.02, 0.07), self._rng.uniform(-0.3, 0.3)
            rays += np.exp(-(((x - x0 - tilt * y) / width) ** 2)) * self._rng.uniform(0.4, 1.0)
        img = img + (18.0 * rays * np.clip(1.0 - y / 0.8, 0.0, 1.0))[..., None] * np.array([1.0, 1.0, 0.8])
        self._pad = pad
        return np.clip(img, 0, 255).astype(np.uint8)

    def _texture(self, marker: int, label: str) -> np.ndarray:
        key = (marker, label)
        if key not in self._textures:
            self._textures[key] = card_texture(marker, label, self.deck.dictionary)
        return self._textures[key]

    def frame(self, index: int) -> np.ndarray:
        """Frame ``index`` (H, W, 3) BGR uint8."""
        w, h = self.size
        t = index / self.fps
        rng = np.random.default_rng([index, 7])
        d = self.water.drift * self._scale
        dx = d * math.sin(0.23 * t) + 0.5 * d * math.sin(0.71 * t + 1.0)
        dy = 0.6 * d * math.sin(0.31 * t + 2.0)
        p = self._pad
        ox, oy = int(round(p + dx)), int(round(p + dy))
        img = self._background[oy : oy + h, ox : ox + w].copy()
        # Marine snow, drifting down behind the cards (a speck on a marker's border would veto it,
        # which is true to life but makes a test scene a lottery).
        for sx, sy, r, v in self._snow:
            x = int((sx * w + 8 * t) % w)
            y = int((sy * h + 5 * t * (0.5 + v)) % h)
            cv2.circle(img, (x, y), 1 if r < 0.8 else 2, (235, 240, 235), -1, cv2.LINE_AA)
        held = []
        for track in self.tracks:
            c = track.at(t)
            if c is not None:
                tex = self._texture(track.marker, track.label)
                held.append((track, card_quad(track, (c[0] + dx, c[1] + dy), tex.shape[:2], self.size[0])))
        # Arms first: an arm passes behind the other hand's card, never over it.
        for track, quad in held:
            draw_arm(img, track, quad)
        for track, quad in held:
            blur = track.speed(t, 1.0 / self.fps)
            paste(img, self._texture(track.marker, track.label), quad, blur, self.water.motion_blur)
        return self._water(img, t, rng)

    def _water(self, img: np.ndarray, t: float, rng: np.random.Generator) -> np.ndarray:
        wat = self.water
        h, w = img.shape[:2]
        # Per channel, the water is affine in the scene's light: a lookup table does it in one pass.
        out = cv2.LUT(img, self._lut)
        if wat.haze != (0, 0, 0) or wat.transmission != (1.0, 1.0, 1.0):
            out = cv2.multiply(out, self._vignette, scale=1.0 / 255.0)
        if wat.blur > 0:
            out = cv2.GaussianBlur(out, (0, 0), max(0.3, wat.blur * self._scale))
        if wat.noise > 0:
            # Sensor noise from a small bank of fields: drawing fresh noise costs more than the rest.
            noise = self._noise[int(rng.integers(0, len(self._noise)))]
            out = np.clip(out.astype(np.int16) + noise, 0, 255).astype(np.uint8)
        return out

    def __iter__(self) -> Iterator[np.ndarray]:
        for i in range(self.frames):
            yield self.frame(i)


def render_video(
    script: Script,
    path: str | Path,
    *,
    deck: Deck | None = None,
    size: tuple[int, int] = (320, 240),
    fps: float = 15.0,
    seed: int = 0,
    water: Water | None = None,
    diver: SimulatedDiver | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> RenderResult:
    """Render ``script`` into ``path`` (see :func:`write_video`); returns what was drawn.
    ``progress(i, n)`` is called after each of the ``n`` frames."""
    r = SceneRenderer(script, deck=deck, size=size, fps=fps, seed=seed, water=water, diver=diver)

    def frames() -> Iterator[np.ndarray]:
        for i, frame in enumerate(r, 1):
            yield frame
            if progress is not None:
                progress(i, r.frames)

    n = write_video(frames(), path, fps)
    return RenderResult(path=Path(path), frames=n, fps=fps, size=r.size, shots=tuple(r.shots))
