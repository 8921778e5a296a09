"""Fixtures of the vision tests: rendered scenes (small and short, rendered once per session)."""

from __future__ import annotations

from pathlib import Path

import pytest

from robochat.gestures import GestureDatabase
from robochat.vision.render import RenderResult, Script, render_video

SIZE = (320, 240)
FPS = 15.0


@pytest.fixture(scope="session")
def database(tmp_path_factory: pytest.TempPathFactory) -> GestureDatabase:
    """The shipped gesture database; a small one trained from simulated divers if it is missing."""
    from robochat.gestures import default_database

    try:
        return default_database()
    except Exception:  # noqa: BLE001 - the gestures part may not have shipped it yet
        from robochat.gestures import iter_dataset, train_database
        from robochat.gestures.simulate import generate_dataset

        root = tmp_path_factory.mktemp("simdivers")
        generate_dataset(root, users=3, samples_per_gesture=6, noise_per_user=5, seed=3)
        return train_database(iter_dataset(root), per_gesture=3)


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
