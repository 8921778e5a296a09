"""Writing frames to a video file or a folder of PNG frames.

The headless OpenCV wheel has no H.264 encoder: ``.avi`` is MJPG, ``.mp4`` is mp4v.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path

import cv2
import numpy as np

from robochat.errors import InputError, SourceError

__all__ = ["write_video"]


def write_video(frames: Sequence[np.ndarray] | Iterator[np.ndarray], path: str | Path, fps: float) -> int:
    """Write frames (H, W, 3) BGR to ``.avi`` (MJPG), ``.mp4`` (mp4v) or a folder of PNGs."""
    p = Path(path)
    suffix = p.suffix.lower()
    count = 0
    if suffix in ("", ".d") or p.is_dir():
        p.mkdir(parents=True, exist_ok=True)
        for count, img in enumerate(frames, start=1):
            cv2.imwrite(str(p / f"{count - 1:05d}.png"), img)
        return count
    fourcc = {".avi": "MJPG", ".mp4": "mp4v"}.get(suffix)
    if fourcc is None:
        raise InputError(f"{p}: cannot write {suffix!r} videos; use .avi (MJPG), .mp4 (mp4v) or a folder")
    p.parent.mkdir(parents=True, exist_ok=True)
    writer: cv2.VideoWriter | None = None
    try:
        for img in frames:
            if writer is None:
                code = cv2.VideoWriter_fourcc(*fourcc)  # type: ignore[attr-defined]
                writer = cv2.VideoWriter(str(p), code, fps, (img.shape[1], img.shape[0]))
                if not writer.isOpened():
                    raise SourceError(f"{p}: cannot open for writing with {fourcc}")
            writer.write(img)
            count += 1
    finally:
        if writer is not None:
            writer.release()
    return count
