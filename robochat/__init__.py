"""RoboChat: program an underwater robot with fiducial cards and gestures.

Four parts, each usable alone: :mod:`robochat.language`, :mod:`robochat.interpreter`,
:mod:`robochat.gestures` and :mod:`robochat.vision`; :mod:`robochat.live` wires a dive
together. The main entry points are here too::

    import robochat
    program = robochat.parse_program("4 REPEAT 9 0 ANGLE 2 DURATION TURN_LEFT MOVE_FORWARD END")
    result = robochat.Session(robochat.SimRobot()).run(program)

``import robochat`` itself loads only the errors: each name below loads its part on first use
(module ``__getattr__``), so that a script that plans programs never pays for OpenCV or numba.

May import: :mod:`robochat.errors`; each part's names are looked up by name on first use (this
surface sits above every part, and nothing inside the package but the CLI's ``__version__`` reads it).
"""

import importlib as _importlib
import typing as _typing

from robochat.errors import (
    DataFileError,
    EmergencyStopped,
    EnvelopeError,
    ExecutionError,
    InputError,
    PositionalError,
    RoboChatError,
    RoboChatSemanticError,
    RoboChatSyntaxError,
    SourceError,
)

__version__ = "0.1.0"

# name -> the module it comes from, loaded on first use
_LAZY = {
    **dict.fromkeys(
        (
            "Composer", "Profile", "Program", "Script", "check_program", "check_script", "default_profile",
            "format_source", "load_profile", "parse", "parse_program", "parse_tokens", "render_text",
        ),
        "robochat.language",
    ),
    **dict.fromkeys(
        (
            "Command", "EStop", "Execution", "Plan", "Pose", "RunResult", "Session", "SimRobot", "TraceWriter",
            "plan_program", "plan_script", "read_trace",
        ),
        "robochat.interpreter",
    ),
    "load_backend": "robochat.backends",
    **dict.fromkeys(
        (
            "GestureDatabase", "ICPConfig", "Observation", "Recognition", "Recognizer", "Vocabulary",
            "default_database", "default_vocabulary", "load_vocabulary", "read_csv",
        ),
        "robochat.gestures",
    ),
    "train_database": "robochat.gestures.training",
    **dict.fromkeys(("Deck", "MarkerDetector", "default_deck", "load_deck", "print_deck"), "robochat.vision"),
    **dict.fromkeys(("Journal", "TokenStream", "read_journal", "replay", "run_demo", "watch"), "robochat.live"),
}  # fmt: skip

__all__ = [
    "Command",
    "Composer",
    "DataFileError",
    "Deck",
    "EStop",
    "EmergencyStopped",
    "EnvelopeError",
    "Execution",
    "ExecutionError",
    "GestureDatabase",
    "ICPConfig",
    "InputError",
    "Journal",
    "MarkerDetector",
    "Observation",
    "Plan",
    "Pose",
    "PositionalError",
    "Profile",
    "Program",
    "Recognition",
    "Recognizer",
    "RoboChatError",
    "RoboChatSemanticError",
    "RoboChatSyntaxError",
    "RunResult",
    "Script",
    "Session",
    "SimRobot",
    "SourceError",
    "TokenStream",
    "TraceWriter",
    "Vocabulary",
    "check_program",
    "check_script",
    "default_database",
    "default_deck",
    "default_profile",
    "default_vocabulary",
    "format_source",
    "load_backend",
    "load_deck",
    "load_profile",
    "load_vocabulary",
    "parse",
    "parse_program",
    "parse_tokens",
    "plan_program",
    "plan_script",
    "print_deck",
    "read_csv",
    "read_journal",
    "read_trace",
    "render_text",
    "replay",
    "run_demo",
    "train_database",
    "watch",
    "__version__",
]


def __getattr__(name: str) -> _typing.Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'robochat' has no attribute {name!r}")
    value = getattr(_importlib.import_module(module), name)
    globals()[name] = value  # once loaded, an ordinary attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))

