"""The vision package stays in modules a reader can hold in their head."""

from __future__ import annotations

from pathlib import Path

import robochat.vision


def test_every_vision_module_is_under_450_lines() -> None:
    folder = Path(robochat.vision.__file__).parent
    sizes = {p.name: len(p.read_text(encoding="utf-8").splitlines()) for p in folder.glob("*.py")}
    assert sizes
    assert {name: n for name, n in sizes.items() if n > 450} == {}


def test_the_renderer_still_offers_the_script_and_video_names() -> None:
    from robochat.vision import render, script, video

    for name in ("CardShot", "GestureShot", "RenderResult", "Script", "Water"):
        assert getattr(render, name) is getattr(script, name)
    assert render.write_video is video.write_video
