"""The batch parser: Fig. 1, the language rules, and errors that point at the token."""

from __future__ import annotations

import pytest

from robochat.errors import RoboChatSemanticError, RoboChatSyntaxError
from robochat.language import (
    Action,
    MacroDef,
    Program,
    Repeat,
    Reset,
    RunMacro,
    Script,
    SetParam,
    check_script,
    parse,
    parse_program,
    parse_tokens,
    render_text,
)

FIG1 = "4 REPEAT 9 0 ANGLE 2 DURATION TURN_LEFT MOVE_FORWARD END EXECUTE"


def test_fig1_parses_to_the_expected_ast() -> None:
    expected = Script(
        (
            Program(
                (
                    Repeat(
                        4,
                        (
                            SetParam("ANGLE", 90.0),
                            SetParam("DURATION", 2.0),
                            Action("TURN_LEFT"),
                            Action("MOVE_FORWARD"),
                        ),
                    ),
                )
            ),
        )
    )
    assert parse(FIG1) == expected
    assert parse_tokens(FIG1.split()) == expected
    assert render_text(parse(FIG1)) == FIG1


def test_positions_are_line_column_for_text_and_index_for_streams() -> None:
    rep = parse("# patrol\n  4 REPEAT TURN_LEFT END").programs[0].body[0]
    assert isinstance(rep, Repeat)
    assert (rep.pos.line, rep.pos.column) == (2, 3)
    assert (rep.keyword_pos.line, rep.keyword_pos.column) == (2, 5)
    rep2 = parse_tokens(["4", "REPEAT", "TURN_LEFT", "END"]).programs[0].body[0]
    assert isinstance(rep2, Repeat)
    assert rep2.keyword_pos.index == 1 and rep2.keyword_pos.line is None


@pytest.mark.parametrize(
    ("text", "value"),
    [("9 0 ANGLE", 90.0), ("90 ANGLE", 90.0), ("2 POINT 5 SPEED", 2.5), ("2.5 speed", 2.5), ("0 0 7 DURATION", 7.0)],
)
def test_numbers(text: str, value: float) -> None:
    (stmt,) = parse_program(text).body
    assert isinstance(stmt, SetParam) and stmt.value == value


def test_case_comments_and_programs() -> None:
    script = parse("hover # wait\nExecute\n  reset\n  1 macro take_picture end 1 run")
    assert script == Script(
        (
            Program((Action("HOVER"),)),
            Program((Reset(), MacroDef(1, (Action("TAKE_PICTURE"),)), RunMacro(1))),
        )
    )
    assert parse("HOVER EXECUTE") == parse("HOVER")  # the last EXECUTE may be omitted
    assert parse("") == Script(())


def _syntax(text: str) -> RoboChatSyntaxError:
    with pytest.raises(RoboChatSyntaxError) as info:
        parse(text)
    return info.value


@pytest.mark.parametrize(
    ("text", "where", "needle"),
    [
        ("4 REPEAT 9 0 ANGLE TURN_LEFT EXECUTE", (1, 3), "REPEAT is never closed: expected END before EXECUTE at 1:30"),
        ("END", (1, 1), "END without a matching REPEAT or MACRO"),
        ("HOVER\n9 0 EXECUTE", (2, 5), "the number 90 must be followed by a parameter, REPEAT, MACRO or RUN"),
        ("ANGLE", (1, 1), "ANGLE must follow a number"),
        ("2 POINT 5 REPEAT HOVER END", (1, 11), "REPEAT needs a whole number"),
        ("2 POINT HOVER", (1, 9), "POINT must be followed by a digit"),
        ("POINT 5 ANGLE", (1, 1), "POINT must follow a digit"),
        ("hover jump", (1, 7), "unknown token 'jump'"),
        ("DELETE", (1, 1), "editing token"),
        ("HOVER ESTOP", (1, 7), "out of band"),
        ("1 MACRO HOVER", (1, 3), "MACRO is never closed"),
    ],
)
def test_syntax_errors_name_the_token_position_and_expectation(
    text: str, where: tuple[int, int], needle: str
) -> None:
    err = _syntax(text)
    assert needle in err.message
    assert (err.line, err.column) == where
    lines = err.context().splitlines()
    assert lines[0] == text.splitlines()[where[0] - 1]
    assert lines[1].index("^") == where[1] - 1


def test_expected_set_is_in_plain_tokens() -> None:
    err = _syntax("4 REPEAT HOVER")
    assert "END" in err.expected and "HOVER" in err.expected and "EXECUTE" not in err.expected
    err = _syntax("9 0 EXECUTE")
    assert set(err.expected) >= {"ANGLE", "REPEAT", "MACRO", "RUN", "POINT", "0"}


def _semantic(text: str) -> RoboChatSemanticError:
    with pytest.raises(RoboChatSemanticError) as info:
        check_script(parse(text), source=text)
    return info.value


@pytest.mark.parametrize(
    ("text", "where", "needle"),
    [
        ("3 RUN", (1, 3), "macro 3 is not defined"),
        ("1 MACRO 1 RUN END", (1, 11), "macro 1 runs itself"),
        ("1 MACRO HOVER END 2 MACRO 1 RUN END 1 MACRO 2 RUN END", (1, 47), "recursion: macro 1 -> 2 -> 1"),
        ("400 ANGLE", (1, 5), "ANGLE 400 deg is outside the allowed range 0 to 360 deg"),
        ("101 REPEAT HOVER END", (1, 5), "REPEAT count 101 is above the limit of 100"),
        ("2 REPEAT 1 MACRO HOVER END END", (1, 12), "macros are defined at the top level"),
    ],
)
def test_semantic_errors_point_at_the_offending_token(text: str, where: tuple[int, int], needle: str) -> None:
    err = _semantic(text)
    assert needle in err.message
    assert (err.line, err.column) == where


def test_macros_persist_across_programs_of_a_file() -> None:
    table = check_script(parse("1 MACRO HOVER END EXECUTE 1 RUN EXECUTE"))
    assert table == {1: MacroDef(1, (Action("HOVER"),))}
