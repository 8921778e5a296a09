"""Evaluation of gesture recognisers on datasets, and the $1 paper's user-dependent protocol.

A dataset is ``<root>/<user>/<gesture>/<sample>.csv``; folders starting with ``_`` hold
non-gestures, which must be rejected. Every recogniser is seen through one small interface,
a *classifier* ``Observation -> Guess``, so RoboChat's ICP recogniser, the clean-room $1 and
dollarpy ($P) are measured by the same code (``benchmarks/gesture_accuracy.py``).

Summary numbers (:class:`Summary`, JSON keys exactly ``top1, top2, n, rejected,
false_accepts, ms_median, per_user, per_gesture``):

- ``n``: gesture samples tested (non-gestures are not counted in ``n``);
- ``top1``: fraction of the n accepted *and* named correctly;
- ``top2``: fraction of the n whose gesture is among the two best-ranked gestures, accepted
  or not (so top2 >= top1);
- ``rejected``: fraction of the n rejected (no gesture);
- ``false_accepts``: number of non-gesture samples accepted as some gesture;
- ``ms_median``: median wall time of one recognition, in milliseconds;
- ``per_user`` / ``per_gesture``: the same numbers per group (``per_gesture`` also has
  ``confused``: accepted wrong names with counts; ``runner_up``: the closest other gesture;
  ``handedness``: for datasets with a simulator manifest, the fraction of correct matches
  reporting the drawn handedness; and ``_noise`` for the non-gestures).

User-dependent protocol (Wobbrock, Wilson & Li, UIST 2007, section "Evaluation"): for each
user and each trial, draw E training samples per gesture at random, train on them, test the
user's other samples of those gestures (all of them, not one per gesture as in the paper:
more tests per trial for the same training cost) and the user's non-gestures; repeat N
trials; pool all tests per E. Gestures with fewer than E + 1 samples for a user are left out
for that user. ``max_tests=1`` tests one random remaining sample per gesture, exactly as
the paper. ``pool=True`` treats the whole dataset as one user (for sets such as 3DTCGS
that hold one sample per gesture per user).
"""

from __future__ import annotations

import math
import time
from collections import Counter, defaultdict
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from robochat.gestures.observation import Observation, Sample, iter_dataset

__all__ = [
    "SUMMARY_KEYS",
    "Classifier",
    "Guess",
    "Progress",
    "Record",
    "Split",
    "Summary",
    "Trainer",
    "classify_all",
    "evaluate_dataset",
    "icp_trainer",
    "load_samples",
    "protocol_splits",
    "recognizer_classifier",
    "run_protocol",
    "summarise",
    "threshold_sweep",
    "write_report",
]

SUMMARY_KEYS = ("top1", "top2", "n", "rejected", "false_accepts", "ms_median", "per_user", "per_gesture")


@dataclass(frozen=True)
class Guess:
    """What a classifier says about one observation.

    ``gesture`` is the accepted name, None when rejected. ``ranking`` holds (gesture, error)
    pairs best first, one per known gesture (lower error is better; a recogniser with a
    similarity score reports ``1 - score``). ``reason`` says why it was rejected.
    """

    gesture: str | None
    ranking: tuple[tuple[str, float], ...] = ()
    reason: str = ""
    handedness: str | None = None

    @property
    def best(self) -> tuple[str | None, float]:
        return self.ranking[0] if self.ranking else (None, math.inf)


Classifier = Callable[[Observation], Guess]
Trainer = Callable[[Sequence[Sample], int], Classifier]


@dataclass(frozen=True)
class Record:
    """One tested sample: its truth, the guess and the time the classifier took."""

    user: str
    truth: str
    path: str
    guess: Guess
    ms: float
    handedness: str | None = None  # the drawn handedness when known (simulated divers' manifest)

    @property
    def is_gesture(self) -> bool:
        return not self.truth.startswith("_")

    @property
    def accepted(self) -> bool:
        return self.guess.gesture is not None

    @property
    def correct(self) -> bool:
        return self.guess.gesture == self.truth

    @property
    def top2(self) -> bool:
        return self.truth in [g for g, _ in self.guess.ranking[:2]]


@dataclass(frozen=True)
class Summary:
    """The evaluation numbers (see the module docstring); ``records`` are the raw results."""

    top1: float
    top2: float
    n: int
    rejected: float
    false_accepts: int
    ms_median: float
    per_user: dict[str, dict[str, Any]]
    per_gesture: dict[str, dict[str, Any]]
    records: tuple[Record, ...] = field(default=(), repr=False)

    def to_json(self) -> dict[str, Any]:
        """Exactly the keys of :data:`SUMMARY_KEYS`."""
        return {
            "top1": round(self.top1, 6),
            "top2": round(self.top2, 6),
            "n": self.n,
            "rejected": round(self.rejected, 6),
            "false_accepts": self.false_accepts,
            "ms_median": round(self.ms_median, 4),
            "per_user": self.per_user,
            "per_gesture": self.per_gesture,
        }


# --- progress -------------------------------------------------------------------------------


class Progress:
    """Progress over ``total`` items: the project's one progress display (a tqdm bar on
    ``stream``, default stderr). ``enabled``: True draws, False never, None only on a terminal."""

    def __init__(
        self, total: int, label: str = "", *, stream: TextIO | None = None, enabled: bool | None = True
    ) -> None:
        from robochat._progress import progress_bar

        self.total = max(int(total), 0)
        self.label = label
        self.done = 0
        self._bar = progress_bar(self.total, label, enabled=enabled if self.total > 0 else False, file=stream)

    def step(self, k: int = 1) -> None:
        self.done += k
        self._bar.update(k)

    def close(self) -> None:
        self._bar.close()


# --- classifiers ------------------------------------------------------------------------------


def _ranking_from(scores: Any) -> tuple[tuple[str, float], ...]:
    """(gesture, error) best first from a mapping or a sequence of pairs/objects."""
    if scores is None:
        return ()
    items: Iterable[Any] = scores.items() if isinstance(scores, dict) else scores
    pairs: list[tuple[str, float]] = []
    for item in items:
        if isinstance(item, tuple | list) and len(item) >= 2:
            name, value = item[0], item[1]
        else:
            name, value = getattr(item, "gesture", None), getattr(item, "error", getattr(item, "score", None))
        if name is None or value is None:
            continue
        v = float(value)
        pairs.append((str(name), v if math.isfinite(v) else math.inf))
    best: dict[str, float] = {}
    for name, v in pairs:
        best[name] = min(v, best.get(name, math.inf))
    return tuple(sorted(best.items(), key=lambda kv: kv[1]))


def recognizer_classifier(recognizer: Any) -> Classifier:
    """Wrap a :class:`robochat.gestures.Recognizer` (its ``recognize(obs)``) as a classifier."""

    def classify(obs: Observation) -> Guess:
        rec = recognizer.recognize(obs)
        ranking = _ranking_from(getattr(rec, "scores", None))
        features = getattr(rec, "features", None)
        return Guess(
            gesture=str(rec.gesture) if rec else None,
            ranking=ranking,
            reason=str(getattr(rec, "reason", "") or ""),
            handedness=getattr(features, "handedness", None) if features is not None else None,
        )

    return classify


def icp_trainer(config: Any = None, variants: Sequence[str] | None = None) -> Trainer:
    """Train RoboChat's ICP recogniser on samples (``per_gesture`` references each);
    ``variants``: the candidate variants (default all eight)."""

    def train(samples: Sequence[Sample], per_gesture: int) -> Classifier:
        from robochat.gestures import VARIANTS, Recognizer, train_database

        db = train_database(
            [s for s in samples if s.is_gesture], per_gesture=per_gesture, config=config,
            variants=VARIANTS if variants is None else variants,
        )
        return recognizer_classifier(Recognizer(db))

    return train


# --- evaluation -----------------------------------------------------------------------------------


def load_samples(root: str | Path) -> list[Sample]:
    """All samples of a dataset folder, in sorted order."""
    return list(iter_dataset(root))


def classify_all(
    classify: Classifier, samples: Iterable[Sample], *, progress: Progress | None = None
) -> list[Record]:
    """Classify every sample, timing each recognition (``time.perf_counter``)."""
    records = []
    for s in samples:
        t0 = time.perf_counter()
        guess = classify(s.observation)
        ms = (time.perf_counter() - t0) * 1000.0
        records.append(Record(s.user, s.gesture, str(s.path), guess, ms))
        if progress is not None:
            progress.step()
    return records


def _group(records: Sequence[Record]) -> dict[str, Any]:
    gestures = [r for r in records if r.is_gesture]
    noise = [r for r in records if not r.is_gesture]
    n = len(gestures)
    out: dict[str, Any] = {
        "top1": round(sum(r.correct for r in gestures) / n, 6) if n else 0.0,
        "top2": round(sum(r.top2 for r in gestures) / n, 6) if n else 0.0,
        "n": n,
        "rejected": round(sum(not r.accepted for r in gestures) / n, 6) if n else 0.0,
        "false_accepts": sum(r.accepted for r in noise),
    }
    if noise:
        out["noise"] = len(noise)
    return out


def summarise(records: Sequence[Record]) -> Summary:
    """The :class:`Summary` of a list of records."""
    records = tuple(records)
    head = _group(records)
    per_user = {u: _group([r for r in records if r.user == u]) for u in sorted({r.user for r in records})}
    per_gesture: dict[str, dict[str, Any]] = {}
    for g in sorted({r.truth for r in records}):
        rows = [r for r in records if r.truth == g]
        if g.startswith("_"):
            accepted_as = Counter(str(r.guess.gesture) for r in rows if r.accepted)
            per_gesture[g] = {"n": len(rows), "false_accepts": sum(accepted_as.values()),
                              "accepted_as": dict(sorted(accepted_as.items()))}
            continue
        entry = _group(rows)
        entry["confused"] = dict(sorted(Counter(str(r.guess.gesture) for r in rows
                                                if r.accepted and not r.correct).items()))
        entry["runner_up"] = dict(sorted(Counter(_runner_up(r) for r in rows).items()))
        handed = [r for r in rows if r.handedness and r.correct]
        if handed:
            # Of the correct matches whose handedness is known: reported the same (TURN_LEFT/RIGHT).
            entry["handedness"] = round(sum(r.guess.handedness == r.handedness for r in handed) / len(handed), 6)
        per_gesture[g] = entry
    ms = [r.ms for r in records]
    return Summary(
        top1=head["top1"], top2=head["top2"], n=head["n"], rejected=head["rejected"],
        false_accepts=head["false_accepts"], ms_median=float(np.median(ms)) if ms else 0.0,
        per_user=per_user, per_gesture=per_gesture, records=records,
    )


def _runner_up(r: Record) -> str:
    """The best-ranked gesture other than the truth (the closest competitor)."""
    for g, _ in r.guess.ranking:
        if g != r.truth:
            return g
    return "-"


def evaluate_dataset(
    database: Any, root: str | Path, *, config: Any = None, progress: bool | None = False
) -> Summary:
    """Evaluate a :class:`robochat.gestures.GestureDatabase` on every sample of a dataset."""
    from robochat.gestures import Recognizer

    samples = load_samples(root)
    classify = recognizer_classifier(Recognizer(database, config))
    bar = Progress(len(samples), "eval", enabled=progress)
    try:
        records = classify_all(classify, samples, progress=bar)
    finally:
        bar.close()
    hands = _manifest_handedness(Path(root))
    if hands:
        records = [replace(r, handedness=hands.get(Path(r.path).resolve())) for r in records]
    return summarise(records)


def _manifest_handedness(root: Path) -> dict[Path, str]:
    """Drawn handedness per file from a simulated dataset's ``manifest.csv`` (empty if none)."""
    if not (root / "manifest.csv").is_file():
        return {}
    from robochat.gestures.simulate import read_manifest

    return {(root / k).resolve(): v["handedness"] for k, v in read_manifest(root).items() if v.get("handedness")}


# --- user-dependent protocol ------------------------------------------------------------------


@dataclass(frozen=True)
class Split:
    """One user's training and test samples in one trial."""

    user: str
    trial: int
    train: tuple[Sample, ...]
    test: tuple[Sample, ...]


def protocol_splits(
    samples: Sequence[Sample],
    templates: int,
    trials: int,
    *,
    seed: int = 0,
    pool: bool = False,
    max_tests: int | None = None,
) -> Iterator[Split]:
    """The splits of the user-dependent protocol (see the module docstring).

    Deterministic per seed. Training samples are never among the test samples of the same
    split; a user's non-gestures are always test samples. ``max_tests`` caps the test
    samples per gesture and split, drawn at random from the rest (``max_tests=1`` is the
    $1 paper's protocol exactly: one remaining sample per gesture per trial).
    """
    if templates < 1:
        raise ValueError(f"templates must be >= 1, got {templates}")
    by_user: dict[str, list[Sample]] = defaultdict(list)
    for s in samples:
        by_user["all" if pool else s.user].append(s)
    for trial in range(trials):
        for ui, user in enumerate(sorted(by_user)):
            rng = np.random.default_rng([seed, trial, ui])
            mine = by_user[user]
            by_gesture: dict[str, list[Sample]] = defaultdict(list)
            for s in mine:
                if s.is_gesture:
                    by_gesture[s.gesture].append(s)
            train: list[Sample] = []
            test: list[Sample] = []
            for g in sorted(by_gesture):
                group = by_gesture[g]
                if len(group) <= templates:
                    continue
                order = rng.permutation(len(group))
                chosen = set(order[:templates].tolist())
                rest = order[templates:] if max_tests is None else order[templates : templates + max_tests]
                tested = set(rest.tolist())
                train += [s for i, s in enumerate(group) if i in chosen]
                test += [s for i, s in enumerate(group) if i in tested]
            if not train:
                continue
            test += [s for s in mine if not s.is_gesture]
            yield Split(user, trial, tuple(train), tuple(test))


def run_protocol(
    samples: Sequence[Sample] | str | Path,
    *,
    templates: Sequence[int] = (1, 3),
    trials: int = 10,
    trainer: Trainer | None = None,
    seed: int = 0,
    pool: bool = False,
    max_tests: int | None = None,
    progress: bool | None = False,
    label: str = "protocol",
) -> dict[str, Summary]:
    """Run the protocol for each E in ``templates``: ``{str(E): Summary}`` over all trials."""
    if isinstance(samples, str | Path):
        samples = load_samples(samples)
    train = trainer or icp_trainer()
    out: dict[str, Summary] = {}
    for e in templates:
        splits = list(protocol_splits(samples, e, trials, seed=seed, pool=pool, max_tests=max_tests))
        bar = Progress(sum(len(s.test) for s in splits), f"{label} E={e}", enabled=progress)
        records: list[Record] = []
        try:
            for split in splits:
                classify = train(split.train, e)
                records += classify_all(classify, split.test, progress=bar)
        finally:
            bar.close()
        out[str(e)] = summarise(records)
    return out


# --- figures (paper Fig. 6-9) -----------------------------------------------------------------------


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

    def save(fig: Any, name: str) -> None:
        p = d / name
        fig.tight_layout()
        fig.savefig(p, dpi=100)
        plt.close(fig)
        written.append(p)

    # Fig. 6 style: accuracy per user and per gesture.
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
    save(fig, "accuracy.png")

    # Fig. 7 style: runner-up matches (truth x closest competitor).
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
    save(fig, "runner_up.png")

    # Fig. 8 style: the largest error among correct matches, per user.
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
    save(fig, "max_correct_error.png")

    # Fig. 9 style: accuracy and rejection rate against the acceptance threshold.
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
    save(fig, "threshold.png")
    return written
