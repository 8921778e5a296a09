"""benchmarks/generalisation.py: its sources and its counting (the run itself is a benchmark)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
sys.path.insert(0, str(BENCH))

import _crosssource as cs  # noqa: E402
import generalisation as gen  # noqa: E402

from robochat.errors import SourceError  # noqa: E402
from robochat.gestures.training.calibrate import Scored  # noqa: E402


def test_every_nth_takes_from_each_class() -> None:
    fam = cs.families(3, divers=1, per_gesture=2, noise=2)
    got = gen.every_nth(fam, 2)
    assert {s.gesture for s in got} == {s.gesture for s in fam}
    assert len(got) == len({(s.gesture, s.user) for s in fam})


def test_folds_keep_each_simulator_apart() -> None:
    fam = cs.families(3, divers=1, per_gesture=1, noise=0)
    classic = cs.classic(3, users=3, per_gesture=1, noise=0)
    assert {cs.fold_of(s).split("-")[0] for s in fam} == {"families"}
    assert {cs.fold_of(s) for s in classic} == {f"classic-{k}" for k in range(cs.FOLDS)}


def test_rates_count_best_matches_before_acceptance() -> None:
    scores = [
        Scored("two", "two", 0.01, True),
        Scored("half_arrow", "two", 0.01, True),
        Scored("half_arrow", "half_arrow", 0.01, True),
        Scored("_noise", "five", 0.01, True),
    ]
    v = gen.rates(scores, lambda s: s.best if s.truth != "half_arrow" else None)
    assert (v["n"], v["best"], v["half_n"], v["half_best"]) == (3, 2, 2, 1)
    assert (v["correct"], v["rejected"], v["wrong"], v["false_accepts"], v["noise"]) == (1, 2, 0, 1, 1)


@pytest.mark.slow
def test_the_midair_set_is_read_from_the_shared_datasets() -> None:
    try:
        got = cs.midair()
    except SourceError as exc:
        pytest.skip(str(exc))
    gestures = [s.gesture for s in got if s.is_gesture]
    assert sorted(set(gestures)) == ["square", "triangle"]
    assert len(got) > 300 and all(s.gesture.startswith("_") or s.gesture in ("square", "triangle") for s in got)
