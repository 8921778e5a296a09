"""The trace plot's layout: each panel's title sits over its own axes."""

from __future__ import annotations

import pytest

from robochat.interpreter import Session, SimRobot, TraceWriter
from robochat.interpreter.plot import trace_figure


@pytest.mark.slow
def test_the_depth_panels_title_sits_just_above_its_own_action_labels() -> None:
    import matplotlib.pyplot as plt

    tw = TraceWriter(keep=True)
    Session(SimRobot(), trace=tw).run("4 REPEAT 9 0 ANGLE 2 DURATION TURN_LEFT MOVE_FORWARD END")
    fig = trace_figure(tw.records, title="square")
    try:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
        top, side = fig.axes[0], fig.axes[1]
        for ax in (top, side):
            title = ax.title.get_window_extent(renderer)
            box = ax.get_window_extent(renderer)
            # Over its own axes: centred on them, and below the figure's title.
            assert box.x0 < (title.x0 + title.x1) / 2 < box.x1
            assert abs((title.x0 + title.x1) / 2 - (box.x0 + box.x1) / 2) < 0.05 * box.width
            assert title.y1 < fig._suptitle.get_window_extent(renderer).y0  # type: ignore[union-attr]
        # The depth panel's action labels (its secondary top axis) lie between the axes and
        # the title, with the title close above them, not floating up at the figure's title.
        labels = side.child_axes[0].get_tightbbox(renderer)
        title = side.title.get_window_extent(renderer)
        assert labels.y1 <= title.y0 + 1
        assert title.y0 - labels.y1 < 0.04 * fig.bbox.height
        # Both panel titles on one line (the depth one only higher by its labels' height).
        assert title.y0 - top.title.get_window_extent(renderer).y0 < labels.height + 0.04 * fig.bbox.height
    finally:
        plt.close(fig)
