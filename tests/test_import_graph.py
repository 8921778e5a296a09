"""The package's dependencies point one way (docs/architecture.md): read from the import
statements of robochat/*, function-level and TYPE_CHECKING imports included."""

from __future__ import annotations

import ast
import functools
import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "robochat"

# Which parts (subpackages, or modules at the package's root) a part may import, besides the
# shared root modules. Nothing imports the CLI, and only the CLI imports the live layer.
ALLOWED: dict[str, set[str]] = {
    "language": set(),
    "gestures": set(),
    "interpreter": {"language"},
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


# --- inside gestures/: the runtime at the top (and its stages prepare/, matching/) never reaches
# the offline parts, and no two modules import each other, directly or round a circle.

GESTURES = PACKAGE / "gestures"
OFFLINE = ("training", "sim", "data", "evaluation")


def module_name(path: Path, package: Path = PACKAGE) -> str:
    rel = path.relative_to(package.parent).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


@functools.cache
def module_graph(package: Path = PACKAGE) -> dict[str, set[str]]:
    """Module -> the robochat modules it imports; ``from pkg import sub`` counts as importing ``pkg.sub``."""
    files = {module_name(p, package): p for p in sorted(package.rglob("*.py"))}
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        out: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                out.update(a.name for a in node.names if a.name in files)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module in files:
                subs = {f"{node.module}.{a.name}" for a in node.names} & set(files)
                out.update(subs)
                if len(subs) < len(node.names):
                    out.add(node.module)
        graph[name] = out - {name}
    return graph


def circles(graph: dict[str, set[str]], within: str) -> list[list[str]]:
    """The strongly connected groups (of two or more modules) among the modules under ``within``."""
    nodes = [n for n in graph if n == within or n.startswith(within + ".")]
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v] & set(nodes)):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                found.append(sorted(group))

    for n in nodes:
        if n not in index:
            visit(n)
    return sorted(found)


def is_offline(module: str) -> bool:
    parts = module.split(".")
    return len(parts) > 2 and parts[1] == "gestures" and parts[2] in OFFLINE


def test_the_gesture_runtime_never_imports_training_sim_data_or_evaluation() -> None:
    graph = module_graph()
    runtime = [m for m in graph if m.startswith("robochat.gestures") and not is_offline(m)]
    bad = sorted(f"{m} imports {d}" for m in runtime for d in graph[m] if is_offline(d))
    assert bad == []


def test_the_package_has_no_import_circles() -> None:
    # Cut in issue 23: gestures recognizer <-> vocabulary (Recognition moved to gestures/result.py);
    # the cli package <-> its subcommands (the exit codes and report() moved to cli/_output.py);
    # backends mavlink <-> _mavlink_actions (VehicleError moved to _mavlink_errors.py); vision
    # sources -> streams -> rosbag -> sources (the deprecated sources.open_source is looked up by
    # name, as interpreter.load_backend is).
    assert circles(module_graph(), "robochat") == []


def test_gestures_has_no_import_circles() -> None:
    assert circles(module_graph(), "robochat.gestures") == []


def test_a_circle_is_found(tmp_path: Path) -> None:
    pkg = tmp_path / "robochat"
    (pkg / "g").mkdir(parents=True)
    for name, src in {"__init__": "", "g/__init__": "", "g/a": "from robochat.g import b\n",
                      "g/b": "def f():\n    import robochat.g.c\n", "g/c": "from robochat.g.a import x\n",
                      "g/d": "from robochat.g import a\n"}.items():  # fmt: skip
        (pkg / f"{name}.py").write_text(src)
    assert circles(module_graph(pkg), "robochat.g") == [["robochat.g.a", "robochat.g.b", "robochat.g.c"]]


def test_import_robochat_gestures_loads_only_the_runtime() -> None:
    import subprocess
    import sys

    code = "import sys, robochat.gestures; print('\\n'.join(m for m in sys.modules if m.startswith('robochat')))"
    env = {**os.environ, "PYTHONPATH": str(PACKAGE.parent)}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    loaded = done.stdout.split()
    assert "robochat.gestures.recognizer" in loaded
    assert [m for m in loaded if is_offline(m)] == []


def test_every_package_says_what_it_is_for_and_what_it_may_import() -> None:
    inits = sorted(PACKAGE.rglob("__init__.py")) + [PACKAGE / "testing.py"]
    silent = [
        str(p.relative_to(PACKAGE.parent))
        for p in inits
        if "May import" not in (ast.get_docstring(ast.parse(p.read_text(encoding="utf-8"))) or "")
    ]
    assert silent == []


# Inside gestures/: which stage may import which (docs/architecture.md, "Inside gestures/").
RUNTIME = {"runtime", "prepare", "matching"}
STAGES: dict[str, set[str]] = {
    "runtime": RUNTIME,
    "prepare": RUNTIME,
    "matching": RUNTIME,
    "sim": RUNTIME,
    "data": RUNTIME,
    "training": RUNTIME | {"sim", "data"},
    "evaluation": RUNTIME | {"sim", "data", "training"},
}


def stage_of(module: str) -> str | None:
    parts = module.split(".")
    if len(parts) < 2 or parts[1] != "gestures":
        return None
    return parts[2] if len(parts) > 2 and parts[2] in STAGES else "runtime"


def test_the_stages_of_gestures_import_only_what_they_may() -> None:
    graph = module_graph()
    bad = [
        f"{m} imports {d}"
        for m, deps in graph.items()
        if (src := stage_of(m)) is not None
        for d in deps
        if (dst := stage_of(d)) is not None and dst != src and dst not in STAGES[src]
    ]
    assert sorted(bad) == []


# --- size limits (issue 23): in gestures/, interpreter/ and backends/ no module is over 400 lines
# and no function over 60, so that each stage reads on one screen. A function's lines run from its
# ``def`` to its last statement (decorators aside), nested functions counted in their parent too.
# Here, beside the import rules, because every landing runs this file.
LIMITED = ("gestures", "interpreter", "backends")
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 60


def oversized(package: Path = PACKAGE, parts: tuple[str, ...] = LIMITED) -> dict[str, int]:
    """Every module over MAX_MODULE_LINES (``path``) and function over MAX_FUNCTION_LINES
    (``path: name``) under ``parts``, with its length in lines."""
    found: dict[str, int] = {}
    for part in parts:
        for path in sorted((package / part).rglob("*.py")):
            rel = path.relative_to(package.parent).as_posix()
            text = path.read_text(encoding="utf-8")
            lines = len(text.splitlines())
            if lines > MAX_MODULE_LINES:
                found[rel] = lines
            for node in ast.walk(ast.parse(text)):
                if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                    length = (node.end_lineno or node.lineno) - node.lineno + 1
                    if length > MAX_FUNCTION_LINES:
                        found[f"{rel}: {node.name}"] = length
    return found


def test_no_module_or_function_over_the_limits_in_gestures_interpreter_and_backends() -> None:
    assert oversized() == {}, "over the limits (lines): split into named stages whose names say what they hold"


def test_a_long_function_and_a_long_module_are_found(tmp_path: Path) -> None:
    pkg = tmp_path / "robochat"
    (pkg / "gestures").mkdir(parents=True)
    body = "".join(f"    x{i} = {i}\n" for i in range(MAX_FUNCTION_LINES))
    (pkg / "gestures" / "long.py").write_text("def short():\n    pass\n\n\ndef long():\n" + body)
    # At the limits exactly: a function of MAX_FUNCTION_LINES lines, a module of MAX_MODULE_LINES.
    (pkg / "gestures" / "ok.py").write_text(
        "def f():\n" + body.split("\n", 1)[1] + "\n" * (MAX_MODULE_LINES - MAX_FUNCTION_LINES)
    )
    (pkg / "gestures" / "big.py").write_text("".join(f"X{i} = {i}\n" for i in range(MAX_MODULE_LINES + 1)))
    assert len((pkg / "gestures" / "ok.py").read_text().splitlines()) == MAX_MODULE_LINES
    assert oversized(pkg, ("gestures",)) == {
        "robochat/gestures/long.py: long": MAX_FUNCTION_LINES + 1,
        "robochat/gestures/big.py": MAX_MODULE_LINES + 1,
    }
