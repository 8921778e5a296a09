"""The package's dependencies point one way (docs/architecture.md): read from the import
statements of robochat/*, function-level and TYPE_CHECKING imports included."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "robochat"

# Which parts (subpackages, or modules at the package's root) a part may import, besides the
# shared root modules. Nothing imports the CLI, and only the CLI imports the live layer.
ALLOWED: dict[str, set[str]] = {
    "language": set(),
    "gestures": set(),
    "interpreter": {"language", "backends"},
    "backends": {"interpreter", "language"},
    "vision": {"gestures", "language"},
    "live": {"vision", "gestures", "interpreter", "language", "backends"},
    "cli": {"live", "vision", "gestures", "interpreter", "language", "backends"},
    "testing": {"language"},
    "__main__": {"cli"},
}
SHARED = {"__init__", "errors", "fileio", "jsonl", "_resources", "_progress"}


def imports_of(source: str) -> set[str]:
    """The robochat modules a source imports (absolute names)."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == "robochat")
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module.split(".")[0] == "robochat":
                out.add(node.module)
    return out


def part_of(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def violations(package: Path = PACKAGE) -> list[str]:
    bad = []
    for path in sorted(package.rglob("*.py")):
        rel = path.relative_to(package)
        src = rel.parts[0] if len(rel.parts) > 1 else rel.stem
        for mod in sorted(imports_of(path.read_text(encoding="utf-8"))):
            dst = part_of(mod)
            if dst != src and dst not in SHARED and dst not in ALLOWED.get(src, set()):
                bad.append(f"robochat/{rel.as_posix()}: {src} imports {mod}")
    return bad


def test_dependencies_point_one_way() -> None:
    assert violations() == []


def test_a_backward_import_is_reported(tmp_path: Path) -> None:
    (tmp_path / "vision").mkdir()
    (tmp_path / "vision" / "frontend.py").write_text("def f():\n    from robochat.live.stream import TokenStream\n")
    (tmp_path / "language").mkdir()
    (tmp_path / "language" / "x.py").write_text("import robochat.errors\nimport robochat.cli\n")
    assert violations(tmp_path) == [
        "robochat/language/x.py: language imports robochat.cli",
        "robochat/vision/frontend.py: vision imports robochat.live.stream",
    ]


def test_the_check_sees_imports_inside_functions_and_type_checking_blocks() -> None:
    src = "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import robochat.live.stream\n"
    src += "def f():\n    from robochat.cli import main\n"
    assert imports_of(src) == {"robochat.live.stream", "robochat.cli"}


def test_every_part_is_in_the_table() -> None:
    parts = {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert parts <= set(ALLOWED), parts - set(ALLOWED)
