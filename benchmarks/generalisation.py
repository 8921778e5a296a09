"""Generalisation measured across sources: train on one simulator, test on the other (issue 24).

    python benchmarks/generalisation.py [--methods fast,vertex] [--paper-every 8] [--cache DIR]
                                        [--json out.json] [--write]

Every database here is trained and calibrated on one source and tested on another, so that no
figure comes from a source that was also trained on:

- ``classic -> families``: trained on the old simulator (``generate_dataset``, 6 divers, seed 0),
  tested on one diver of each of the 11 families of ``robochat.gestures.sim.families`` (seed 1);
- ``families -> classic``: the other way round (one diver per family, seed 0; 6 divers of the
  old simulator, seed 1);
- ``simulators -> $1 pen`` and ``simulators -> 3DTCGS mid-air``: trained on both simulators'
  training divers, tested on real people: the $1 pen logs (every subject of the shared copy)
  and the 3DTCGS mid-air set (13 people), their triangles and rectangles as triangle and
  square, every other class a non-gesture.

The thresholds and the acceptance model of a one-simulator database are fitted, as the shipped
database's are, on held-out scores: folds of that simulator's own divers, each scored by a
database trained without it. The two-simulator database is calibrated on each simulator's
training divers scored by the database of the other simulator.

Headline: **best match correct**, the share of gestures whose best-ranked gesture is right
before any acceptance (what ranking alone achieves), beside the decisions: accepted and
correct, rejected, accepted as another gesture, non-gestures accepted. Methods: ``fast``
(today's default matching), ``vertex`` (the same references, ICP's errors re-weighed by the
vertex chains, ``ICPConfig(vertex_weight=2)``; ``vertex@W`` or ``vertex@W/T`` for other weights
and numbers of gestures compared), ``vertexicp`` (the same ranking, the acceptance model
weighing ICP's own error: ``vertex_evidence="icp"``) and ``paper`` (``ICPConfig(method="paper")``: the paper's ICP
on the same reference samples; it is hundreds of times slower, so it runs on every
``--paper-every``-th test sample of each class and decides by the thresholds its own training
calibrates, without an acceptance
model). The last row of each direction is, for contrast only, the same simulator's new divers.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _crosssource as cs  # noqa: E402
from _machine import machine  # noqa: E402
from _report import add_write_option, invocation, markdown_table, write_section  # noqa: E402

from robochat.errors import SourceError  # noqa: E402
from robochat.gestures.config import ICPConfig  # noqa: E402
from robochat.gestures.database import GestureDatabase  # noqa: E402
from robochat.gestures.observation import Sample  # noqa: E402
from robochat.gestures.training.calibrate import Scored, decide, score_samples  # noqa: E402
from robochat.gestures.training.train import train_database  # noqa: E402

VERTEX_WEIGHT = 2.0
VERTEX_TOP = 3
PEN_SUBJECTS = ("s01", "s02", "s03", "s04", "s05", "s06")


def _same(db: GestureDatabase) -> GestureDatabase:
    return db


Method = Callable[[GestureDatabase], GestureDatabase]


def _vertex(weight: float, top: int = VERTEX_TOP, evidence: str = "weighed") -> Method:
    def method(db: GestureDatabase) -> GestureDatabase:
        cfg = replace(db.config, vertex_weight=weight, vertex_top=top, vertex_evidence=evidence)
        return replace(db, config=cfg)

    return method


#: Matching methods that reuse the trained references as they are (they change only how an
#: observation is matched and ranked); each maps a trained database to the one to score with.
#: ``vertex``: ICP re-weighed by the vertex chains (``ICPConfig.vertex_weight``), the acceptance
#: model weighing the re-weighed error; ``vertexicp``: the same, the model weighing ICP's own.
METHODS: dict[str, Callable[[GestureDatabase], GestureDatabase]] = {
    "fast": _same,
    "vertex": _vertex(VERTEX_WEIGHT),
    "vertexicp": _vertex(VERTEX_WEIGHT, evidence="icp"),
}


def method_of(name: str) -> Callable[[GestureDatabase], GestureDatabase]:
    """The method called ``name`` (:data:`METHODS`, or ``vertex@W``, ``vertex@W/T``, and the same
    for ``vertexicp``: weight W, the T best gestures compared); KeyError otherwise."""
    base, at, spec = name.partition("@")
    if at and base in ("vertex", "vertexicp"):
        w, _, t = spec.partition("/")
        return _vertex(float(w), int(t) if t else VERTEX_TOP, "icp" if base == "vertexicp" else "weighed")
    return METHODS[name]


def paper_database(db: GestureDatabase, samples: Sequence[Sample]) -> GestureDatabase:
    """The same reference samples as ``db``'s, trained for the paper's method (its own
    pre-processing), with the thresholds that training calibrates from them."""
    by_path = {f"{s.user}/{s.gesture}/{s.path.name}": s for s in samples}
    refs = [by_path[r.source] for r in db.references if r.source in by_path]
    return train_database(refs, per_gesture=len(refs), config=ICPConfig(method="paper"))


def rates(scores: Sequence[Scored], decision: Callable[[Scored], str | None]) -> dict[str, float]:
    """Counts of one test set: gestures, best match correct (all, half arrow), decisions."""
    g = [s for s in scores if s.is_gesture]
    ng = [s for s in scores if not s.is_gesture]
    half = [s for s in g if s.truth == "half_arrow"]
    dec = [(s, decision(s)) for s in g]
    return {
        "n": len(g),
        "best": sum(s.best == s.truth for s in g),
        "half_n": len(half),
        "half_best": sum(s.best == s.truth for s in half),
        "half_correct": sum(d == s.truth for s, d in dec if s.truth == "half_arrow"),
        "correct": sum(d == s.truth for s, d in dec),
        "rejected": sum(d is None for _s, d in dec),
        "wrong": sum(d is not None and d != s.truth for s, d in dec),
        "noise": len(ng),
        "false_accepts": sum(decision(s) is not None for s in ng),
    }


def _by_model(thr: dict[str, float], model: object) -> Callable[[Scored], str | None]:
    return lambda s: decide(s, model, thr)  # type: ignore[arg-type]


def _by_threshold(db: GestureDatabase) -> Callable[[Scored], str | None]:
    def decision(s: Scored) -> str | None:
        ok = s.best is not None and s.passed and s.error <= db.threshold_for(s.best)
        return s.best if ok else None

    return decision


def run_methods(cal_scores: Callable[[str], list[Scored]], db: GestureDatabase, tests: dict[str, list[Sample]],
                methods: Sequence[str]) -> dict[str, dict[str, dict[str, float]]]:  # fmt: skip
    """Per method and test set, :func:`rates` of ``db`` calibrated on ``cal_scores(method)``."""
    out: dict[str, dict[str, dict[str, float]]] = {}
    for m in methods:
        t0 = time.perf_counter()
        thr, model = cs.fit(cal_scores(m), db.gestures)
        scorer = method_of(m)(db)
        out[m] = {name: rates(score_samples(scorer, got), _by_model(thr, model)) for name, got in tests.items()}
        print(f"  {m}: {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    return out


def every_nth(samples: Sequence[Sample], every: int) -> list[Sample]:
    """Every ``every``-th sample of each class (each gesture, each non-gesture class)."""
    seen: dict[str, int] = {}
    out = []
    for s in samples:
        k = seen[s.gesture] = seen.get(s.gesture, -1) + 1
        if k % every == 0:
            out.append(s)
    return out


def run_paper(db: GestureDatabase, train: Sequence[Sample], tests: dict[str, list[Sample]], every: int) -> dict:  # type: ignore[type-arg]
    """The paper's method on every ``every``-th sample of each test set."""
    t0 = time.perf_counter()
    pdb = paper_database(db, train)
    got = {name: rates(score_samples(pdb, every_nth(s, every)), _by_threshold(pdb)) for name, s in tests.items()}
    print(f"  paper: {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    return got


def _pct(k: float, n: float) -> str:
    return "-" if not n else f"{100 * k / n:.1f} %"


def table(results: dict[str, dict[str, dict[str, dict[str, float]]]]) -> str:
    """One row per direction, test set and method."""
    head = ["trained on -> tested on", "method", "gestures", "best match correct", "half arrow best / accepted",
            "accepted and correct", "rejected", "accepted as another", "non-gestures accepted"]  # fmt: skip
    rows = []
    for direction, per_method in results.items():
        for m, per_test in per_method.items():
            for test, v in per_test.items():
                half = f"{v['half_best']:.0f} / {v['half_correct']:.0f} of {v['half_n']:.0f}" if v["half_n"] else "-"
                rows.append([f"{direction}: {test}", m, f"{v['n']:.0f}",
                             f"**{_pct(v['best'], v['n'])}** ({v['best']:.0f})", half,
                             _pct(v["correct"], v["n"]), _pct(v["rejected"], v["n"]), f"{v['wrong']:.0f}",
                             f"{v['false_accepts']:.0f} of {v['noise']:.0f}"])  # fmt: skip
    return markdown_table(head, rows)


def _sources(args: argparse.Namespace) -> dict[str, list[Sample]]:
    print("sources ...", file=sys.stderr, flush=True)
    src = {
        "classic-train": cs.classic(0, users=6, per_gesture=5, noise=5),
        "classic-test": cs.classic(1, users=6, per_gesture=5, noise=5),
        "families-train": cs.families(0, divers=1, per_gesture=4, noise=4),
        "families-test": cs.families(1, divers=1, per_gesture=5, noise=5),
    }
    for name, load in (("pen", lambda: cs.pen(PEN_SUBJECTS)), ("midair", cs.midair)):
        try:
            src[name] = [] if args.no_real else load()
        except SourceError as exc:
            print(f"no {name} data: {exc}", file=sys.stderr)
            src[name] = []
    return src


def _directions(src: dict[str, list[Sample]], methods: Sequence[str], every: int, cache: Path | None) -> dict:  # type: ignore[type-arg]
    """Every direction's results (see the module docstring)."""
    out: dict[str, dict] = {}  # type: ignore[type-arg]
    cals = {}
    for a, b in (("classic", "families"), ("families", "classic")):
        print(f"{a} -> {b}", file=sys.stderr, flush=True)
        cal = cals[a] = cs.calibrated(src[f"{a}-train"], a, cache)
        tests = {b: src[f"{b}-test"], f"{a}, new divers (contrast only)": src[f"{a}-test"]}
        out[f"{a}"] = run_methods(lambda m, cal=cal: cs.held_out(cal, method_of(m)), cal.db, tests, methods)
        if every:
            out[f"{a}"]["paper"] = run_paper(cal.db, cal.samples, tests, every)
    real = {k: src[k] for k in ("pen", "midair") if src[k]}
    if real:
        print("simulators -> real people", file=sys.stderr, flush=True)
        both = src["classic-train"] + src["families-train"]
        db = cs.trained(both, "both", cache)

        def cross(m: str) -> list[Scored]:
            f = method_of(m)
            return cs.score_with(cals["families"].db, f, src["classic-train"], "sim") + cs.score_with(
                cals["classic"].db, f, src["families-train"], "sim"
            )

        names = {"pen": "$1 pen (real)", "midair": "3DTCGS mid-air (real)"}
        tests = {names[k]: v for k, v in real.items()}
        out["both simulators"] = run_methods(cross, db, tests, methods)
        if every:
            out["both simulators"]["paper"] = run_paper(db, both, tests, every * 5)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--methods", default=",".join(METHODS), help=f"comma list of {', '.join(METHODS)}")
    ap.add_argument("--paper-every", type=int, default=8, help="the paper's method on every N-th test sample (0: off)")
    ap.add_argument("--no-real", action="store_true", help="simulators only (no pen or mid-air data)")
    ap.add_argument("--json", help="write the counts here")
    ap.add_argument("--cache", help="keep the trained databases in this folder and reuse them (same data, same result)")
    add_write_option(ap)
    args = ap.parse_args(argv)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = [m for m in methods if m not in METHODS and not m.startswith(("vertex@", "vertexicp@"))]
    if unknown:
        ap.error(f"unknown method(s) {', '.join(unknown)}; expected some of {', '.join(METHODS)}")
    t0 = time.perf_counter()
    cache = Path(args.cache) if args.cache else None
    results = _directions(_sources(args), methods, args.paper_every, cache)
    where = machine()
    body = table(results) + (
        "\n\nBest match correct: the best-ranked gesture is the drawn one, before acceptance. The decisions are "
        "the recogniser's (thresholds and acceptance model fitted on held-out folds of the training source only; "
        "the paper's method by its own training's thresholds, on every "
        f"{args.paper_every}-th test sample of each class, 5x sparser on the real sets). Real sets: triangles and "
        "rectangles as triangle and square, every other class a non-gesture. "
        f"Wall time {time.perf_counter() - t0:.0f} s."
    )
    print(f"Machine: {where}\n\n{body}")
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": where, "results": results}, indent=1) + "\n")
    if args.write:
        write_section("generalisation", "Generalisation across sources (leave one simulator out)",
                      command=invocation(argv), machine=where, body=body)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
