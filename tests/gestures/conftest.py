"""Fixtures shared by the gesture tests."""

from __future__ import annotations

import pytest

from robochat.gestures import GestureDatabase
from robochat.gestures.observation import iter_dataset
from robochat.gestures.sim.simulate import generate_dataset
from robochat.gestures.training import train_database


@pytest.fixture(scope="session")
def small(tmp_path_factory: pytest.TempPathFactory) -> tuple[GestureDatabase, list]:  # type: ignore[type-arg]
    """Three simulated divers, 3 samples a gesture and 3 non-gestures each, and a database trained
    on them (one reference a gesture)."""
    root = tmp_path_factory.mktemp("small")
    generate_dataset(root, users=3, samples_per_gesture=3, noise_per_user=3, seed=5)
    samples = list(iter_dataset(root))
    return train_database(samples, per_gesture=1), samples
