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
:class:`Drawing`; :func:`generate_dataset` also writes it to ``<root>/manifest.csv``.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from robochat.gestures.geometry import rotate
from robochat.gestures.observation import Observation, write_csv
from robochat.gestures.shapes import GESTURE_PATHS, NO_MIRROR
from robochat.gestures.sim.divers import FRAME, Drawing, SimulatedDiver
from robochat.gestures.sim.motion import bbox_centre, bowed, place, render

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

NOISE_KINDS: tuple[str, ...] = ("scribble", "near_line", "circle", "spiral", "wander")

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
    shape = np.asarray(GESTURE_PATHS[gesture], dtype=float)
    mirror, handedness = _mirror_of(gesture, rng, mirror, handedness)
    if reverse is None:
        reverse = bool(rng.random() < diver.reverse_prob)
    if rotation_deg is None:
        rotation_deg = float(rng.uniform(0.0, 360.0))
    if size_px is None:
        size_px = diver.size_px * (1.0 if clean else math.exp(rng.normal(0.0, 0.15)))

    shape = _shaped(shape, diver, rng, mirror=mirror, reverse=reverse, clean=clean, rotation_deg=rotation_deg)
    pixels, origin, size_px = place(rng, shape, size_px, diver.card_side_px, frame, centre)
    bows = np.zeros(len(pixels) - 1) if clean else rng.normal(0.0, diver.bow, len(pixels) - 1)
    strokes = [bowed(pixels[i], pixels[i + 1], float(bows[i])) for i in range(len(pixels) - 1)]
    li = (rng.random() < diver.lead_in_prob) if lead_in is None else lead_in
    lo = (rng.random() < diver.lead_out_prob) if lead_out is None else lead_out
    obs, start, duration = render(
        rng,
        diver,
        strokes,
        corners=True,
        clean=clean,
        fps=fps,
        frame=frame,
        origin=origin,
        t0=t0,
        lead_in=bool(li and not clean),
        lead_out=bool(lo and not clean),
        origin_marker=origin_marker,
        free_marker=free_marker,
        seg_speed_px=diver.speed * size_px,
    )
    return Drawing(
        observation=obs,
        gesture=gesture,
        handedness=handedness,
        mirrored=bool(mirror),
        reversed=bool(reverse),
        rotation_deg=float(rotation_deg) % 360.0,
        size_px=float(size_px),
        centre=bbox_centre(pixels),
        duration_s=duration,
        card_side_px=diver.card_side_px,
        fps=fps,
        origin_marker=origin_marker,
        free_marker=free_marker,
        vertices_px=pixels,
        start_s=start,
    )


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


def _noise_shape(kind: str, rng: np.random.Generator) -> tuple[list[np.ndarray], bool]:
    """A non-gesture in the unit box (y up): (strokes, has corners)."""
    if kind == "circle":
        turns = rng.uniform(0.9, 1.4)
        a = rng.uniform(0, 2 * math.pi) + np.linspace(0.0, 2 * math.pi * turns, 80) * rng.choice([-1, 1])
        ecc = rng.uniform(0.75, 1.0)
        return [np.column_stack([np.cos(a), ecc * np.sin(a)])], False
    if kind == "spiral":
        a = np.linspace(0.0, 2 * math.pi * rng.uniform(1.5, 2.5), 120)
        r = np.linspace(0.2, 1.0, len(a))
        return [np.column_stack([r * np.cos(a), r * np.sin(a)])], False
    if kind == "near_line":
        # A nearly straight stroke, sometimes there and back again.
        a, b = np.array([0.0, 0.0]), np.array([1.0, rng.normal(0.0, 0.04)])
        strokes = [bowed(a, b, float(rng.normal(0.0, 0.05)))]
        if rng.random() < 0.5:
            strokes.append(bowed(b, a + rng.normal(0.0, 0.04, 2), float(rng.normal(0.0, 0.05))))
        return strokes, True
    if kind == "wander":
        # Aimless, tangled movement: many short random steps, so that the whole is no shape
        # of the vocabulary (a walk of a few long steps could be a half arrow or a two).
        knots = int(rng.integers(24, 36))
        steps = np.cumsum(rng.normal(0.0, 1.0, (knots, 2)), axis=0)
        t = np.linspace(0, knots - 1, 8 * knots)
        k = np.arange(knots)
        return [np.column_stack([np.interp(t, k, steps[:, 0]), np.interp(t, k, steps[:, 1])])], False
    # scribble: a smooth curve through many random points (Catmull-Rom)
    ctrl = rng.uniform(0.0, 1.0, (int(rng.integers(7, 12)), 2))
    p = np.vstack([ctrl[:1], ctrl, ctrl[-1:]])
    s = np.linspace(0.0, 1.0, 12)[:, None]
    out = []
    for i in range(1, len(p) - 2):
        p0, p1, p2, p3 = p[i - 1], p[i], p[i + 1], p[i + 2]
        out.append(
            0.5
            * ((2 * p1) + (-p0 + p2) * s + (2 * p0 - 5 * p1 + 4 * p2 - p3) * s**2 + (-p0 + 3 * p1 - 3 * p2 + p3) * s**3)
        )
    return [np.vstack(out)], False


def simulate_noise(
    rng: np.random.Generator,
    diver: SimulatedDiver | None = None,
    *,
    kind: str | None = None,
    origin_marker: int = 0,
    free_marker: int = 1,
    fps: float = 30.0,
    frame: tuple[int, int] = FRAME,
    centre: tuple[float, float] | None = None,
    size_px: float | None = None,
    t0: float = 0.0,
) -> Drawing:
    """A non-gesture (scribble, near-line, circle, spiral, wander) with the same imperfections."""
    if diver is None:
        diver = SimulatedDiver.random(rng)
    if kind is None:
        kind = str(rng.choice(NOISE_KINDS))
    if kind not in NOISE_KINDS:
        raise ValueError(f"unknown non-gesture {kind!r}; expected one of {', '.join(NOISE_KINDS)}")
    strokes, corners = _noise_shape(kind, rng)
    rot = float(rng.uniform(0.0, 360.0))
    allpts, lengths = np.vstack(strokes), [len(s) for s in strokes]
    allpts = (allpts - allpts.min(axis=0)) / max(float(np.ptp(allpts, axis=0).max()), 1e-9)
    rotated = rotate(allpts, rot)
    if size_px is None:
        size_px = diver.size_px * math.exp(rng.normal(0.0, 0.15))
    pixels, origin, size_px = place(rng, rotated, size_px, diver.card_side_px, frame, centre)
    parts = np.split(pixels, np.cumsum(lengths)[:-1])
    obs, start, duration = render(
        rng,
        diver,
        parts,
        corners=corners,
        clean=False,
        fps=fps,
        frame=frame,
        origin=origin,
        t0=t0,
        lead_in=bool(rng.random() < diver.lead_in_prob),
        lead_out=bool(rng.random() < diver.lead_out_prob),
        origin_marker=origin_marker,
        free_marker=free_marker,
        seg_speed_px=diver.speed * size_px,
    )
    return Drawing(
        observation=obs,
        gesture="_noise",
        kind=kind,
        rotation_deg=rot,
        size_px=float(size_px),
        centre=bbox_centre(pixels),
        duration_s=duration,
        card_side_px=diver.card_side_px,
        fps=fps,
        origin_marker=origin_marker,
        free_marker=free_marker,
        vertices_px=pixels,
        start_s=start,
    )


def draw_noise(rng: np.random.Generator, diver: SimulatedDiver | None = None, **options: object) -> Observation:
    """Just the observation of :func:`simulate_noise` (same options)."""
    return simulate_noise(rng, diver, **options).observation  # type: ignore[arg-type]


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
