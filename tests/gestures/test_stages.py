"""The seams between the gesture stages: method defaults, pre-processing options, the kernel's
parameter record and the training phases."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robochat.gestures import ICPConfig
from robochat.gestures.config import ALIGNED_WEIGHT, DIRECTION_WEIGHT, METHOD_DEFAULTS, MatchParams, MethodDefaults
from robochat.gestures.prepare.preprocess import Prepared, PrepareOptions, prepare, prepare_windows
from robochat.gestures.shapes import GESTURE_PATHS, canonical_observation
from robochat.gestures.training.select import collect, pick_medoids, prepare_samples, settle_windows

from ._helpers import gesture_observation


@pytest.mark.parametrize("method", ["fast", "paper"])
def test_resolved_takes_every_unset_field_from_the_method_table(method: str) -> None:
    cfg = ICPConfig(method=method).resolved()  # type: ignore[arg-type]
    table = METHOD_DEFAULTS[method]
    for f in fields(MethodDefaults):
        want = getattr(table, f.name)
        if f.name in ("aligned_weight", "direction_weight") and table.windows:
            want = 0.0  # the shape terms are for whole drawings
        assert getattr(cfg, f.name) == want, f.name
    assert cfg.resolved() is cfg  # nothing left to resolve


def test_whole_drawings_get_the_shape_terms_and_set_fields_win() -> None:
    whole = ICPConfig(windows=False).resolved()
    assert (whole.aligned_weight, whole.direction_weight) == (ALIGNED_WEIGHT, DIRECTION_WEIGHT)
    mine = ICPConfig(points=48, aligned_weight=0.3, trim=True).resolved()
    assert (mine.points, mine.aligned_weight, mine.trim) == (48, 0.3, True)
    assert ICPConfig(method="paper", windows=True).resolved().aligned_weight == 0.0


@settings(max_examples=30, deadline=None)
@given(
    max_scale=st.floats(1.01, 4.0),
    rotation=st.floats(0.0, 180.0),
    stretch=st.sampled_from([None, 1.0, 1.3, 2.0]),
    prune=st.sampled_from([None, 0, 2]),
)
def test_match_params_is_the_resolved_config_in_kernel_types(
    max_scale: float, rotation: float, stretch: float | None, prune: int | None
) -> None:
    cfg = ICPConfig(max_scale=max_scale, max_rotation=rotation, max_stretch=stretch, prune_after=prune).resolved()
    p = cfg.match_params()
    assert isinstance(p, MatchParams)
    # One type per field whatever the config holds: the compiled kernel has one specialisation.
    assert [type(v) for v in p] == [int, bool, float, float, int, float, float, float, float, int, float, float]
    assert p.hi_s == max_scale and p.lo_s == pytest.approx(1.0 / max_scale)
    assert p.max_rot == pytest.approx(np.radians(rotation))
    assert p.steps == (cfg.stretch_steps if p.stretch > 1.0 else 0)
    assert p.prune == bool(cfg.prune_after)


def test_prepare_takes_an_options_record_or_its_fields_as_keywords() -> None:
    obs = gesture_observation("square")
    a = prepare(obs, PrepareOptions(points=16, aspect="keep"))
    b = prepare(obs, points=16, aspect="keep")
    c = prepare(obs, PrepareOptions(points=16, aspect="keep"), points=24)  # keywords win
    assert isinstance(a, Prepared) and isinstance(b, Prepared) and isinstance(c, Prepared)
    assert np.array_equal(a.points, b.points)
    assert len(c.points) == 24
    wins = prepare_windows(obs, ICPConfig().prepare_options())
    assert not isinstance(wins, Prepared) and len(wins) >= 1
    with pytest.raises(TypeError):
        prepare(obs, pointz=16)  # type: ignore[call-arg]


def test_prepare_kwargs_is_the_options_record_as_a_dict() -> None:
    cfg = ICPConfig(method="paper")
    assert PrepareOptions(**cfg.prepare_kwargs()) == cfg.prepare_options()  # type: ignore[arg-type]
    assert cfg.prepare_options().points is None  # the paper keeps the observed points


def test_pen_like_drawings_train_without_trimming_windows() -> None:
    # Canonical paths have no lead-ins: no sample needs a window, so the windows phase turns
    # them off and the whole drawings get the shape terms.
    rng = np.random.default_rng(0)
    items = []
    for g in ("square", "triangle", "hourglass"):
        for k in range(3):
            path = np.asarray(GESTURE_PATHS[g]) + rng.normal(0.0, 0.01, (len(GESTURE_PATHS[g]), 2))
            items.append((g, f"{g}/{k}", canonical_observation([tuple(v) for v in path])))
    data = prepare_samples(items, ICPConfig().resolved(), auto_lines=True, may_orient=True)
    assert data.gestures == ("square", "triangle", "hourglass") and data.cfg.windows
    sel = pick_medoids(data, 1, GESTURE_PATHS, ("identity", "rot180"))
    after, sel2, share = settle_windows(
        data, sel, 1, GESTURE_PATHS, ("identity", "rot180"), auto_aligned=True, auto_direction=True
    )
    assert share < 0.1
    assert not after.cfg.windows and after.cfg.aligned_weight == ALIGNED_WEIGHT
    assert all(len(sel2.chosen[g]) == 1 for g in after.gestures)


def test_collect_names_samples_of_a_mapping_by_gesture_and_index() -> None:
    o = gesture_observation("two")
    assert [(g, sid) for g, sid, _ in collect({"two": [o, o], "five": [o]})] == [
        ("two", "two/0"),
        ("two", "two/1"),
        ("five", "five/0"),
    ]
