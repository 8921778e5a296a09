"""ICP's ranking re-weighed by vertex chains (ICPConfig.vertex_weight, matching/vertex_rank.py)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from robochat.gestures import GestureDatabase, Recognizer
from robochat.gestures.matching.vertex_rank import VertexRanker
from robochat.gestures.matching.vertices import CAP
from robochat.gestures.shapes import GESTURE_PATHS

from ._helpers import gesture_observation, move


def _with_vertices(db: GestureDatabase, weight: float, top: int = 3) -> Recognizer:
    return Recognizer(db, config=replace(db.config, vertex_weight=weight, vertex_top=top))


def test_weight_zero_is_icp_alone(small: tuple[GestureDatabase, list]) -> None:  # type: ignore[type-arg]
    db, samples = small
    plain, off = Recognizer(db), _with_vertices(db, 0.0)
    assert off._vertex is None
    for s in samples[::7]:
        a, b = plain.recognize(s.observation), off.recognize(s.observation)
        assert (a.gesture, a.best, a.error) == (b.gesture, b.best, b.error)


@pytest.mark.parametrize("name", sorted(GESTURE_PATHS))
def test_clean_gestures_are_still_recognised(small: tuple[GestureDatabase, list], name: str) -> None:  # type: ignore[type-arg]
    db, _ = small
    rec = _with_vertices(db, 1.0)
    got = rec.recognize(move(gesture_observation(name), angle_deg=35.0, scale=0.8))
    assert got.best == name


def test_errors_are_icps_times_the_vertex_factor(small: tuple[GestureDatabase, list]) -> None:  # type: ignore[type-arg]
    db, samples = small
    plain, rec = Recognizer(db), _with_vertices(db, 0.7, top=2)
    s = next(s for s in samples if s.gesture == "two")
    icp = plain._match(plain.prepare(s.observation))
    got = rec._match(rec.prepare(s.observation))
    assert rec._vertex is not None
    d = rec._vertex.distances(icp.err, icp.groups, icp.wins)
    assert len(d) == 2  # the two best gestures by ICP, nothing else
    for g, name in enumerate(db.gestures):
        factor = math.exp(0.7 * d.get(g, CAP))
        assert got.scores[name] == pytest.approx(icp.scores[name] * factor, rel=1e-9)


def test_nothing_finite_means_nothing_compared() -> None:
    refs = [np.column_stack([np.linspace(0, 1, 8), np.zeros(8), np.linspace(0, 1, 8)])]
    vr = VertexRanker(refs, np.array([0]), ["identity"], weight=1.0, top=3)
    err = np.array([np.inf])
    assert vr.distances(err, np.array([0]), ()) == {}
    assert np.isinf(vr.reweigh(err, np.array([0]), ())).all()


def test_a_database_keeps_its_vertex_settings(small: tuple[GestureDatabase, list], tmp_path) -> None:  # type: ignore[no-untyped-def, type-arg]
    db, _ = small
    on = replace(db, config=replace(db.config, vertex_weight=1.5, vertex_top=4))
    on.save(tmp_path / "on.json")
    back = GestureDatabase.load(tmp_path / "on.json")
    assert (back.config.vertex_weight, back.config.vertex_top) == (1.5, 4)
    db.save(tmp_path / "off.json")  # off: written without the vertex keys, as before they existed
    assert "vertex" not in (tmp_path / "off.json").read_text()
    assert GestureDatabase.load(tmp_path / "off.json").config.vertex_weight == 0.0


def test_the_model_may_weigh_icps_own_error(small: tuple[GestureDatabase, list]) -> None:  # type: ignore[type-arg]
    db, samples = small
    plain = Recognizer(db)
    weighed = _with_vertices(db, 1.0)
    own = Recognizer(db, config=replace(db.config, vertex_weight=1.0, vertex_evidence="icp"))
    s = next(s for s in samples if s.gesture == "square")
    (_, [a]), (_, [b]), (_, [c]) = (r.weigh(s.observation, 1) for r in (plain, weighed, own))
    assert b.error == c.error > a.error  # the ranking's error is the re-weighed one either way
    assert c.evidence["log_error"] == pytest.approx(a.evidence["log_error"])  # ICP's own, for the model
    assert b.evidence["log_error"] > a.evidence["log_error"]
    assert c.evidence["log_runner_ratio"] == pytest.approx(b.evidence["log_runner_ratio"])


def test_a_database_refuses_an_unknown_vertex_evidence(small: tuple[GestureDatabase, list], tmp_path) -> None:  # type: ignore[no-untyped-def, type-arg]
    import json

    from robochat.errors import InputError

    db, _ = small
    replace(db, config=replace(db.config, vertex_weight=1.0, vertex_evidence="icp")).save(tmp_path / "db.json")
    assert GestureDatabase.load(tmp_path / "db.json").config.vertex_evidence == "icp"
    data = json.loads((tmp_path / "db.json").read_text())
    data["config"]["vertex_evidence"] = "cloud"
    (tmp_path / "bad.json").write_text(json.dumps(data))
    with pytest.raises(InputError, match="vertex_evidence"):
        GestureDatabase.load(tmp_path / "bad.json")


@pytest.mark.slow
def test_the_wide_trainer_sets_the_matching_on_every_database() -> None:
    from robochat.gestures.sim.families import family_samples
    from robochat.gestures.training.corpus import train_wide

    samples = family_samples(("rhythm",), divers=1, per_gesture=2, noise=1, seed=4)
    db = train_wide(1, matching={"vertex_weight": 2.0, "vertex_evidence": "icp"})(samples)
    assert (db.config.vertex_weight, db.config.vertex_evidence) == (2.0, "icp")
    assert train_wide(1)(samples).config.vertex_weight == 0.0
