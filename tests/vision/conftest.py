"""Fixtures of the vision tests: rendered scenes (small and short, rendered once per session)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from robochat.gestures import GestureDatabase
from robochat.vision.render import RenderResult, Script, render_video

SIZE = (320, 240)
FPS = 15.0


@pytest.fixture(scope="session")
def shipped_database() -> GestureDatabase:
    """The shipped gesture database (gestures/default_db.json): it ships, so it must load."""
    from robochat.gestures import default_database

    return default_database()


@pytest.fixture(scope="session")
def tiny_database() -> GestureDatabase:
    """Two clean drawings per gesture: trains in a second, and accepts almost nothing real."""
    from robochat.gestures import train_database
    from robochat.gestures.simulate import GESTURE_PATHS, simulate

    rng = np.random.default_rng(0)
    return train_database({g: [simulate(g, rng, clean=True).observation for _ in range(2)] for g in GESTURE_PATHS})


@pytest.fixture(scope="session")
def database(shipped_database: GestureDatabase) -> GestureDatabase:
    """For card-only scenes: the shipped database."""
    return shipped_database


class Scenes:
    """Renders each named script once, on first use."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self._done: dict[str, RenderResult] = {}

    def get(self, name: str, script: Script, seed: int = 0) -> RenderResult:
        if name not in self._done:
            self._done[name] = render_video(script, self.root / f"{name}.avi", size=SIZE, fps=FPS, seed=seed)
        return self._done[name]


@pytest.fixture(scope="session")
def scenes(tmp_path_factory: pytest.TempPathFactory) -> Scenes:
    return Scenes(tmp_path_factory.mktemp("scenes"))
