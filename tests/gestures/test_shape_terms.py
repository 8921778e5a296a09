"""The fast method's shape terms (i <-> i residual and tangent directions, past IV-E)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from robochat.gestures import GESTURES, GestureDatabase, ICPConfig
from robochat.gestures.matching.icp import ALIGNED_WEIGHT, DIRECTION_WEIGHT, match_windows
from robochat.gestures.prepare.preprocess import prepare
from robochat.gestures.training import train_database

from ._helpers import gesture_observation, move, polyline_observation


def test_terms_are_on_only_for_the_fast_method_without_windows() -> None:
    assert ICPConfig().resolved().aligned_weight == 0.0
    assert ICPConfig().resolved().direction_weight == 0.0
    whole = ICPConfig(windows=False).resolved()
    assert (whole.aligned_weight, whole.direction_weight) == (ALIGNED_WEIGHT, DIRECTION_WEIGHT)
    paper = ICPConfig(method="paper").resolved()
    assert (paper.aligned_weight, paper.direction_weight) == (0.0, 0.0)
    forced = ICPConfig(aligned_weight=0.3, direction_weight=0.0).resolved()
    assert (forced.aligned_weight, forced.direction_weight) == (0.3, 0.0)


def _points(obs: object, cfg: ICPConfig) -> np.ndarray:
    p = prepare(obs, cfg.prepare_options())
    assert p
    return p.points


def test_terms_vanish_on_a_match_and_separate_corners_from_curves() -> None:
    on = ICPConfig(windows=False).resolved()
    off = ICPConfig(windows=False, aligned_weight=0.0, direction_weight=0.0).resolved()
    bracket = [(1.0, 1.0), (0.0, 1.0), (0.0, 0.0), (1.0, 0.0)]
    t = np.linspace(0.0, np.pi, 40)
    curve = [(float(0.5 + 0.5 * np.sin(a)), float(0.5 + 0.5 * np.cos(a))) for a in t]
    ref = _points(polyline_observation(bracket), on)
    same = _points(move(polyline_observation(bracket), angle_deg=25, scale=1.4), on)
    other = _points(polyline_observation(curve), on)
    refs = ref[None]
    e_same_on = float(match_windows(same[None], refs, on).error[0])
    e_same_off = float(match_windows(same[None], refs, off).error[0])
    e_other_on = float(match_windows(other[None], refs, on).error[0])
    e_other_off = float(match_windows(other[None], refs, off).error[0])
    assert e_same_on == pytest.approx(e_same_off, abs=2e-3)
    assert e_other_on > e_other_off + 1e-3


def test_training_without_lead_ins_turns_them_on_and_old_files_keep_them_off(tmp_path: Path) -> None:
    data = {g: [gesture_observation(g), move(gesture_observation(g, duration=3.0), angle_deg=20)] for g in GESTURES}
    db = train_database(data)
    assert not db.config.windows
    assert db.config.aligned_weight == ALIGNED_WEIGHT and db.config.direction_weight == DIRECTION_WEIGHT
    path = tmp_path / "db.json"
    db.save(path)
    assert GestureDatabase.load(path).config.direction_weight == DIRECTION_WEIGHT
    raw = json.loads(path.read_text())
    del raw["config"]["aligned_weight"], raw["config"]["direction_weight"]
    path.write_text(json.dumps(raw))
    old = GestureDatabase.load(path).config
    assert (old.aligned_weight, old.direction_weight) == (0.0, 0.0)
