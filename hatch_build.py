"""Build hook: the project URLs, and the README as PyPI shows it, with absolute links.

PyPI renders the README outside the repository, where ``[docs/language.md](docs/language.md)``
leads nowhere. This hook rewrites every relative link and image of README.md against the
``repository`` of ``[tool.hatch.metadata.hooks.custom]`` in pyproject.toml (the one place the
address is written), ``blob/main/`` for pages and ``raw/main/`` for images; absolute links,
``mailto:`` and in-page anchors stay as they are. The project URLs (``[project.urls]``) are
made from the same address.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from hatchling.metadata.plugin.interface import MetadataHookInterface

__all__ = ["ReadmeHook", "absolute_links", "project_urls"]

# [text](target) and ![alt](target); the target stops at a space (a title) or the bracket
_LINK = re.compile(r"(!?)\[([^\]]*)\]\(([^)\s]+)([^)]*)\)")
_ABSOLUTE = re.compile(r"^(?:[a-z][a-z0-9+.-]*:|#|/)", re.I)


def absolute_links(text: str, repository: str, ref: str = "main") -> str:
    """``text`` with its relative Markdown links pointing into ``repository`` at ``ref``."""
    base = repository.rstrip("/")

    def fix(m: re.Match[str]) -> str:
        bang, label, target, rest = m.groups()
        if _ABSOLUTE.match(target):
            return m.group(0)
        kind = "raw" if bang else "blob"
        path = target[2:] if target.startswith("./") else target
        return f"{bang}[{label}]({base}/{kind}/{ref}/{path}{rest})"

    return _LINK.sub(fix, text)


def project_urls(repository: str, ref: str = "main") -> dict[str, str]:
    """The ``[project.urls]`` of a repository."""
    base = repository.rstrip("/")
    return {
        "Homepage": base,
        "Repository": base,
        "Documentation": f"{base}/tree/{ref}/docs",
        "Issues": f"{base}/issues",
        "Changelog": f"{base}/blob/{ref}/CHANGELOG.md",
    }


class ReadmeHook(MetadataHookInterface):
    PLUGIN_NAME = "custom"

    def update(self, metadata: dict[str, Any]) -> None:
        repository = str(self.config["repository"])
        text = (Path(self.root) / "README.md").read_text(encoding="utf-8")
        metadata["readme"] = {"content-type": "text/markdown", "text": absolute_links(text, repository)}
        metadata["urls"] = project_urls(repository)
