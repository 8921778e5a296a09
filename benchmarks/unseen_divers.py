"""The shipped database on divers and people its training never saw (issue 11 targets).

    python benchmarks/unseen_divers.py [--db DB.json] [--json out.json] [--write]

Test sets (none of them trains or calibrates anything):

- ``test families``: the families of ``robochat.gestures.sim.families.TEST_FAMILIES``, which no
  training ever used (4 divers each, 6 samples per gesture, 12 non-gestures each, seed 1);
- ``training families, new divers``: the other families, divers of seed 1 (training: seed 0);
- ``old simulator``: ``generate_dataset(seed=S, noise_per_user=10)``, S = 1, 2 (training: 0);
- ``$1 s05-s06``: real pen strokes of two people not used in training (their triangles and
  rectangles as ``triangle`` and ``square``, their 14 other classes as non-gestures).

Each row: accepted and correct, rejected, accepted as another gesture, non-gestures accepted.
Then the operating curve: the database's own calibration (``curve`` in its sidecar,
held-out scores of the training folds) and, for the same thresholds, what the test sets get.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import machine  # noqa: E402
from _report import add_write_option, invocation, markdown_table, write_section  # noqa: E402

from robochat._resources import shared_file  # noqa: E402
from robochat.errors import SourceError  # noqa: E402
from robochat.gestures import default_database, iter_dataset  # noqa: E402
from robochat.gestures.acceptance import AcceptanceModel  # noqa: E402
from robochat.gestures.database import GestureDatabase  # noqa: E402
from robochat.gestures.sim.families import TEST_FAMILIES, TRAIN_FAMILIES, family_samples  # noqa: E402
from robochat.gestures.sim.simulate import generate_dataset  # noqa: E402
from robochat.gestures.training.budget import shifted  # noqa: E402
from robochat.gestures.training.calibrate import Scored, decide, score_samples, summarise_decisions, summarise_scores  # noqa: E402
from robochat.gestures.training.corpus import PEN_TEST_SUBJECTS, load_pen  # noqa: E402
from robochat.gestures.training.sidecar import with_curves  # noqa: E402


def test_scores(db: GestureDatabase, pen: bool = True) -> list[Scored]:
    out = score_samples(
        db, family_samples(TEST_FAMILIES, divers=4, per_gesture=6, noise=12, seed=1), population="test families"
    )
    out += score_samples(
        db,
        family_samples(TRAIN_FAMILIES, divers=1, per_gesture=6, noise=8, seed=1),
        population="training families, new divers",
    )
    with tempfile.TemporaryDirectory() as tmp:
        for seed in (1, 2):
            generate_dataset(Path(tmp) / str(seed), seed=seed, noise_per_user=10)
            out += score_samples(db, iter_dataset(Path(tmp) / str(seed)), population="old simulator, seeds 1-2")
    if pen:
        try:
            out += score_samples(db, load_pen(PEN_TEST_SUBJECTS), population="$1 s05-s06 (pen)")
        except SourceError as exc:
            print(f"no pen strokes: {exc}", file=sys.stderr)
    return out


def _curve_table(curve: list[dict], scores: list[Scored], pops: list[str], chosen: object, thr: dict) -> str:  # type: ignore[type-arg]
    """The acceptance model's operating curve: calibration and test sets, one row per error cost."""
    nested = all("nested" in pt for pt in curve)
    head = ["error cost", "calibration: sim correct / non-gestures", "calibration: pen correct / non-gestures"]
    if nested:
        head += ["nested: sim correct / non-gestures", "nested: pen correct / non-gestures"]
    head += [f"{p}: correct / non-gestures" for p in pops]
    rows = []
    for pt in curve:
        m = AcceptanceModel.from_json(pt["acceptance"])
        t = summarise_decisions(scores, lambda s, m=m: decide(s, m, thr))
        mark = " (default, before the budget)" if chosen is not None and float(pt["cost"]) == float(chosen) else ""
        cells = [f"{pt['cost']:g}{mark}"]
        for pop in ("sim", "pen"):
            cells.append(f"{_pct(pt['correct'].get(pop, math.nan))} / {_pct(pt['false_accepts'].get(pop, math.nan))}")
        if nested:
            cells += [_rates(pt["nested"].get(pop, {})) for pop in ("sim", "pen")]
        cells += [_rates(t[p]) for p in pops]
        rows.append(cells)
    return (
        "Operating curve. Each row's acceptance models are fitted on the held-out scores of the "
        "training folds (calibration columns) for one error cost; the other columns are what "
        "the test sets get with them (chosen without looking at them)."
        + (
            " The nested columns decide each training fold by models fitted on the other folds"
            " alone: what the fit does for divers it never saw, where the calibration columns"
            " judge it on its own data."
            if nested
            else ""
        )
        + "\n\n"
        + markdown_table(head, rows)
    )


def _budget_table(calibration: dict, scores: list[Scored], pops: list[str]) -> str:  # type: ignore[type-arg]
    """The budget's operating curve: per budget, the cut offsets, the nested rates they were
    chosen on, and what the test sets get with the cost point's models so shifted."""
    base = next(pt for pt in calibration["acceptance_curve"] if float(pt["cost"]) == float(calibration["cost"]))
    model = AcceptanceModel.from_json(base["acceptance"])
    head = ["budget", "cut offsets", "nested: sim correct / non-gestures", "nested: pen correct / non-gestures"]
    head += [f"{p}: correct / rejected / non-gestures" for p in pops]
    rows = []
    for pt in calibration["budget_curve"]:
        mark = " (default)" if float(pt["budget"]) == float(calibration.get("budget", math.nan)) else ""
        m = shifted(model, pt["offsets"])
        t = summarise_decisions(scores, lambda s, m=m: decide(s, m, {}))
        offsets = ", ".join(f"{g} {v:+g}" for g, v in pt["offsets"].items()) or "none"
        cells = [f"{100 * pt['budget']:g} %{mark}", offsets]
        cells += [_rates(pt["nested"].get(pop, {})) for pop in ("sim", "pen")]
        cells += [_rates(t[p], "correct", "rejected", "false_accepts") for p in pops]
        rows.append(cells)
    return (
        "Budget curve. The default point starts from the cost-8 models and lowers cuts while, on the "
        "nested rates, no population's false accepts (nor wrong gestures) exceed the budget "
        "(robochat.gestures.training.budget; chosen on the calibration folds alone). The test columns are "
        "what the test sets get at each budget.\n\n" + markdown_table(head, rows)
    )


def _ratio_table(calibration: dict) -> str:  # type: ignore[type-arg]
    """The acceptance model's own ratio test: per bound, the nested rates and objective it was chosen on."""
    rows = []
    for pt in calibration["ratio_curve"]:
        mark = " (default)" if float(pt["max_ratio"]) == float(calibration.get("model_max_ratio", math.nan)) else ""
        label = f"{pt['max_ratio']:g}{mark}" + (", none" if float(pt["max_ratio"]) >= 1.0 else "")
        cells = [label, f"{pt['objective']:.4f}"]
        cells += [_rates(pt["nested"].get(pop, {})) for pop in ("sim", "pen")]
        rows.append(cells)
    head = ["model's ratio test (error / rival's)", "nested objective", "nested: sim correct / non-gestures",
            "nested: pen correct / non-gestures"]  # fmt: skip
    return (
        "The acceptance model's own ratio test (AcceptanceModel.max_ratio), chosen on the nested "
        f"objective (correct minus {calibration.get('cost', 8):g} x errors, summed over the populations) "
        "before the cost and budget points above; the database's thresholds keep their own.\n\n"
        + markdown_table(head, rows)
    )


def _rates(v: dict, *keys: str) -> str:  # type: ignore[type-arg]
    """``v``'s rates (correct / false accepts unless ``keys`` name others) as one cell."""
    return " / ".join(_pct(v.get(k, math.nan)) for k in keys or ("correct", "false_accepts"))


def _pct(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{100 * v:.1f} %"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--db", help="database (default: the shipped one)")
    ap.add_argument("--json", help="write the numbers here")
    ap.add_argument("--no-pen", action="store_true")
    add_write_option(ap)
    args = ap.parse_args(argv)
    db = GestureDatabase.load(args.db) if args.db else default_database()
    scores = test_scores(db, pen=not args.no_pen)
    thr = {g: db.threshold_for(g) for g in db.gestures}
    alone = summarise_scores(scores, thr)
    model = db.acceptance
    summ = alone if model is None else summarise_decisions(scores, lambda s: decide(s, model, thr))
    pops = list(dict.fromkeys(s.population for s in scores))
    rows = []
    for p in pops:
        v = summ[p]
        rows.append(
            [
                p,
                int(v["n"]),
                _pct(v["correct"]),
                _pct(v["rejected"]),
                _pct(v["wrong"]),
                f"{round(v['false_accepts'] * v['noise'])} of {int(v['noise'])} ({_pct(v['false_accepts'])})",
                f"{_pct(alone[p]['correct'])} / {round(alone[p]['false_accepts'] * v['noise'])}",
            ]
        )
    body = markdown_table(
        [
            "held-out set",
            "gestures",
            "accepted and correct",
            "rejected",
            "accepted as another",
            "non-gestures accepted",
            "thresholds alone: correct / non-gestures",
        ],
        rows,
    )
    body += (
        "\n\nDecided as the recogniser decides: by the acceptance model where the database has one "
        "(docs/gestures.md), else by the thresholds; the last column is the same database "
        "deciding by its thresholds alone."
    )
    # the curves are kept beside the database (not loaded by a dive): training/sidecar.py
    db_path = args.db or shared_file("gestures", "default_db.json")
    calibration = with_curves(db, db_path).meta.get("calibration") or {}
    chosen = calibration.get("cost")
    if model is not None and calibration.get("acceptance_curve"):
        body += "\n\n" + _curve_table(calibration["acceptance_curve"], scores, pops, chosen, thr)
        if calibration.get("budget_curve"):
            body += "\n\n" + _budget_table(calibration, scores, pops)
        if calibration.get("ratio_curve"):
            body += "\n\n" + _ratio_table(calibration)
    curve = calibration.get("curve") or []
    if curve and model is None:
        head = ["error cost", "calibration: sim correct / non-gestures", "calibration: pen non-gestures"]
        head += [f"{p}: correct / non-gestures" for p in pops]
        crow = []
        for pt in curve:
            t = summarise_scores(scores, pt["thresholds"])
            mark = " (default)" if chosen is not None and float(pt["cost"]) == float(chosen) else ""
            cells = [
                f"{pt['cost']:g}{mark}",
                f"{_pct(pt['correct'].get('sim', math.nan))} / {_pct(pt['false_accepts'].get('sim', math.nan))}",
                _pct(pt["false_accepts"].get("pen", math.nan)),
            ]
            cells += [f"{_pct(t[p]['correct'])} / {_pct(t[p]['false_accepts'])}" for p in pops]
            crow.append(cells)
        body += (
            "\n\nOperating curve. Each row's thresholds are chosen on the held-out scores of the "
            "training folds (calibration columns) for one error cost; the other columns are what "
            "the test sets get with them (chosen without looking at them).\n\n" + markdown_table(head, crow)
        )
    where = machine()  # one reading of the load for the printed, written and JSON copies
    print(f"Machine: {where}\n\n{body}")
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": where, "summary": summ}, indent=1) + "\n")
    if args.write:
        write_section(
            "unseen_divers",
            "Gestures on divers and people the training never saw",
            command=invocation(argv),
            machine=where,
            body=body,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
