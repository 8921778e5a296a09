"""`robochat gestures ...`: train, recognise, evaluate, run the $1 protocol, import real data.

Other parts add subcommands to the same group (vision adds ``record``) with
:func:`add_gesture_command`, from their own ``register`` (which :mod:`robochat.cli` calls
after this module's)::

    from robochat.cli.gestures import add_gesture_command
    p = add_gesture_command("record", "record a gesture from a camera or video")
    p.add_argument(...); p.set_defaults(func=run_record)
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from robochat._progress import elapsed
from robochat.cli._logging import show_progress
from robochat.cli._values import distinct_outputs, positive, positive_int
from robochat.errors import SourceError

__all__ = ["add_gesture_command", "gesture_subparsers", "register"]

_GROUP: argparse._SubParsersAction | None = None  # type: ignore[type-arg]


def gesture_subparsers() -> argparse._SubParsersAction:  # type: ignore[type-arg]
    """The subparsers of ``robochat gestures`` (after :func:`register` ran)."""
    if _GROUP is None:
        raise RuntimeError("robochat.cli.gestures.register() has not run yet")
    return _GROUP


def add_gesture_command(name: str, help: str, **kwargs: Any) -> argparse.ArgumentParser:
    """Add ``robochat gestures <name>``; set its ``func`` with ``set_defaults(func=...)``."""
    return gesture_subparsers().add_parser(name, help=help, description=help, **kwargs)


def _progress_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar on stderr (default: when stderr is a terminal)",
    )


def _database(path: str | None) -> Any:
    from robochat.gestures import GestureDatabase, default_database

    if path is None:
        return default_database()
    if not Path(path).is_file():
        raise SourceError(f"{path}: no such gesture database")
    return GestureDatabase.load(path)


def _samples(folder: str) -> list[Any]:
    from robochat.gestures.evaluation.evaluate import load_samples

    samples = load_samples(folder)
    if not samples:
        raise SourceError(f"{folder}: no samples (expected <dir>/<user>/<gesture>/<sample>.csv)")
    return samples


def _settings(args: argparse.Namespace) -> tuple[Any, tuple[str, ...]]:
    """The ICP config and candidate variants of --method and --oriented."""
    from robochat.gestures import VARIANTS, ICPConfig
    from robochat.gestures.matching.icp import ORIENTED_VARIANTS

    if args.oriented:
        return ICPConfig.oriented(method=args.method), ORIENTED_VARIANTS
    return ICPConfig(method=args.method), VARIANTS


def _cmd_train(args: argparse.Namespace) -> int:
    from robochat.gestures.training import train_database

    distinct_outputs({"the samples": args.dir}, {"--out": args.out})  # never write over a sample
    samples = _samples(args.dir)
    config, variants = _settings(args)
    with elapsed(f"training on {len(samples)} samples", enabled=show_progress(args)):
        db = train_database(samples, per_gesture=args.per_gesture, config=config, variants=variants)
    db.save(args.out)
    print(
        f"trained {len(db.references)} references of {len(db.gestures)} gestures "
        f"({', '.join(db.gestures)}); threshold {db.threshold:.4f}; wrote {args.out}"
    )
    for d in db.decisions:
        print(f"  {d.gesture}: variant {d.variant} {d.action} (vs {d.other})")
    return 0


def _cmd_enrol(args: argparse.Namespace) -> int:
    import time

    from robochat.gestures.training.collisions import check_collisions, render_collisions
    from robochat.gestures.training.enrol import enrol, read_enrolment

    # --out may be --db (the database is read whole, then replaced atomically), never a sample.
    distinct_outputs({"the samples": args.dir}, {"--out": args.out})
    base = _database(args.db)
    samples = read_enrolment(args.dir)
    t0 = time.perf_counter()
    db = enrol(base, samples, diver=Path(args.dir).name)
    db.save(args.out)
    info = db.meta["enrolment"]
    print(
        f"enrolled {info['added']} samples of {', '.join(info['samples'])} "
        f"({info['noise']} non-gestures) into {args.db or 'the shipped database'} "
        f"in {time.perf_counter() - t0:.1f} s; wrote {args.out}"
    )
    for g, t in info["thresholds"].items():
        if t.get("threshold") != t.get("base"):
            print(f"  {g}: threshold {t['base']} -> {t['threshold']}")
    for g, c in info.get("acceptance", {}).items():
        if c.get("cut") != c.get("base"):
            print(f"  {g}: acceptance cut {c['base']} -> {c['cut']}")
    print(render_collisions(check_collisions(db, samples)))
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from robochat.gestures.training.collisions import check_collisions, render_collisions
    from robochat.gestures.training.enrol import read_enrolment

    db = _database(args.db)
    samples = read_enrolment(args.dir) if args.dir is not None else None
    report = check_collisions(db, samples)
    if args.json:
        print(json.dumps(report.to_json(), indent=1))
    else:
        print(render_collisions(report))
    return 0


def _tokens(rec: Any) -> list[str] | None:
    try:
        from robochat.gestures import default_vocabulary

        return list(default_vocabulary().tokens_for(rec)) if rec else []
    except Exception:  # noqa: BLE001 - tokens are a convenience; recognition stands without them
        return None


def _cmd_recognize(args: argparse.Namespace) -> int:
    from robochat.gestures import Recognizer, read_csv

    obs = read_csv(args.file)
    db = _database(args.db)
    rec = Recognizer(db).recognize(obs)
    tokens = _tokens(rec)
    if args.json:
        out = rec.to_json()
        out["tokens"] = tokens
        print(json.dumps(out, indent=1))
        return 0
    if not rec:
        print(f"no gesture: {rec.reason}")
        return 0
    f = rec.features
    line = f"{rec.gesture} (error {rec.error:.4f}, variant {rec.variant}"
    if rec.runner_up:
        line += f", runner-up {rec.runner_up} {rec.runner_up_error:.4f}"
    if rec.passed_over:
        line += f"; passed over {', '.join(rec.passed_over)}, refused by the acceptance model"
    print(line + ")")
    if f is not None:
        hand = f", {f.handedness}-handed" if f.handedness else ""
        print(
            f"  size {f.size:.2f} {f.size_unit}, orientation {f.orientation:.0f} deg, "
            f"duration {f.duration:.2f} s{hand}"
        )
    if tokens:
        print("  tokens: " + " ".join(tokens))
    return 0


def _table(summary: Any, title: str) -> str:
    head = (
        f"{title}: top-1 {summary.top1:.4f}  top-2 {summary.top2:.4f}  n {summary.n}  "
        f"rejected {summary.rejected:.4f}  false accepts {summary.false_accepts}  "
        f"median {summary.ms_median:.3f} ms"
    )
    rows = [head, f"  {'group':<22} {'top-1':>7} {'top-2':>7} {'rejected':>8} {'n':>5}"]
    for name, groups in (("user", summary.per_user), ("gesture", summary.per_gesture)):
        for k, v in groups.items():
            if "top1" in v:
                rows.append(f"  {name} {k:<17} {v['top1']:>7.3f} {v['top2']:>7.3f} {v['rejected']:>8.3f} {v['n']:>5}")
            else:
                rows.append(f"  {name} {k:<17} {'':>7} {'':>7} {'':>8} {v['n']:>5}  false accepts {v['false_accepts']}")
    return "\n".join(rows)


def _cmd_eval(args: argparse.Namespace) -> int:
    from robochat.gestures.evaluation.evaluate import evaluate_dataset, write_report

    db = _database(args.db)
    _samples(args.dir)  # a clear error for a missing or empty folder
    summary = evaluate_dataset(db, args.dir, progress=show_progress(args))
    if args.report:
        files = write_report(summary, args.report, threshold=db.threshold)
        print(f"wrote {len(files)} figures to {args.report}", file=sys.stderr)
    if args.json:
        print(json.dumps(summary.to_json(), indent=1))
    else:
        print(_table(summary, "eval"))
    return 0


def _templates(text: str) -> list[int]:
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected comma-separated integers such as 1,3") from None
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected integers >= 1 such as 1,3")
    return values


def _cmd_protocol(args: argparse.Namespace) -> int:
    from robochat.gestures.evaluation.evaluate import icp_trainer, run_protocol

    samples = _samples(args.dir)
    result = run_protocol(
        samples,
        templates=args.templates,
        trials=args.trials,
        trainer=icp_trainer(*_settings(args)),
        seed=args.seed,
        pool=args.pool,
        max_tests=args.max_tests,
        progress=show_progress(args),
    )
    if args.json:
        print(json.dumps({k: v.to_json() for k, v in result.items()}, indent=1))
    else:
        for k, v in result.items():
            print(_table(v, f"E={k}"))
    return 0


def _cmd_import_dollar(args: argparse.Namespace) -> int:
    from robochat.gestures.data.importers import import_dollar_xml

    distinct_outputs({"SRC": args.src}, {"OUT": args.out})
    print(import_dollar_xml(args.src, args.out, by_speed=not args.by_subject).describe())
    return 0


def _cmd_import_midair(args: argparse.Namespace) -> int:
    from robochat.gestures.data.importers import import_midair_json

    distinct_outputs({"SRC": args.src}, {"OUT": args.out})
    print(import_midair_json(args.src, args.out, scale=args.scale, joint=args.joint).describe())
    return 0


def _usage(parser: argparse.ArgumentParser) -> Any:
    """A command for a bare group: print its help, exit 2 (a usage error)."""

    def run(_args: argparse.Namespace) -> int:
        parser.print_help()
        return 2

    return run


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add ``robochat gestures`` and its subcommands."""
    global _GROUP
    top = sub.add_parser("gestures", help="train, recognise and evaluate gestures; import real data")
    group = top.add_subparsers(dest="gestures_command", metavar="SUBCOMMAND")
    _GROUP = group
    top.set_defaults(func=_usage(top))

    p = add_gesture_command("train", "train a gesture database from a dataset folder")
    p.add_argument("dir", metavar="DIR", help="dataset <DIR>/<user>/<gesture>/<sample>.csv (_noise: non-gestures)")
    p.add_argument("--out", required=True, metavar="DB.json", help="database file to write")
    p.add_argument("--per-gesture", type=positive_int, default=1, metavar="K",
                   help="references per gesture (default 1)")
    p.add_argument("--method", choices=("fast", "paper"), default="fast", help="ICP settings (default fast)")
    p.add_argument("--oriented", action="store_true",
                   help="gestures differ by direction (swipes): no rotation invariance, identity variant only")
    _progress_flag(p)
    p.set_defaults(func=_cmd_train)

    p = add_gesture_command("enrol", "adapt a database to one diver from 1-3 samples per gesture")
    p.add_argument("dir", metavar="DIR", help="one diver's <DIR>/<gesture>/<sample>.csv (_noise: non-gestures)")
    p.add_argument("--out", required=True, metavar="DB.json", help="database file to write")
    p.add_argument("--db", metavar="BASE.json", help="base database (default: the shipped one)")
    p.set_defaults(func=_cmd_enrol)

    p = add_gesture_command("check", "report the pairs of gestures a diver's samples put close together")
    p.add_argument("db", metavar="DB", help="a gesture database (.json)")
    p.add_argument("dir", metavar="DIR", nargs="?", default=None,
                   help="the diver's <DIR>/<gesture>/<sample>.csv (default: the database's enrolled references)")
    p.add_argument("--json", action="store_true", help="print the margins as JSON")
    p.set_defaults(func=_cmd_check)

    p = add_gesture_command("recognize", "recognise one observation CSV (t,marker,x,y)")
    p.add_argument("file", metavar="FILE.csv")
    p.add_argument("--db", metavar="DB.json", help="database (default: the shipped one)")
    p.add_argument("--json", action="store_true", help="print the recognition as JSON")
    p.set_defaults(func=_cmd_recognize)

    p = add_gesture_command("eval", "evaluate a database on a dataset folder")
    p.add_argument("--db", metavar="DB.json", help="database (default: the shipped one)")
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--json", action="store_true", help="print the numbers as JSON")
    p.add_argument("--report", metavar="DIR", help="write PNG figures (paper Fig. 6-9) into DIR")
    _progress_flag(p)
    p.set_defaults(func=_cmd_eval)

    p = add_gesture_command("protocol", "the $1 paper's user-dependent protocol on a dataset folder")
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--templates", type=_templates, default=[1, 3], metavar="E,E", help="templates per gesture (1,3)")
    p.add_argument("--trials", type=positive_int, default=10, metavar="N", help="random trials per user (default 10)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-tests", type=positive_int, default=None, metavar="K",
                   help="test at most K samples per gesture and trial (1: exactly the $1 paper)")
    p.add_argument("--pool", action="store_true", help="treat all users as one (one sample per user and gesture)")
    p.add_argument("--method", choices=("fast", "paper"), default="fast", help="ICP settings (default fast)")
    p.add_argument("--oriented", action="store_true",
                   help="gestures differ by direction (swipes): no rotation invariance, identity variant only")
    p.add_argument("--json", action="store_true", help='print {"1": {...}, "3": {...}} as JSON')
    _progress_flag(p)
    p.set_defaults(func=_cmd_protocol)

    imp = add_gesture_command("import", "convert real gesture data into observation CSVs")
    isub = imp.add_subparsers(dest="import_format", metavar="FORMAT")
    imp.set_defaults(func=_usage(imp))
    p = isub.add_parser("dollar-xml", help="the $1 unistroke logs (<Gesture>/<Point X Y T>)")
    p.add_argument("src", metavar="SRC", help="an XML file or a folder (searched recursively)")
    p.add_argument("out", metavar="OUT", help="dataset folder to write")
    p.add_argument("--by-subject", action="store_true", help="one user per subject (default: subject-speed)")
    p.set_defaults(func=_cmd_import_dollar)
    p = isub.add_parser("midair-json", help="mid-air JSON trajectories (strokes of {x, y, z, t})")
    p.add_argument("src", metavar="SRC", help="a JSON file, a folder or a .tar.xz archive")
    p.add_argument("out", metavar="OUT", help="dataset folder to write")
    p.add_argument("--scale", type=positive("scale factor"), default=None,
                   help="multiply x and y (default: metres to mm)")  # fmt: skip
    p.add_argument("--joint", default="Palm", help="joint of SHREC-style files (paths.<joint>)")
    p.set_defaults(func=_cmd_import_midair)
