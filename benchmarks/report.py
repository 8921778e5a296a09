"""Regenerate docs/performance.md: run every benchmark with ``--write``, one after another.

    python benchmarks/report.py            # everything (the accuracy runs take the longest)
    python benchmarks/report.py --quick    # the fast ones: interpreter, e-stop soak and disarm, vision, speed, divers
    python benchmarks/report.py --only gesture_speed,sim_divers
    python benchmarks/report.py --list     # the commands, without running them

Each benchmark replaces its own section of the page and leaves the others alone, so a partial
run keeps the sections it did not touch. The benchmarks run one at a time (they time
themselves, and two at once would slow each other down); each run's wall time is printed at
the end. The shared datasets are found as the benchmarks find them (``$ROBOCHAT_DATASETS`` or
``../shared/datasets``); without them the sections that need them say so or are left out.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent

__all__ = ["RUNS", "Run", "main", "stale_headlines"]


@dataclass(frozen=True)
class Run:
    """One benchmark invocation: its name (``--only``), script, arguments, and whether it is fast."""

    name: str
    script: str
    args: tuple[str, ...] = ()
    quick: bool = True

    def command(self) -> list[str]:
        return [sys.executable, str(HERE / self.script), *self.args, "--write"]

    def shown(self) -> str:
        return " ".join(["python", f"benchmarks/{self.script}", *self.args, "--write"])


_PEERS = ("--recognizers", "ours-fast,ours-oriented,dollar1,dollarpy")
# dollarpy is pure Python (tens of ms per recognition): on the $1 logs it runs 1 trial with 2
# tests per gesture; the mid-air set is small enough for 3 trials of 12.
RUNS: tuple[Run, ...] = (
    Run("interpreter", "interpreter_bench.py"),
    Run("estop_soak", "estop_soak.py"),
    Run("vision", "vision_bench.py"),
    Run("gesture_speed", "gesture_speed.py"),
    Run("sim_divers", "sim_divers.py"),
    Run("estop_disarm", "estop_disarm.py"),
    Run("signal_trials", "signal_trials.py", quick=False),
    Run("camera_stream", "camera_stream.py", quick=False),
    Run("unseen_divers", "unseen_divers.py", quick=False),
    Run("generalisation", "generalisation.py", quick=False),
    Run("programs", "programs.py", ("--divers", "3"), quick=False),
    Run("verdict", "verdict_rule.py", quick=False),
    Run("signals", "signals.py"),
    Run("enrolment", "enrolment.py", ("--trials", "2"), quick=False),
    Run("gesture_accuracy-dollar", "gesture_accuracy.py",
        ("--trials", "3", "--datasets", "dollar", *_PEERS, "--slow-trials", "1", "--slow-max-tests", "2"), quick=False),
    Run("gesture_accuracy-midair", "gesture_accuracy.py",
        ("--trials", "3", "--datasets", "midair", *_PEERS, "--slow-trials", "3", "--slow-max-tests", "12"),
        quick=False),
    Run("gesture_accuracy-sim", "gesture_accuracy.py",
        ("--trials", "3", "--datasets", "sim", "--recognizers", "ours-fast,ours-paper,dollar1,dollarpy",
         "--slow-trials", "1", "--slow-max-tests", "1"), quick=False),
)  # fmt: skip


def stale_headlines(readme: str, page: str) -> list[str]:
    """The figures of the README's headline table that the performance page no longer shows."""
    if "## Headline figures" not in readme:
        return []
    section = readme.split("## Headline figures", 1)[1].split("\n## ", 1)[0]
    rows = [r for r in section.splitlines() if r.startswith("|") and not r.startswith("|---")][1:]
    stale = []
    for row in rows:
        for number in re.findall(r"\d[\d,.]*\d|\d", row.split("|", 2)[2]):
            if number not in page:
                stale.append(f"{number} ({row.split('|')[1].strip()})")
    return stale


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="only the fast benchmarks (no accuracy protocol runs)")
    ap.add_argument("--only", help="comma list of run names (see --list)")
    ap.add_argument("--list", action="store_true", help="print the runs and their commands, run nothing")
    args = ap.parse_args(argv)
    runs = [r for r in RUNS if r.quick or not args.quick]
    if args.only:
        wanted = {w.strip() for w in args.only.split(",") if w.strip()}
        unknown = wanted - {r.name for r in RUNS}
        if unknown:
            print(f"unknown run(s): {', '.join(sorted(unknown))}; expected some of: "
                  f"{', '.join(r.name for r in RUNS)}", file=sys.stderr)  # fmt: skip
            return 2
        runs = [r for r in RUNS if r.name in wanted]
    if args.list:
        for r in runs:
            print(f"{r.name:26} {r.shown()}")
        return 0
    took: list[tuple[Run, float, int]] = []
    for r in runs:
        print(f"== {r.name}: {r.shown()}", flush=True)
        t0 = time.perf_counter()
        rc = subprocess.call(r.command(), cwd=HERE.parent)
        took.append((r, time.perf_counter() - t0, rc))
    print("\nrun                        seconds  exit")
    for r, seconds, rc in took:
        print(f"{r.name:26} {seconds:8.0f}  {rc}")
    page = HERE.parent / "docs" / "performance.md"
    if page.is_file():
        stale = stale_headlines((HERE.parent / "README.md").read_text(encoding="utf-8"), page.read_text("utf-8"))
        if stale:
            print("\nREADME.md's headline figures not on docs/performance.md any more (update the README):")
            for s in stale:
                print(f"  {s}")
    return 1 if any(rc for *_, rc in took) else 0


if __name__ == "__main__":
    sys.exit(main())
