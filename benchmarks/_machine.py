"""Name the machine a benchmark ran on (every benchmark prints it above its table)."""

from __future__ import annotations

import os
import platform
from pathlib import Path

import numpy as np

__all__ = ["machine"]


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine(*extra: str) -> str:
    """CPU, cores, OS, Python, numpy and the load average, plus ``extra`` facts (e.g. OpenCV)."""
    load = f"load {os.getloadavg()[0]:.2f}" if hasattr(os, "getloadavg") else ""
    parts = [
        _cpu(),
        f"{os.cpu_count()} cores",
        f"{platform.system()} {platform.release()}",
        f"Python {platform.python_version()}",
        f"numpy {np.__version__}",
        *extra,
        load,
    ]
    return ", ".join(p for p in parts if p)
