"""Figures like the paper's Fig. 6-9 from an evaluation :class:`~robochat.gestures.evaluation.scoring.Summary`."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from robochat.gestures.evaluation.scoring import Record, Summary

__all__ = ["threshold_sweep", "write_report"]


def threshold_sweep(records: Sequence[Record], thresholds: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Accuracy, rejection rate and false accepts if only the best error decided acceptance.

    Returns arrays of shape (T,): ``threshold``, ``accuracy`` (best is right and its error
    is under the threshold), ``rejected`` (fraction of gestures over it), ``false_accepts``
    (non-gestures under it). Rejections for other reasons (degenerate input: no ranking)
    count as rejected at every threshold.
    """
    g = [r for r in records if r.is_gesture]
    z = [r for r in records if not r.is_gesture]
    err = np.array([r.guess.best[1] for r in g], dtype=float)
    right = np.array([r.guess.best[0] == r.truth for r in g], dtype=bool)
    nerr = np.array([r.guess.best[1] for r in z], dtype=float)
    if thresholds is None:
        finite = np.concatenate([err[np.isfinite(err)], nerr[np.isfinite(nerr)]])
        hi = float(np.quantile(finite, 0.99)) * 1.2 if len(finite) else 1.0
        thresholds = np.linspace(0.0, max(hi, 1e-6), 101)
    th = np.asarray(thresholds, dtype=float)
    n = max(len(g), 1)
    acc = np.array([np.sum(right & (err <= t)) / n for t in th])
    rej = np.array([np.sum(err > t) / n for t in th])
    fa = np.array([np.sum(nerr <= t) for t in th])
    return {"threshold": th, "accuracy": acc, "rejected": rej, "false_accepts": fa}


def write_report(summary: Summary, out: str | Path, *, threshold: float | None = None) -> list[Path]:
    """PNG figures like the paper's Fig. 6-9 into ``out``; returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for name, draw in (
        ("accuracy.png", _fig_accuracy),
        ("runner_up.png", _fig_runner_up),
        ("max_correct_error.png", _fig_max_correct_error),
        ("threshold.png", _fig_threshold),
    ):
        fig = draw(plt, summary, threshold)
        p = d / name
        fig.tight_layout()
        fig.savefig(p, dpi=100)
        plt.close(fig)
        written.append(p)
    return written


def _fig_accuracy(plt: Any, summary: Summary, threshold: float | None) -> Any:
    """Fig. 6 style: accuracy per user and per gesture."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    for ax, groups, title in ((axes[0], summary.per_user, "per user"), (axes[1], summary.per_gesture, "per gesture")):
        names = [k for k, v in groups.items() if v.get("n") and "top1" in v]
        x = np.arange(len(names))
        for off, key, label in ((-0.27, "top1", "top-1"), (0.0, "top2", "top-2"), (0.27, "rejected", "rejected")):
            ax.bar(x + off, [groups[k][key] for k in names], width=0.27, label=label)
        ax.set_xticks(x, names, rotation=60, ha="right", fontsize=8)
        ax.set_ylim(0, 1.05)
        ax.set_title(f"accuracy {title}")
        ax.legend(fontsize=8)
    return fig


def _fig_runner_up(plt: Any, summary: Summary, threshold: float | None) -> Any:
    """Fig. 7 style: runner-up matches (truth x closest competitor)."""
    gestures = [k for k in summary.per_gesture if not k.startswith("_")]
    others = sorted({r for k in gestures for r in summary.per_gesture[k].get("runner_up", {})})
    m = np.array([[summary.per_gesture[k].get("runner_up", {}).get(o, 0) for o in others] for k in gestures])
    fig, ax = plt.subplots(figsize=(1 + 0.45 * max(len(others), 4), 1 + 0.4 * max(len(gestures), 4)))
    if m.size:
        ax.imshow(m, cmap="Blues")
        for (i, j), v in np.ndenumerate(m):
            if v:
                ax.text(j, i, str(v), ha="center", va="center", fontsize=7)
    ax.set_xticks(range(len(others)), others, rotation=60, ha="right", fontsize=8)
    ax.set_yticks(range(len(gestures)), gestures, fontsize=8)
    ax.set_xlabel("runner-up")
    ax.set_ylabel("drawn")
    ax.set_title("runner-up matches")
    return fig


def _fig_max_correct_error(plt: Any, summary: Summary, threshold: float | None) -> Any:
    """Fig. 8 style: the largest error among correct matches, per user."""
    users = sorted({r.user for r in summary.records})
    worst = []
    for u in users:
        errs = [r.guess.best[1] for r in summary.records if r.user == u and r.is_gesture and r.guess.best[0] == r.truth]
        worst.append(max((e for e in errs if math.isfinite(e)), default=0.0))
    fig, ax = plt.subplots(figsize=(max(5, 0.4 * len(users) + 2), 4))
    ax.bar(range(len(users)), worst)
    if threshold is not None:
        ax.axhline(threshold, color="r", ls="--", label=f"threshold {threshold:.3g}")
        ax.legend(fontsize=8)
    ax.set_xticks(range(len(users)), users, rotation=60, ha="right", fontsize=8)
    ax.set_ylabel("largest error of a correct match")
    ax.set_title("largest correct-match error per user")
    return fig


def _fig_threshold(plt: Any, summary: Summary, threshold: float | None) -> Any:
    """Fig. 9 style: accuracy and rejection rate against the acceptance threshold."""
    sw = threshold_sweep(summary.records)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(sw["threshold"], sw["accuracy"], label="top-1 accuracy")
    ax.plot(sw["threshold"], sw["rejected"], label="rejection rate")
    noise = sum(1 for r in summary.records if not r.is_gesture)
    if noise:
        ax.plot(sw["threshold"], sw["false_accepts"] / noise, label="accepted non-gestures")
    if threshold is not None:
        ax.axvline(threshold, color="r", ls="--", label=f"threshold {threshold:.3g}")
    ax.set_xlabel("acceptance threshold (symmetric error)")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=8)
    ax.set_title("accuracy and rejection against the threshold")
    return fig
