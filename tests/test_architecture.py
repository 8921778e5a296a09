"""The dependency direction docs/architecture.md describes, read from the import statements."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "robochat"
PARTS = ("language", "interpreter", "gestures", "vision")

# What each package must not import (the arrows of docs/architecture.md point the other way).
FORBIDDEN = {
    "language": {"interpreter", "gestures", "vision", "live", "backends", "cli"},
    # The interpreter re-exports the backend loader under its old name (robochat.interpreter.load_backend).
    "interpreter": {"gestures", "vision", "live", "cli"},
    "gestures": {"interpreter", "vision", "live", "backends", "cli"},
    "vision": {"interpreter", "live", "backends", "cli"},
    "live": {"cli"},
    "backends": {"gestures", "vision", "live", "cli"},
    "testing": {"cli"},
}


def _imports() -> dict[str, set[tuple[str, str]]]:
    """Per top-level package (or module): the robochat packages it imports, with the file."""
    out: dict[str, set[tuple[str, str]]] = {}
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE)
        owner = rel.parts[0] if len(rel.parts) > 1 else rel.stem
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names: list[str] = []
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            for name in names:
                parts = name.split(".")
                if parts[0] == "robochat" and len(parts) > 1 and parts[1] != owner:
                    out.setdefault(owner, set()).add((parts[1], str(rel)))
    return out


def test_imports_point_one_way() -> None:
    wrong = [
        f"{where} imports robochat.{target}"
        for owner, targets in _imports().items()
        for target, where in sorted(targets)
        if target in FORBIDDEN.get(owner, set())
    ]
    assert not wrong, wrong


def test_only_the_entry_point_imports_the_cli() -> None:
    users = sorted(w for owner, t in _imports().items() for target, w in t if target == "cli" and owner != "cli")
    assert users == ["__main__.py"]


def test_the_parts_and_the_live_layer_exist_where_the_page_says() -> None:
    for name in (*PARTS, "live", "cli"):
        assert (PACKAGE / name / "__init__.py").is_file(), name
