"""--backend: names, entry points, files, modules; options; never the current folder."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from robochat.backends import BackendSpecError, available_backends, load_backend
from robochat.cli import main
from robochat.errors import DataFileError
from robochat.interpreter import SimRobot
from robochat.language import load_profile

ROOT = Path(__file__).resolve().parents[2]
SQUARE = ROOT / "examples" / "square.rc"

ROBOT = textwrap.dedent("""
    import threading

    class Robot:
        made = []

        def __init__(self, **kwargs):
            Robot.made.append(kwargs)
            self._halt = threading.Event()

        def perform(self, command):
            pass

        def stop(self):
            self._halt.set()
""")

TRAP = "import pathlib\npathlib.Path(__file__).with_name('TRAPPED').write_text('executed')\nraise SystemExit(99)\n"


def _env() -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=str(ROOT))


def test_builtin_names_and_the_legacy_import() -> None:
    import robochat.interpreter

    with pytest.warns(DeprecationWarning, match="import it from robochat.backends"):
        legacy = robochat.interpreter.load_backend
    assert legacy is load_backend
    with pytest.warns(DeprecationWarning):
        assert robochat.interpreter.BackendSpecError is BackendSpecError
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        robochat.interpreter.nope  # noqa: B018
    assert isinstance(load_backend("sim"), SimRobot)
    robot = load_backend("sim", options={"realtime": "yes", "time_scale": "4"})
    assert robot.realtime and robot.time_scale == 4.0
    assert {"sim", "mavlink"} <= set(available_backends())


def test_the_readme_example_loads_from_its_file_by_path(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(ROOT)
    robot = load_backend("examples/printing_backend.py:PrintingRobot")
    assert type(robot).__name__ == "PrintingRobot"
    monkeypatch.chdir(tmp_path)  # an absolute path works from anywhere
    assert type(load_backend(f"{ROOT}/examples/printing_backend.py:PrintingRobot")).__name__ == "PrintingRobot"


def test_file_backend_gets_options_and_connect(tmp_path: Path) -> None:
    (tmp_path / "bot.py").write_text(ROBOT)
    robot = load_backend(f"{tmp_path}/bot.py:Robot", options={"port": "7"}, connect="serial:/dev/x")
    assert type(robot).made[-1] == {"port": "7", "connect": "serial:/dev/x"}


def test_an_installed_entry_point_is_a_backend_name(tmp_path: Path, monkeypatch) -> None:
    # What `pip install robochat-mybot` leaves in site-packages: a module and its dist-info.
    (tmp_path / "robochat_mybot.py").write_text(ROBOT)
    info = tmp_path / "robochat_mybot-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: robochat-mybot\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[robochat.backends]\nmybot = robochat_mybot:Robot\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert available_backends()["mybot"] == "robochat_mybot:Robot"
    robot = load_backend("mybot", options={"speed": "fast"})
    assert type(robot).__name__ == "Robot" and type(robot).made[-1] == {"speed": "fast"}


def test_profile_table_gives_defaults_and_cli_options_override(tmp_path: Path) -> None:
    text = (ROOT / "robochat" / "data" / "profile.toml").read_text()
    prof = tmp_path / "p.toml"
    prof.write_text(text + "\n[backend.sim]\nrealtime = true\ntime_scale = 3.0\n")
    profile = load_profile(prof)
    assert profile.backends == {"sim": {"realtime": True, "time_scale": 3.0}}
    assert load_backend("sim", profile=profile).time_scale == 3.0
    assert load_backend("sim", profile=profile, options={"time_scale": "5"}).time_scale == 5.0
    prof.write_text(text + "\n[backend.sim]\nbogus = 1\n")
    with pytest.raises(DataFileError, match=r"p\.toml.*\[backend\.sim\] bogus"):
        load_backend("sim", profile=load_profile(prof))
    prof.write_text(text + "\n[backend.sim]\ntime_scale = nan\n")
    with pytest.raises(DataFileError, match="backend.sim.time_scale"):
        load_profile(prof)
    prof.write_text(text + "\n[backend]\nsim = 3\n")
    with pytest.raises(DataFileError, match=r"\[backend\.sim\]"):
        load_profile(prof)


@pytest.mark.parametrize(
    ("spec", "says"),
    [
        ("", "expected a backend name"),
        ("sim:", "expected a backend name"),
        ("nosuchbot", "no backend of that name"),
        ("no_such_module_q:X", "cannot import no_such_module_q"),
        ("missing/file.py:Robot", "no such file missing/file.py"),
        ("a b:C", "not a module name"),
        ("robochat.interpreter:Nope", "has no Nope"),
        ("robochat.interpreter:Command", "constructing it failed"),
    ],
)
def test_bad_specs_are_usage_errors_naming_the_spec(spec: str, says: str) -> None:
    with pytest.raises(BackendSpecError, match=says) as info:
        load_backend(spec)
    assert repr(spec) in str(info.value)


def test_a_file_that_fails_to_run_is_reported_not_raised(tmp_path: Path) -> None:
    (tmp_path / "broken.py").write_text("1 / 0\n")
    with pytest.raises(BackendSpecError, match="running .*broken.py failed: ZeroDivisionError"):
        load_backend(f"{tmp_path}/broken.py:Robot")


@pytest.mark.parametrize(
    "argv",
    [
        ["--backend", "nosuchbot"],
        ["--backend-option", "novalue"],
        ["--backend-option", "realtime=maybe"],
        ["--backend-option", "a=1", "--backend-option", "a=2"],
        ["--connect", "tcp:127.0.0.1:1"],
    ],
)
def test_cli_bad_backend_arguments_exit_2(argv: list[str], capsys) -> None:
    assert main(["run", str(SQUARE), *argv]) == 2
    assert "error:" in capsys.readouterr().err


@pytest.mark.slow
def test_cwd_modules_are_never_imported(tmp_path: Path) -> None:
    """A booby-trapped matplotlib.py and mybot.py in the current folder: --plot must use the real
    matplotlib, and --backend mybot:Robot must not find the file (it names it by path instead)."""
    (tmp_path / "matplotlib.py").write_text(TRAP)
    (tmp_path / "mybot.py").write_text(TRAP)
    run = [sys.executable, "-m", "robochat", "run", str(SQUARE)]
    ok = subprocess.run([*run, "--plot", "out.png"], cwd=tmp_path, env=_env(), capture_output=True, text=True,
                        timeout=120)  # fmt: skip
    assert ok.returncode == 0, ok.stderr
    assert (tmp_path / "out.png").stat().st_size > 1000
    bad = subprocess.run([*run, "--backend", "mybot:Robot"], cwd=tmp_path, env=_env(), capture_output=True,
                         text=True, timeout=60)  # fmt: skip
    assert bad.returncode == 2
    assert "cannot import mybot" in bad.stderr and "--backend ./mybot.py:Robot" in bad.stderr
    assert not (tmp_path / "TRAPPED").exists()


@pytest.mark.parametrize("command", ["watch", "replay"])
def test_watch_and_replay_load_backends_alike(command: str, tmp_path: Path, monkeypatch, capsys) -> None:
    (tmp_path / "mybot.py").write_text(TRAP)
    monkeypatch.chdir(tmp_path)
    monkeypatch.delitem(sys.modules, "mybot", raising=False)  # another test's mybot must not answer for it
    source = str(tmp_path / "missing.avi")
    assert main([command, source, "--backend", "mybot:Robot"]) == 2
    err = capsys.readouterr().err
    assert "cannot import mybot" in err
    assert not (tmp_path / "TRAPPED").exists()
    assert main([command, source, "--backend", "sim", "--backend-option", "bogus=1"]) == 2
    assert "unknown option 'bogus'" in capsys.readouterr().err


@pytest.mark.slow
def test_the_readme_command_works_from_the_repo_root(tmp_path: Path) -> None:
    # examples/square.rc takes 16 s of real time by design; a short program loads the same way.
    prog = tmp_path / "short.rc"
    prog.write_text("TAKE_PICTURE 0 POINT 2 DURATION HOVER EXECUTE\n")
    cmd = [sys.executable, "-m", "robochat", "run", str(prog),
           "--backend", "examples/printing_backend.py:PrintingRobot", "--quiet"]  # fmt: skip
    proc = subprocess.run(cmd, cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "-> TAKE_PICTURE" in proc.stdout and "-> HOVER" in proc.stdout
