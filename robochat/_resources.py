"""Locate the data files that ship with the package.

The grammar (``grammar/``) and the gesture data (``gestures/``) live at the top of the
repository; the wheel carries them as ``robochat/_data/<folder>``. A source checkout (or an
editable install) has no ``_data`` folder, so we fall back to the repository's top level.
Files that belong to the package itself (robot profile, deck) live in ``robochat/data``.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["data_file", "shared_file"]

_PACKAGE = Path(__file__).resolve().parent


def data_file(name: str) -> Path:
    """Path of a file in ``robochat/data`` (shipped as ordinary package data)."""
    return _PACKAGE / "data" / name


def shared_file(folder: str, name: str) -> Path:
    """Path of ``<folder>/<name>``, where folder is a top-level data folder (grammar, gestures)."""
    packaged = _PACKAGE / "_data" / folder / name
    if packaged.exists():
        return packaged
    return _PACKAGE.parent / folder / name
