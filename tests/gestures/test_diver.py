"""Issue 24 item 3: an enrolled diver's own route (robochat.gestures.diver) and its file format."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import pytest

from robochat.errors import DataFileError
from robochat.gestures import GestureDatabase, Recognizer
from robochat.gestures.database import Reference
from robochat.gestures.diver import DiverProfile, is_own
from robochat.gestures.sim.families import family_samples
from robochat.gestures.training.enrol import OWN_LIMIT, OWN_RATIO, enrol


@pytest.fixture(scope="module")
def diver() -> list:  # type: ignore[type-arg]
    """One diver of a test family (never trained on): 3 samples a gesture, 2 non-gestures."""
    return family_samples(("slanted",), divers=1, per_gesture=3, noise=2, seed=4)


def _with_own(db: GestureDatabase, samples: list, profile: DiverProfile) -> GestureDatabase:  # type: ignore[type-arg]
    """``db`` with each sample's best window as an own reference, every threshold tiny (the
    base refuses everything) and ``profile``."""
    rec = Recognizer(db, threshold=math.inf)
    own = []
    for s in samples:
        wins = rec.prepare(s.observation)
        w = min(wins, key=lambda w: rec.recognize_prepared((w,)).scores[s.gesture])
        own.append(Reference(s.gesture, w.points, db.by_gesture(s.gesture)[0].variants, f"enrol:me/{s.path}"))
    strict = {g: 1e-30 for g in db.gestures}
    return replace(
        db, references=db.references + tuple(own), threshold=1e-30, thresholds=strict, acceptance=None, diver=profile
    )


def test_profile_json_round_trip_and_errors() -> None:
    p = DiverProfile("me", 0.1, {"two": 0.002, "five": 0.003})
    assert DiverProfile.from_json(json.loads(json.dumps(p.to_json()))) == p
    for bad, what in (
        ([], "must be an object"),
        ({"name": "me", "ratio": 0.0}, "ratio"),
        ({"name": "me", "ratio": 1.5}, "ratio"),
        ({"name": "me", "ratio": "0.1"}, "ratio"),
        ({"name": 3, "ratio": 0.1}, "name"),
        ({"name": "me", "ratio": 0.1, "limits": {"two": -1}}, "limits"),
        ({"name": "me", "ratio": 0.1, "limits": {"two": float("nan")}}, "limits"),
    ):
        with pytest.raises(ValueError, match=what):
            DiverProfile.from_json(bad)
    assert is_own("enrol:me/two/01.csv") and not is_own("diver01/two/01.csv")


def test_a_database_file_keeps_the_route_and_refuses_a_bad_one(small, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    db, _ = small
    mine = replace(db, diver=DiverProfile("me", 0.2, {"square": 0.01}))
    mine.save(tmp_path / "me.json")
    assert GestureDatabase.load(tmp_path / "me.json").diver == mine.diver
    data = mine.to_json()
    data["diver"]["limits"] = {"circle": 0.01}
    (tmp_path / "bad.json").write_text(json.dumps(data))
    with pytest.raises(DataFileError, match=r"bad\.json.*circle"):
        GestureDatabase.load(tmp_path / "bad.json")
    data["diver"] = {"name": "me", "ratio": 7}
    (tmp_path / "bad.json").write_text(json.dumps(data))
    with pytest.raises(DataFileError, match="diver.ratio"):
        GestureDatabase.load(tmp_path / "bad.json")


def test_the_route_accepts_an_own_match_within_its_limit_and_ratio(small, diver) -> None:  # type: ignore[no-untyped-def]
    db, _ = small
    enrolled, tests = [s for s in diver if s.is_gesture and s.path.name == "01.csv"], diver
    loose = DiverProfile("me", 1.0, {g: 1.0 for g in db.gestures})
    mine = _with_own(db, enrolled, loose)
    s = enrolled[0]
    got = Recognizer(mine).recognize(s.observation)  # its own reference: an exact own match
    assert got.gesture == s.gesture and "own_error" in got.evidence and got.reason == ""
    assert not Recognizer(replace(mine, diver=None)).recognize(s.observation)  # the base refuses it
    # Explicit thresholds (calibration, evaluation) decide without the route.
    assert not Recognizer(mine, threshold=1e-30).recognize(s.observation)
    accepted = 0
    for t in (x for x in tests if x.is_gesture and x.path.name != "01.csv"):
        r = Recognizer(mine).recognize(t.observation)
        if not r:
            continue
        accepted += 1
        own, ratio = r.evidence["own_error"], r.evidence["own_ratio"]
        assert own == pytest.approx(r.error) and ratio <= 1.0
        # Tighter than this match in either number, the route refuses it.
        for tight in (
            replace(loose, limits={**loose.limits, r.gesture: own * 0.99}),
            replace(loose, ratio=ratio * 0.99),
        ):
            assert not Recognizer(replace(mine, diver=tight)).recognize(t.observation)
    assert accepted >= 3  # of the 12 other drawings, by the route alone


def test_the_route_never_refuses_what_the_base_accepts(small, diver) -> None:  # type: ignore[no-untyped-def]
    db, _ = small
    mine = replace(
        _with_own(db, [s for s in diver if s.is_gesture][:4], DiverProfile("me", 1e-9, {"square": 1e-12})),
        threshold=1.0,
        thresholds={},
        max_ratio=math.inf,
    )
    for s in diver:
        with_route, without = Recognizer(mine).recognize(s.observation), Recognizer(replace(mine, diver=None))
        assert with_route.gesture == without.recognize(s.observation).gesture is not None


def test_enrolment_fits_the_route_and_holds_it_under_the_divers_noise(small, diver) -> None:  # type: ignore[no-untyped-def]
    db, _ = small
    db = replace(db, threshold=1e-30, thresholds={g: 1e-30 for g in db.gestures})  # the base refuses all
    samples = [(s.gesture, f"{s.gesture}/{s.path.name}", s.observation) for s in diver if s.path.name != "03.csv"]
    mine = enrol(db, samples, diver="me")
    assert mine.diver is not None and mine.diver.ratio == OWN_RATIO and mine.diver.name == "me"
    assert set(mine.diver.limits) == {g for g, _s, _o in samples if not g.startswith("_")}
    assert mine.meta["enrolment"]["own_route"] == mine.diver.to_json()
    # Each limit is OWN_LIMIT times the largest leave-one-out error of the diver's own samples.
    for g, limit in mine.diver.limits.items():
        mine_g = [o for h, _s, o in samples if h == g]
        own = [r for r in mine.references if is_own(r.source) and r.gesture == g]
        worst = 0.0
        for k, obs in enumerate(mine_g):
            only = replace(db, references=tuple(r for j, r in enumerate(own) if j != k), diver=None)
            worst = max(worst, Recognizer(only, threshold=math.inf).recognize(obs).scores[g])
        assert limit == pytest.approx(OWN_LIMIT * worst, rel=1e-6)
    # A drawing the diver calls a non-gesture is never accepted by their own route.
    third = next(
        s
        for s in diver
        if s.path.name == "03.csv" and "own_error" in Recognizer(mine).recognize(s.observation).evidence
    )
    strict = enrol(db, [*samples, ("_noise", "_noise/x.csv", third.observation)], diver="me")
    r = Recognizer(strict).recognize(third.observation)
    assert "own_error" not in r.evidence
    # One sample per gesture: nothing to leave out, no own route.
    one = enrol(db, [s for s in samples if s[1].endswith("01.csv")])
    assert one.diver is None and "own_route" not in one.meta["enrolment"]
