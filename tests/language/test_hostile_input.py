"""Hostile programs (issue 13 items 1, 5 and 6): refused with the project's positioned errors,
quickly, never a traceback; tokens are ASCII."""

from __future__ import annotations

import pytest

from robochat.errors import EnvelopeError, PositionalError, RoboChatSyntaxError
from robochat.language import Composer, check_program, parse, parse_program, parse_tokens
from robochat.language.checker import MAX_DIGITS
from robochat.language.nodes import Action, Program, Repeat


def test_nesting_is_refused_when_parsed_even_inside_a_zero_repeat() -> None:
    text = "0 REPEAT " + "1 REPEAT " * 8 + "STOP " + "END " * 9
    with pytest.raises(EnvelopeError) as info:
        parse(text)
    err = info.value
    assert err.limit == "max_nesting" and err.value == 9 and err.token == "REPEAT"
    assert (err.line, err.column) == (1, len("0 REPEAT " + "1 REPEAT " * 7) + 3)


@pytest.mark.slow
@pytest.mark.parametrize("depth", [330, 5000])
def test_deep_nesting_is_a_positioned_error_not_a_recursion_error(depth: int) -> None:
    text = "1 REPEAT " * depth + "STOP" + " END" * depth
    with pytest.raises(EnvelopeError) as info:
        parse(text)
    assert info.value.column is not None and "max_nesting" in str(info.value)
    with pytest.raises(EnvelopeError):
        parse_tokens(text.split())


def test_the_checker_refuses_nesting_built_as_a_tree() -> None:
    body: tuple = (Action("STOP"),)
    for _ in range(9):
        body = (Repeat(0, body),)
    with pytest.raises(EnvelopeError):
        check_program(Program(body))


@pytest.mark.parametrize("digits", [16, 309, 4301, 5000])
def test_a_number_with_too_many_digits_is_refused_at_the_first_digit_too_many(digits: int) -> None:
    text = "5" * digits + " REPEAT STOP END"
    with pytest.raises(RoboChatSyntaxError) as info:
        parse(text)
    assert info.value.column == MAX_DIGITS + 1 and f"at most {MAX_DIGITS} digits" in str(info.value)
    with pytest.raises(RoboChatSyntaxError) as info:
        parse_tokens(["5"] * digits + ["REPEAT", "STOP", "END"])
    assert info.value.index == MAX_DIGITS
    assert parse_program("0" * (MAX_DIGITS - 2) + "90 ANGLE").body[0].value == 90.0  # 15 digits are fine


def test_a_long_fraction_is_refused_too() -> None:
    with pytest.raises(RoboChatSyntaxError):
        parse("0." + "1" * 400 + " SPEED")


@pytest.mark.slow
def test_the_composer_rejects_the_digit_too_many_and_never_raises() -> None:
    c = Composer()
    fbs = [c.feed("5") for _ in range(5000)] + [c.feed("REPEAT")]
    assert all(fb.accepted for fb in fbs[:MAX_DIGITS])
    assert not any(fb.accepted for fb in fbs[MAX_DIGITS:-1])
    assert fbs[MAX_DIGITS].error is not None and fbs[MAX_DIGITS].error.index == MAX_DIGITS
    assert not fbs[-1].accepted and "max_repeat" in fbs[-1].reason  # 15 fives is a number, too many repeats
    c = Composer()
    for w in ["1", "REPEAT"] * 8:
        assert c.feed(w).accepted
    assert c.feed("1").accepted
    fb = c.feed("REPEAT")
    assert not fb.accepted and "max_nesting" in fb.reason


@pytest.mark.parametrize(
    "word", ["²", "٩", "९", "９", "９０", "TAKE_PıCTURE", "ſPEED", "MOVE_FORWARD\u0307", "ＨＯＶＥＲ"]
)
def test_only_ascii_digits_are_digits_and_only_ascii_letters_fold(word: str) -> None:
    with pytest.raises(RoboChatSyntaxError) as info:
        parse(f"{word} TAKE_PICTURE")
    assert info.value.column == 1 and "unknown token" in info.value.message
    with pytest.raises(RoboChatSyntaxError) as info:
        parse_tokens([word])
    assert "unknown token" in info.value.message
    c = Composer()
    fb = c.feed(word)
    assert not fb.accepted and c.pending == ()
    fb = c.feed("9")
    assert fb.accepted
    assert not c.feed(word).accepted  # "9²" is not 9 followed by a digit


def test_ascii_case_folding_still_works() -> None:
    assert parse_program("take_picture 9 0 angle Turn_Left") == parse_program("TAKE_PICTURE 90 ANGLE TURN_LEFT")


def test_a_utf8_byte_order_mark_is_ignored(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from robochat.cli import main

    assert parse("\ufeffTAKE_PICTURE") == parse("TAKE_PICTURE")
    f = tmp_path / "bom.rc"
    f.write_bytes("\ufeff4 REPEAT TAKE_PICTURE END\n".encode())
    assert main(["check", str(f)]) == 0


@pytest.mark.parametrize(
    "text",
    ["1 REPEAT " * 400, "9" * 400 + " SPEED", "² REPEAT", "1" * 5000 + " RUN", "0." + "0" * 5000 + "1 SPEED"],
)
def test_cli_check_gives_a_positioned_error_never_a_traceback(text: str, tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    from robochat.cli import main

    f = tmp_path / "bad.rc"
    f.write_text(text)
    assert main(["check", str(f)]) == 1
    out = capsys.readouterr()
    assert "Traceback" not in out.err and f"{f}:1:" in out.out + out.err


def test_every_error_here_is_positioned() -> None:
    for text in ["1 REPEAT " * 9, "5" * 20 + " SPEED", "²"]:
        with pytest.raises(PositionalError) as info:
            parse(text)
        assert info.value.line == 1 and info.value.column is not None
