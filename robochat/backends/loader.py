"""Finding and building a robot backend from a ``--backend`` spec.

A spec is one of:

* a name: ``sim`` and ``mavlink`` (built in), or any entry point in the group
  ``robochat.backends`` of an installed distribution (``pip install robochat-mybot`` makes
  ``--backend mybot`` work; our own ``sim`` and ``mavlink`` are registered the same way);
* ``path/to/file.py:Class``: the class is loaded from that file, by its path;
* ``package.module:Class``: the class is imported from an *installed* module.

Nothing here puts the current folder on ``sys.path``: a ``matplotlib.py`` lying next to the
user's mission files must never be imported in place of the real one, and a backend that is not
installed is named by its file.

Options: ``options`` (``--backend-option key=value`` strings) override the profile's
``[backend.<name>]`` table (typed TOML values); ``connect`` is ``--connect URL``. A class with a
``from_options(options, *, connect)`` class method gets them as they are (it validates them);
any other class is called as ``Class(**options, connect=URL)`` (only what was given).
"""

from __future__ import annotations

import importlib
import importlib.util
import re
import sys
from collections.abc import Callable, Mapping
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

from robochat.errors import DataFileError, SourceError

if TYPE_CHECKING:  # pragma: no cover
    from robochat.interpreter.backend import Backend
    from robochat.language.profile import Profile

__all__ = [
    "BUILTIN",
    "ENTRY_POINT_GROUP",
    "BackendOptionError",
    "BackendSpecError",
    "available_backends",
    "load_backend",
    "parse_option",
]

ENTRY_POINT_GROUP = "robochat.backends"
#: Built-in names, usable without the package's entry points being installed (a source checkout).
BUILTIN = {"sim": "robochat.interpreter.sim:SimRobot", "mavlink": "robochat.backends.mavlink:MavlinkBackend"}
_EXPECTED = "expected a backend name (sim, mavlink, an installed one), path/to/file.py:Class or module:Class"
_MODULE = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*\Z")


class BackendSpecError(SourceError):
    """``--backend``, ``--connect`` or ``--backend-option`` cannot be used (a usage error: exit 2)."""


class BackendOptionError(BackendSpecError):
    """A backend option has a bad key or value; ``key`` names it (the loader says where it came from)."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(message)
        self.key = key
        self.message = message


def parse_option(text: str) -> tuple[str, str]:
    """``key=value`` (from ``--backend-option``) as a pair; a usage error otherwise."""
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key.isidentifier():
        raise BackendSpecError(f"--backend-option {text!r}: expected key=value (key a word, e.g. allow_any_type=1)")
    return key, value.strip()


def available_backends() -> dict[str, str]:
    """Every backend name that works in ``--backend NAME``, with what it loads."""
    found = dict(BUILTIN)
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        found.setdefault(ep.name, ep.value)
    return found


def _attribute(obj: Any, attr: str, spec: str, where: str) -> Any:
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise BackendSpecError(f"backend {spec!r}: {where} has no {attr}") from None
    return obj


def _from_file(path_text: str, attr: str, spec: str) -> Any:
    path = Path(path_text)
    if not path.is_file():
        raise BackendSpecError(f"backend {spec!r}: no such file {path_text}")
    name = "robochat_user_backend_" + re.sub(r"\W", "_", path.stem)
    loader_spec = importlib.util.spec_from_file_location(name, path)
    if loader_spec is None or loader_spec.loader is None:
        raise BackendSpecError(f"backend {spec!r}: {path_text} cannot be loaded as Python (expected a .py file)")
    module = importlib.util.module_from_spec(loader_spec)
    sys.modules[name] = module  # dataclasses and pickling look their module up here
    try:
        loader_spec.loader.exec_module(module)
    except Exception as exc:  # a user's file: report it as a bad spec, not a traceback
        del sys.modules[name]
        raise BackendSpecError(f"backend {spec!r}: running {path_text} failed: {type(exc).__name__}: {exc}") from exc
    return _attribute(module, attr, spec, path_text)


def _from_module(module_name: str, attr: str, spec: str) -> Any:
    if not _MODULE.match(module_name):
        raise BackendSpecError(f"backend {spec!r}: {module_name!r} is not a module name; {_EXPECTED}")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        local = Path(*module_name.split(".")).with_suffix(".py")
        hint = f"; to load the file {local}, name it: --backend ./{local}:{attr}" if local.is_file() else ""
        raise BackendSpecError(f"backend {spec!r}: cannot import {module_name} ({exc}){hint}") from exc
    return _attribute(module, attr, spec, module_name)


def _named(name: str, spec: str) -> Any:
    target = BUILTIN.get(name)
    if target is None:
        eps = [ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP) if ep.name == name]
        if not eps:
            known = ", ".join(sorted(available_backends()))
            raise BackendSpecError(f"backend {spec!r}: no backend of that name (known: {known}); {_EXPECTED}")
        try:
            return eps[0].load()
        except Exception as exc:  # an installed plug-in that does not import
            raise BackendSpecError(f"backend {spec!r}: loading entry point {eps[0].value} failed: {exc}") from exc
    module_name, _, attr = target.partition(":")
    return _attribute(importlib.import_module(module_name), attr, spec, module_name)


def _resolve(spec: str) -> tuple[Any, str | None]:
    """The class (or factory) a spec names, and the backend's name for its profile table."""
    spec = spec.strip()
    if not spec:
        raise BackendSpecError(f"backend '': {_EXPECTED}")
    where, sep, attr = spec.rpartition(":")
    if not sep:
        return _named(spec, spec), spec
    if not where or not attr or not all(p.isidentifier() for p in attr.split(".")):
        raise BackendSpecError(f"backend {spec!r}: {_EXPECTED}")
    if where.endswith(".py") or "/" in where or "\\" in where:
        return _from_file(where, attr, spec), None
    return _from_module(where, attr, spec), None


def _sim_factory(options: Mapping[str, Any], *, connect: str | None = None, **kwargs: Any) -> Any:
    from robochat.interpreter.sim import SimRobot

    if connect is not None:
        raise BackendSpecError("--connect: the simulator (--backend sim) connects to nothing")
    known: dict[str, Callable[[Any], Any]] = {"realtime": _truth, "time_scale": float}
    for key, value in options.items():
        if key not in known:
            raise BackendOptionError(key, f"unknown option {key!r} of the simulator; known: {', '.join(known)}")
        try:
            kwargs.setdefault(key, known[key](value))
        except (TypeError, ValueError) as exc:
            raise BackendOptionError(key, f"option {key}={value!r}: {exc}") from None
    return SimRobot(**kwargs)


def _truth(value: Any) -> bool:
    """A yes/no option: TOML booleans, or 1/0, true/false, yes/no, on/off."""
    if isinstance(value, bool):
        return value
    text = str(value).strip().lower()
    if text in ("1", "true", "yes", "on"):
        return True
    if text in ("0", "false", "no", "off"):
        return False
    raise ValueError(f"expected 1/0, true/false, yes/no or on/off, got {value!r}")


def _build(factory: Any, options: Mapping[str, Any], connect: str | None, kwargs: dict[str, Any]) -> Any:
    from_options: Callable[..., Any] | None = getattr(factory, "from_options", None)
    if from_options is not None:
        return from_options(options, connect=connect, **kwargs)
    kw = {**options, **kwargs}
    if connect is not None:
        kw["connect"] = connect
    return factory(**kw)


def load_backend(
    spec: str,
    *,
    options: Mapping[str, Any] | None = None,
    connect: str | None = None,
    profile: Profile | None = None,
    **kwargs: Any,
) -> Backend:
    """Build the backend named by ``spec`` (see the module docstring). ``kwargs`` go to the
    constructor as they are (``load_backend("sim", realtime=True)``). Errors are
    :class:`BackendSpecError` (exit 2), or :class:`~robochat.errors.DataFileError` for a bad
    value in the profile's ``[backend.<name>]`` table."""
    factory, name = _resolve(spec)
    table: Mapping[str, Any] = {}
    if name is not None and profile is not None:
        table = getattr(profile, "backends", {}).get(name, {})
    given = dict(options or {})
    merged = {**table, **given}
    try:
        if name == "sim":
            backend = _sim_factory(merged, connect=connect, **kwargs)
        else:
            backend = _build(factory, merged, connect, kwargs)
    except BackendOptionError as exc:
        if exc.key in table and exc.key not in given:
            path = getattr(profile, "path", None) or "the profile"
            raise DataFileError(f"[backend.{name}] {exc.key}: {exc.message}", path=path) from None
        raise BackendSpecError(f"backend {spec!r}: --backend-option {exc.message}") from None
    except (BackendSpecError, DataFileError):
        raise
    except Exception as exc:  # a user's constructor: report it as a bad spec
        raise BackendSpecError(f"backend {spec!r}: constructing it failed: {type(exc).__name__}: {exc}") from exc
    if not callable(getattr(backend, "perform", None)) or not callable(getattr(backend, "stop", None)):
        raise BackendSpecError(f"backend {spec!r}: it has no perform(command) and stop() methods")
    return backend  # type: ignore[no-any-return]
