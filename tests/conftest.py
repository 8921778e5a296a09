"""Shared fixtures. Real datasets come from ``$ROBOCHAT_DATASETS`` or ``../shared/datasets``."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

ROOT = Path(__file__).resolve().parents[1]

# The whole suite must stay well under two minutes on a 2-core machine.
settings.register_profile(
    "robochat", max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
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
