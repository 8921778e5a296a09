"""Scoring (robochat.gestures.evaluation.scoring): one classifier interface, records, summaries, progress."""

from __future__ import annotations

import io

import numpy as np

from robochat.gestures.evaluation.evaluate import (
    SUMMARY_KEYS,
    Progress,
    summarise,
    threshold_sweep,
)
from robochat.gestures.observation import Observation

from ._helpers import record

_EMPTY = Observation(points=np.zeros((0, 4)))


def test_summary_definitions() -> None:
    records = [
        record("a", "a", [("a", 0.1), ("b", 0.5)]),  # right
        record("a", "b", [("b", 0.1), ("a", 0.2)], user="v"),  # wrong, but in the top two
        record("b", None, [("b", 0.9), ("a", 1.0)]),  # rejected, best would be right
        record("b", None, [("a", 0.9), ("c", 1.0), ("b", 1.1)]),  # rejected, not in top two
        record("_noise", "a", [("a", 0.1)]),  # a false accept
        record("_noise", None, [("a", 0.8)]),
    ]
    s = summarise(records)
    assert list(s.to_json()) == list(SUMMARY_KEYS)
    assert (s.n, s.top1, s.top2, s.rejected, s.false_accepts) == (4, 0.25, 0.75, 0.5, 1)
    assert s.per_user["v"]["top1"] == 0.0 and s.per_user["v"]["top2"] == 1.0
    assert s.per_gesture["a"]["confused"] == {"b": 1}
    assert s.per_gesture["b"]["runner_up"] == {"a": 2}
    assert s.per_gesture["_noise"] == {"n": 2, "false_accepts": 1, "accepted_as": {"a": 1}}
    sweep = threshold_sweep(records, np.array([0.0, 0.15, 0.95, 2.0]))
    assert list(sweep["accuracy"]) == [0.0, 0.25, 0.5, 0.5]
    assert list(sweep["rejected"]) == [1.0, 0.5, 0.0, 0.0]
    assert list(sweep["false_accepts"]) == [0, 1, 2, 2]


def test_progress_bar_writes_to_its_stream() -> None:
    buf = io.StringIO()
    bar = Progress(3, "work", stream=buf)
    for _ in range(3):
        bar.step()
    bar.close()
    assert "3/3" in buf.getvalue() and "work:" in buf.getvalue()
    quiet = io.StringIO()
    Progress(3, stream=quiet, enabled=False).step()
    assert quiet.getvalue() == ""
