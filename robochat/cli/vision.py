"""`robochat` subcommands of the vision part: watch, markers, cards, replay, demo, gestures record."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from tqdm import tqdm

from robochat._progress import FrameProgress
from robochat.cli._logging import add_quiet_option, show_progress
from robochat.cli._signals import stop_signals
from robochat.cli._values import distinct_outputs, non_negative, positive, positive_int
from robochat.cli.backends import add_backend_arguments, close_backend, open_backend
from robochat.cli.language import add_json_option, add_profile_option, profile_from_args
from robochat.errors import InputError, SourceError

# robochat.vision.tracking.DETECTORS, spelt out: the parser must not load OpenCV.
DETECTORS = ("tracking", "fast", "classic", "aruco3")

__all__ = ["register"]

#: Seconds a program read back waits for the diver's EXECUTE or OK (``--confirm`` alone).
CONFIRM_SECONDS = 20.0


def _dictionary(name: str) -> str:
    """``--dict``: a bad value is a usage error (exit 2), like every bad option value."""
    from robochat.vision.markers import dictionary_size

    try:
        dictionary_size(name)
    except InputError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return name


def _label(text: str) -> str:
    if not text or "/" in text or "\\" in text or text.startswith("."):
        raise argparse.ArgumentTypeError(f"{text!r}: expected a gesture name such as 'triangle' (or '_noise')")
    return text


def _printer(quiet: bool) -> Any:
    from robochat.live.feedback import FeedbackEvent, describe, topic

    def show(ev: FeedbackEvent) -> None:
        if topic(ev) != "card" and not quiet:  # cards are echoed by their token line
            tqdm.write(describe(ev))  # above the progress bar, which is redrawn below it
            sys.stdout.flush()

    return show


def _summary(res: Any) -> str:
    p = res.pose
    fps = res.frames / res.elapsed if res.elapsed > 0 else float("inf")
    return (
        f"{res.frames} frames, {res.duration:.2f} s of source in {res.elapsed:.2f} s ({fps:.0f} frames/s); "
        f"{len(res.programs)} program(s); robot at x={p.x:.2f} y={p.y:.2f} depth={p.depth:.2f} heading={p.heading:.1f}"
    )


def _cmd_watch(args: argparse.Namespace) -> int:
    from robochat.live.camera import watch

    distinct_outputs(
        {"the source": args.source, "--deck": args.deck, "--db": args.db, "--profile": args.profile},
        {"--annotate": args.annotate, "--trace": args.trace, "--journal": args.journal,
         "--telemetry": args.telemetry},
    )
    progress = FrameProgress("watch", enabled=show_progress(args))
    profile = profile_from_args(args)
    with stop_signals():  # SIGTERM and SIGHUP act as Ctrl-C: the e-stop, then the vehicle disarmed
        backend = open_backend(args, profile)
        try:
            res = watch(
                args.source, deck=args.deck, database=args.db, backend=backend, profile=profile,
                annotate=args.annotate, trace=args.trace, journal=args.journal, telemetry=args.telemetry,
                on_event=_printer(args.quiet),
                progress=progress, fps=args.fps, hold=args.hold, timeout=args.timeout, detector_mode=args.detector,
                reconnect=args.reconnect, topic=args.topic,
                grammar=args.grammar, confirm=args.confirm, motion=args.motion_answers,
            )  # fmt: skip
        except KeyboardInterrupt as exc:
            return _interrupted(exc)
        finally:
            progress.close()
            close_backend(backend)
    print(_summary(res))
    for what, path in (("annotated video", args.annotate), ("trace", args.trace), ("journal", args.journal)):
        if path:
            print(f"{what}: {path}")
    status = _session_status(res)
    if res.truncated:
        print(
            f"warning: {args.source}: the video's header promises {res.expected_frames} frames, but only "
            f"{res.frames} could be decoded (a truncated or damaged file)",
            file=sys.stderr,
        )
        status = 1
    return status


def _session_status(res: Any) -> int:
    """1 when a program of the session failed or was e-stopped, or the e-stop was triggered at
    all (each said on stderr), else 0: the same as ``run`` after an e-stop."""
    bad = res.failures()
    for ev in bad:
        what = "failed" if ev.status == "failed" else "was e-stopped"
        print(f"error: program {ev.program} {what} at {ev.t:.2f} s", file=sys.stderr)
    stops = res.of("estop")
    if stops and not bad:
        print(f"error: emergency stop at {stops[0].t:.2f} s ({stops[0].reason})", file=sys.stderr)
    return 1 if bad or stops else 0


def _interrupted(exc: KeyboardInterrupt) -> int:
    """Ctrl-C, SIGTERM or SIGHUP during a session: the library has e-stopped the robot; exit 1, as ``run``."""
    print(f"error: emergency stop (interrupted ({exc or 'Ctrl-C'})): the session was stopped", file=sys.stderr)
    return 1


def _cmd_replay(args: argparse.Namespace) -> int:
    from robochat.live.replay import replay

    distinct_outputs(
        {"the journal replayed": args.journal_file, "--db": args.db, "--profile": args.profile},
        {"--trace": args.trace, "--journal": args.journal, "--telemetry": args.telemetry},
    )
    profile = profile_from_args(args)
    with stop_signals():  # SIGTERM and SIGHUP act as Ctrl-C: the e-stop
        backend = open_backend(args, profile)
        try:
            res = replay(
                args.journal_file, database=args.db, backend=backend, profile=profile,
                trace=args.trace, journal=args.journal, telemetry=args.telemetry, on_event=_printer(args.quiet),
                grammar=args.grammar,
                confirm=args.confirm, motion=args.motion_answers,
            )  # fmt: skip
        except KeyboardInterrupt as exc:
            return _interrupted(exc)
        finally:
            close_backend(backend)
    print(_summary(res))
    return _session_status(res)


def _cmd_markers(args: argparse.Namespace) -> int:

    from robochat.vision.markers import MarkerDetector
    from robochat.vision.sources import read_image

    detector = MarkerDetector(args.dict, mode=args.detector)
    report: list[dict[str, Any]] = []
    for name in args.images:
        if not Path(name).is_file():
            raise SourceError(f"{name}: no such image")
        image = read_image(name)
        det = detector.detect(image)
        markers = [{k: v for k, v in m.to_dict().items() if k != "t"} for m in det.markers]  # a still has no time
        report.append({"file": name, "dictionary": args.dict, "markers": markers})
        if not args.json:
            print(f"{name}: {len(det.markers)} marker(s) of {args.dict}")
            for m in det.markers:
                print(f"  id {m.id:4d}  centre ({m.centre[0]:7.1f}, {m.centre[1]:7.1f})  side {m.side:6.1f} px")
    if args.json:
        print(json.dumps(report if len(report) != 1 else report[0], indent=2))
    return 0


def _cmd_cards(args: argparse.Namespace) -> int:
    from robochat.cli._output import EXIT_USAGE, report
    from robochat.vision.deck import default_deck, load_deck
    from robochat.vision.printing import card_layout, print_deck

    try:
        layout = card_layout(args.paper, args.card_mm)
    except InputError as err:  # a bad option value: a usage error
        report(err)
        return EXIT_USAGE
    deck = load_deck(args.deck, profile=profile_from_args(args)) if args.deck else default_deck()
    files = print_deck(deck, args.out, paper=args.paper, card_mm=args.card_mm)
    n = len(deck.cards) + 2
    print(
        f"{n} cards ({len(deck.cards)} tokens + origin and free gesture cards) of deck {deck.name!r}, "
        f"{args.card_mm:g} mm markers, {layout.per_page} to a {layout.paper} page:"
    )
    for f in files:
        print(f"  {f}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from robochat.live.demo import FIG1, run_demo

    print(f"robochat demo: a diver programs the square patrol of the paper's Fig. 1:\n  {FIG1}")
    print("cards for 4 REPEAT 9 0 ANGLE, the gesture 'two' for the 2, cards for the rest", flush=True)
    bars: dict[str, FrameProgress] = {}

    def progress(stage: str, i: int, n: int | None) -> None:
        if stage not in bars:
            for bar in bars.values():  # one stage at a time: the previous one is over
                bar.close()
            bars[stage] = FrameProgress(f"{stage:9s}", enabled=show_progress(args))
        bars[stage](i, n)

    t0 = time.perf_counter()
    with stop_signals():  # SIGTERM and SIGHUP act as Ctrl-C: the e-stop
        backend = open_backend(args, profile_from_args(args))
        try:
            res = run_demo(args.out, seed=args.seed, database=args.db, on_event=_printer(args.quiet), progress=progress,
                           backend=backend)  # fmt: skip
        except KeyboardInterrupt as exc:
            return _interrupted(exc)
        finally:
            close_backend(backend)
    for bar in bars.values():
        bar.close()
    print(_summary(res.session))
    folder = res.folder.resolve()
    print(f"demo folder: {folder}")
    for name, what in (
        ("scene.avi", "the rendered diver scene (input)"), ("annotated.avi", "what the robot saw and understood"),
        ("journal.jsonl", "every token, gesture, program and action"), ("trace.jsonl", "the robot's actions"),
        ("path.png", "the path swum"), ("telemetry.jsonl", "the robot sampled at 10 Hz; the plan"),
        ("telemetry.png", "the sampled path against the planned one, depth over time"),
    ):  # fmt: skip
        print(f"  {name:16s} {what}")
    print(f"finished in {time.perf_counter() - t0:.1f} s")
    if _session_status(res.session):
        return 1
    if not res.ok:
        got = " | ".join(str(p) for p in res.session.programs) or "no program"
        print(f"error: the demo did not yield the Fig. 1 program and the square path (got: {got})", file=sys.stderr)
        return 1
    print("ok: the program is exactly Fig. 1's, and the robot swam the square back to its start")
    return 0


def _cmd_record(args: argparse.Namespace) -> int:
    from robochat.gestures.observation import write_csv
    from robochat.vision.capture import GestureCapture
    from robochat.vision.deck import default_deck, load_deck
    from robochat.vision.markers import MarkerDetector
    from robochat.vision.streams import open_source

    distinct_outputs({"the source": args.source, "--deck": args.deck}, {"--out": args.out})
    deck = load_deck(args.deck) if args.deck else default_deck()
    src = open_source(args.source, fps=args.fps)
    detector = MarkerDetector(deck.dictionary)
    capture = GestureCapture(deck.origin, deck.free, timeout=args.timeout)
    folder = Path(args.out) / args.label
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        src.close()
        raise SourceError(f"{folder}: cannot make the folder for the samples ({exc.strerror or exc})") from None
    n = max((int(p.stem) for p in folder.glob("*.csv") if p.stem.isdigit()), default=0)
    written = 0
    progress = FrameProgress("record", enabled=show_progress(args))

    def keep(g: Any) -> None:
        nonlocal n, written
        if g.frames < args.min_frames:
            print(f"  skipped a capture of {g.frames} frame(s) at {g.t_start:.2f} s (fewer than {args.min_frames})")
            return
        n += 1
        path = folder / f"{n:02d}.csv"
        write_csv(g.observation, path)
        written += 1
        print(f"  {path}: {g.t_start:.2f}-{g.t_end:.2f} s, {len(g.observation.points)} points")

    try:
        for frame in src:
            got = capture.update(detector.detect(frame.pixels, frame.t))
            if got is not None:
                keep(got)
            progress(frame.index + 1, src.frame_count, frame.t)
        last = capture.finish()
        if last is not None:
            keep(last)
    finally:
        progress.close()
        src.close()
    print(f"{written} gesture(s) written to {folder}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add this part's subcommands."""
    p = sub.add_parser("watch", help="watch a video, image folder, camera or stream: cards and gestures -> robot")
    p.add_argument("source", metavar="SOURCE", help="a video file, a folder of images, a camera index (0), "
                   "RTP/H.264 over UDP (bluerov2 = udp://:5600, BlueOS's default), an SDP file, a stream URL "
                   "(rtsp://, http://, file://) or a GStreamer pipeline")  # fmt: skip
    p.add_argument("--reconnect", type=non_negative("seconds"), default=60.0, metavar="S",
                   help="retry a network stream that is not up yet, or dropped, for S seconds "
                   "(default 60; 0: one attempt, and the session ends with the stream)")  # fmt: skip
    p.add_argument("--topic", metavar="T", help="the image topic of a recorded ROS 2 bag (sensor_msgs Image or "
                   "CompressedImage; needs the rosbag extra)")  # fmt: skip
    p.add_argument("--deck", metavar="D", help="card deck TOML (default: the shipped deck)")
    p.add_argument("--db", metavar="DB", help="gesture database JSON (default: the shipped one)")
    add_backend_arguments(p)
    p.add_argument("--annotate", metavar="OUT.avi", help="write the annotated video (.avi MJPG or .mp4 mp4v)")
    p.add_argument("--trace", metavar="T.jsonl", help="write the robot's trace (JSON lines)")
    p.add_argument("--journal", metavar="J.jsonl", help="write the session journal (JSON lines)")
    p.add_argument("--telemetry", metavar="T.jsonl", help="sample the robot at 10 Hz while programs run, with plans")
    p.add_argument(
        "--fps", type=positive("frames per second"), help="frame rate of an image folder (default 15) or a video's"
    )
    p.add_argument("--hold", type=non_negative("seconds"), default=0.3,
                   help="seconds a card must be held to count (default 0.3)")  # fmt: skip
    p.add_argument("--timeout", type=positive("seconds"), default=0.5,
                   help="seconds without both gesture cards that end a gesture")  # fmt: skip
    p.add_argument(
        "--detector",
        choices=DETECTORS,
        default="tracking",
        help="marker detector: tracking between full searches (default), or one mode on every whole frame",
    )
    add_quiet_option(p, "print only the summary")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None, help="progress on stderr")
    p.add_argument("--grammar", action=argparse.BooleanOptionalAction, default=True,
                   help="grammar-aware choice between close gesture candidates (default on)")  # fmt: skip
    p.add_argument("--confirm", nargs="?", const=CONFIRM_SECONDS, default=None, type=positive("seconds"), metavar="S",
                   help=f"read each program back before it runs: EXECUTE again or the OK card within S s "
                        f"(default {CONFIRM_SECONDS:g}) runs it, CLEAR cancels (default off)")  # fmt: skip
    p.add_argument("--motion-answers", action="store_true",
                   help="the idle robot also answers by motion: a heave bob for ACCEPTED, a yaw wiggle for NOT "
                        "UNDERSTOOD (default off)")  # fmt: skip
    add_profile_option(p)
    p.set_defaults(func=_cmd_watch)

    p = sub.add_parser("markers", help="print the markers found in still images")
    p.add_argument("images", nargs="+", metavar="IMAGE")
    p.add_argument("--dict", default="DICT_APRILTAG_36h11", type=_dictionary, metavar="NAME",
                   help="marker dictionary (OpenCV name)")  # fmt: skip
    p.add_argument(
        "--detector", choices=("fast", "classic", "aruco3"), default="fast", help="marker detector mode (default fast)"
    )
    add_json_option(p)
    p.set_defaults(func=_cmd_markers)

    p = sub.add_parser("cards", help="print the card deck (PDF, or PNG pages)")
    p.add_argument("--deck", metavar="D", help="card deck TOML (default: the shipped deck)")
    p.add_argument("--out", required=True, metavar="FILE", help="cards.pdf (vector), or cards.png for cards-1.png ...")
    p.add_argument("--paper", default="a4", type=str.lower, choices=("a4", "letter"), help="paper size (default a4)")
    p.add_argument("--card-mm", type=float, default=70.0, metavar="MM", help="marker side in mm (default 70)")
    add_profile_option(p)
    p.set_defaults(func=_cmd_cards)

    p = sub.add_parser("replay", help="re-run a session from its journal (e.g. with another gesture database)")
    p.add_argument("journal_file", metavar="JOURNAL")
    p.add_argument("--db", metavar="DB", help="gesture database to re-recognise the gestures with")
    add_backend_arguments(p)
    p.add_argument("--trace", metavar="T.jsonl", help="write the robot's trace")
    p.add_argument("--journal", metavar="J.jsonl", help="write the replayed session's journal")
    p.add_argument("--telemetry", metavar="T.jsonl", help="sample the robot at 10 Hz while programs run, with plans")
    add_quiet_option(p, "print only the summary")
    p.add_argument("--grammar", action=argparse.BooleanOptionalAction, default=None,
                   help="grammar-aware choice (default: as the journaled session did)")  # fmt: skip
    p.add_argument("--confirm", nargs="?", const=CONFIRM_SECONDS, default=None, type=positive("seconds"), metavar="S",
                   help="read each program back and wait S s for EXECUTE or OK (default: as the journaled "
                        "session did)")  # fmt: skip
    p.add_argument("--motion-answers", action=argparse.BooleanOptionalAction, default=None,
                   help="motion answers of the idle robot (default: as the journaled session did)")  # fmt: skip
    add_profile_option(p)
    p.set_defaults(func=_cmd_replay)

    p = sub.add_parser("demo", help="a diver programs the paper's Fig. 1 square patrol: render, watch, run, plot")
    p.add_argument("--out", default="robochat-demo", metavar="DIR", help="output folder (default: robochat-demo)")
    p.add_argument("--seed", type=int, default=2, help="seed of the rendered scene")
    p.add_argument("--db", metavar="DB", help="gesture database JSON (default: the shipped one)")
    add_quiet_option(p, "do not print the feedback events")
    add_backend_arguments(p)
    p.set_defaults(func=_cmd_demo)

    from robochat.cli.gestures import add_gesture_command

    p = add_gesture_command("record", "record gestures from a video, image folder or camera: one CSV each")
    p.add_argument("source", metavar="SOURCE", help="a video file, a folder of images, or a camera index")
    p.add_argument("--label", required=True, type=_label, metavar="NAME",
                   help="the gesture drawn (folder name, e.g. triangle)")  # fmt: skip
    p.add_argument("--out", required=True, metavar="DIR", help="writes DIR/NAME/01.csv ... (DIR: a user's folder)")
    p.add_argument("--deck", metavar="D", help="card deck TOML naming the gesture cards")
    p.add_argument("--fps", type=positive("frames per second"), help="frame rate of an image folder (default 15)")
    p.add_argument("--timeout", type=positive("seconds"), default=0.5,
                   help="seconds without both gesture cards that end a gesture")  # fmt: skip
    p.add_argument("--min-frames", type=positive_int, default=5, help="skip captures shorter than this (default 5)")
    p.set_defaults(func=_cmd_record)
