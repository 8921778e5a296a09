"""The calibration curves of a database, kept beside it and never loaded by a dive.

A database's ``meta["calibration"]`` holds what the recogniser's provenance needs (the cost,
the folds, the budget and the cut offsets it chose); the curves it was chosen from (the
operating curves, the ratio and budget curves, with every point's models and nested rates)
are for maintainers and benchmarks, so they go to ``<name>.calibration.json`` beside
``<name>.json``. :meth:`GestureDatabase.load` never reads that file: a dive's decisions do not
depend on it.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

from robochat.errors import DataFileError
from robochat.fileio import read_text
from robochat.gestures.database import GestureDatabase

__all__ = ["CURVES", "load_curves", "save_with_sidecar", "sidecar_path", "with_curves"]

#: The keys of ``meta["calibration"]`` that move to the sidecar.
CURVES = ("curve", "acceptance_curve", "ratio_curve", "budget_curve")
SCHEMA = 1


def sidecar_path(db_path: str | Path) -> Path:
    """``gestures/default_db.json`` -> ``gestures/default_db.calibration.json``."""
    p = Path(db_path)
    return p.with_name(p.stem + ".calibration.json")


def _split(db: GestureDatabase) -> tuple[GestureDatabase, dict[str, Any]]:
    calibration = dict(db.meta.get("calibration") or {})
    curves = {k: calibration.pop(k) for k in CURVES if k in calibration}
    if not curves:
        return db, {}
    return replace(db, meta={**db.meta, "calibration": calibration}), curves


def save_with_sidecar(db: GestureDatabase, path: str | Path) -> Path | None:
    """Write ``db`` without its curves to ``path`` and the curves (if any) to the sidecar, the
    sidecar first. Returns the sidecar's path, or None when there were no curves."""
    lean, curves = _split(db)
    side = None
    if curves:
        side = sidecar_path(path)
        side.parent.mkdir(parents=True, exist_ok=True)
        body = {"schema": SCHEMA, "database": Path(path).name, "calibration": curves}
        side.write_text(json.dumps(body, indent=1) + "\n", encoding="utf-8")
    lean.save(path)
    return side


def load_curves(db_path: str | Path) -> dict[str, Any]:
    """The curves kept beside the database at ``db_path`` ({} when it has none). Raises
    :class:`DataFileError` naming the sidecar when it is not what it should be."""
    side = sidecar_path(db_path)
    if not side.is_file():
        return {}
    try:
        data = json.loads(read_text(side, "the calibration sidecar"))
    except json.JSONDecodeError as exc:
        raise DataFileError(f"not JSON ({exc.msg})", path=str(side), line=exc.lineno) from None
    if not isinstance(data, dict) or data.get("schema") != SCHEMA or not isinstance(data.get("calibration"), dict):
        raise DataFileError(f"expected an object with schema {SCHEMA} and 'calibration'", path=str(side))
    return {k: v for k, v in data["calibration"].items() if k in CURVES}


def with_curves(db: GestureDatabase, db_path: str | Path) -> GestureDatabase:
    """``db`` (loaded from ``db_path``) with its sidecar's curves back in ``meta["calibration"]``."""
    curves = load_curves(db_path)
    if not curves:
        return db
    return replace(db, meta={**db.meta, "calibration": {**(db.meta.get("calibration") or {}), **curves}})
