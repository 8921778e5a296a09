"""The layout: the live layer loads without OpenCV, and the vision front end knows nothing of it."""

from __future__ import annotations

import subprocess
import sys

import pytest


def _run(code: str) -> None:
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr


@pytest.mark.slow
def test_importing_the_live_layer_does_not_load_opencv() -> None:
    _run("import robochat.live, sys; assert 'cv2' not in sys.modules")


@pytest.mark.slow
def test_a_replay_needs_no_opencv() -> None:
    _run(
        "from robochat.live import Journal, TokenStream, read_journal, replay; import sys; "
        "assert 'cv2' not in sys.modules"
    )


@pytest.mark.slow
def test_the_camera_parts_load_on_first_use() -> None:
    _run(
        "import robochat.live as live, robochat.live.camera, inspect; "
        "assert inspect.isfunction(live.watch) and inspect.isfunction(live.run_demo) and isinstance(live.FIG1, str)"
    )


@pytest.mark.slow
def test_vision_does_not_import_the_live_layer() -> None:
    _run("import robochat.vision, sys; assert not [m for m in sys.modules if m.startswith('robochat.live')]")
