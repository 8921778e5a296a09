"""Packaging: one version, LICENSE, py.typed, metadata, the data files in the wheel, PyPI links."""

from __future__ import annotations

import importlib.util
import re
import tomllib
import zipfile
from pathlib import Path
from types import ModuleType

import pytest

import robochat

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def _hook() -> ModuleType:
    pytest.importorskip("hatchling")
    spec = importlib.util.spec_from_file_location("hatch_build", ROOT / "hatch_build.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_one_version_source() -> None:
    project = PYPROJECT["project"]
    assert "version" not in project and "version" in project["dynamic"]
    source = ROOT / PYPROJECT["tool"]["hatch"]["version"]["path"]
    assert re.findall(r'^__version__ = "([^"]+)"$', source.read_text(encoding="utf-8"), re.M) == [robochat.__version__]


def test_license_and_metadata() -> None:
    project = PYPROJECT["project"]
    assert project["license"] == "MIT" and project["license-files"] == ["LICENSE"]
    assert (ROOT / "LICENSE").read_text(encoding="utf-8").startswith("MIT License")
    assert project["authors"] and len(project["keywords"]) >= 5
    assert "Typing :: Typed" in project["classifiers"] and "urls" in project["dynamic"]
    assert (ROOT / "robochat" / "py.typed").is_file()
    assert "## Unreleased" in (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")


def test_the_readme_links_are_made_absolute() -> None:
    hook = _hook()
    base = "https://example.org/me/robochat"
    text = (
        "[docs](docs/language.md), [anchor](#set-up), [web](https://x.org/a.md), ![fig](./docs/f.png)"
        ' [mail](mailto:a@b.c) [titled](docs/a.md "A") [root](/abs)'
    )
    assert hook.absolute_links(text, base + "/") == (
        f"[docs]({base}/blob/main/docs/language.md), [anchor](#set-up), [web](https://x.org/a.md), "
        f'![fig]({base}/raw/main/docs/f.png) [mail](mailto:a@b.c) [titled]({base}/blob/main/docs/a.md "A") '
        "[root](/abs)"
    )
    assert hook.project_urls(base)["Changelog"] == f"{base}/blob/main/CHANGELOG.md"
    # the placeholder address is written once, in pyproject.toml
    repository = PYPROJECT["tool"]["hatch"]["metadata"]["hooks"]["custom"]["repository"]
    for name in ("pyproject.toml", "hatch_build.py", "CHANGELOG.md", "README.md"):
        count = (ROOT / name).read_text(encoding="utf-8").count(repository)
        assert count == (1 if name == "pyproject.toml" else 0), name


@pytest.mark.slow
def test_the_wheel_ships_the_data_and_a_pypi_readme(tmp_path: Path) -> None:
    pytest.importorskip("hatchling")
    from hatchling.builders.wheel import WheelBuilder

    wheel = Path(next(iter(WheelBuilder(str(ROOT)).build(directory=str(tmp_path)))))
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        meta = z.read(f"robochat-{robochat.__version__}.dist-info/METADATA").decode("utf-8")
    for want in (
        "robochat/py.typed",
        "robochat/_data/grammar/robochat.lark",
        "robochat/_data/gestures/default_db.json",
        "robochat/_data/gestures/vocabulary.toml",
        "robochat/data/profile.toml",
        "robochat/data/deck.toml",
        f"robochat-{robochat.__version__}.dist-info/licenses/LICENSE",
    ):
        assert want in names, want
    assert f"Version: {robochat.__version__}\n" in meta and "License-Expression: MIT" in meta
    assert "Project-URL: Repository, " in meta and "Description-Content-Type: text/markdown" in meta
    links = re.findall(r"\]\(([^)\s]+)", meta.split("\n\n", 1)[1])
    assert links and all(re.match(r"https?://|#|mailto:", link) for link in links), links
