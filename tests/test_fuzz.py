"""Hostile input in bulk (issue 13, tests): over 10^4 hypothesis cases per run into the parser,
the composer, the planner and the loaders. Each asserts that only the project's own errors come
out, that program errors are positioned, and (the per-case deadline) that no case takes long.

The cases are cheap by design (short streams, small programs, small files) so that the suite
adds well under a minute.
"""

from __future__ import annotations

import copy
import json
import math
import tomllib
from datetime import timedelta
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robochat._resources import data_file
from robochat.errors import DataFileError, EnvelopeError, InputError, PositionalError
from robochat.gestures import GestureDatabase
from robochat.interpreter import plan_program
from robochat.language import Composer, check_script, default_profile, parse, parse_tokens, render
from robochat.language.profile import _from_dict
from robochat.live.journal import read_journal
from robochat.testing import programs

DEADLINE = timedelta(milliseconds=1500)  # generous on a loaded 2-core machine; a hang is minutes


def fast(n: int) -> settings:
    """``n`` cases, each within the deadline. The counts below add up to 10,900."""
    return settings(
        max_examples=n,
        deadline=DEADLINE,
        database=None,  # nothing to replay between runs: every run draws afresh
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
    )


PROFILE = default_profile()

# Words a stream may hold: the vocabulary, near misses, and the hostile ones of issue 13.
HOSTILE = ["²", "٩", "९", "９", "TAKE_PıCTURE", "ſPEED", "\ufeff", "9" * 20, "1.5", "0.", "", " ", "#", "END END"]
WORDS = st.one_of(
    st.sampled_from(PROFILE.vocabulary()),
    st.sampled_from(HOSTILE),
    st.text(min_size=0, max_size=4),
)
STREAMS = st.lists(WORDS, max_size=30)


def _positioned_stream(err: PositionalError, n: int) -> None:
    assert 0 <= err.index <= n, (err.index, n)
    assert err.where() and err.message


def _positioned_text(err: PositionalError, text: str) -> None:
    assert err.line is not None and err.column is not None and err.line >= 1 and err.column >= 1
    assert err.describe()


@pytest.mark.slow
@fast(2500)
@given(STREAMS)
def test_random_token_streams_into_the_parser(words: list[str]) -> None:
    try:
        parse_tokens(words)
    except PositionalError as err:
        _positioned_stream(err, len(words))


@pytest.mark.slow
@fast(2000)
@given(STREAMS)
def test_random_text_into_the_parser_and_checker(words: list[str]) -> None:
    text = " ".join(words)
    try:
        script = parse(text)
        check_script(script, source=text)
    except PositionalError as err:
        _positioned_text(err, text)


@pytest.mark.slow
@fast(1000)
@given(st.lists(WORDS, max_size=20))
def test_the_composer_never_raises_and_positions_every_rejection(words: list[str]) -> None:
    c = Composer()
    for w in words:
        before = len(c.pending)
        fb = c.feed(w)
        if not fb.accepted and fb.error is not None and isinstance(fb.error, PositionalError):
            assert fb.error.index == before
        if not fb.accepted:
            assert len(c.pending) == before  # a rejected token changes nothing


def _mutate(draw: st.DrawFn, tokens: list[str]) -> list[str]:
    out = list(tokens)
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.integers(0, 3))
        at = draw(st.integers(0, len(out)))
        word = draw(WORDS)
        if op == 0:
            out.insert(at, word)
        elif op == 1 and out:
            del out[min(at, len(out) - 1)]
        elif op == 2 and out:
            out[min(at, len(out) - 1)] = word
        else:  # nest: wrap a slice in REPEAT ... END
            out[at:at] = [str(draw(st.integers(0, 9))), "REPEAT"] * draw(st.integers(1, 12))
    return out


@pytest.mark.slow
@fast(900)
@given(st.data())
def test_mutated_valid_programs_into_parser_checker_and_planner(data: st.DataObject) -> None:
    program = data.draw(programs(max_repeat=2, max_len=3))
    tokens = _mutate(data.draw, list(render(program)))
    try:
        script = parse_tokens(tokens)
        macros = check_script(script)
        macros = {}
        for p in script.programs:
            plan = plan_program(p, macros=macros)
            macros = dict(plan.macros_after)
    except PositionalError as err:
        _positioned_stream(err, len(tokens))


@pytest.mark.slow
@fast(300)
@given(programs(max_repeat=3, max_len=5), st.integers(1, 60), st.integers(1, 8))
def test_the_planner_under_small_envelopes(program: Any, max_actions: int, max_nesting: int) -> None:
    from dataclasses import replace

    prof = replace(PROFILE, envelope=replace(PROFILE.envelope, max_actions=max_actions, max_nesting=max_nesting))
    try:
        plan = plan_program(program, profile=prof)
    except EnvelopeError as err:
        assert err.limit and math.isfinite(float(err.value))
        return
    except PositionalError:
        return
    assert len(plan) <= max_actions


# -- loaders --------------------------------------------------------------------------------
SHIPPED_PROFILE = tomllib.loads(data_file("profile.toml").read_text(encoding="utf-8"))
VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**20), 10**20),
    st.booleans(),
    st.text(max_size=5),
    st.lists(st.integers(), max_size=2),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
    st.none(),
)


def _paths(data: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix] if prefix else []
    if isinstance(data, dict):
        for k, v in data.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data[:4]):
            out += _paths(v, (*prefix, i))
    return out


def _replace(data: Any, path: tuple[Any, ...], value: Any) -> Any:
    data = copy.deepcopy(data)
    node = data
    for k in path[:-1]:
        node = node[k]
    if value is None and isinstance(node, dict):
        node.pop(path[-1], None)
    else:
        node[path[-1]] = value
    return data


def _changed(data: Any, changes: list[tuple[tuple[Any, ...], Any]]) -> Any:
    """``data`` with each change applied where its path still exists."""
    for path, value in changes:
        try:
            data = _replace(data, path, value)
        except (KeyError, IndexError, TypeError):
            continue
    return data


PROFILE_PATHS = _paths(SHIPPED_PROFILE)


@pytest.mark.slow
@fast(1800)
@given(st.lists(st.tuples(st.sampled_from(PROFILE_PATHS), VALUES), min_size=1, max_size=3))
def test_random_profiles_load_or_are_refused_with_a_data_file_error(changes: list) -> None:  # type: ignore[type-arg]
    data = _changed(SHIPPED_PROFILE, changes)
    try:
        prof = _from_dict(data, "random.toml")
    except DataFileError as err:
        assert "random.toml" in str(err)
        return
    env = prof.envelope
    for name in ("max_depth", "max_speed", "max_mission_time", "vertical_speed", "turn_rate"):
        value = getattr(env, name)
        assert isinstance(value, float) and math.isfinite(value) and value >= 0
    assert env.vertical_speed > 0 and env.turn_rate > 0
    assert isinstance(env.max_actions, int) and env.max_actions >= 1
    for spec in prof.parameters.values():
        assert all(math.isfinite(v) for v in (spec.min, spec.default, spec.max))


SMALL_DB: dict[str, Any] = {
    "schema": "robochat.gestures/1",
    "config": {"method": "fast"},
    "threshold": 0.003,
    "thresholds": {"b": 0.001},
    "max_ratio": 0.5,
    "gestures": ["a", "b"],
    "handed": ["a"],
    "references": [
        {"gesture": "a", "source": "x", "variants": ["identity"], "frame_angle": 1.0, "frame_mirrored": False,
         "points": [[0.0, 0.0, 0.0], [1.0, 0.0, 0.5], [1.0, 1.0, 1.0]]},
        {"gesture": "b", "points": [[0.0, 1.0, 0.0], [0.5, 0.0, 0.5], [1.0, 1.0, 1.0]]},
    ],
    "decisions": [{"gesture": "a", "variant": "mirror", "other": "b", "error": 0.1, "own": None, "action": "disabled"}],
    "acceptance": {"depth": 2, "models": {"a": {
        "features": ["log_error", "log_gap"], "mean": [-6.0, -5.0], "scale": [1.0, 0.5], "weights": [-1.0, -0.5],
        "bias": 0.2, "cut": "-inf"}}},
    "meta": {},
}  # fmt: skip
DB_PATHS = _paths(SMALL_DB)


@pytest.mark.slow
@fast(1200)
@given(st.lists(st.tuples(st.sampled_from(DB_PATHS), VALUES), min_size=1, max_size=3), st.booleans())
def test_random_databases_load_or_are_refused_with_a_data_file_error(changes: list, scale: bool) -> None:  # type: ignore[type-arg]
    data: Any = _changed(SMALL_DB, changes)
    if scale and isinstance(data.get("references"), list) and data["references"]:
        ref = data["references"][0]
        if isinstance(ref, dict) and isinstance(ref.get("points"), list):
            ref["points"] = [[v * 1e300 if isinstance(v, float) else v for v in row] if isinstance(row, list) else row
                             for row in ref["points"]]  # fmt: skip
    try:
        db = GestureDatabase.from_json(data, name="random.json")
    except DataFileError as err:
        assert "random.json" in str(err)
        return
    assert math.isfinite(db.threshold) and db.threshold > 0
    assert all(math.isfinite(v) and v > 0 for v in db.thresholds.values())
    for r in db.references:
        assert abs(r.points).max() <= 1e6
    for m in db.acceptance.models.values() if db.acceptance else ():
        assert all(math.isfinite(v) for v in (*m.mean, *m.weights, m.bias)) and all(v > 0 for v in m.scale)
        assert m.features and len(m.features) == len(m.mean) == len(m.scale) == len(m.weights)


JOURNAL = [
    {"type": "session", "version": 1, "source": "v.avi", "fps": 30.0, "hold": 0.3},
    {"type": "card", "t": 1.0, "token": "HOVER", "marker": 3, "since": 0.7},
    {"type": "gesture", "t": 2.0, "t_start": 1.5, "gesture": "two", "tokens": ["2"], "reason": "", "recognition": {},
     "observation": {"points": [[1.5, 1, 10.0, 20.0], [1.6, 2, 11.0, 21.0]], "side": {"1": 30.0}}},
    {"type": "token", "t": 2.0, "token": "2", "source": "gesture", "accepted": True, "reason": "", "expected": [],
     "pending": ["2"]},
    {"type": "end", "t": 3.0, "frames": 90},
]  # fmt: skip
JOURNAL_PATHS = [p for p in _paths(JOURNAL) if len(p) > 1 and p[1] != "type"]


@pytest.mark.slow
@fast(1200)
@given(st.lists(st.tuples(st.sampled_from(JOURNAL_PATHS), VALUES), min_size=1, max_size=3))
def test_random_journal_records_read_or_are_refused_at_their_line(tmp_path_factory: Any, changes: list) -> None:  # type: ignore[type-arg]
    records: Any = _changed(JOURNAL, changes)
    f: Path = tmp_path_factory.getbasetemp() / "fuzz.jsonl"
    try:
        f.write_text("".join(json.dumps(r) + "\n" for r in records))
    except ValueError:
        return
    try:
        out = read_journal(f)
    except DataFileError as err:
        assert err.line is not None and 1 <= err.line <= len(records)
        return
    except InputError:
        return
    for rec in out[1:]:
        assert isinstance(rec["t"], int | float) and math.isfinite(rec["t"]) and rec["t"] >= 0
