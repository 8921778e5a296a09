"""Shared fixtures. Real datasets come from ``$ROBOCHAT_DATASETS`` or ``../shared/datasets``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import pytest
from hypothesis import HealthCheck, settings

if TYPE_CHECKING:
    from robochat.gestures import GestureDatabase
    from robochat.vision.render import RenderResult, Script

ROOT = Path(__file__).resolve().parents[1]
# Rendered scenes of the vision and live tests: small and short, rendered once per session.
SIZE = (320, 240)
FPS = 15.0

# The whole suite must stay well under two minutes on a 2-core machine.
settings.register_profile("robochat", max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "robochat"))


def datasets_root() -> Path | None:
    env = os.environ.get("ROBOCHAT_DATASETS")
    candidates = [Path(env)] if env else []
    candidates.append(ROOT.parent / "shared" / "datasets")
    for c in candidates:
        if c.is_dir():
            return c
    return None


@pytest.fixture(scope="session")
def datasets() -> Path:
    """The shared real-data folder; the test is skipped when it is absent."""
    root = datasets_root()
    if root is None:
        pytest.skip("shared datasets not found (set ROBOCHAT_DATASETS)")
    return root


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def shipped_database() -> GestureDatabase:
    """The shipped gesture database (gestures/default_db.json): it ships, so it must load."""
    from robochat.gestures import default_database

    return default_database()


@pytest.fixture(scope="session")
def tiny_database() -> GestureDatabase:
    """Two clean drawings per gesture: trains in a second, and accepts almost nothing real."""
    import numpy as np

    from robochat.gestures.sim.simulate import GESTURE_PATHS, simulate
    from robochat.gestures.training import train_database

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
            from robochat.vision.render import render_video

            self._done[name] = render_video(script, self.root / f"{name}.avi", size=SIZE, fps=FPS, seed=seed)
        return self._done[name]


@pytest.fixture(scope="session")
def scenes(tmp_path_factory: pytest.TempPathFactory) -> Scenes:
    return Scenes(tmp_path_factory.mktemp("scenes"))
