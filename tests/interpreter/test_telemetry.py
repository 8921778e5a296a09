"""Telemetry beside the trace (run --telemetry) and robochat plot."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from robochat.cli import main
from robochat.errors import DataFileError
from robochat.interpreter.telemetry import TelemetryWriter, read_telemetry

SQUARE = Path(__file__).parents[2] / "examples" / "square.rc"


@pytest.mark.slow
def test_run_samples_the_simulator_at_10_hz_beside_the_plan(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    tel, trace = tmp_path / "t.jsonl", tmp_path / "trace.jsonl"
    argv = ["run", str(SQUARE), "--profile", "bluerov2", "--telemetry", str(tel), "--trace", str(trace), "-q"]
    assert main(argv) == 0
    samples, planned, actions = read_telemetry(tel)
    assert actions == [] and len(planned) == 1
    ts = [s["t"] for s in samples]
    assert ts == sorted(ts) and ts[0] == 0.0
    assert ts[-1] == pytest.approx(planned[0]["path"][-1][0])  # to the plan's end (56.4 s)
    assert (len(ts) - 1) / (ts[-1] - ts[0]) >= 5.0
    assert {s["pose_source"] for s in samples} == {"simulated"}
    end = samples[-1]["pose"]
    assert abs(end["x"]) < 1e-6 and abs(end["y"]) < 1e-6  # the square closes
    with trace.open("a") as f:  # a trace may hold signals to the diver between its actions
        f.write(json.dumps({"type": "signal", "t": 1.0, "signal": "finished", "detail": ""}) + "\n")
    out = tmp_path / "p.png"
    assert main(["plot", str(tel), str(trace), "--out", str(out)]) == 0
    assert out.stat().st_size > 10_000
    assert "8 actions" in capsys.readouterr().out


def test_a_cut_program_is_sampled_up_to_the_cut(tmp_path: Path) -> None:
    prog = tmp_path / "p.rc"
    prog.write_text("5 DURATION HOVER EXECUTE 1 0 DEPTH GOTO_DEPTH EXECUTE\n")
    tel = tmp_path / "t.jsonl"
    assert main(["run", str(prog), "--telemetry", str(tel), "-q"]) == 0
    samples, planned, _ = read_telemetry(tel)
    assert [p["program"] for p in planned] == [1, 2]
    assert max(s["pose"]["depth"] for s in samples) == pytest.approx(10.0)


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("not json", "not JSON"),
        ('{"type": "sample", "t": 1}', "a sample needs"),
        ('{"type": "planned", "t0": 0, "path": [[0, 1]]}', "a planned record needs"),
        ('{"type": "weather"}', "unknown record type 'weather'"),
        ('{"seq": 1, "t_start": 0, "t_end": "x", "pose": {}}', "a trace record needs"),
    ],
)
def test_bad_lines_are_named(tmp_path: Path, line: str, message: str) -> None:
    f = tmp_path / "t.jsonl"
    f.write_text(json.dumps({"type": "sample", "t": 0, "pose": {"x": 0, "y": 0, "depth": 0, "heading": 0}}) + "\n"
                 + line + "\n")  # fmt: skip
    with pytest.raises(DataFileError, match=message) as err:
        read_telemetry(f)
    assert err.value.line == 2


def test_plot_refuses_nothing_to_draw_and_a_missing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    empty = tmp_path / "e.jsonl"
    empty.write_text("")
    assert main(["plot", str(empty), "--out", str(tmp_path / "p.png")]) == 2
    assert main(["plot", str(tmp_path / "missing.jsonl"), "--out", str(tmp_path / "p.png")]) == 2
    assert "nothing to draw" in capsys.readouterr().err


@given(st.lists(st.floats(0.001, 0.5), min_size=1, max_size=200), st.sampled_from([5.0, 10.0, 20.0]))
def test_samples_are_due_at_the_rate_on_the_robots_clock(steps: list[float], rate: float) -> None:
    import io

    w = TelemetryWriter(io.StringIO(), rate=rate)
    t, taken = 0.0, []
    for dt in steps:
        if w.due(t):
            taken.append(t)
        t += dt
    assert taken[0] == 0.0
    gaps = [b - a for a, b in zip(taken, taken[1:], strict=False)]
    # Never faster than the rate on average, never a gap longer than a period plus one poll.
    assert len(taken) <= t * rate + 1
    assert all(g <= 1.0 / rate + max(steps) + 1e-9 for g in gaps)


def test_the_rate_is_bounded() -> None:
    import io

    with pytest.raises(ValueError, match="5..100 Hz"):
        TelemetryWriter(io.StringIO(), rate=2.0)
