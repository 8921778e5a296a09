"""Accuracy of RoboChat's gesture recogniser beside the clean-room $1 and dollarpy ($P), same run.

The $1 paper's user-dependent protocol (Wobbrock, Wilson & Li, UIST 2007) at E = 1 and E = 3
training samples per gesture on:

- ``dollar``: the shared $1 unistroke logs, subjects s02-s06 (s01 is the pilot), each
  subject's slow / medium / fast sets as separate groups as in the $1 paper: 15 groups x 16
  gestures x 10 samples;
- ``midair``: the shared 3DTCGS mid-air set (26 gestures, 13 users, one sample per gesture
  and user): pooled, all users as one group, since there is nothing user-dependent to test;
  ``midair-2d`` is the same without the 8 deliberately 3-D classes (poly3D*, arc3D*), whose
  x-y projections need not differ (18 classes);
- ``sim``: simulated divers (6 users x 6 gestures x 10 samples + 5 non-gestures each, seed 7).

Recognisers: ``ours-fast`` (``ICPConfig()``, the default), ``ours-oriented``
(``ICPConfig.oriented()``, identity variant: for vocabularies that differ by direction), ``ours-paper``
(``ICPConfig(method="paper")``), ``dollar1`` (benchmarks/dollar1.py) and ``dollarpy`` ($P,
PyPI). dollarpy (pure Python) and ours-paper (the paper's settings, 30 iterations on all
observed points) are slow, so they run fewer trials and tests: see the n column. Neither
peer rejects anything, so their false accepts count every non-gesture.

Also ``default-db``: the shipped default database evaluated on unseen simulated divers.

Usage: ``python benchmarks/gesture_accuracy.py [--trials 3] [--quick] [--json out.json] [--write]``.
``--write`` puts the tables into docs/performance.md, one section per dataset family run
(``gesture_accuracy-dollar``, ``gesture_accuracy-midair``, ``gesture_accuracy-sim``), so the
families can be run with different settings for the slow recognisers.
The data are unpacked into a temporary folder (never into the repository).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import machine  # noqa: E402
from _report import add_write_option, invocation, markdown_table, sig, write_section  # noqa: E402
from dollar1 import dollar1_trainer, stroke_of  # noqa: E402

from robochat.gestures.evaluation.evaluate import Classifier, Guess, Summary, icp_trainer, run_protocol  # noqa: E402
from robochat.gestures.matching import jit  # noqa: E402
from robochat.gestures.observation import Observation, Sample  # noqa: E402

# 3DTCGS classes that are deliberately 3-D: their x-y projections need not differ.
THREE_D = ("poly3d", "arc3d")
# Pure Python (dollarpy) or the paper's unbatched settings: fewer trials and tests by default.
SLOW = frozenset({"ours-paper", "dollarpy"})


def dollarpy_trainer() -> Any:
    """$P from dollarpy, templates normalised once; ranking from its own cloud distance.

    dollarpy's ``recognize`` returns only the best name and re-normalises every template per
    call; we call its own ``_normalize`` / ``_greedy_cloud_match`` to get the distance to each
    template (same algorithm, same top-1). Its ``_scale`` starts ``x_max`` at 0, which breaks
    on negative coordinates, so strokes are shifted to positive coordinates first (translation
    does not change $P otherwise).
    """
    from dollarpy import Point, Recognizer, Template

    n = 32

    def points(stroke: np.ndarray) -> list[Any]:
        s = stroke - stroke.min(axis=0) + 1.0
        return [Point(float(x), float(y), 1) for x, y in s]

    def train(samples: Sequence[Sample], per_gesture: int) -> Classifier:
        rec = Recognizer([])
        templates = []
        for s in samples:
            if s.is_gesture:
                stroke = stroke_of(s.observation)
                templates.append((s.gesture, rec._normalize(Template(s.gesture, points(stroke)), n)))

        def classify(obs: Observation) -> Guess:
            stroke = stroke_of(obs)
            if len(stroke) < 2:
                return Guess(None, (), reason="fewer than 2 points")
            try:
                cand = rec._normalize(points(stroke), n)
                dist = [(g, rec._greedy_cloud_match(cand, t, n)) for g, t in templates]
            except (IndexError, ZeroDivisionError, TypeError) as exc:
                return Guess(None, (), reason=f"dollarpy failed: {exc!r}")
            best: dict[str, float] = {}
            for g, d in dist:
                best[g] = min(d, best.get(g, math.inf))
            ranking = tuple(sorted(best.items(), key=lambda kv: kv[1]))
            return Guess(ranking[0][0], ranking)

        return classify

    return train


def prepare(tmp: Path, which: Sequence[str], datasets: Path | None) -> dict[str, tuple[Path, bool]]:
    """Dataset folders (root, pooled) written into ``tmp``."""
    from robochat.gestures.data.importers import import_dollar_xml, import_midair_json
    from robochat.gestures.sim.simulate import generate_dataset

    out: dict[str, tuple[Path, bool]] = {}
    if "dollar" in which and datasets is not None:
        logs = datasets / "dollar1-unistroke/xml_logs"
        for subject in ("s02", "s03", "s04", "s05", "s06"):
            if (logs / subject).is_dir():
                import_dollar_xml(logs / subject, tmp / "dollar")
        if (tmp / "dollar").is_dir():
            out["dollar"] = (tmp / "dollar", False)
    if "midair" in which and datasets is not None:
        archive = datasets / "midair-3d-trajectories/3DTCGS.tar.xz"
        if archive.is_file():
            import_midair_json(archive, tmp / "midair")
            out["midair"] = (tmp / "midair", True)
            out["midair-2d"] = (tmp / "midair", True)
    if "sim" in which:
        generate_dataset(tmp / "sim", users=6, samples_per_gesture=10, noise_per_user=5, seed=7)
        out["sim"] = (tmp / "sim", False)
    return out


def trainers() -> dict[str, Any]:
    from robochat.gestures import ICPConfig
    from robochat.gestures.matching.icp import ORIENTED_VARIANTS

    return {
        "ours-fast": icp_trainer(ICPConfig()),
        "ours-oriented": icp_trainer(ICPConfig.oriented(), ORIENTED_VARIANTS),
        "ours-paper": icp_trainer(ICPConfig(method="paper")),
        "dollar1": dollar1_trainer(),
        "dollarpy": dollarpy_trainer(),
    }


def row(dataset: str, e: str, name: str, s: Summary, seconds: float) -> dict[str, Any]:
    return {
        "dataset": dataset,
        "E": e,
        "recognizer": name,
        "top1": s.top1,
        "top2": s.top2,
        "n": s.n,
        "rejected": s.rejected,
        "false_accepts": s.false_accepts,
        "noise": sum(1 for r in s.records if not r.is_gesture),
        "ms_median": s.ms_median,
        "seconds": seconds,
    }


def table(rows: Sequence[dict[str, Any]]) -> str:
    lines = [
        "| dataset | E | recognizer | top-1 | top-2 | rejected | false accepts | n | ms median |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        fa = f"{r['false_accepts']}/{r['noise']}" if r["noise"] else "-"
        lines.append(
            f"| {r['dataset']} | {r['E']} | {r['recognizer']} | {r['top1']:.4f} | {r['top2']:.4f} | "
            f"{r['rejected']:.4f} | {fa} | {r['n']} | {r['ms_median']:.2f} |"
        )
    return "\n".join(lines)


NAMES = {
    "ours-fast": "ours (default)",
    "ours-oriented": "ours, `--oriented`",
    "ours-paper": "ours, the paper's method",
    "dollar1": "clean-room $1",
    "dollarpy": "dollarpy ($P)",
    "default-db": "shipped default database",
}
FAMILIES = {
    "dollar": ("$1 unistroke logs", {"dollar": "$1 logs, 15 groups"}),
    "midair": ("3DTCGS mid-air set", {"midair": "3DTCGS, all 26 classes", "midair-2d": "3DTCGS, 18 planar classes"}),
    "sim": ("simulated divers", {"sim": "simulated divers (seed 7)", "sim-unseen": "unseen divers (seed 1000)"}),
}


def pivot(rows: Sequence[dict[str, Any]], labels: dict[str, str]) -> str:
    """Top-1 (n) per dataset and E in rows, one column per recogniser, then the median times."""
    names = list(dict.fromkeys(r["recognizer"] for r in rows))
    cell = {(r["dataset"], r["E"], r["recognizer"]): r for r in rows}
    out = []
    for dname, label in labels.items():
        for e in dict.fromkeys(r["E"] for r in rows if r["dataset"] == dname):
            cells = []
            for name in names:
                r = cell.get((dname, e, name))
                extra = f", rejected {100 * r['rejected']:.1f} %" if r and r["rejected"] else ""
                if r and r["noise"]:
                    extra += f", {r['false_accepts']}/{r['noise']} non-gestures accepted"
                cells.append(f"{100 * r['top1']:.2f} % ({r['n']}{extra})" if r else "")
            out.append([f"{label}, E={e}" if e != "-" else label, *cells])
        times = [
            " / ".join(sig(cell[(dname, e, n)]["ms_median"], 2) for e in ("1", "3", "-") if (dname, e, n) in cell)
            for n in names
        ]
        if any(times):
            out.append([f"{label}: ms per recognition (median{', E=1 / E=3' if dname != 'sim-unseen' else ''})",
                        *times])  # fmt: skip
    return markdown_table(["top-1 (n tests)", *(NAMES.get(n, n) for n in names)], out)


def write_families(rows: Sequence[dict[str, Any]], args: argparse.Namespace, argv: Sequence[str] | None) -> None:
    """One section of docs/performance.md per dataset family present in ``rows``."""
    for family, (title, labels) in FAMILIES.items():
        mine = [r for r in rows if r["dataset"] in labels]
        if not mine:
            continue
        slow = ", ".join(sorted(SLOW & {r["recognizer"] for r in mine}))
        setting = f"trials: {args.trials}, tests per gesture and trial: {args.max_tests or 'all remaining'}"
        if slow:
            trials = f"{args.slow_trials} trial{'s' if args.slow_trials != 1 else ''}"
            setting += f" ({slow}: {trials}, {args.slow_max_tests} tests per gesture and trial)"
        es = " and ".join(args.templates.split(","))
        intro = (
            f"The $1 paper's user-dependent protocol at E = {es} training samples per gesture, {setting}"
            + ("; pooled over users (one sample per user and gesture)" if family == "midair" else "")
            + ". All recognisers in the same run; neither peer rejects anything. Cells: top-1 accuracy (tests)."
        )
        if family == "sim":
            intro += (" Simulated divers: 6 divers x 6 gestures x 10 samples and 5 non-gestures each; the shipped "
                      "database is evaluated on the divers of seed 1000.")  # fmt: skip
        body = f"{intro}\n\n{pivot(mine, labels)}\n\nEvery row of the run:\n\n{table(mine)}"
        path = write_section(f"gesture_accuracy-{family}", f"Gesture accuracy: {title}", command=invocation(argv),
                             machine=machine(), body=body)  # fmt: skip
        print(f"wrote {path}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=3, help="trials per user and E (default 3; the paper used 100)")
    ap.add_argument("--max-tests", type=int, default=None, help="test samples per gesture and trial (default all)")
    ap.add_argument("--slow-trials", type=int, default=1, help="trials for the slow ones: ours-paper, dollarpy")
    ap.add_argument("--slow-max-tests", type=int, default=1, help="tests per gesture and trial for the slow ones")
    ap.add_argument("--datasets", default="dollar,midair,sim", help="comma list of dollar, midair, sim")
    ap.add_argument("--recognizers", default="ours-fast,ours-paper,dollar1,dollarpy", help="comma list")
    ap.add_argument("--templates", default="1,3")
    ap.add_argument("--quick", action="store_true", help="1 trial, 1 test per gesture: a few minutes")
    ap.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    ap.add_argument("--progress", action=argparse.BooleanOptionalAction, default=sys.stderr.isatty())
    add_write_option(ap)
    args = ap.parse_args(argv)
    jit.warm_up()  # time the compiled kernel, not the numpy code that serves while it compiles
    if args.quick:
        args.trials, args.max_tests = 1, 1
    env = os.environ.get("ROBOCHAT_DATASETS")
    datasets: Path | None = Path(env) if env else ROOT.parent / "shared" / "datasets"
    if datasets is not None and not datasets.is_dir():
        print(f"no shared datasets at {datasets}: only simulated divers", file=sys.stderr)
        datasets = None
    templates = [int(v) for v in args.templates.split(",")]
    wanted = [r.strip() for r in args.recognizers.split(",") if r.strip()]
    all_trainers = trainers()
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="robochat-accuracy-") as tmp:
        folders = prepare(Path(tmp), [d.strip() for d in args.datasets.split(",")], datasets)
        from robochat.gestures.evaluation.evaluate import load_samples

        for dname, (folder, pool) in folders.items():
            samples = load_samples(folder)
            if dname == "midair-2d":
                samples = [s for s in samples if not s.gesture.startswith(THREE_D)]
            for rname in wanted:
                slow = rname in SLOW
                t0 = time.perf_counter()
                result = run_protocol(
                    samples,
                    templates=templates,
                    trials=args.slow_trials if slow else args.trials,
                    trainer=all_trainers[rname],
                    pool=pool,
                    max_tests=args.slow_max_tests if slow else args.max_tests,
                    progress=args.progress,
                    label=f"{dname} {rname}",
                )
                seconds = time.perf_counter() - t0
                for e, s in result.items():
                    rows.append(row(dname, e, rname, s, seconds))
                    print(table(rows[-1:]).splitlines()[-1], file=sys.stderr, flush=True)
        if "sim" in folders:
            try:
                from robochat.gestures import default_database
                from robochat.gestures.evaluation.evaluate import evaluate_dataset
                from robochat.gestures.sim.simulate import generate_dataset

                db = default_database()
                generate_dataset(Path(tmp) / "unseen", users=6, samples_per_gesture=10, noise_per_user=5, seed=1000)
                t0 = time.perf_counter()
                s = evaluate_dataset(db, Path(tmp) / "unseen", progress=args.progress)
                rows.append(row("sim-unseen", "-", "default-db", s, time.perf_counter() - t0))
            except Exception as exc:  # noqa: BLE001 - the default database may not be shipped yet
                print(f"default database not evaluated: {exc}", file=sys.stderr)
    print(f"Machine: {machine()}")
    print(
        f"Protocol: user-dependent, trials={args.trials} ({', '.join(sorted(SLOW))}: {args.slow_trials}), "
        f"tests per gesture and trial: {args.max_tests or 'all remaining'} "
        f"({', '.join(sorted(SLOW))}: {args.slow_max_tests}); midair pooled over users\n"
    )
    print(table(rows))
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": machine(), "rows": rows}, indent=1) + "\n")
    if args.write:
        write_families(rows, args, argv)
    return 0


if __name__ == "__main__":
    sys.exit(main())
