"""Simulated divers: realistic observations of the six gestures and of non-gestures.

A diver holds the *origin* card nearly still and draws with the *free* card around it, in
front of a camera (default 640x480 px at 30 fps, cards 40-80 px wide). Each
:class:`SimulatedDiver` has their own traits: rhythm (speed and its variation), pauses at
the vertices (the paper asks divers to pause there, section III), tremor, motion-blur
drop-outs while the card moves fast, lead-in and lead-out movements (often entering from
the frame edge), camera and diver drift that moves both cards, and shape distortion.
Every sample gets a random rotation (any orientation), size, direction and, where the
gesture allows, a mirror image.

Handedness convention (``half_arrow``): the path of issue 4, ``(0,0) -> (1,0) ->
(0.72,0.28)`` in the y-up frame, is **left**-handed: looking along the shaft towards the
tip, the barb lies on the left, as the image is displayed (image y points down, so the
shape is drawn with y flipped and looks the way the issue writes it). Its mirror image is
**right**-handed. Rotations and reversing the drawing direction keep the handedness; only
a mirror image changes it. ``two`` and ``five`` are mirror images of each other, so they
are never mirrored (reversing them equals a 180 degree rotation, which is allowed).
``triangle``, ``square`` and ``hourglass`` may be mirrored freely.

Ground truth of each sample (handedness, rotation, size, duration ...) is in
:class:`Drawing`; :func:`generate_dataset` also writes it to ``<root>/manifest.csv``. The
non-gestures (:func:`simulate_noise`, :func:`draw_noise`) are drawn by
:mod:`robochat.gestures.sim.noise`, and exported here too.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from robochat.gestures.geometry import rotate
from robochat.gestures.observation import Observation, write_csv
from robochat.gestures.shapes import GESTURE_PATHS, NO_MIRROR
from robochat.gestures.sim.divers import FRAME, Drawing, SimulatedDiver
from robochat.gestures.sim.motion import bowed, film, place
from robochat.gestures.sim.noise import NOISE_KINDS, draw_noise, simulate_noise

__all__ = [
    "FRAME",
    "GESTURE_PATHS",
    "MANIFEST_FIELDS",
    "NOISE_KINDS",
    "Drawing",
    "SimulatedDiver",
    "draw",
    "draw_noise",
    "generate_dataset",
    "read_manifest",
    "simulate",
    "simulate_noise",
]

MANIFEST_FIELDS: tuple[str, ...] = (
    "path",
    "user",
    "gesture",
    "kind",
    "handedness",
    "mirrored",
    "reversed",
    "rotation_deg",
    "orientation_deg",
    "size_px",
    "duration_s",
    "card_side_px",
    "fps",
)


def simulate(
    gesture: str,
    rng: np.random.Generator,
    diver: SimulatedDiver | None = None,
    *,
    origin_marker: int = 0,
    free_marker: int = 1,
    fps: float = 30.0,
    frame: tuple[int, int] = FRAME,
    centre: tuple[float, float] | None = None,
    size_px: float | None = None,
    rotation_deg: float | None = None,
    handedness: str | None = None,
    reverse: bool | None = None,
    mirror: bool | None = None,
    lead_in: bool | None = None,
    lead_out: bool | None = None,
    clean: bool = False,
    t0: float = 0.0,
) -> Drawing:
    """One sample of ``gesture`` by ``diver`` (a random diver when None), with ground truth.

    Unset options are drawn at random: rotation uniform in [0, 360), direction by the
    diver's ``reverse_prob``, mirror image 50 % (never for two/five; for half_arrow the
    mirror is set by ``handedness``, "left" or "right", random when None), size around
    the diver's ``size_px``. ``clean=True`` removes every imperfection (tremor, drift,
    drop-outs, lead-in/out, distortion, speed jitter) and pauses 0.2 s at each vertex, so
    the free card passes exactly through the vertices.
    """
    if gesture not in GESTURE_PATHS:
        raise ValueError(f"unknown gesture {gesture!r}; expected one of {', '.join(GESTURE_PATHS)}")
    if diver is None:
        diver = SimulatedDiver.random(rng)
    how = _how(gesture, rng, diver, mirror, handedness, reverse, rotation_deg, size_px, clean=clean)
    pixels, origin, size_px, strokes, (li, lo) = _laid_out(
        gesture, rng, diver, how, frame, centre, clean=clean, leads=(lead_in, lead_out)
    )
    return film(
        rng,
        diver,
        strokes,
        pixels,
        origin=origin,
        size_px=size_px,
        corners=True,
        clean=clean,
        leads=(bool(li and not clean), bool(lo and not clean)),
        fps=fps,
        frame=frame,
        t0=t0,
        markers=(origin_marker, free_marker),
        gesture=gesture,
        handedness=how.handedness,
        mirrored=bool(how.mirror),
        reversed=bool(how.reverse),
        rotation_deg=float(how.rotation_deg) % 360.0,
    )


class _How(NamedTuple):
    """How a diver draws one sample: mirrored, its handedness, reversed, rotation, size."""

    mirror: bool
    handedness: str | None
    reverse: bool
    rotation_deg: float
    size_px: float


def _how(
    gesture: str,
    rng: np.random.Generator,
    diver: SimulatedDiver,
    mirror: bool | None,
    handedness: str | None,
    reverse: bool | None,
    rotation_deg: float | None,
    size_px: float | None,
    *,
    clean: bool,
) -> _How:
    """Stage *choose* of :func:`simulate`: the options left unset, drawn at random."""
    mirror, handedness = _mirror_of(gesture, rng, mirror, handedness)
    if reverse is None:
        reverse = bool(rng.random() < diver.reverse_prob)
    if rotation_deg is None:
        rotation_deg = float(rng.uniform(0.0, 360.0))
    if size_px is None:
        size_px = diver.size_px * (1.0 if clean else math.exp(rng.normal(0.0, 0.15)))
    return _How(mirror, handedness, reverse, rotation_deg, size_px)


def _laid_out(
    gesture: str,
    rng: np.random.Generator,
    diver: SimulatedDiver,
    how: _How,
    frame: tuple[int, int],
    centre: tuple[float, float] | None,
    *,
    clean: bool,
    leads: tuple[bool | None, bool | None],
) -> tuple[np.ndarray, np.ndarray, float, list[np.ndarray], tuple[bool, bool]]:
    """Stage *lay out* of :func:`simulate`: the shape as the diver draws it, placed in the
    frame, its strokes bowed, and whether a lead-in and a lead-out come (drawn when None).
    Returns the vertices (K, 2) px, the origin card, the size px, the strokes and the leads."""
    shape = np.asarray(GESTURE_PATHS[gesture], dtype=float)
    shape = _shaped(
        shape, diver, rng, mirror=how.mirror, reverse=how.reverse, clean=clean, rotation_deg=how.rotation_deg
    )
    pixels, origin, size_px = place(rng, shape, how.size_px, diver.card_side_px, frame, centre)
    bows = np.zeros(len(pixels) - 1) if clean else rng.normal(0.0, diver.bow, len(pixels) - 1)
    strokes = [bowed(pixels[i], pixels[i + 1], float(bows[i])) for i in range(len(pixels) - 1)]
    lead_in, lead_out = leads
    li = (rng.random() < diver.lead_in_prob) if lead_in is None else lead_in
    lo = (rng.random() < diver.lead_out_prob) if lead_out is None else lead_out
    return pixels, origin, size_px, strokes, (li, lo)


def _shaped(
    shape: np.ndarray, diver: SimulatedDiver, rng: np.random.Generator, *, mirror: bool, reverse: bool, clean: bool,
    rotation_deg: float,
) -> np.ndarray:  # fmt: skip
    """The vertex path (K, 2) as this diver draws it this time: mirrored, reversed, stretched,
    slanted and jittered (unless ``clean``), turned by ``rotation_deg``."""
    if mirror:
        shape = shape * np.array([-1.0, 1.0])
    if reverse:
        shape = shape[::-1]
    if not clean:
        # The diver's habitual stretch and slant (det > 0: keeps handedness) and a
        # misplaced vertex now and then.
        shape = shape @ np.array([[diver.aspect, diver.shear], [0.0, 1.0 / diver.aspect]]).T
        shape = shape + rng.normal(0.0, diver.vertex_jitter, shape.shape)
    return rotate(shape, rotation_deg)


def _mirror_of(
    gesture: str, rng: np.random.Generator, mirror: bool | None, handedness: str | None
) -> tuple[bool, str | None]:
    """Whether the drawing is mirrored, and its handedness (the half arrow's alone: its mirror
    is set by the hand; a two or a five is never mirrored, its mirror image is the other)."""
    if gesture == "half_arrow":
        if handedness is None:
            handedness = "left" if rng.random() < 0.5 else "right"
        if handedness not in ("left", "right"):
            raise ValueError(f"handedness {handedness!r}; expected 'left' or 'right'")
        return handedness == "right", handedness
    if gesture in NO_MIRROR:
        if mirror:
            raise ValueError(f"{gesture} cannot be mirrored: its mirror image is another gesture")
        return False, None
    return (bool(rng.random() < 0.5) if mirror is None else mirror), None


def draw(
    gesture: str,
    rng: np.random.Generator,
    diver: SimulatedDiver | None = None,
    *,
    origin_marker: int = 0,
    free_marker: int = 1,
    **options: object,
) -> Observation:
    """Just the observation of :func:`simulate` (same options)."""
    return simulate(
        gesture,
        rng,
        diver,
        origin_marker=origin_marker,
        free_marker=free_marker,
        **options,  # type: ignore[arg-type]
    ).observation


def _manifest_row(d: Drawing, rel: str, user: str) -> dict[str, str]:
    return {
        "path": rel,
        "user": user,
        "gesture": d.gesture,
        "kind": d.kind,
        "handedness": d.handedness or "",
        "mirrored": str(int(d.mirrored)),
        "reversed": str(int(d.reversed)),
        "rotation_deg": f"{d.rotation_deg:.3f}",
        "orientation_deg": f"{d.orientation_deg:.3f}",
        "size_px": f"{d.size_px:.3f}",
        "duration_s": f"{d.duration_s:.4f}",
        "card_side_px": f"{d.card_side_px:.3f}",
        "fps": f"{d.fps:g}",
    }


def generate_dataset(
    root: str | Path,
    *,
    users: int = 6,
    samples_per_gesture: int = 10,
    noise_per_user: int = 5,
    seed: int = 0,
    fps: float = 30.0,
) -> None:
    """Write ``<root>/<user>/<gesture>/<n>.csv`` and ``<root>/<user>/_noise/<n>.csv``.

    Users are ``diver01`` ... with traits from :meth:`SimulatedDiver.random`. Each user's
    samples come from their own generator seeded by ``(seed, user index)``, so a user's
    files do not change when ``users`` grows. ``half_arrow`` samples alternate left and
    right handedness. Ground truth goes to ``<root>/manifest.csv`` (see :func:`read_manifest`).
    """
    r = Path(root)
    r.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, str]] = []
    for u in range(users):
        rng = np.random.default_rng([seed, u])
        name = f"diver{u + 1:02d}"
        diver = SimulatedDiver.random(rng, name)
        for gesture in GESTURE_PATHS:
            for n in range(1, samples_per_gesture + 1):
                hand = ("left" if n % 2 else "right") if gesture == "half_arrow" else None
                d = simulate(gesture, rng, diver, handedness=hand, fps=fps)
                rel = f"{name}/{gesture}/{n:02d}.csv"
                write_csv(d.observation, r / rel)
                rows.append(_manifest_row(d, rel, name))
        for n in range(1, noise_per_user + 1):
            d = simulate_noise(rng, diver, kind=NOISE_KINDS[(n - 1) % len(NOISE_KINDS)], fps=fps)
            rel = f"{name}/_noise/{n:02d}.csv"
            write_csv(d.observation, r / rel)
            rows.append(_manifest_row(d, rel, name))
    with (r / "manifest.csv").open("w", encoding="utf-8", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=MANIFEST_FIELDS, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)


def read_manifest(root: str | Path) -> dict[str, dict[str, str]]:
    """``{relative path: row}`` of ``<root>/manifest.csv`` written by :func:`generate_dataset`."""
    with (Path(root) / "manifest.csv").open(encoding="utf-8", newline="") as fh:
        return {row["path"]: row for row in csv.DictReader(fh)}
