"""Vision front-end benchmark: throughput per resolution, `watch` of H.264 files, detection rate, ESTOP latency.

    python benchmarks/vision_bench.py            # full run (about ten minutes on a shared 2-core machine)
    python benchmarks/vision_bench.py --quick    # fewer repeats, frames and trials
    python benchmarks/vision_bench.py --json out.json
    python benchmarks/vision_bench.py --write    # the tables into docs/performance.md

Detectors: ``classic`` (OpenCV's default settings), ``fast`` (the classic pipeline with two
threshold windows; the default before tracking), ``aruco3`` (OpenCV's fast mode) and
``tracking`` (:mod:`robochat.vision.tracking`, the default). classic and aruco3 are the peers.

1. Throughput: per frame, detection alone and the whole front end (detection, debouncing,
   gesture capture, the recognizer on its worker thread, the merge, the composer, the robot on
   the video clock), frames rendered into memory first (decoding excluded), on 6 s of the
   rendered Fig. 1 scene at 30 fps (the two gesture cards drawing, then cards) at 640x480,
   1280x720 and 1920x1080. Medians of repeats, detectors interleaved.
2. ``watch`` of the whole Fig. 1 scene written as H.264 (PyAV's libx264) at each resolution,
   decoding included (OpenCV's FFmpeg reader, as ``watch`` reads it); decoding alone is the
   peer. The tokens and program of each detector are compared with ``fast``'s. Then the 1080p
   file again in a process pinned to one core (``os.sched_setaffinity``): the companion
   computer estimate. And the 1080p scene as a real RTSP/H.264 stream on 127.0.0.1, paced at
   30 fps (robochat.vision.loopback): frames received, CPU time per frame.
3. Held-out scenes: the rendered scenes of the live tests (320x240, 15 fps) watched with every
   detector: same tokens, same programs as ``fast``?
4. Detection rate against marker side, blur and noise, at 640x480 and 1920x1080 (one card,
   random pose, the underwater model); tracking reads the frames in order, as a video.
5. ESTOP latency: from the ESTOP card's first frame (the first in which the classic detector
   finds it) to the robot's ``stop()`` called, at 1080p 30 fps, source time plus the wall time
   of the frame that found it: a card of the rendered scenes' size and a small, distant one.
6. Real photographs (the shared marker-images, when present): markers found per detector.
"""

from __future__ import annotations

import os
import sys

if "--pinned-watch" in sys.argv:  # before OpenCV starts its threads: one core for the whole process
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections.abc import Iterable  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import cv2  # noqa: E402
import numpy as np  # noqa: E402
from _machine import machine as _machine_name  # noqa: E402
from _report import add_write_option, invocation, markdown_table, pct, write_section  # noqa: E402

from robochat.gestures.matching import jit  # noqa: E402
from robochat.interpreter import Session  # noqa: E402
from robochat.interpreter.sim import SimRobot  # noqa: E402
from robochat.live.camera import watch  # noqa: E402
from robochat.live.demo import fig1_script  # noqa: E402
from robochat.live.frames import Frames  # noqa: E402
from robochat.live.stream import TokenStream  # noqa: E402
from robochat.vision.deck import default_deck  # noqa: E402
from robochat.vision.frontend import FrontEnd  # noqa: E402
from robochat.vision.markers import MarkerDetector  # noqa: E402
from robochat.vision.render import SceneRenderer, Script, Water, render_video  # noqa: E402
from robochat.vision.streams import Backoff, open_source  # noqa: E402
from robochat.vision.tracking import FULL_SEARCH_INTERVAL, make_detector  # noqa: E402

MODES = ("classic", "fast", "aruco3", "tracking")
GREY_RUNS = ("fast", "tracking")  # also timed on grey frames, as the PyAV decoder hands them
SIZES = ((640, 480), (1280, 720), (1920, 1080))
FPS = 30.0
WINDOW = (4.0, 10.0)  # seconds of the Fig. 1 scene timed per frame: the gesture, then cards
ESTOP_TARGET = 1 / FPS + 0.005  # the bound: one frame interval + 5 ms at 30 fps
NEVER = 10_000  # an ESTOP trial in which the card was never found (sorts last)


class _NoGesture:
    """A stand-in recognizer, used only when the shipped gesture database is missing."""

    def __call__(self, obs: object) -> None:
        return None


def machine() -> str:
    return _machine_name(f"OpenCV {cv2.__version__} ({cv2.getNumThreads()} threads)")


def recognizer() -> tuple[object, object, str]:
    """The real recognizer on its worker thread (it shares the 2 cores with the frame loop)."""
    try:
        from robochat.gestures import Recognizer, default_database, default_vocabulary

        return Recognizer(default_database()).recognize, default_vocabulary().tokens_for, "shipped database"
    except Exception as exc:  # noqa: BLE001 - the benchmark still measures the frame loop
        return _NoGesture(), (lambda r: ()), f"no recognizer ({exc})"


# -- 1. throughput ------------------------------------------------------------------------------
def throughput(size: tuple[int, int], repeats: int, window: tuple[float, float]) -> dict[str, dict[str, float]]:
    renderer = SceneRenderer(fig1_script(), size=size, fps=FPS, seed=2)
    frames = [(i / FPS, renderer.frame(i)) for i in range(int(window[0] * FPS), int(window[1] * FPS))]
    greys = [(t, cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)) for t, img in frames]  # what PyAV's luma plane gives
    deck = default_deck()
    recognize, _tokens_for, _ = recognizer()
    det_ms: dict[str, list[float]] = {m: [] for m in MODES}
    front_ms: dict[str, list[float]] = {m: [] for m in MODES}
    grey_ms: dict[str, list[float]] = {m: [] for m in GREY_RUNS}
    searches: dict[str, float] = {}
    # Detectors interleaved within each repeat, so a busy spell of the machine hits them alike.
    for _ in range(repeats):
        for mode in MODES:
            detector = make_detector(deck.dictionary, mode)  # a tracker starts afresh (time goes back)
            t0 = time.perf_counter()
            for t, img in frames:
                detector.detect(img, t)
            det_ms[mode].append((time.perf_counter() - t0) / len(frames) * 1e3)
            if mode == "tracking":
                searches[mode] = getattr(detector, "full_searches", 0) / len(frames)
            for inputs, times in ((frames, front_ms), (greys, grey_ms)):
                if mode not in times:
                    continue
                front = Frames(
                    FrontEnd(deck, detector=make_detector(deck.dictionary, mode), frame_interval=1 / FPS),
                    TokenStream(Session()),
                    recognize,  # type: ignore[arg-type]
                )
                t0 = time.perf_counter()
                for t, img in inputs:
                    front.frame(img, t)
                times[mode].append((time.perf_counter() - t0) / len(inputs) * 1e3)
                front.close()
    out: dict[str, dict[str, float]] = {}
    load = round(os.getloadavg()[0], 1)  # the machine is shared: the load while this row ran
    for mode in MODES:
        d, f = statistics.median(det_ms[mode]), statistics.median(front_ms[mode])
        out[mode] = {
            "detect_ms": round(d, 3),
            "frontend_ms": round(f, 3),
            "fps": round(1e3 / f, 1),
            "frames": len(frames),
            "full_search_share": round(searches.get(mode, 1.0), 3),
            "load": load,
        }
        if mode in grey_ms:
            out[mode]["frontend_grey_ms"] = round(statistics.median(grey_ms[mode]), 3)
    for r in out.values():
        r["vs_classic"] = round(out["classic"]["frontend_ms"] / r["frontend_ms"], 2)
        r["vs_aruco3"] = round(out["aruco3"]["frontend_ms"] / r["frontend_ms"], 2)
        r["vs_fast"] = round(out["fast"]["frontend_ms"] / r["frontend_ms"], 2)
    return out


# -- 2. watch of H.264 files and a loopback stream ----------------------------------------------
def write_h264(frames: Iterable[np.ndarray], path: Path, fps: float, size: tuple[int, int]) -> int:
    """Frames (H, W, 3) BGR into an H.264 MP4 (PyAV's libx264, yuv420p, a keyframe a second)."""
    import av

    n = 0
    with av.open(str(path), "w") as out:
        stream = out.add_stream("libx264", rate=int(fps))
        stream.width, stream.height = size
        stream.pix_fmt = "yuv420p"
        stream.options = {"preset": "veryfast", "crf": "23", "g": str(int(fps))}
        for img in frames:
            for packet in stream.encode(av.VideoFrame.from_ndarray(img, format="bgr24")):
                out.mux(packet)
            n += 1
        for packet in stream.encode():
            out.mux(packet)
    return n


def decode_fps(path: str, decoder: str = "opencv") -> str:
    """Frames per second of decoding alone, "wall (CPU time)": OpenCV's FFmpeg reader to BGR
    (``opencv``, as ``watch`` read files before), or PyAV to the grey luma plane (``pyav``)."""
    src = open_source(path, decoder=decoder)
    n, t0, cpu0 = 0, time.perf_counter(), time.process_time()
    for frame in src:
        frame.pixels  # noqa: B018 - what the detector would read
        n += 1
    dt, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    src.close()
    return f"{n / dt:.0f} ({n / max(cpu, 1e-9):.0f})"


def _signature(res: object) -> dict[str, object]:
    tokens = [(e.token, e.source, e.accepted) for e in res.of("token")]  # type: ignore[attr-defined]
    times = [round(e.t, 4) for e in res.of("token")]  # type: ignore[attr-defined]
    return {"tokens": tokens, "programs": [str(p) for p in res.programs], "token_times": times}  # type: ignore[attr-defined]


# (label, detector, decoder): every detector on the default decoder (PyAV), and tracking on
# OpenCV's reader as the decoder's peer.
WATCH_RUNS = (*((m, m, "auto") for m in MODES), ("tracking, OpenCV decoding", "tracking", "opencv"))


def watch_runs(path: str, repeats: int) -> dict[str, dict[str, object]]:
    """``watch`` of ``path`` per detector and decoder: fps (frames / elapsed, decoding
    included, median of ``repeats``) and what it yielded."""
    out: dict[str, dict[str, object]] = {}
    fps: dict[str, list[float]] = {label: [] for label, _, _ in WATCH_RUNS}
    cpu_fps: dict[str, list[float]] = {label: [] for label, _, _ in WATCH_RUNS}
    for _ in range(repeats):
        for label, mode, decoder in WATCH_RUNS:
            cpu0 = time.process_time()
            res = watch(open_source(path, decoder=decoder), detector_mode=mode, reconnect=0)
            cpu_fps[label].append(res.frames / max(1e-9, time.process_time() - cpu0))
            fps[label].append(res.frames / res.elapsed)
            out[label] = {"frames": res.frames, **_signature(res)}
    for label in fps:
        out[label]["fps"] = round(statistics.median(fps[label]), 1)
        out[label]["cpu_fps"] = round(statistics.median(cpu_fps[label]), 1)
        out[label]["ms"] = round(1e3 / statistics.median(fps[label]), 2)
    return out


def pinned_watch(path: str, repeats: int) -> dict[str, object]:
    """The 1080p file's decode and ``watch`` fps in a child process pinned to one core."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "pinned.json"
        cmd = [sys.executable, __file__, "--pinned-watch", path, "--repeats", str(repeats), "--json", str(out)]
        subprocess.run(cmd, check=True, timeout=1800)
        return json.loads(out.read_text())  # type: ignore[no-any-return]


def _pinned_main(path: str, repeats: int, out: str) -> int:
    jit.warm_up()
    report: dict[str, object] = {"cores": sorted(os.sched_getaffinity(0)), "opencv_threads": cv2.getNumThreads()}
    report["decode_fps"] = decode_fps(path)
    report["decode_fps_pyav"] = decode_fps(path, "pyav")
    report["watch"] = watch_runs(path, repeats)
    report["load"] = round(os.getloadavg()[0], 1)
    Path(out).write_text(json.dumps(report))
    return 0


def loopback_watch(renderer: SceneRenderer, frames: int) -> dict[str, object]:
    """The 1080p scene as a real RTSP/H.264 stream on 127.0.0.1 (:mod:`robochat.vision.loopback`,
    paced at 30 fps like a camera), read by ``watch`` with tracking: frames received, and the
    process's CPU time per frame (decoding included; the sender's thread too)."""
    from robochat.vision.loopback import RtspServer, encode_clip

    clip = encode_clip(frames, renderer.size, FPS, source=lambda i, size: renderer.frame(i))
    with RtspServer(clip, frames=frames) as server:
        cpu0, wall0 = time.process_time(), time.perf_counter()
        src = open_source(server.url, backoff=Backoff(give_up=0))
        res = watch(src, detector_mode="tracking")
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    n = max(1, res.frames)
    return {
        "sent": frames,
        "decoder": getattr(src, "decoded_by", "opencv"),
        "frames": res.frames,
        "cpu_ms": round(cpu / n * 1e3, 2),
        "capacity_fps": round(n / cpu, 1),
        "wall_s": round(wall, 1),
        **_signature(res),
    }


# -- 3. held-out scenes ---------------------------------------------------------------------------
def held_out_scripts() -> dict[str, Script]:
    """The scripts of tests/live/test_end_to_end.py (rendered there at 320x240, 15 fps)."""
    return {
        "fig1": fig1_script(),
        "estop": Script().cards("9 DURATION MOVE_FORWARD EXECUTE").pause(2.0).cards("ESTOP"),
        "editing": Script().cards("7 CLEAR 2 REPEAT 5 DELETE 9 0 ANGLE TURN_LEFT END EXECUTE"),
        "four-four": Script().cards("4 4 DURATION HOVER EXECUTE"),
        "noise": Script().cards("3 DURATION").noise("spiral").cards("HOVER EXECUTE"),
        "arrows": Script()
        .cards("2 DURATION")
        .gesture("half_arrow", rotation_deg=45, handedness="left")
        .gesture("half_arrow", rotation_deg=270, handedness="right")
        .cards("EXECUTE"),
    }


def held_out(tmp: Path) -> list[dict[str, object]]:
    rows = []
    for name, script in held_out_scripts().items():
        path = tmp / f"{name}.avi"
        render_video(script, path, size=(320, 240), fps=15.0, seed=0)
        # The reference is the default before tracking: fast, the video decoded to BGR.
        runs = {m: _signature(watch(str(path), detector_mode=m)) for m in MODES}
        ref = runs["fast"]
        row: dict[str, object] = {"scene": name, "programs": ref["programs"]}
        for m in MODES:
            row[m] = {
                "tokens": runs[m]["tokens"] == ref["tokens"],
                "programs": runs[m]["programs"] == ref["programs"],
                "times": runs[m]["token_times"] == ref["token_times"],
            }
        rows.append(row)
    return rows


# -- 4. detection rate ----------------------------------------------------------------------------
def _card_frames(size: tuple[int, int], side: float, blur: float, noise: float, n: int, seed: int) -> list[np.ndarray]:
    script = Script(hold=n / 15.0 + 1.0, t=0.0).cards("4")
    water = Water(blur=blur, noise=noise)
    scale = size[0] / 640.0  # the renderer's card side and blur are in 640x480 pixels: given in this frame's
    water = Water(blur=blur / scale, noise=noise)
    r = SceneRenderer(script, size=size, fps=15.0, seed=seed, water=water, card_side=side / scale, tail=0.0)
    # Skip the first 0.2 s: the card is still being raised.
    return [r.frame(i) for i in range(3, 3 + n)]


def rate_grid(size: tuple[int, int]) -> dict[str, list[tuple[float, float, float]]]:
    """(side px, blur σ px, noise σ) per axis, in the frame's own pixels at every size: a card as
    small and as blurred in pixels, in a larger frame (where the whole-frame search costs most)."""
    card = 48.0
    return {
        "side": [(s, 0.9, 5.0) for s in (12, 16, 20, 24, 32, 40, 48, 64, 96, 160, 240)],
        "blur": [(card, b, 5.0) for b in (0.0, 1.0, 1.5, 2.0, 2.5, 3.0)],
        "noise": [(card, 0.9, s) for s in (0.0, 5.0, 10.0, 20.0, 30.0)],
    }


def detection_rates(size: tuple[int, int], n: int) -> dict[str, list[dict[str, float]]]:
    marker = default_deck().marker_for("4")
    out: dict[str, list[dict[str, float]]] = {}
    for axis, points in rate_grid(size).items():
        rows = []
        for k, (side, blur, noise) in enumerate(points):
            frames = _card_frames(size, side, blur, noise, n, seed=100 + k)
            row: dict[str, float] = {"side_px": side, "blur": blur, "noise": noise}
            for mode in MODES:
                det = make_detector(mode=mode)  # a tracker reads the frames in order, as a video at 15 fps
                hits = sum(marker in det.detect(f, i / 15.0).ids for i, f in enumerate(frames))
                row[mode] = round(hits / len(frames), 3)
            rows.append(row)
        out[axis] = rows
    return out


# -- 5. ESTOP latency -----------------------------------------------------------------------------
class _StopClock(SimRobot):
    """The simulated robot, noting when ``stop()`` is first called (perf_counter s)."""

    def __init__(self) -> None:
        super().__init__()
        self.stopped: float | None = None

    def stop(self) -> None:
        if self.stopped is None:
            self.stopped = time.perf_counter()
        super().stop()


def estop_latency(trials: int, card_side: float, modes: tuple[str, ...] = ("tracking", "fast")) -> dict[str, object]:
    """ESTOP card's first frame (the first the classic detector finds it in) -> ``stop()``, at
    1920x1080, 30 fps: source time to the frame that found it plus that frame's wall time.
    Each trial starts the detector at a random frame, so full searches fall at any phase."""
    deck = default_deck()
    marker = deck.marker_for("ESTOP")
    rng = np.random.default_rng(7)
    classic = MarkerDetector(deck.dictionary, mode="classic")
    lat: dict[str, list[float]] = {m: [] for m in modes}
    source_frames: dict[str, list[int]] = {m: [] for m in modes}
    for k in range(trials):
        script = Script(t=0.4).cards("ESTOP")
        r = SceneRenderer(script, size=(1920, 1080), fps=FPS, seed=300 + k, card_side=card_side / 3.0, tail=0.0)
        start = int(rng.integers(0, 8))
        frames = [r.frame(i) for i in range(start, min(r.frames, start + 30))]
        first = next((i for i, f in enumerate(frames) if marker in classic.detect(f).ids), None)
        if first is None:
            continue
        for mode in modes:
            robot = _StopClock()
            stream = TokenStream(Session(robot))
            front = Frames(
                FrontEnd(deck, detector=make_detector(deck.dictionary, mode), frame_interval=1 / FPS),
                stream,
                lambda o: None,  # type: ignore[arg-type, return-value]
                threaded=False,
            )
            for i, img in enumerate(frames):
                t0 = time.perf_counter()
                front.frame(img, (start + i) / FPS)
                if robot.stopped is not None:
                    lat[mode].append(max(0, i - first) / FPS + (robot.stopped - t0))
                    source_frames[mode].append(i - first)
                    break
            else:
                lat[mode].append(float("inf"))
                source_frames[mode].append(NEVER)
            front.close()
    out: dict[str, object] = {"card_side_px": card_side, "trials": len(lat[modes[0]])}
    if not lat[modes[0]]:  # the classic detector never found the card: nothing to time
        return out
    for mode in modes:
        xs, late = lat[mode], source_frames[mode]
        out[mode] = {
            "p50_ms": round(pct(xs, 50) * 1e3, 1),
            "p99_ms": round(pct(xs, 99) * 1e3, 1),
            "max_ms": round(max(xs) * 1e3, 1),
            "late_frames": {"never" if d == NEVER else str(d): late.count(d) for d in sorted(set(late))},
        }
    return out


# -- 6. real photographs ----------------------------------------------------------------------
# The ids each photograph holds, from ../shared/datasets/marker-images/README.md (with the dictionary).
PHOTOS: dict[str, tuple[str | None, int]] = {
    "swat_IMG_0612.jpg": (None, 1),
    "swat_IMG_0615.jpg": (None, 1),
    "swat_clipboard00.png": (None, 20),
    "ocvc_singlemarkersoriginal.jpg": ("DICT_6X6_250", 6),
    "ocvc_choriginal.jpg": ("DICT_6X6_250", 17),
}


def photographs() -> list[dict[str, object]]:
    """Markers found in the real photographs by each detector (empty without the shared datasets)."""
    root = Path(os.environ.get("ROBOCHAT_DATASETS", Path(__file__).resolve().parents[2] / "shared" / "datasets"))
    rows: list[dict[str, object]] = []
    for name, (dictionary, listed) in PHOTOS.items():
        path = root / "marker-images" / name
        image = cv2.imread(str(path)) if path.is_file() else None
        if image is None:
            continue
        row: dict[str, object] = {"photo": name, "listed": listed}
        for mode in MODES:
            row[mode] = len(make_detector(dictionary or default_deck().dictionary, mode).detect(image).ids)
        rows.append(row)
    return rows


# -- the page -------------------------------------------------------------------------------------
def _yes(flag: object) -> str:
    return "same" if flag else "**differs**"


def _write(report: dict[str, object], args: argparse.Namespace, command: str | None = None) -> Path:
    thr = report["throughput"]
    assert isinstance(thr, dict)
    rows = [
        [
            size,
            "**tracking** (default)" if mode == "tracking" else mode,
            f"{r['detect_ms']:.2f}",
            f"{r['frontend_ms']:.2f}",
            f"{r['frontend_grey_ms']:.2f}" if "frontend_grey_ms" in r else "",
            f"{r['fps']:.0f}",
            f"{r['full_search_share']:.2f}",
            f"{r['vs_classic']:.2f}",
            f"{r['vs_aruco3']:.2f}",
            f"{r['vs_fast']:.2f}",
            f"{r['load']:.1f}",
        ]
        for size, res in thr.items()
        for mode, r in res.items()
    ]
    body = [
        "Marker detection alone and the whole front end (detection, debouncing, gesture capture with the shipped "
        "database on its worker thread, merge, composer, simulated robot) per frame, frames rendered into memory "
        f"first (decoding excluded): {WINDOW[1] - WINDOW[0]:.0f} s of the rendered Fig. 1 scene at 30 fps (the two "
        f"gesture cards drawing `two`, then cards: a card in view throughout), medians of {args.repeats} runs with "
        "the detectors interleaved. Peers in the same run: `classic` (OpenCV's default settings) and `aruco3`; "
        "`fast` was the default before tracking. `grey frames`: the same frames as grey images, as the PyAV decoder "
        "hands them (the luma plane; no conversion). `full searches` is the share of frames searched whole at full "
        "resolution; `speed vs X` is X's time over this row's. The machine was shared with other developers' "
        "work: read the ratios.\n",
        markdown_table(
            [
                "frame",
                "detector",
                "detection ms",
                "front end ms",
                "front end ms, grey frames",
                "fps",
                "full searches",
                "speed vs classic",
                "speed vs aruco3",
                "speed vs fast",
                "load",
            ],
            rows,
        ),
    ]
    wat = report["watch"]
    assert isinstance(wat, dict)
    labels = [label for label, _, _ in WATCH_RUNS]

    def watch_row(name: str, w: dict[str, object], runs: dict[str, dict[str, object]]) -> list[object]:
        same = ", ".join(
            _yes(runs[m]["tokens"] == runs["fast"]["tokens"] and runs[m]["programs"] == runs["fast"]["programs"])
            for m in labels
        )
        return [
            name, w["decode_fps"], w["decode_fps_pyav"],
            *(f"{runs[m]['fps']:.0f} ({runs[m]['cpu_fps']:.0f})" for m in labels),
            f"{runs['tracking']['ms']:.2f}", same, f"{w.get('load', 0):.1f}",
        ]  # fmt: skip

    wrows = [watch_row(size, w, w["runs"]) for size, w in wat.items()]
    pinned = report.get("pinned")
    if isinstance(pinned, dict):
        wrows.append(watch_row("1920x1080, **one core**", pinned, pinned["watch"]))
    body += [
        "\n`watch` of the whole Fig. 1 scene (30 fps) as an H.264 file (libx264 through PyAV, yuv420p, `veryfast`, "
        "CRF 23, a keyframe a second), decoding included: frames over `watch`'s elapsed time, median of "
        f"{args.watch_repeats} runs. `watch` decodes with PyAV (`robochat.vision.decoder`: the luma plane is the grey "
        "image, no BGR); `tracking, OpenCV decoding` is the same with OpenCV's FFmpeg reader to BGR (the decoder "
        "before). Peers: decoding alone, OpenCV to BGR and PyAV to grey. `one core`: the same file in a process "
        "pinned to one core (`os.sched_setaffinity`), the companion-computer estimate. In brackets: frames per "
        "second of the process's own CPU time (on one core, what the run would reach with the core to itself; the "
        "machine was shared, so the wall-clock figure is lower). Last column: tokens and programs of each run "
        "against fast's.\n",
        markdown_table(
            [
                "video",
                "decode alone fps, OpenCV (BGR)",
                "decode alone fps, PyAV (grey)",
                *(f"watch fps, {m}" for m in labels),
                "watch ms/frame, tracking",
                "tokens and programs vs fast",
                "load",
            ],
            wrows,
        ),
    ]
    loop = report.get("loopback")
    if isinstance(loop, dict):
        body.append(
            f"\nLoopback stream: the 1080p scene as a real RTSP/H.264 stream on 127.0.0.1, paced at 30 fps like a "
            f"camera (`robochat.vision.loopback`, libx264 `ultrafast`, zero latency), read by `watch` as a live source "
            f"with tracking (decoded by {loop['decoder']}): {loop['frames']} of {loop['sent']} frames received, "
            f"{loop['cpu_ms']:.1f} ms of the process's CPU time per frame (decoding, front end, the sender's thread), "
            f"that is {loop['capacity_fps']:.0f} fps of capacity.\n"
        )
    held = report["held_out"]
    assert isinstance(held, list)
    hrows = [
        [
            f"`{r['scene']}`",
            str(len(r["programs"])),
            *(
                f"{_yes(r[m]['tokens'] and r[m]['programs'])}{'' if r[m]['times'] else ' (times differ)'}"
                for m in ("classic", "aruco3", "tracking")
            ),
        ]
        for r in held
    ]
    body += [
        "\nHeld-out scenes: the rendered scenes of `tests/live/test_end_to_end.py` (320x240, 15 fps), watched with "
        "each detector; tokens (value, source, accepted) and programs against `fast`'s.\n",
        markdown_table(["scene", "programs run (fast)", "classic", "aruco3", "tracking"], hrows),
    ]
    for size, rates in report["detection"].items():  # type: ignore[attr-defined]
        drows = []
        worst = 1.0
        for axis, points in rates.items():
            for r in points:
                cond = {
                    "side": f"side {r['side_px']:.0f} px (blur 0.9, noise 5)",
                    "blur": f"blur σ {r['blur']:.1f} ({r['side_px']:.0f} px card)",
                    "noise": f"noise σ {r['noise']:.0f} grey levels ({r['side_px']:.0f} px card)",
                }[axis]
                gap = r["tracking"] - r["classic"]
                worst = min(worst, gap)
                drows.append([cond, *(f"{r[m]:.2f}" for m in MODES), f"{gap:+.2f}"])
        body += [
            f"\nDetection rate at {size}: the fraction of {args.n} rendered frames (one card, random pose, underwater "
            "model; side and blur σ in the frame's own pixels) in which the card is found; tracking reads them "
            f"in order, as a 15 fps video. Worst tracking − classic: {worst:+.2f} (target ≥ −0.02).\n",
            markdown_table(["condition", *MODES, "tracking − classic"], drows),
        ]
    est = report["estop"]
    assert isinstance(est, list)
    erows = []
    for e in est:
        for m in ("tracking", "fast"):
            r = e[m]
            late = ", ".join(f"{k}: {v}" for k, v in r["late_frames"].items())
            erows.append(
                [
                    f"{e['card_side_px']:.0f} px",
                    m,
                    e["trials"],
                    f"{r['p50_ms']:.1f}",
                    f"{r['p99_ms']:.1f}",
                    f"{r['max_ms']:.1f}",
                    late,
                ]
            )
    body += [
        "\nESTOP latency at 1920x1080, 30 fps: from the card's first frame (the first in which the classic detector "
        "finds it) to the robot's `stop()` called: the source time to the frame that found it plus that frame's "
        "wall time. Each trial starts the detector at a random frame, so the full searches fall at any phase. "
        f"Target with tracking: p99 ≤ {ESTOP_TARGET * 1e3:.1f} ms (one frame interval + 5 ms). A card of the "
        "rendered scenes' size (216 px: the coarse search reads it), and smaller ones (64 and 40 px: too small to "
        "read in the coarse search, read at full resolution where it saw their squares, in the same frame; the "
        f"full search, every {FULL_SEARCH_INTERVAL * 1e3:.0f} ms of source time, is the bound for smaller cards "
        "still). `frames late`: frames after the first, and how many trials (negative: found before the classic "
        "detector; never: not found within the trial's 30 frames). Trials count only when the classic detector finds "
        "the card at all: the small cards are blurred as the scenes are (σ 2.7 px at 1080p), the 40 px one at the "
        "limit of detection, shown in a few frames only.\n",
        markdown_table(["card", "detector", "trials", "p50 ms", "p99 ms", "max ms", "frames late: trials"], erows),
    ]
    photos = report.get("photographs") or []
    if photos:
        body.append("\nReal photographs (`../shared/datasets/marker-images`): markers found, of those listed.\n")
        prow = [[f"`{r['photo']}`", r["listed"], *(r[m] for m in MODES)] for r in photos]  # type: ignore[index]
        body.append(markdown_table(["photograph", "listed", *MODES], prow))
    command = command or invocation([a for a in sys.argv[1:] if a != "--json" and not a.endswith(".json")])
    return write_section("vision", "Vision front end", command=command, machine=machine(), body="\n".join(body))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", metavar="OUT")
    ap.add_argument("--pinned-watch", metavar="VIDEO", help=argparse.SUPPRESS)  # the child of the one-core run
    ap.add_argument("--repeats", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--rerun", metavar="WxH", help="re-run one size's throughput rows (a busy spell of the shared "
                    "machine) into the report --json holds, then --write; the other rows are kept")  # fmt: skip
    add_write_option(ap)
    args = ap.parse_args()
    if args.pinned_watch:
        return _pinned_main(args.pinned_watch, args.repeats or 1, args.json)
    jit.warm_up()  # time the compiled kernel, not the numpy code that serves while it compiles
    args.repeats, args.n, trials = (1, 20, 8) if args.quick else (args.repeats or 5, 60, 30)
    args.watch_repeats = 1 if args.quick else 2  # a watch of the whole scene is long: 2 runs, 1 on one core
    if args.rerun:
        report = json.loads(Path(args.json).read_text())
        w, h = (int(x) for x in args.rerun.lower().split("x"))
        report["throughput"][f"{w}x{h}"] = throughput((w, h), args.repeats, WINDOW)
        Path(args.json).write_text(json.dumps(report, indent=2))
        for mode, r in report["throughput"][f"{w}x{h}"].items():
            print(f"{w}x{h} {mode:>9} front end {r['frontend_ms']:.2f} ms, x classic {r['vs_classic']}, "
                  f"x fast {r['vs_fast']}")  # fmt: skip
        if args.write:
            again = f"python benchmarks/vision_bench.py --rerun {args.rerun} --json r.json --write"
            first = "python benchmarks/vision_bench.py --write --json r.json"
            print(f"wrote {_write(report, args, command=f'{first}`, then the {args.rerun} rows again: `{again}')}")
        return 0
    window = (5.0, 7.0) if args.quick else WINDOW
    print(f"machine: {machine()}")
    report: dict[str, object] = {"machine": machine(), "throughput": {}, "watch": {}, "detection": {}}
    print(f"\nthroughput per frame (decoding excluded; median of {args.repeats} runs; gestures: {recognizer()[2]})")
    print(
        f"{'size':>10} {'detector':>9} {'detect ms':>10} {'front ms':>9} {'fps':>6} {'full':>5} {'×classic':>9} "
        f"{'×aruco3':>8} {'×fast':>6}"
    )
    for size in SIZES:
        res = throughput(size, args.repeats, window)
        report["throughput"][f"{size[0]}x{size[1]}"] = res  # type: ignore[index]
        for mode, r in res.items():
            print(
                f"{size[0]}x{size[1]:<5} {mode:>9} {r['detect_ms']:10.2f} {r['frontend_ms']:9.2f} {r['fps']:6.0f} "
                f"{r['full_search_share']:5.2f} {r['vs_classic']:9.2f} {r['vs_aruco3']:8.2f} {r['vs_fast']:6.2f}"
            )
    with tempfile.TemporaryDirectory() as tmp:
        print("\nwatch of H.264 files (decoding included)")
        script = fig1_script() if not args.quick else Script().cards("4 REPEAT").gesture("two").cards("END EXECUTE")
        for size in SIZES:
            r = SceneRenderer(script, size=size, fps=FPS, seed=2)
            path = Path(tmp) / f"fig1-{size[0]}x{size[1]}.mp4"
            write_h264((r.frame(i) for i in range(r.frames)), path, FPS, size)
            w = {
                "decode_fps": decode_fps(str(path)),
                "decode_fps_pyav": decode_fps(str(path), "pyav"),
                "runs": watch_runs(str(path), args.watch_repeats),
                "load": round(os.getloadavg()[0], 1),
            }
            report["watch"][f"{size[0]}x{size[1]}"] = w  # type: ignore[index]
            print(
                f"  {size[0]}x{size[1]}: decode {w['decode_fps']} fps OpenCV, {w['decode_fps_pyav']} PyAV; "
                "watch fps "
                + ", ".join(f"{m} {w['runs'][m]['fps']:.0f} ({w['runs'][m]['cpu_fps']:.0f})" for m, _, _ in WATCH_RUNS)
                + "; programs "
                + "; ".join(w["runs"]["tracking"]["programs"])
            )
        big = str(Path(tmp) / "fig1-1920x1080.mp4")
        report["pinned"] = pinned = pinned_watch(big, 1)
        print(
            f"  one core {pinned['cores']} (OpenCV {pinned['opencv_threads']} threads): decode "
            f"{pinned['decode_fps']} fps OpenCV, {pinned['decode_fps_pyav']} PyAV; watch fps "
            + ", ".join(f"{m} {r['fps']:.0f} ({r['cpu_fps']:.0f})" for m, r in pinned["watch"].items())
        )  # type: ignore[index]
        scene = SceneRenderer(script, size=(1920, 1080), fps=FPS, seed=2)
        report["loopback"] = loop = loopback_watch(scene, min(scene.frames, 150 if args.quick else 300))
        print(
            f"  loopback RTSP stream, tracking: {loop['frames']} of {loop['sent']} frames, {loop['cpu_ms']} ms CPU "
            f"per frame ({loop['capacity_fps']} fps of capacity)"
        )
        print("\nheld-out scenes (320x240, 15 fps): same tokens and programs as fast?")
        report["held_out"] = held = held_out(Path(tmp))
        for h in held:
            print(f"  {h['scene']:10} " + "  ".join(f"{m} {h[m]}" for m in MODES if m != "fast"))
    for size in ((640, 480), (1920, 1080)):
        print(f"\ndetection rate at {size[0]}x{size[1]} ({args.n} frames per condition)")
        rates = detection_rates(size, args.n)
        report["detection"][f"{size[0]}x{size[1]}"] = rates  # type: ignore[index]
        for axis, rows in rates.items():
            for row in rows:
                print(
                    f"  {axis:5} side {row['side_px']:5.0f} blur {row['blur']:3.1f} noise {row['noise']:4.1f}  "
                    + "  ".join(f"{m} {row[m]:4.2f}" for m in MODES)
                )
    print("\nESTOP latency at 1920x1080, 30 fps")
    report["estop"] = est = [e for side in (216.0, 64.0, 40.0) if (e := estop_latency(trials, side))["trials"]]
    for e in est:
        print(
            f"  card {e['card_side_px']:.0f} px, {e['trials']} trials: "
            + "; ".join(
                f"{m} p50 {e[m]['p50_ms']} p99 {e[m]['p99_ms']} max {e[m]['max_ms']} ms {e[m]['late_frames']}"
                for m in ("tracking", "fast")
            )
        )  # type: ignore[index]
    report["photographs"] = photos = photographs()
    for p in photos:
        print(f"  {p['photo']:32} listed {p['listed']:3}   " + "   ".join(f"{m} {p[m]:3}" for m in MODES))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2))
    if args.write:
        print(f"wrote {_write(report, args)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
