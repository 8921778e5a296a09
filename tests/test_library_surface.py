"""``import robochat``: the main entry points, loaded lazily; clean public namespaces."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import types
from pathlib import Path

import pytest

import robochat

ROOT = Path(__file__).resolve().parents[1]

#: The modules a user imports names from: each package's front door, the errors and the testing kit.
PUBLIC_MODULES = (
    "robochat",
    "robochat.errors",
    "robochat.language",
    "robochat.interpreter",
    "robochat.gestures",
    "robochat.vision",
    "robochat.live",
    "robochat.backends",
    "robochat.testing",
)


def _python(code: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)


@pytest.mark.slow
def test_import_robochat_is_cheap_and_loads_parts_on_first_use() -> None:
    code = (
        "import sys, robochat\n"
        "heavy = [m for m in ('cv2', 'numpy', 'lark', 'numba', 'robochat.language') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
        "r = robochat.Session(robochat.SimRobot()).run(robochat.parse_program('2 DURATION HOVER'))\n"
        "assert r.ok and r.t_end == 2.0\n"
        "assert 'numpy' not in sys.modules and 'cv2' not in sys.modules, 'planning loaded numpy or OpenCV'\n"
        "robochat.Recognizer, robochat.replay, robochat.plan_script\n"
        "assert 'cv2' not in sys.modules, 'planning, recognising or replaying loaded OpenCV'\n"
        "robochat.MarkerDetector\n"
        "assert 'cv2' in sys.modules\n"
    )
    done = _python(code)
    assert done.returncode == 0, done.stderr


def test_every_name_in_all_resolves_to_its_parts_object() -> None:
    from robochat.gestures import Recognizer
    from robochat.interpreter import Session
    from robochat.language import parse_program
    from robochat.live import replay

    for name in robochat.__all__:
        assert getattr(robochat, name) is not None, name
    assert robochat.parse_program is parse_program and robochat.Session is Session
    assert robochat.Recognizer is Recognizer and robochat.replay is replay
    assert set(robochat.__all__) <= set(dir(robochat))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        robochat.nope  # noqa: B018


@pytest.mark.parametrize("name", PUBLIC_MODULES)
def test_public_names_are_in_all_or_private(name: str) -> None:
    module = importlib.import_module(name)
    exported = set(module.__all__)
    leaked = [
        k
        for k, v in vars(module).items()
        if not k.startswith("_")
        and k not in exported
        and not (isinstance(v, types.ModuleType) and v.__name__ == f"{name}.{k}")  # its own submodules
    ]
    assert leaked == [], f"{name} leaks {leaked} (make them private or add them to __all__)"
    assert [k for k in exported if not hasattr(module, k)] == []


def test_testing_says_which_extra_it_needs_without_hypothesis() -> None:
    code = (
        "import sys\n"
        "sys.modules['hypothesis'] = None  # as if not installed\n"
        "try:\n"
        "    import robochat.testing\n"
        "except ImportError as exc:\n"
        "    print(exc)\n"
        "else:\n"
        "    raise SystemExit('imported')\n"
    )
    done = _python(code)
    assert done.returncode == 0, done.stderr
    assert "robochat.testing needs hypothesis" in done.stdout and "robochat[test]" in done.stdout
