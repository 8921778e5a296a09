"""Docs that run: every TOML, shell and Python snippet of README.md and docs/ is checked.

The fenced code blocks are found by their language, in every page (new pages and new
snippets are covered as they are written):

* ``toml``: parsed; a profile (or a fragment of one: ``[actions.*]``, ``[backend.*]`` ...) is
  loaded by the profile loader, a fragment merged into a shipped profile as the docs tell
  users to do; a deck by the deck loader; a gesture vocabulary by the vocabulary loader.
* ``sh``/``bash``/``console``: each ``robochat ...`` command is parsed by the real command
  line parser (the subcommand and every flag must exist, values must be valid); in an
  untagged block that starts with a command (a synopsis: ``[--db DB]``, ``DIR``), the
  subcommands and flags must exist; ``check``, ``plan``, ``tokens`` and ``fmt`` commands whose
  files are in the checkout (``examples/square.rc``) are run, and must exit 0; ``pip
  install`` lines may only name extras that pyproject.toml declares; ``python -m robochat...``
  modules and ``python FILE`` scripts must exist.
* ``python``: run in a fresh interpreter in a temporary folder holding ``examples/``, a
  recorded gesture (``drawing.csv``), a diver's recordings (``my_dives/``) and a short rendered
  dive (``dive.mp4``), bounded in time; a snippet that uses names it does not
  define (a fragment, e.g. ``program`` from the text around it) is compiled and its imports
  are run.
"""

from __future__ import annotations

import argparse
import ast
import builtins
import contextlib
import io
import re
import shlex
import shutil
import subprocess
import sys
import textwrap
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md")])
_FENCE = re.compile(r"^(?P<indent>[ \t]*)(?P<fence>`{3,}|~{3,})(?P<lang>[\w+-]*)[^\n]*$")
SHELL = ("sh", "bash", "shell", "console")
PROFILE_TABLES = {"profile", "parameters", "actions", "limits", "envelope", "backend", "dynamics"}
PYTHON_TIMEOUT = 120  # s: a snippet that hangs fails instead of stalling the suite


@dataclass(frozen=True)
class Snippet:
    page: Path
    line: int  # of the opening fence, 1-based
    lang: str
    text: str

    @property
    def where(self) -> str:
        return f"{self.page.relative_to(ROOT).as_posix()}:{self.line}"


def snippets(page: Path) -> list[Snippet]:
    """The fenced code blocks of a Markdown page (indented ones in lists too), dedented."""
    out: list[Snippet] = []
    lines = page.read_text(encoding="utf-8").splitlines()
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, start = m.group("fence"), i
        body: list[str] = []
        i += 1
        while i < len(lines) and not lines[i].strip().startswith(fence):
            body.append(lines[i])
            i += 1
        text = textwrap.dedent("\n".join(body))
        lang = m.group("lang").lower() or _untagged(text)
        out.append(Snippet(page, start + 1, lang, text))
        i += 1
    return out


def _untagged(text: str) -> str:
    """An untagged block that starts with a command is a shell snippet; else it is shown text."""
    first = next((line.strip() for line in text.splitlines() if line.strip()), "")
    return "synopsis" if re.match(r"(\$ )?(robochat|python3?|pip) ", first) else ""


ALL = [s for page in PAGES for s in snippets(page)]


def _of(*langs: str) -> list[Any]:
    return [pytest.param(s, id=s.where) for s in ALL if s.lang in langs]


def test_the_pages_have_snippets_of_each_kind() -> None:
    langs = {s.lang for s in ALL}
    assert {"toml", "python", "sh"} <= langs, langs
    assert _FENCE.match("   ```toml") and not _FENCE.match("text ```toml")


def test_a_fence_inside_a_list_item_is_found(tmp_path: Path) -> None:
    page = tmp_path / "p.md"
    page.write_text(
        "1. Put it in:\n\n   ```toml\n   [a]\n   b = 1\n   ```\n\n```sh\nrobochat demo\n```\n"
        "```\nrobochat run x.rc\n```\n```\n  0.80 s  + 4\n```\n"
    )
    got = snippets(page)
    assert [(s.lang, s.line, s.text) for s in got] == [
        ("toml", 3, "[a]\nb = 1"), ("sh", 8, "robochat demo"), ("synopsis", 11, "robochat run x.rc"),
        ("", 14, "0.80 s  + 4"),
    ]  # fmt: skip


# --- TOML ---------------------------------------------------------------------------------
def _merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in extra.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _load_profile(data: dict[str, Any], where: str) -> None:
    from robochat.language import profile as prof

    if "parameters" in data:  # a whole profile: loaded as it is
        prof._from_dict(data, where)
        return
    # A fragment: the docs tell the user to add it to a copy of a shipped profile.
    errors = []
    for name, file in prof.SHIPPED_PROFILES.items():
        shipped = tomllib.loads(prof.data_file(file).read_text(encoding="utf-8"))
        try:
            prof._from_dict(_merge(shipped, data), f"{where} (added to the shipped {name} profile)")
            return
        except Exception as exc:
            errors.append(str(exc))
    raise AssertionError(f"{where}: the fragment loads into no shipped profile: {'; '.join(errors)}")


@pytest.mark.parametrize("snippet", _of("toml"))
def test_toml_snippets_load(snippet: Snippet) -> None:
    data = tomllib.loads(snippet.text)
    if PROFILE_TABLES & set(data):
        _load_profile(data, snippet.where)
    if "deck" in data or "cards" in data:
        from robochat.vision.deck import parse_deck

        parse_deck(snippet.text, path=snippet.where)
    if "gestures" in data:
        from robochat.gestures.vocabulary import parse_vocabulary

        parse_vocabulary(data, snippet.where)


def test_a_profile_fragment_that_no_shipped_profile_takes_fails() -> None:
    with pytest.raises(AssertionError, match="loads into no shipped profile"):
        _load_profile({"actions": {"LIGHTS_ON": {"reads": ["BRIGHTNESS"]}}}, "x.md:1")
    with pytest.raises(Exception, match=r"no \[actions"):
        _load_profile({"parameters": {"SPEED": {"default": 1, "min": 0, "max": 2}}}, "x.md:1")


# --- shell ----------------------------------------------------------------------------------
def _commands(text: str) -> list[list[str]]:
    """Each simple command of a shell snippet, as argv (comments, prompts and && ; | split off)."""
    out: list[list[str]] = []
    for line in text.replace("\\\n", " ").splitlines():
        line = line.strip()
        if line.startswith("$ "):
            line = line[2:]
        try:
            words = shlex.split(line, comments=True)
        except ValueError as exc:
            raise AssertionError(f"{line!r}: not a shell line ({exc})") from None
        cmd: list[str] = []
        redirect = False
        for w in words:
            if redirect:  # the file of a redirection
                redirect = False
            elif w in ("&&", "||", ";", "|"):
                if cmd:
                    out.append(cmd)
                cmd = []
            elif re.fullmatch(r"\d?[<>]{1,2}", w):
                redirect = True
            else:
                cmd.append(w.rstrip(";"))
        if cmd:
            out.append(cmd)
    return out


def _extras() -> set[str]:
    data = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    return set(data["project"]["optional-dependencies"])


def check_command(argv: list[str]) -> str | None:
    """What is wrong with one command of a snippet, or None."""
    from robochat.cli import _build_parser

    if argv[0] == "robochat":
        err = io.StringIO()
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                _build_parser().parse_args(argv[1:])
        except SystemExit as exc:
            if exc.code:
                return f"{shlex.join(argv)}: {err.getvalue().strip().splitlines()[-1]}"
        return None
    if argv[:2] == ["pip", "install"]:
        for spec in argv[2:]:
            m = re.fullmatch(r"(?:\.|robochat)\[([\w,-]+)\]", spec)
            if m:
                unknown = set(m.group(1).split(",")) - _extras()
                if unknown:
                    return f"{shlex.join(argv)}: no extra {', '.join(sorted(unknown))} in pyproject.toml"
        return None
    if argv[0] in ("python", "python3") and len(argv) > 1:
        if argv[1] == "-m" and len(argv) > 2 and argv[2].startswith("robochat"):
            import importlib.util

            if importlib.util.find_spec(argv[2]) is None:
                return f"{shlex.join(argv)}: no module {argv[2]}"
        elif argv[1].endswith(".py") and not (ROOT / argv[1]).is_file():
            return f"{shlex.join(argv)}: no file {argv[1]} in the checkout"
    return None


def check_synopsis(argv: list[str]) -> str | None:
    """A usage line (``robochat gestures eval [--db DB] DIR``): its subcommands and flags exist."""
    from robochat.cli import _build_parser

    if argv[0] != "robochat":
        return check_command(argv) if argv[0] in ("pip", "python", "python3") else None
    parser = _build_parser()
    words = [w.strip("[]") for w in argv[1:]]
    for w in words:
        if w.startswith("-"):
            break
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs:
            break
        if w not in subs[0].choices:
            return f"{shlex.join(argv)}: no subcommand {w!r} (expected one of {', '.join(subs[0].choices)})"
        parser = subs[0].choices[w]
    flags = {o for a in parser._actions for o in a.option_strings}
    unknown = [w.split("=")[0] for w in words if w.startswith("-") and w.split("=")[0] not in flags]
    return f"{shlex.join(argv)}: no option {', '.join(unknown)}" if unknown else None


CHEAP = ("check", "plan", "tokens", "fmt")  # commands that only read: run when their files exist


def run_if_cheap(argv: list[str], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> str | None:
    """Run ``robochat check/plan/tokens/fmt ...`` from the checkout when every file it names
    is there (``examples/square.rc``; a user's ``prog.rc`` is not); what went wrong, or None."""
    from robochat.cli import main

    if argv[0] != "robochat" or len(argv) < 2 or argv[1] not in CHEAP or "--write" in argv:
        return None
    files = [w for w in argv[2:] if not w.startswith("-") and ("." in w or "/" in w)]
    if not all((ROOT / f).exists() for f in files):
        return None
    monkeypatch.chdir(ROOT)
    code = main(argv[1:])
    out = capsys.readouterr()
    return None if code == 0 else f"{shlex.join(argv)}: exit {code}: {out.err.strip()[-300:]}"


@pytest.mark.parametrize("snippet", _of(*SHELL, "synopsis"))
def test_shell_snippets_name_commands_and_flags_that_exist(
    snippet: Snippet, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    check = check_synopsis if snippet.lang == "synopsis" else check_command
    bad = [why for argv in _commands(snippet.text) if (why := check(argv))]
    if snippet.lang != "synopsis":
        bad += [why for argv in _commands(snippet.text) if (why := run_if_cheap(argv, capsys, monkeypatch))]
    assert bad == [], f"{snippet.where}: " + "; ".join(bad)


def test_the_shell_check_catches_what_a_user_would_trip_on() -> None:
    assert _commands("robochat watch 0 --quiet  # camera\npip install '.[test]' && pytest") == [
        ["robochat", "watch", "0", "--quiet"], ["pip", "install", ".[test]"], ["pytest"],
    ]  # fmt: skip
    assert check_command(["robochat", "watch", "0", "--no-such-flag"]) is not None
    assert check_command(["robochat", "nosuchcommand"]) is not None
    assert check_command(["robochat", "watch", "0", "--reconnect", "soon"]) is not None
    assert check_command(["pip", "install", "robochat[nosuchextra]"]) is not None
    assert check_command(["python", "-m", "robochat.nosuchmodule"]) is not None
    assert check_command(["python", "benchmarks/nosuch.py"]) is not None
    assert check_command(["robochat", "watch", "bluerov2", "--reconnect", "30"]) is None
    assert _commands("robochat tokens --json > t.json") == [["robochat", "tokens", "--json"]]
    assert check_synopsis(["robochat", "gestures", "eval", "[--db", "DB.json]", "DIR", "[--json]"]) is None
    assert check_synopsis(["robochat", "gestures", "eval", "[--nope]"]) is not None
    assert check_synopsis(["robochat", "gesture", "eval"]) is not None


# --- Python ---------------------------------------------------------------------------------
def free_names(source: str) -> set[str]:
    """Names a snippet reads that it never binds (nor are builtins): it is a fragment then."""
    tree = ast.parse(source)
    bound: set[str] = set(dir(builtins))
    loads: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            (loads if isinstance(node.ctx, ast.Load) else bound).add(node.id)
        elif isinstance(node, ast.alias):
            bound.add((node.asname or node.name).split(".")[0])
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef | ast.Lambda):
            if not isinstance(node, ast.Lambda):
                bound.add(node.name)
            if not isinstance(node, ast.ClassDef):
                a = node.args
                bound.update(x.arg for x in [*a.posonlyargs, *a.args, *a.kwonlyargs])
                bound.update(x.arg for x in (a.vararg, a.kwarg) if x is not None)
        elif isinstance(node, ast.ExceptHandler) and node.name:
            bound.add(node.name)
    return loads - bound


def _imports_only(source: str) -> str:
    tree = ast.parse(source)
    return "\n".join(ast.unparse(n) for n in tree.body if isinstance(n, ast.Import | ast.ImportFrom))


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """What the snippets expect beside them: the examples, a recorded gesture, a diver's folder."""
    from robochat.gestures.observation import write_csv
    from robochat.gestures.sim.simulate import SimulatedDiver, draw, generate_dataset
    from robochat.vision import Script, render_video

    work = tmp_path_factory.mktemp("snippets")
    shutil.copytree(ROOT / "examples", work / "examples")
    rng = np.random.default_rng(2)
    write_csv(draw("two", rng, SimulatedDiver.random(rng, "doc")), work / "drawing.csv")
    generate_dataset(work / "my_dives", users=1, samples_per_gesture=2, noise_per_user=0, seed=3)
    render_video(Script().cards("MOVE_FORWARD EXECUTE"), work / "dive.mp4", size=(160, 120), fps=10)
    return work


@pytest.mark.parametrize("snippet", _of("python", "py"))
def test_python_snippets_run(snippet: Snippet, workdir: Path, tmp_path: Path) -> None:
    source = snippet.text
    compile(source, snippet.where, "exec")
    missing = free_names(source)
    code = _imports_only(source) if missing else source
    here = tmp_path / "run"
    shutil.copytree(workdir, here)
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=here, capture_output=True, text=True, timeout=PYTHON_TIMEOUT,
        env={**_env(), "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    what = "its imports" if missing else "it"
    assert proc.returncode == 0, f"{snippet.where}: {what} failed:\n{proc.stderr[-2000:]}"


def _env() -> dict[str, str]:
    import os

    return {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | {"MPLBACKEND": "Agg"}


def test_a_fragment_is_told_from_a_whole_snippet() -> None:
    assert free_names("import numpy as np\nx = np.zeros(3)\nprint(x)") == set()
    assert free_names("for ev in ex.advance(t):\n    print(ev)") == {"ex", "t"}
    assert free_names("class R(SimRobot):\n    def f(self, e):\n        return e") == {"SimRobot"}
    assert free_names("f = lambda e: print(e)\ny = [v for v in range(3)]") == set()


def test_cheap_commands_are_run(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    assert run_if_cheap(["robochat", "check", "examples/square.rc"], capsys, monkeypatch) is None
    assert "exit 1" in (run_if_cheap(["robochat", "check", "examples/errors/unclosed.rc"], capsys, monkeypatch) or "")
    assert run_if_cheap(["robochat", "check", "prog.rc"], capsys, monkeypatch) is None  # a user's file: not run
