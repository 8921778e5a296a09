"""``fmt`` keeps comments and blank lines; ``fmt --check`` and ``fmt --write``."""

from __future__ import annotations

import io
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robochat.cli import main
from robochat.language import format_source, parse, render, tokenize
from robochat.language.format import comments
from robochat.testing import scripts

COMMENTED = """\
# A square, commented.

4 REPEAT   # four legs
  90 angle 2 DURATION   # a quarter turn
  turn_left MOVE_FORWARD
  # nothing more in the loop
END


# no EXECUTE at the end: fmt adds it
"""


def test_fmt_keeps_comments_and_blank_lines() -> None:
    assert format_source(COMMENTED) == (
        "# A square, commented.\n"
        "\n"
        "4 REPEAT  # four legs\n"
        "  9 0 ANGLE\n"
        "  2 DURATION  # a quarter turn\n"
        "  TURN_LEFT\n"
        "  MOVE_FORWARD\n"
        "  # nothing more in the loop\n"
        "END\n"
        "EXECUTE\n"
        "\n"
        "# no EXECUTE at the end: fmt adds it\n"
    )


def test_a_comment_inside_a_number_goes_before_its_line() -> None:
    out = format_source("9 # nine\n0 ANGLE TURN_LEFT # left\n")
    assert out == "# nine\n9 0 ANGLE\nTURN_LEFT  # left\nEXECUTE\n"
    assert format_source(out) == out


def test_oneline_keeps_the_comments_on_lines_of_their_own() -> None:
    out = format_source(COMMENTED, oneline=True)
    assert out.splitlines()[-3:] == [
        "4 REPEAT 9 0 ANGLE 2 DURATION TURN_LEFT MOVE_FORWARD END EXECUTE",
        "",
        "# no EXECUTE at the end: fmt adds it",
    ]
    assert [c.text for c in comments(out)] == [c.text for c in comments(COMMENTED)]
    assert format_source(out, oneline=True) == out


def test_examples_keep_their_comments(repo_root: Path) -> None:
    for path in sorted((repo_root / "examples").glob("*.rc")):
        src = path.read_text()
        out = format_source(src)
        assert [c.text for c in comments(out)] == [c.text for c in comments(src)], path
        assert parse(out) == parse(src) and format_source(out) == out


_TEXT = st.text(alphabet="abcxyz ABC 0189 #.,:;!?-_()'", max_size=16).map(str.rstrip)


@st.composite
def _sources(draw: st.DrawFn) -> str:
    """A valid file laid out badly: any case, numbers written whole or with leading zeros,
    random line breaks and blank lines, comments alone and after code, EXECUTE maybe left out."""
    words = list(render(draw(scripts(max_programs=2))))
    if words and draw(st.booleans()):
        words.pop()  # the last EXECUTE is optional in a file
    parts: list[str] = []
    i = 0
    while i < len(words):
        j = i
        while j < len(words) and (words[j].isdigit() or words[j] == "POINT"):
            j += 1
        if j > i:
            run = words[i:j]
            if draw(st.booleans()):
                run = ["0", *run]
            if "POINT" in run and draw(st.booleans()):
                run = [*run, "0"]
            if draw(st.booleans()):
                run = ["".join("." if w == "POINT" else w for w in run)]
            parts.extend(run)
            i = j
        else:
            parts.append(draw(st.sampled_from([str.upper, str.lower, str.title]))(words[i]))
            i += 1
    seps = st.one_of(
        st.sampled_from([" ", "  ", "\t", "\n", "\n\n", "\n   \n\n"]),
        _TEXT.map(lambda t: f"  #{t}\n"),
        _TEXT.map(lambda t: f"#{t}\n"),
        _TEXT.map(lambda t: f"\n# {t}\n"),
        _TEXT.map(lambda t: f"\n\n  #{t}\n\n"),
    )
    out = draw(st.sampled_from(["", "\n", "# head\n\n"]))
    for p in parts:
        out += p + draw(seps)
    return out + draw(st.sampled_from(["", "\n", "# tail\n", "\n\n# tail\n\n"]))


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_sources())
def test_fmt_is_idempotent_and_keeps_tokens_and_comments(src: str) -> None:
    out = format_source(src)
    assert format_source(out) == out
    assert tuple(t.word for t in tokenize(out)) == render(parse(src))
    assert parse(out) == parse(src)
    assert [c.text for c in comments(out)] == [c.text for c in comments(src)]
    lines = out.splitlines()
    assert all(line == line.rstrip() for line in lines)
    assert "\n\n\n" not in out and not out.startswith("\n")
    one = format_source(src, oneline=True)
    assert format_source(one, oneline=True) == one and parse(one) == parse(src)
    assert [c.text for c in comments(one)] == [c.text for c in comments(src)]


def test_fmt_check_and_write(tmp_path: Path, capsys) -> None:
    ugly, neat = tmp_path / "ugly.rc", tmp_path / "neat.rc"
    ugly.write_text(COMMENTED)
    ugly.chmod(0o640)
    neat.write_text(format_source(COMMENTED))
    assert main(["fmt", "--check", str(neat)]) == 0
    assert capsys.readouterr().out == ""
    assert main(["fmt", "--check", str(neat), str(ugly)]) == 1
    assert capsys.readouterr().out == f"{ugly}: not in canonical form (robochat fmt --write {ugly})\n"
    assert main(["fmt", "--write", str(neat), str(ugly)]) == 0
    assert capsys.readouterr().out == f"{ugly}: formatted\n"
    assert ugly.read_text() == neat.read_text() and (ugly.stat().st_mode & 0o777) == 0o640
    assert sorted(os.listdir(tmp_path)) == ["neat.rc", "ugly.rc"]  # no temporary file left
    assert main(["fmt", "--check", str(ugly)]) == 0


def test_fmt_errors_and_exit_codes(tmp_path: Path, monkeypatch, capsys) -> None:
    bad = tmp_path / "bad.rc"
    bad.write_text("4 REPEAT HOVER\n")
    before = bad.read_text()
    assert main(["fmt", "--write", str(bad)]) == 1
    assert "never closed" in capsys.readouterr().err and bad.read_text() == before
    assert main(["fmt", "--check", str(bad), str(tmp_path / "none.rc")]) == 2
    assert main(["fmt", str(bad), str(bad)]) == 2  # printing takes one file
    assert main(["fmt", "--write", "-"]) == 2
    assert main(["fmt", "--check", "--write", str(bad)]) == 2
    capsys.readouterr()
    monkeypatch.setattr("sys.stdin", io.StringIO("hover # stay\n"))
    assert main(["fmt", "-"]) == 0
    assert capsys.readouterr().out == "HOVER  # stay\nEXECUTE\n"


@pytest.mark.parametrize("flag", ["--check", "--write"])
def test_fmt_check_and_write_need_a_file(flag: str) -> None:
    assert main(["fmt", flag]) == 2
