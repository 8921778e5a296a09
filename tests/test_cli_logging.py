"""Logging like a library: -v/-q/--log-file anywhere on the line; one progress display (tqdm)."""

from __future__ import annotations

import importlib
import io
import logging
import re
from pathlib import Path

import pytest

from robochat._progress import FrameProgress, elapsed, progress_bar
from robochat.cli import _build_parser, main

FIG1 = "4 REPEAT 9 0 ANGLE 2 DURATION TURN_LEFT MOVE_FORWARD END EXECUTE\n"
PACKAGE = Path(__file__).resolve().parents[1] / "robochat"


@pytest.fixture
def square(tmp_path: Path) -> Path:
    p = tmp_path / "square.rc"
    p.write_text(FIG1)
    return p


@pytest.mark.parametrize(
    "argv",
    [
        ["-vv", "--log-file", "L", "-q", "check", "F"],
        ["check", "F", "-vv", "--log-file", "L", "-q"],
        ["-v", "check", "-vv", "F", "--log-file", "L", "--quiet"],  # after the command wins
        ["--verbose", "--verbose", "--log-file=L", "check", "-q", "F"],
    ],
)
def test_global_options_before_or_after_the_command(argv: list[str]) -> None:
    args = _build_parser().parse_args(argv)
    assert (args.verbose, args.quiet, args.log_file, args.files) == (2, True, "L", ["F"])


def test_every_command_takes_the_global_options() -> None:
    parser = _build_parser()
    for argv in (["run", "F"], ["watch", "0"], ["demo"], ["gestures", "eval", "D"], ["gestures", "import",
                 "dollar-xml", "S", "O"], ["tokens"], ["markers", "I"], ["cards", "--out", "c.pdf"]):  # fmt: skip
        args = parser.parse_args([*argv, "-v", "-q", "--log-file", "L"])
        assert (args.verbose, args.quiet, args.log_file) == (1, True, "L"), argv
        args = parser.parse_args(argv)
        assert (args.verbose, args.quiet, args.log_file) == (0, False, None), argv


def test_quiet_before_the_command_quiets_run(square: Path, capsys) -> None:
    assert main(["run", str(square)]) == 0
    assert "TURN_LEFT" in capsys.readouterr().out
    for argv in (["-q", "run", str(square)], ["run", str(square), "-q"]):
        assert main(argv) == 0
        out = capsys.readouterr().out
        assert "TURN_LEFT" not in out and "program 1 finished" in out, argv


def test_verbose_and_log_file(square: Path, tmp_path: Path, capsys) -> None:
    log = tmp_path / "robochat.log"
    assert main(["check", str(square)]) == 0
    assert "planned" not in capsys.readouterr().err  # warnings only by default
    assert main(["-v", "check", str(square)]) == 0
    planned = f"INFO robochat.interpreter.script: {square}: program 1 planned: 8 actions, 16.00 s"
    assert planned in capsys.readouterr().err
    assert main(["run", str(square), "--json", "-q", "--log-file", str(log)]) == 0
    cap = capsys.readouterr()
    assert cap.err == ""
    text = log.read_text()
    finished = r"^\d{4}-\d\d-\d\d .* INFO robochat.cli.interpreter: 16.00 s  program 1 finished"
    assert re.search(finished, text, re.M), text
    assert main(["check", str(square), "--log-file", str(tmp_path / "no" / "dir" / "x.log")]) == 2
    assert "cannot open the log file" in capsys.readouterr().err
    # the CLI takes its handlers off again: the library is left as it was
    assert logging.getLogger("robochat").handlers == [] and logging.getLogger("robochat").level == logging.NOTSET


def test_the_library_never_configures_logging() -> None:
    root = list(logging.getLogger().handlers)
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE)
        if rel.parts[0] == "cli":
            continue
        text = path.read_text(encoding="utf-8")
        assert not re.search(r"basicConfig\(|addHandler\(|\.setLevel\(|dictConfig\(|fileConfig\(", text), rel
        if rel.name != "__main__.py":
            importlib.import_module("robochat." + ".".join(rel.with_suffix("").parts).removesuffix(".__init__"))
    assert logging.getLogger("robochat").handlers == [] and logging.getLogger().handlers == root


def test_progress_is_silent_off_a_terminal_and_drawn_when_asked() -> None:
    off, on = io.StringIO(), io.StringIO()
    bar = progress_bar(3, "work", file=off)  # a StringIO is not a terminal
    bar.update(3)
    bar.close()
    assert off.getvalue() == ""
    frames = FrameProgress("watch", enabled=True, file=on)
    for i in range(1, 11):
        frames(i, 10, i / 15)
    frames.close()
    assert "watch" in on.getvalue() and "10/10" in on.getvalue() and "s of source" in on.getvalue()
    timer = io.StringIO()
    with elapsed("training", enabled=True, file=timer):
        pass
    assert "training: 00:00" in timer.getvalue()


@pytest.mark.slow
def test_commands_print_no_progress_when_not_on_a_terminal(tmp_path: Path, capsys) -> None:
    from robochat.gestures.sim.simulate import generate_dataset

    generate_dataset(tmp_path / "data", users=2, samples_per_gesture=1, noise_per_user=0, seed=3)
    db = tmp_path / "db.json"
    assert main(["gestures", "train", str(tmp_path / "data"), "--out", str(db)]) == 0
    assert main(["gestures", "eval", "--db", str(db), str(tmp_path / "data")]) == 0
    err = capsys.readouterr().err
    assert "it/s" not in err and "training on" not in err and "eval" not in err
    assert main(["gestures", "eval", "--db", str(db), str(tmp_path / "data"), "--progress"]) == 0
    assert "12/12" in capsys.readouterr().err
