"""The checker's findings are values (kind, token, position, facts); the message is rendered from them."""

from __future__ import annotations

import pytest

from robochat.errors import RoboChatSemanticError
from robochat.language import Composer, check_program, parse_program
from robochat.language.checker import Finding, FindingKind


@pytest.mark.parametrize(
    ("source", "kind", "token", "position", "facts"),
    [
        ("3 RUN", FindingKind.MACRO_UNDEFINED, "RUN", 1, {"number": 3, "defined": ()}),
        ("1000 REPEAT HOVER END", FindingKind.REPEAT_TOO_MANY, "REPEAT", 4, {"count": 1000}),
        ("1 MACRO 1 RUN END", FindingKind.MACRO_RUNS_ITSELF, "RUN", 3, {"number": 1}),
    ],
)
def test_the_checker_raises_a_structured_finding(
    source: str, kind: FindingKind, token: str, position: int, facts: dict[str, object]
) -> None:
    with pytest.raises(RoboChatSemanticError) as info:
        check_program(parse_program(source))
    found = info.value.finding
    assert isinstance(found, Finding)
    assert (found.kind, found.token, found.position) == (kind, token, position)
    assert {k: found.fact(k) for k in facts} == facts
    assert info.value.message == found.message == str(found)


def test_the_composer_hands_the_finding_over_with_the_refusal() -> None:
    composer = Composer()
    assert composer.feed("3")
    fb = composer.feed("RUN")
    assert not fb and fb.finding is not None
    assert fb.finding.kind is FindingKind.MACRO_UNDEFINED and fb.finding.fact("number") == 3
    assert (fb.finding.token, fb.finding.position) == ("RUN", 1)
    assert fb.reason == fb.finding.message == "macro 3 is not defined (defined macros: none)"


def test_every_kind_renders_its_message_from_its_facts() -> None:
    facts = {
        FindingKind.TOO_MANY_DIGITS: {"limit": 15, "digits": 16},
        FindingKind.NESTED_TOO_DEEP: {"depth": 9, "limit": 8},
        FindingKind.OUT_OF_RANGE: {"param": "ANGLE", "value": 400.0, "unit": " deg", "min": 0.0, "max": 360.0},
        FindingKind.REPEAT_TOO_MANY: {"count": 20, "limit": 10},
        FindingKind.MACRO_NOT_AT_TOP: {"number": 2, "inside": "a REPEAT"},
        FindingKind.MACRO_RUNS_ITSELF: {"number": 2},
        FindingKind.MACRO_UNDEFINED: {"number": 2, "defined": (), "known": "none"},
        FindingKind.MACRO_RECURSION: {"number": 2, "path": (2, 1), "chain": "1 -> 2 -> 1"},
        FindingKind.UNKNOWN_PARAMETER: {"param": "SPIN"},
        FindingKind.UNKNOWN_ACTION: {"name": "FLY", "profile": "aqua"},
    }
    assert set(facts) == set(FindingKind)
    for kind, f in facts.items():
        message = Finding.of(kind, **f).message
        assert message and "{" not in message
        assert all(str(v) in message for k, v in f.items() if k in ("number", "param", "name", "count"))
