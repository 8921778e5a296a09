"""The acceptance model: fitting, its file format, the recogniser's walk, calibration and enrolment."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robochat.errors import DataFileError
from robochat.gestures import GestureDatabase, Recognizer
from robochat.gestures.acceptance import (
    BASE_FEATURES,
    EVIDENCE,
    AcceptanceModel,
    GestureModel,
    _logistic,
    evidence,
    fit_gesture_model,
)
from robochat.gestures.sim.simulate import simulate
from robochat.gestures.training.enrol import MARGIN, MAX_RAISE, _adapt_cuts, _error_units, _raised
from robochat.gestures.variants import VARIANTS

from ._helpers import gesture_model

# --- the model ---------------------------------------------------------------------------


def test_fit_separates_and_chooses_the_cut_on_the_objective() -> None:
    rng = np.random.default_rng(0)
    good = rng.normal(-7.0, 0.3, size=(60, 1))
    bad = rng.normal(-5.0, 0.3, size=(40, 1))
    x = np.vstack([good, bad])
    y = np.r_[np.ones(60, bool), np.zeros(40, bool)]
    gain, loss = np.full(100, 1.0), np.full(100, 4.0)
    m = fit_gesture_model(("log_error",), x, y, gain, loss)
    assert m.weights[0] < 0  # a larger error is less likely a match
    accepted = np.array([m.accepts({"log_error": float(v)}) for v in x[:, 0]])
    assert accepted[:60].mean() > 0.95 and accepted[60:].mean() < 0.05
    # Costly errors move the cut up: fewer accepted.
    strict = fit_gesture_model(("log_error",), x, y, gain, np.full(100, 1000.0))
    assert sum(strict.accepts({"log_error": float(v)}) for v in x[:, 0]) <= accepted.sum()


def test_fit_of_nothing_accepts_nothing() -> None:
    m = fit_gesture_model(BASE_FEATURES, np.zeros((0, 3)), np.zeros(0, bool), np.zeros(0), np.zeros(0))
    assert m.cut == math.inf and not m.accepts(dict.fromkeys(BASE_FEATURES, 0.0))


def test_only_errors_means_accept_none_and_only_matches_accept_all() -> None:
    x = np.linspace(-8, -4, 20)[:, None]
    none = fit_gesture_model(("log_error",), x, np.zeros(20, bool), np.ones(20), np.ones(20))
    assert not any(none.accepts({"log_error": float(v)}) for v in x[:, 0])
    every = fit_gesture_model(("log_error",), x, np.ones(20, bool), np.ones(20), np.ones(20))
    assert all(every.accepts({"log_error": float(v)}) for v in x[:, 0])


@pytest.mark.slow
@given(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.floats(allow_nan=True, allow_infinity=True),
)
def test_evidence_is_always_finite(error: float, gap: float, runner: float, rev: bool, stretch: float) -> None:
    ev = evidence(error=error, gap=gap, runner_error=runner, reversed_variant=rev, stretch=stretch)
    assert set(ev) == set(EVIDENCE) and all(math.isfinite(v) for v in ev.values())
    # Clamped logarithms: [log 1e-7, log 10], whatever came in (an exact match, nothing matched, nan).
    low, high = math.log(1e-7), math.log(10.0)
    assert all(low <= ev[k] <= high for k in ("log_error", "log_gap"))
    assert ev["log_runner_ratio"] == pytest.approx(
        ev["log_error"]
        - evidence(error=runner, gap=0.0, runner_error=1.0, reversed_variant=False, stretch=1.0)["log_error"]
    )
    assert ev["reversed"] == float(rev) and ev["log_stretch"] >= 0.0  # a stretch below 1 counts as none
    # In range, the evidence is the logarithm itself, and a worse match never has less of it.
    if 1e-7 <= error <= 10.0:
        assert ev["log_error"] == pytest.approx(math.log(error))
        worse = evidence(
            error=min(2 * error, 10.0), gap=gap, runner_error=runner, reversed_variant=rev, stretch=stretch
        )
        assert worse["log_error"] >= ev["log_error"]


finite = st.floats(-1e6, 1e6, allow_nan=False)


@pytest.mark.slow
@settings(max_examples=60)
@given(
    st.lists(st.sampled_from(EVIDENCE), min_size=1, max_size=5, unique=True),
    st.data(),
)
def test_model_json_round_trip(features: list[str], data: st.DataObject) -> None:
    k = len(features)
    m = GestureModel(
        tuple(features),
        tuple(data.draw(st.lists(finite, min_size=k, max_size=k))),
        tuple(data.draw(st.lists(st.floats(1e-3, 1e3), min_size=k, max_size=k))),
        tuple(data.draw(st.lists(finite, min_size=k, max_size=k))),
        data.draw(finite),
        data.draw(st.one_of(finite, st.sampled_from([math.inf, -math.inf]))),
    )
    back = GestureModel.from_json(json.loads(json.dumps(m.to_json())), "m")
    assert back.features == m.features
    assert np.allclose(back.weights, m.weights, rtol=1e-9) and np.allclose(back.mean, m.mean, rtol=1e-9)
    assert back.cut == pytest.approx(m.cut, rel=1e-9) or back.cut == m.cut


@pytest.mark.parametrize(
    ("patch", "message"),
    [
        ({"features": ["log_error", "colour"]}, "features must be a non-empty list"),
        ({"weights": [1.0]}, "weights must be 3 finite numbers"),
        ({"scale": [1.0, 0.0, 1.0]}, "scale must be > 0"),
        ({"bias": float("nan")}, "bias must be a finite number"),
        ({"cut": "huge"}, "cut must be a finite number"),
    ],
)
def test_database_names_a_bad_acceptance_model(
    small: tuple[GestureDatabase, list],  # type: ignore[type-arg]
    tmp_path: Path,
    patch: dict,  # type: ignore[type-arg]
    message: str,
) -> None:
    db = replace(small[0], acceptance=AcceptanceModel({"square": gesture_model()}))
    data = db.to_json()
    data["acceptance"]["models"]["square"].update(patch)
    p = tmp_path / "db.json"
    p.write_text(json.dumps(data))
    with pytest.raises(DataFileError, match=message) as err:
        GestureDatabase.load(p)
    assert "acceptance.models.square" in str(err.value) and str(p) in str(err.value)


@pytest.mark.parametrize("ratio", [0, -1, "half", float("nan"), True])
def test_database_names_a_bad_ratio_test_of_its_model(
    small: tuple[GestureDatabase, list],  # type: ignore[type-arg]
    tmp_path: Path,
    ratio: object,
) -> None:
    data = replace(small[0], acceptance=AcceptanceModel({"square": gesture_model()})).to_json()
    data["acceptance"]["max_ratio"] = ratio
    p = tmp_path / "db.json"
    p.write_text(json.dumps(data))
    with pytest.raises(DataFileError, match=r"acceptance\.max_ratio must be a finite number > 0") as err:
        GestureDatabase.load(p)
    assert str(p) in str(err.value)


def test_a_models_own_ratio_test_round_trips_and_decides(small: tuple[GestureDatabase, list], tmp_path: Path) -> None:  # type: ignore[type-arg]
    # A database whose own ratio test refuses every match (max_ratio tiny), with a model that
    # accepts everything and brings a ratio test of 1 (none): the model's decides.
    db = replace(small[0], max_ratio=1e-9)
    accept_all = AcceptanceModel({g: gesture_model(cut=-math.inf) for g in db.gestures}, max_ratio=1.0)
    replace(db, acceptance=accept_all).save(tmp_path / "db.json")
    back = GestureDatabase.load(tmp_path / "db.json")
    assert back.acceptance is not None and back.acceptance.max_ratio == 1.0
    obs = simulate("square", np.random.default_rng(2)).observation
    assert Recognizer(back).recognize(obs)
    refused = Recognizer(replace(back, acceptance=replace(back.acceptance, max_ratio=None))).recognize(obs)
    assert not refused and "not clearly better" in refused.reason


def test_database_refuses_a_model_of_a_gesture_it_does_not_have(small: tuple[GestureDatabase, list]) -> None:  # type: ignore[type-arg]
    data = replace(small[0], acceptance=AcceptanceModel({"octagon": gesture_model()})).to_json()
    with pytest.raises(DataFileError, match="octagon"):
        GestureDatabase.from_json(data)


def test_database_round_trips_its_model(small: tuple[GestureDatabase, list], tmp_path: Path) -> None:  # type: ignore[type-arg]
    db = replace(
        small[0],
        acceptance=AcceptanceModel({"square": gesture_model(cut=-0.5), "triangle": gesture_model(cut=math.inf)}),
    )
    db.save(tmp_path / "db.json")
    back = GestureDatabase.load(tmp_path / "db.json")
    assert back.acceptance is not None and back.acceptance.models["triangle"].cut == math.inf
    assert back.acceptance.models["square"] == db.acceptance.models["square"]  # type: ignore[union-attr]


# --- the recogniser's walk ---------------------------------------------------------------


def test_a_refused_gesture_is_passed_over_for_the_next(small: tuple[GestureDatabase, list]) -> None:  # type: ignore[type-arg]
    db = small[0]
    obs = simulate("square", np.random.default_rng(2)).observation
    plain = Recognizer(replace(db, max_ratio=math.inf)).recognize(obs)
    assert plain.gesture == "square"
    second = sorted((e, g) for g, e in plain.scores.items() if g != "square")[0][1]
    model = AcceptanceModel({"square": gesture_model(cut=math.inf), second: gesture_model(cut=-math.inf)})
    got = Recognizer(replace(db, max_ratio=math.inf, acceptance=model)).recognize(obs)
    assert got.gesture == second and got.best == second and got.passed_over == ("square",)
    # The runner-up is the best gesture still in the running: not the one passed over.
    assert got.runner_up not in (None, "square", second) and got.runner_up_error >= got.error
    assert got.evidence["cut"] == -math.inf and set(EVIDENCE) <= set(got.evidence)
    assert got.to_json()["passed_over"] == ["square"]


def test_refused_by_every_model_names_each(small: tuple[GestureDatabase, list]) -> None:  # type: ignore[type-arg]
    db = small[0]
    obs = simulate("triangle", np.random.default_rng(3)).observation
    model = AcceptanceModel({g: gesture_model(cut=math.inf) for g in db.gestures})
    got = Recognizer(replace(db, max_ratio=math.inf, acceptance=model)).recognize(obs)
    assert not got and got.best is not None
    assert got.reason.count("refused by its acceptance model") == model.depth
    assert len(got.passed_over) == model.depth - 1


def test_an_explicit_threshold_ignores_the_model(small: tuple[GestureDatabase, list]) -> None:  # type: ignore[type-arg]
    db = replace(small[0], acceptance=AcceptanceModel({g: gesture_model(cut=math.inf) for g in small[0].gestures}))
    obs = simulate("square", np.random.default_rng(2)).observation
    got = Recognizer(db, threshold=math.inf, max_ratio=math.inf).recognize(obs)
    assert got.gesture == "square" and got.evidence == {} and got.passed_over == ()


# --- enrolment -----------------------------------------------------------------------------


def test_enrolment_lowers_a_cut_by_at_most_the_raise_limit() -> None:
    gm = replace(gesture_model(cut=0.0), scale=(0.5, 1.0, 1.0))
    model = AcceptanceModel({"square": gm, "triangle": gm, "two": gm})
    adapted, report = _adapt_cuts(model, {"square": [-0.1, 3.0], "triangle": [-100.0], "two": [-0.1, -100.0]})
    assert adapted is not None
    limit = _error_units(gm, MAX_RAISE)
    assert limit == pytest.approx(math.log(MAX_RAISE) / 0.5)  # _model weighs the error only
    # A diver just under the cut: lowered under their worst sample.
    assert adapted.models["square"].cut < -0.1 and adapted.models["square"].cut >= -limit
    # A sample no cut within the limit would accept lowers nothing: part way would not bring
    # it in, only loosen the gesture for the diver's accidental shapes.
    assert adapted.models["triangle"].cut == 0.0
    assert report["triangle"]["base"] == 0.0
    # Beside one within reach, the cut comes down for that one alone.
    assert adapted.models["two"].cut == adapted.models["square"].cut


def test_enrolment_raises_a_threshold_by_at_most_the_raise_limit() -> None:
    assert _raised(1.0, [0.5, 0.7]) == 1.0  # all accepted: unchanged
    assert _raised(1.0, [0.5, 1.2]) == pytest.approx(1.2 * MARGIN)  # the worst, with the margin
    assert _raised(1.0, [MAX_RAISE / MARGIN]) == pytest.approx(MAX_RAISE)  # just within reach
    # Out of reach, or not matched at all (inf): nothing raised for it, the others still count.
    assert _raised(1.0, [10.0 * MAX_RAISE, math.inf]) == 1.0
    assert _raised(1.0, [1.2, 10.0 * MAX_RAISE]) == pytest.approx(1.2 * MARGIN)


def test_enrolment_bounds_a_model_that_ignores_the_error_by_its_gap() -> None:
    gm = GestureModel(BASE_FEATURES, (0.0,) * 3, (1.0, 0.5, 1.0), (0.0, -2.0, 0.0), 0.0, 0.0)
    assert _error_units(gm, MAX_RAISE) == pytest.approx(2.0 / 0.5 * math.log(MAX_RAISE))
    adapted, _ = _adapt_cuts(AcceptanceModel({"square": gm}), {"square": [-1.0]})
    assert adapted is not None and adapted.models["square"].cut < -1.0


def test_enrolment_leaves_a_model_alone_when_the_diver_passes() -> None:
    model = AcceptanceModel({"square": gesture_model(cut=0.0)})
    adapted, _ = _adapt_cuts(model, {"square": [5.0, 6.0]})
    assert adapted is not None and adapted.models["square"].cut == 0.0
    assert _adapt_cuts(None, {"square": [1.0]}) == (None, {})


def test_a_worse_match_is_never_more_acceptable() -> None:
    """The error keeps a weight <= 0 even when the data would pull it positive."""
    rng = np.random.default_rng(1)
    n = 200
    gap = rng.normal(0, 1, n)
    err = gap + rng.normal(0, 0.3, n)  # collinear with the gap
    y = gap - 0.5 * err < 0.3 * rng.normal(0, 1, n)  # given the gap, more error "helps"
    x = np.column_stack([err, gap])
    unconstrained = _logistic((x - x.mean(0)) / x.std(0), y.astype(float), np.ones(n))
    assert unconstrained[0] > 0  # the data pull the error's weight positive ...
    m = fit_gesture_model(("log_error", "log_gap"), x, y, np.ones(n), np.ones(n))
    assert m.weights[0] <= 0  # ... the fit does not follow
    base = {"log_error": -6.0, "log_gap": -5.0}
    assert m.score({**base, "log_error": -4.0}) <= m.score(base)


def test_recognize_cli_says_what_was_passed_over(
    small: tuple[GestureDatabase, list],  # type: ignore[type-arg]
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    from robochat.cli import main
    from robochat.gestures import write_csv

    db = small[0]
    obs = simulate("square", np.random.default_rng(2)).observation
    plain = Recognizer(replace(db, max_ratio=math.inf)).recognize(obs)
    second = sorted((e, g) for g, e in plain.scores.items() if g != "square")[0][1]
    model = AcceptanceModel({"square": gesture_model(cut=math.inf), second: gesture_model(cut=-math.inf)})
    replace(db, max_ratio=1e9, acceptance=model).save(tmp_path / "db.json")
    write_csv(obs, tmp_path / "square.csv")
    capsys.readouterr()
    assert main(["gestures", "recognize", str(tmp_path / "square.csv"), "--db", str(tmp_path / "db.json")]) == 0
    out = capsys.readouterr().out
    assert out.startswith(second) and "passed over square, refused by the acceptance model" in out
    assert (
        main(["gestures", "recognize", str(tmp_path / "square.csv"), "--db", str(tmp_path / "db.json"), "--json"]) == 0
    )
    got = json.loads(capsys.readouterr().out)
    assert got["passed_over"] == ["square"] and got["evidence"]["cut"] is None  # -inf is not JSON


@given(
    st.floats(-720, 720),
    st.floats(-3.2, 3.2),
    st.sampled_from(VARIANTS),
    st.floats(-360, 360),
    st.booleans(),
)
def test_orientation_in_closed_form_is_the_matrix_chain(
    obs: float, theta: float, name: str, ref: float, ref_mirrored: bool
) -> None:
    """measure()'s closed form equals Rot(obs) . Rot(-theta) . V . M . Rot(-ref) (features.py)."""
    from robochat.gestures.features import measure
    from robochat.gestures.geometry import rotation
    from robochat.gestures.variants import variant

    frame = (np.diag([1.0, -1.0]) if ref_mirrored else np.eye(2)) @ rotation(-ref)
    chain = rotation(obs) @ rotation(-math.degrees(theta)) @ variant(name).spatial @ frame
    want = math.degrees(math.atan2(chain[1, 0], chain[0, 0])) % 360.0
    f = measure(obs_angle=obs, extent=(1.0, 1.0), side=None, seconds=np.zeros(2), kept=(0, 1), icp_theta=theta,
                variant_name=name, ref_angle=ref, ref_mirrored=ref_mirrored, handed=True)  # fmt: skip
    assert abs((f.orientation - want + 180.0) % 360.0 - 180.0) < 1e-6
    assert (f.handedness == "right") == (float(np.linalg.det(chain)) < 0)
