"""Random profiles, journals and gesture databases into the loaders (issue 13, Tests): each
either loads with every value finite and in range, or is the project's DataFileError naming the
file; never another exception, never a hang (a generous per-case deadline: a hang guard)."""

from __future__ import annotations

import copy
import json
import math
import re
from datetime import timedelta
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robochat._resources import data_file, shared_file
from robochat.errors import DataFileError
from robochat.gestures import GestureDatabase
from robochat.language import load_profile
from robochat.live.journal import read_journal


# Case counts sized to keep the suite fast on a shared 2-core machine.
def _fuzz(n: int) -> settings:
    return settings(
        max_examples=n, deadline=timedelta(seconds=10), suppress_health_check=[HealthCheck.function_scoped_fixture]
    )


PROFILE_TEXT = data_file("profile.toml").read_text(encoding="utf-8")
#: The ``key = value`` lines of the shipped profile, by line number: the values a fuzz case replaces.
VALUE_LINES = [i for i, line in enumerate(PROFILE_TEXT.splitlines()) if re.match(r"^\w+ = ", line)]

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**30), 10**30),
    st.sampled_from([0, -1, 1, 0.0, -0.0, 1e-300, 1e300, 2**63, 10**18]),
)


def _toml(value: Any) -> str:
    """A TOML literal for a JSON-like value (nan and inf as TOML spells them)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return "{ " + ", ".join(f"{json.dumps(k)} = {_toml(v)}" for k, v in value.items()) + " }"


toml_values = st.recursive(
    st.one_of(st.booleans(), numbers, st.text(max_size=8)),
    lambda inner: st.one_of(
        st.lists(inner, max_size=3), st.dictionaries(st.text("abc", max_size=3), inner, max_size=2)
    ),
    max_leaves=4,
)


@pytest.mark.slow
@_fuzz(300)
@given(st.lists(st.tuples(st.sampled_from(VALUE_LINES), toml_values), min_size=1, max_size=4))
def test_a_profile_with_random_values_loads_valid_or_is_a_data_file_error(tmp_path: Path, edits: list) -> None:
    lines = PROFILE_TEXT.splitlines()
    for i, value in edits:
        key = lines[i].split(" = ", 1)[0]
        lines[i] = f"{key} = {_toml(value)}"
    f = tmp_path / "p.toml"
    f.write_text("\n".join(lines) + "\n", encoding="utf-8")
    try:
        prof = load_profile(f)
    except DataFileError as err:
        assert str(f) in str(err) or f.name in str(err)
        return
    env = prof.envelope
    for name in ("max_depth", "max_speed", "max_mission_time", "vertical_speed", "turn_rate"):
        value = getattr(env, name)
        assert isinstance(value, float) and math.isfinite(value) and value > 0, (name, value)
    assert isinstance(env.max_actions, int) and env.max_actions >= 1
    assert isinstance(env.max_nesting, int) and env.max_nesting >= 1
    for spec in prof.parameters.values():
        assert all(math.isfinite(v) for v in (spec.default, spec.min, spec.max))


FIELD_NAMES = ["t", "token", "marker", "since", "observation", "seq", "params", "pose", "version", "seconds"]
RECORD_TYPES = ["session", "card", "gesture", "token", "program", "action", "estop", "resume", "gap", "end", "x"]
json_values = st.recursive(
    st.one_of(st.none(), st.booleans(), numbers, st.text(max_size=8)),
    lambda inner: st.one_of(st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=4), inner, max_size=3)),
    max_leaves=6,
)
records = st.builds(
    lambda kind, fields: {**fields, "type": kind},
    st.sampled_from(RECORD_TYPES),
    st.dictionaries(
        st.sampled_from(
            ["t", "token", "marker", "since", "observation", "seq", "params", "pose", "version", "seconds"]
        ),
        json_values,
        max_size=4,
    ),
)


@pytest.mark.slow
@_fuzz(300)
@given(st.lists(records, max_size=5))
def test_a_journal_of_random_records_reads_or_is_a_data_file_error(tmp_path: Path, recs: list) -> None:
    f = tmp_path / "j.jsonl"
    head = [{"type": "session", "version": 1}]
    f.write_text("".join(json.dumps(r) + "\n" for r in head + recs), encoding="utf-8")
    try:
        out = read_journal(f)
    except DataFileError as err:
        assert str(f) in str(err)
        return
    for rec in out[1:]:
        if rec["type"] == "session":  # a session's header carries no time
            continue
        t = rec.get("t")
        assert isinstance(t, int | float) and not isinstance(t, bool) and math.isfinite(t) and t >= 0


DB: dict[str, Any] = json.loads(shared_file("gestures", "default_db.json").read_text(encoding="utf-8"))
DB_PATHS = ["threshold", "max_ratio", "thresholds", "gestures", "handed", "decisions", "meta", "config"] + [
    f"references.0.{k}" for k in DB["references"][0]
]


@pytest.mark.slow
@_fuzz(100)
@given(st.lists(st.tuples(st.sampled_from(DB_PATHS), json_values), min_size=1, max_size=3))
def test_a_gesture_database_with_random_fields_loads_or_is_a_data_file_error(tmp_path: Path, edits: list) -> None:
    data = copy.deepcopy(DB)
    for path, value in edits:
        *head, last = path.split(".")
        node: Any = data
        for k in head:
            node = node[int(k)] if isinstance(node, list) else node[k]
        node[last] = value
    f = tmp_path / "db.json"
    f.write_text(json.dumps(data), encoding="utf-8")
    try:
        db = GestureDatabase.load(f)
    except DataFileError as err:
        assert str(f) in str(err)
        return
    assert math.isfinite(db.threshold) and db.threshold > 0
