"""Vision front-end benchmark: throughput, and detection rate against blur, noise and marker size.

    python benchmarks/vision_bench.py            # full run (about a minute)
    python benchmarks/vision_bench.py --quick    # fewer repeats and frames
    python benchmarks/vision_bench.py --json out.json
    python benchmarks/vision_bench.py --write    # the tables into docs/performance.md

1. Throughput: frames per second of the whole front end (marker detection, card debouncing,
   gesture capture, the time-ordered merge, the composer and the robot on the video clock;
   frame decoding excluded: the frames are rendered into memory first) on the rendered Fig. 1
   scene at 640x480 and 1280x720, for both detector modes. Peer in the same run: detection
   alone, so the table shows what the rest of the front end costs as a ratio. Medians over
   repeats.
2. Detection rate: the fraction of rendered frames (one card, random pose, the underwater
   model) in which the card is found, against the marker's side in pixels, lens blur and
   sensor noise, for the three detector modes.
3. Real photographs (the shared marker-images, when present): markers found per mode against
   the ids their README lists.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import cv2  # noqa: E402
import numpy as np  # noqa: E402
from _machine import machine as _machine_name  # noqa: E402
from _report import add_write_option, invocation, markdown_table, write_section  # noqa: E402

from robochat.gestures.matching import jit  # noqa: E402
from robochat.interpreter import Session  # noqa: E402
from robochat.live.demo import fig1_script  # noqa: E402
from robochat.live.stream import TokenStream  # noqa: E402
from robochat.vision.deck import default_deck  # noqa: E402
from robochat.vision.frontend import FrontEnd  # noqa: E402
from robochat.vision.markers import MarkerDetector  # noqa: E402
from robochat.vision.render import SceneRenderer, Script, Water  # noqa: E402

MODES = ("classic", "fast", "aruco3")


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


def throughput(size: tuple[int, int], repeats: int, step: int) -> dict[str, dict[str, float]]:
    renderer = SceneRenderer(fig1_script(), size=size, fps=15.0, seed=2)
    frames = [(i / 15.0, renderer.frame(i)) for i in range(0, renderer.frames, step)]
    deck = default_deck()
    recognize, tokens_for, _ = recognizer()
    out: dict[str, dict[str, float]] = {}
    det_ms: dict[str, list[float]] = {m: [] for m in MODES}
    front_ms: dict[str, list[float]] = {m: [] for m in MODES}
    # Modes interleaved within each repeat, so a busy spell of the machine hits them alike.
    for _ in range(repeats):
        for mode in MODES:
            detector = MarkerDetector(deck.dictionary, mode=mode)  # type: ignore[arg-type]
            t0 = time.perf_counter()
            for t, img in frames:
                detector.detect(img, t)
            det_ms[mode].append((time.perf_counter() - t0) / len(frames) * 1e3)

            stream = TokenStream(Session())
            front = FrontEnd(deck, stream, recognize, tokens_for, detector=detector, frame_interval=1 / 15)  # type: ignore[arg-type]
            t0 = time.perf_counter()
            for t, img in frames:
                front.process(img, t)
            front_ms[mode].append((time.perf_counter() - t0) / len(frames) * 1e3)
            front.close()
    for mode in MODES:
        d, f = statistics.median(det_ms[mode]), statistics.median(front_ms[mode])
        out[mode] = {"detect_ms": round(d, 3), "frontend_ms": round(f, 3), "fps": round(1e3 / f, 1),
                     "frontend_over_detect": round(f / d, 3), "frames": len(frames)}  # fmt: skip
    peer = out["classic"]["frontend_ms"]
    for r in out.values():
        r["time_vs_classic"] = round(r["frontend_ms"] / peer, 3)
    return out


def _card_frames(side: float, blur: float, noise: float, n: int, seed: int) -> list[np.ndarray]:
    script = Script(hold=n / 15.0 + 1.0, t=0.0).cards("4")
    water = Water(blur=blur, noise=noise)
    r = SceneRenderer(script, size=(640, 480), fps=15.0, seed=seed, water=water, card_side=side, tail=0.0)
    # Skip the first 0.2 s: the card is still being raised.
    return [r.frame(i) for i in range(3, 3 + n)]


def detection_rates(n: int) -> dict[str, list[dict[str, float]]]:
    marker = default_deck().marker_for("4")
    detectors = {m: MarkerDetector(mode=m) for m in MODES}  # type: ignore[arg-type]
    grid: dict[str, list[tuple[float, float, float]]] = {
        "side": [(s, 0.9, 5.0) for s in (12, 16, 20, 24, 32, 40, 48, 64, 96, 160, 240)],
        "blur": [(48, b, 5.0) for b in (0.0, 1.0, 1.5, 2.0, 2.5, 3.0)],
        "noise": [(48, 0.9, s) for s in (0.0, 5.0, 10.0, 20.0, 30.0)],
    }
    out: dict[str, list[dict[str, float]]] = {}
    for axis, points in grid.items():
        rows = []
        for k, (side, blur, noise) in enumerate(points):
            frames = _card_frames(side, blur, noise, n, seed=100 + k)
            row: dict[str, float] = {"side_px": side, "blur": blur, "noise": noise}
            for mode, det in detectors.items():
                hits = sum(marker in det.detect(f).ids for f in frames)
                row[mode] = round(hits / len(frames), 3)
            rows.append(row)
        out[axis] = rows
    return out


# The ids each photograph holds, from ../shared/datasets/marker-images/README.md (with the dictionary).
PHOTOS: dict[str, tuple[str | None, int]] = {
    "swat_IMG_0612.jpg": (None, 1),
    "swat_IMG_0615.jpg": (None, 1),
    "swat_clipboard00.png": (None, 20),
    "ocvc_singlemarkersoriginal.jpg": ("DICT_6X6_250", 6),
    "ocvc_choriginal.jpg": ("DICT_6X6_250", 17),
}


def photographs() -> list[dict[str, object]]:
    """Markers found in the real photographs by each mode (empty without the shared datasets)."""
    import os

    root = Path(os.environ.get("ROBOCHAT_DATASETS", Path(__file__).resolve().parents[2] / "shared" / "datasets"))
    rows: list[dict[str, object]] = []
    for name, (dictionary, listed) in PHOTOS.items():
        path = root / "marker-images" / name
        image = cv2.imread(str(path)) if path.is_file() else None
        if image is None:
            continue
        row: dict[str, object] = {"photo": name, "listed": listed}
        for mode in MODES:
            det = MarkerDetector(dictionary, mode=mode) if dictionary else MarkerDetector(mode=mode)  # type: ignore[arg-type]
            row[mode] = len(det.detect(image).ids)
        rows.append(row)
    return rows


def _write(report: dict[str, object], repeats: int, n: int) -> Path:
    thr = report["throughput"]
    assert isinstance(thr, dict)
    rows = [
        [size, f"**{mode}** (default)" if mode == "fast" else mode, f"{r['detect_ms']:.2f}", f"{r['frontend_ms']:.2f}",
         f"{r['fps']:.0f}", f"{r['frontend_over_detect']:.2f}", f"{r['time_vs_classic']:.2f}"]
        for size, res in thr.items() for mode, r in res.items()
    ]  # fmt: skip
    body = [
        f"Whole front end (detection, debouncing, gesture capture with the shipped database on its worker thread, "
        f"merge, composer, simulated robot), frames rendered into memory first so decoding is excluded; the "
        f"rendered Fig. 1 scene, medians of {repeats} runs with the modes interleaved. Peer in the same run: the "
        f"`classic` detector (OpenCV's default settings); `front/detect` compares the whole front end with "
        f"detection alone.\n",
        markdown_table(["frame", "detector", "detection ms", "front end ms", "fps", "front/detect", "time vs classic"],
                       rows),
        f"\nDetection rate: the fraction of {n} rendered 640x480 frames (one card, random pose, underwater model) "
        "in which the card is found.\n",
    ]  # fmt: skip
    det = report["detection"]
    assert isinstance(det, dict)
    drows = []
    for axis, points in det.items():
        for r in points:
            cond = {"side": f"side {r['side_px']:.0f} px (blur 0.9, noise 5)",
                    "blur": f"blur σ {r['blur']:.1f} px (48 px card)",
                    "noise": f"noise σ {r['noise']:.0f} grey levels (48 px card)"}[axis]  # fmt: skip
            drows.append([cond, *(f"{r[m]:.2f}" for m in MODES)])
    body.append(markdown_table(["condition", *MODES], drows))
    photos = report.get("photographs") or []
    if photos:
        body.append("\nReal photographs (`../shared/datasets/marker-images`): markers found, of those listed.\n")
        prow = [[f"`{r['photo']}`", r["listed"], *(r[m] for m in MODES)] for r in photos]  # type: ignore[index]
        body.append(markdown_table(["photograph", "listed", *MODES], prow))
    return write_section("vision", "Vision front end", command=invocation(), machine=machine(), body="\n".join(body))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", metavar="OUT")
    add_write_option(ap)
    args = ap.parse_args()
    jit.warm_up()  # time the compiled kernel, not the numpy code that serves while it compiles
    repeats, step, n = (3, 3, 20) if args.quick else (7, 1, 60)
    print(f"machine: {machine()}")
    report: dict[str, object] = {"machine": machine(), "throughput": {}, "detection": {}}
    gestures = recognizer()[2]
    print(f"\nthroughput (whole front end, decoding excluded; median of {repeats} runs; gestures: {gestures})")
    print(f"{'size':>10} {'mode':>8} {'detect ms':>10} {'front end ms':>13} {'fps':>7} {'front/detect':>13} "
          f"{'vs classic':>11}")  # fmt: skip
    for size in ((640, 480), (1280, 720)):
        res = throughput(size, repeats, step)
        report["throughput"][f"{size[0]}x{size[1]}"] = res  # type: ignore[index]
        for mode, r in res.items():
            print(f"{size[0]}x{size[1]:<5} {mode:>8} {r['detect_ms']:10.2f} {r['frontend_ms']:13.2f} "
                  f"{r['fps']:7.0f} {r['frontend_over_detect']:13.2f} {r['time_vs_classic']:11.2f}")  # fmt: skip
    print(f"\ndetection rate ({n} frames per condition, 640x480, one card, random pose, underwater model)")
    rates = detection_rates(n)
    report["detection"] = rates
    for axis, rows in rates.items():
        print(f"  against {axis}:")
        for row in rows:
            print(
                f"    side {row['side_px']:5.0f} px  blur {row['blur']:4.1f}  noise {row['noise']:4.1f}   "
                + "   ".join(f"{m} {row[m]:5.2f}" for m in MODES)
            )
    report["photographs"] = photos = photographs()
    if photos:
        print("\nreal photographs: markers found (listed)")
        for r in photos:
            print(f"  {r['photo']:32} listed {r['listed']:3}   " + "   ".join(f"{m} {r[m]:3}" for m in MODES))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2))
    if args.write:
        print(f"wrote {_write(report, repeats, n)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
