"""Properties of the language front end, found with hypothesis."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from robochat.errors import PositionalError, RoboChatError
from robochat.language import Composer, Program, check_script, parse, parse_tokens, render, render_pretty, render_text
from robochat.testing import programs, scripts, words

word_lists = st.lists(words(), max_size=25)


@pytest.mark.slow
@given(scripts())
def test_render_parse_round_trip(script) -> None:  # type: ignore[no-untyped-def]
    assert parse_tokens(render(script)) == script
    assert parse(render_text(script)) == script
    assert parse(render_pretty(script)) == script
    check_script(script)  # generated scripts are valid


@pytest.mark.slow
@given(st.lists(st.one_of(words(editing=True), st.text(max_size=6)), max_size=25))
def test_any_token_sequence_raises_only_robochat_errors_pointing_inside(seq: list[str]) -> None:
    seq = [w for w in seq if w.strip() and not any(c.isspace() for c in w)]
    try:
        check_script(parse_tokens(seq), tokens=seq)
    except PositionalError as err:
        assert 0 <= err.index <= len(seq)
        assert err.context()  # always shows where
    except RoboChatError:
        raise AssertionError("batch errors on tokens are always positional") from None


@given(st.lists(st.one_of(words(), st.sampled_from(["1 2", "#", "x y", "2.5", "07"])), max_size=20))
def test_text_errors_point_inside_the_text(parts: list[str]) -> None:
    text = " ".join(parts)
    try:
        check_script(parse(text), source=text)
    except PositionalError as err:
        lines = text.splitlines() or [""]
        assert err.line is not None and 1 <= err.line <= len(lines)
        assert err.column is not None and 1 <= err.column <= len(lines[err.line - 1]) + 2


def _batch_ok(seq: list[str]) -> bool:
    try:
        check_script(parse_tokens(seq))
    except RoboChatError:
        return False
    return True


@given(word_lists)
def test_composer_accepts_exactly_what_the_batch_parser_accepts(seq: list[str]) -> None:
    seq = seq + ["EXECUTE"]
    composer = Composer()
    first_rejected = next((i for i, w in enumerate(seq) if not composer.feed(w).accepted), None)
    assert (first_rejected is None) == _batch_ok(seq)
    if first_rejected is not None:  # every token before the rejected one fits some valid program
        assert composer.pending == tuple(_pending_after(seq[:first_rejected]))


def _pending_after(prefix: list[str]) -> list[str]:
    out: list[str] = []
    for w in prefix:
        out = [] if w == "EXECUTE" else [*out, w]
    return out


@pytest.mark.slow
@given(scripts())
def test_composer_accepts_every_valid_script_token_by_token(script) -> None:  # type: ignore[no-untyped-def]
    composer = Composer()
    got = []
    for w in render(script):
        fb = composer.feed(w)
        assert fb.accepted, fb.reason
        if fb.program is not None:
            got.append(fb.program)
    assert tuple(got) == script.programs


def _state(c: Composer) -> tuple[object, ...]:
    return (c.pending, c.expected(), dict(c.macros))


@pytest.mark.slow
@given(word_lists, words())
def test_delete_after_any_accepted_token_restores_the_previous_state(prefix: list[str], extra: str) -> None:
    composer = Composer()
    for w in prefix:
        composer.feed(w)
    before = _state(composer)
    fb = composer.feed(extra)
    if fb.accepted and fb.program is None:
        assert composer.feed("DELETE").accepted
    assert _state(composer) == before or fb.program is not None


@pytest.mark.slow
@given(st.lists(st.one_of(words(), st.just("DELETE")), max_size=30))
def test_the_program_handed_back_is_the_pending_tokens_whatever_was_deleted(seq: list[str]) -> None:
    composer = Composer()
    for w in seq:
        composer.feed(w)
    pending = composer.pending
    fb = composer.feed("EXECUTE")
    if fb.accepted:
        assert fb.program is not None
        assert fb.program == (parse_tokens(pending).programs or (Program(()),))[0]


@given(word_lists, words())
def test_a_rejected_token_changes_nothing(prefix: list[str], extra: str) -> None:
    composer = Composer()
    for w in prefix:
        composer.feed(w)
    before = _state(composer)
    fb = composer.feed(extra)
    if not fb.accepted:
        assert _state(composer) == before
        assert fb.reason and fb.error is not None


@pytest.mark.slow
@given(programs(), st.data())
def test_a_token_taken_back_with_delete_leaves_no_trace(program, data) -> None:  # type: ignore[no-untyped-def]
    words_in = list(render(program))
    for _ in range(data.draw(st.integers(1, 4))):
        at = data.draw(st.integers(0, len(words_in) - 1))
        words_in[at:at] = [data.draw(words()), "DELETE"]
    composer = Composer()
    fed = [composer.feed(w) for w in words_in]
    # A rejected stray token is followed by a DELETE that removes the token before it, so only
    # check sequences whose every token fitted.
    if all(fb.accepted for fb in fed):
        assert fed[-1].program == program
