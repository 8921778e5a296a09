"""Issue 11: families of simulated divers, held-out calibration, enrolment."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from robochat.cli import main
from robochat.gestures import GestureDatabase, Recognizer, write_csv
from robochat.gestures.observation import iter_dataset
from robochat.gestures.prepare.preprocess import Rejected
from robochat.gestures.sim.families import (
    FAMILIES,
    FAMILY_NOISE,
    TEST_FAMILIES,
    TRAIN_FAMILIES,
    Traits,
    draw_family_gesture,
    family_of,
    family_samples,
)
from robochat.gestures.sim.simulate import GESTURE_PATHS, generate_dataset
from robochat.gestures.training import train_database
from robochat.gestures.training.enrol import enrol, read_enrolment

G = tuple(GESTURE_PATHS)


@pytest.fixture(scope="module")
def base(tmp_path_factory: pytest.TempPathFactory) -> GestureDatabase:
    root = tmp_path_factory.mktemp("base")
    generate_dataset(root, users=2, samples_per_gesture=4, noise_per_user=3, seed=3)
    return train_database(iter_dataset(root), per_gesture=2)


# --- families ---------------------------------------------------------------------------


def test_families_are_deterministic_and_split() -> None:
    a = family_samples(("rhythm",), divers=1, per_gesture=1, noise=2, seed=4)
    b = family_samples(("rhythm",), divers=1, per_gesture=1, noise=2, seed=4)
    assert [s.path for s in a] == [s.path for s in b]
    assert all(np.array_equal(x.observation.points, y.observation.points) for x, y in zip(a, b, strict=True))
    assert {s.gesture for s in a} == set(G) | {"_noise"}
    assert family_of(a[0].user) == "rhythm"
    assert set(TRAIN_FAMILIES).isdisjoint(TEST_FAMILIES) and set(TRAIN_FAMILIES) | set(TEST_FAMILIES) == set(FAMILIES)
    with pytest.raises(ValueError, match="unknown family"):
        family_samples(("nope",))


@pytest.mark.parametrize("family", FAMILIES)
def test_every_family_draws_usable_gestures(family: str, base: GestureDatabase) -> None:
    rec = Recognizer(base)
    samples = family_samples((family,), divers=1, per_gesture=1, noise=len(FAMILY_NOISE), seed=2)
    for s in samples:
        pts = s.observation.points
        assert np.isfinite(pts).all() and set(s.observation.markers) == {0, 1}
        assert (np.diff(s.observation.track(1)[:, 0]) > 0).all()
    usable = [not isinstance(rec.prepare(s.observation), Rejected) for s in samples if s.is_gesture]
    assert sum(usable) >= len(usable) - 1


def test_family_traits_change_the_drawing() -> None:
    rng = np.random.default_rng(0)
    slow = draw_family_gesture("square", Traits(fps=10.0), rng)
    rng = np.random.default_rng(0)
    fast = draw_family_gesture("square", Traits(fps=30.0), rng)
    assert len(fast.track(1)) > 2 * len(slow.track(1))


# --- calibration ------------------------------------------------------------------------











# --- enrolment --------------------------------------------------------------------------


def _write(samples: list, root: Path) -> Path:  # type: ignore[type-arg]
    for s in samples:
        write_csv(s.observation, root / s.gesture / s.path.name)
    return root


def _stretched_diver(n: int, seed: int = 7) -> list:  # type: ignore[type-arg]
    """A diver whose triangles are far flatter than anyone's in the base (a distinctive style)."""
    from robochat.gestures.observation import Sample

    rng = np.random.default_rng(seed)
    tr = Traits(aspect=2.2, lead_prob=0.0, vertex_bias=0.0, vertex_jitter=0.01, reverse_prob=0.0, pause_prob=1.0)
    return [Sample("me", "triangle", Path(f"{k:02d}.csv"), draw_family_gesture("triangle", tr, rng)) for k in range(n)]


def test_enrolment_accepts_a_distinctive_style_the_base_rejects(base: GestureDatabase) -> None:
    samples = _stretched_diver(8)
    before = Recognizer(base)
    assert sum(before.recognize(s.observation).gesture == "triangle" for s in samples[2:]) <= 2
    mine = enrol(base, [("triangle", s.path.name, s.observation) for s in samples[:2]], diver="me")
    after = Recognizer(mine)
    assert sum(after.recognize(s.observation).gesture == "triangle" for s in samples[2:]) >= 5
    assert len(mine.references) == len(base.references) + 2
    assert mine.meta["enrolment"]["samples"] == {"triangle": 2}
    assert all(mine.threshold_for(g) <= 2.0 * base.threshold_for(g) + 1e-12 for g in base.gestures)


def test_enrolment_keeps_thresholds_under_the_divers_own_non_gestures(base: GestureDatabase) -> None:
    samples = _stretched_diver(3)
    mine = enrol(base, [("triangle", s.path.name, s.observation) for s in samples[:2]])
    # The diver's third triangle given as a non-gesture of theirs: it must not be accepted.
    strict = enrol(
        base,
        [("triangle", s.path.name, s.observation) for s in samples[:2]] + [("_noise", "x.csv", samples[2].observation)],
    )
    r = Recognizer(strict).recognize(samples[2].observation)
    assert not r or r.gesture != "triangle" or Recognizer(mine).recognize(samples[2].observation).error > 0
    assert not Recognizer(strict).recognize(samples[2].observation)


def test_enrol_cli_round_trip(base: GestureDatabase, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    base_path = tmp_path / "base.json"
    base.save(base_path)
    samples = [s for s in family_samples(("pauses",), divers=1, per_gesture=2, noise=1, seed=9)]
    folder = _write(samples, tmp_path / "me")
    out = tmp_path / "me.json"
    assert main(["gestures", "enrol", str(folder), "--out", str(out), "--db", str(base_path)]) == 0
    assert "enrolled 12 samples" in capsys.readouterr().out
    db = GestureDatabase.load(out)
    assert len(db.references) == len(base.references) + 12
    assert db.meta["enrolment"]["noise"] == 1
    f = folder / "square" / "01.csv"
    assert main(["gestures", "recognize", str(f), "--db", str(out), "--json"]) == 0
    assert '"gesture": "square"' in capsys.readouterr().out


def test_enrol_cli_errors(base: GestureDatabase, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = str(tmp_path / "x.json")
    assert main(["gestures", "enrol", str(tmp_path / "missing"), "--out", out]) == 2
    (tmp_path / "empty").mkdir()
    assert main(["gestures", "enrol", str(tmp_path / "empty"), "--out", out]) == 2
    bad = tmp_path / "bad" / "square"
    bad.mkdir(parents=True)
    (bad / "01.csv").write_text("t,marker,x,y\n0,0,1,nope\n")
    assert main(["gestures", "enrol", str(tmp_path / "bad"), "--out", out]) == 1
    assert "01.csv" in capsys.readouterr().err
    s = _stretched_diver(1)[0]
    write_csv(s.observation, tmp_path / "odd" / "circle" / "01.csv")
    assert main(["gestures", "enrol", str(tmp_path / "odd"), "--out", out]) == 1
    assert "circle" in capsys.readouterr().err
    assert not Path(out).exists()
    assert read_enrolment(tmp_path / "odd")[0][0] == "circle"
    assert main(["gestures", "enrol", str(tmp_path / "odd"), "--out", out, "--db", str(tmp_path / "no.json")]) == 2


def test_enrol_rejects_unusable_samples(base: GestureDatabase) -> None:
    from robochat.errors import InputError
    from robochat.gestures.observation import Observation

    before = base.to_json()
    still = Observation.from_tracks(
        {
            0: np.array([[t, 10.0, 10.0] for t in range(10)], dtype=float),
            1: np.array([[t, 50.0, 50.0] for t in range(10)], dtype=float),
        }
    )
    with pytest.raises(InputError, match="not usable"):
        enrol(base, [("square", "s.csv", still)])
    with pytest.raises(InputError, match="only non-gestures"):
        enrol(base, [("_noise", "s.csv", still)])
    assert base.to_json() == before  # a refused enrolment leaves the database as it was


def test_training_the_default_says_when_the_pen_strokes_are_missing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from robochat.errors import SourceError
    from robochat.gestures.training import default as train_default
    from robochat.gestures.training.corpus import load_pen

    monkeypatch.setenv("ROBOCHAT_DATASETS", str(tmp_path))
    with pytest.raises(SourceError, match="dollar1-unistroke"):
        load_pen(("s01",))
    monkeypatch.setattr(train_default, "sim_training_samples", lambda: [])
    assert train_default.main(["--out", str(tmp_path / "db.json")]) == 2
    assert not (tmp_path / "db.json").exists()


def test_training_the_default_refuses_a_scores_cache_without_rival_errors(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # An older cache recorded only whether each candidate passed the database's ratio test;
    # the model's own ratio test cannot be chosen from it.
    import json

    from robochat.gestures.training import default as train_default

    cand = {"gesture": "square", "error": 1e-3, "passes_ratio": True, "evidence": {}}
    row = {"truth": "square", "best": "square", "error": 1e-3, "passed": True, "candidates": [cand]}
    cache = tmp_path / "scores.json"
    cache.write_text(json.dumps([row]))
    monkeypatch.setattr(train_default, "sim_training_samples", lambda: [])
    monkeypatch.setattr(train_default, "load_pen", lambda subjects: [])
    assert train_default.main(["--scores", str(cache), "--out", str(tmp_path / "db.json")]) == 2
    assert "rivals' errors" in capsys.readouterr().err and not (tmp_path / "db.json").exists()
